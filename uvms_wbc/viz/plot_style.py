"""What every figure of a run shares: matplotlib set up once per process (the Agg canvas attached to each
:class:`~matplotlib.figure.Figure`, no pyplot state, no display, one style applied while a figure is drawn),
the decimation of long series to what the pixels can show, the marks of the stack's events and blends, and the
titles (a paper figure number only on the paper's scenarios).

Decimation (:func:`decimate`): a line never needs more points than the figure has pixel columns. Each column
keeps its first sample's time order and its minimum and maximum (min/max decimation), so the line drawn from
the decimated series has the same envelope, column by column, as the full one; a non-finite sample is kept
where it breaks the line.
"""

from __future__ import annotations

import contextvars
import functools
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from uvms_wbc.sim.recorder import RunFileError
from uvms_wbc.viz.run_data import ReplayRun

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: resolution of the PNGs [dots per inch] and their width [in]: 960 pixel columns
DPI = 120
WIDTH = 8.0
#: the pixel columns of a figure: the most points a line of it needs per extremum (:func:`decimate`)
COLUMNS = int(WIDTH * DPI)
#: zlib level of the PNGs: 1 writes them in a third of the time of the default 6, about 1.3 times larger
PNG_COMPRESSION = 1
#: legible at 100 %: 9 pt text, 8 pt ticks and legends at 120 dpi
STYLE = {"font.size": 9.0, "axes.titlesize": 9.0, "axes.labelsize": 9.0, "legend.fontsize": 8.0,
         "xtick.labelsize": 8.0, "ytick.labelsize": 8.0, "figure.titlesize": 10.0, "lines.linewidth": 1.2,
         "axes.grid": True, "grid.alpha": 0.3, "legend.framealpha": 0.85}
#: the shipped scenarios that are the paper's (Liu et al. 2025, Sec. 5): only their titles cite its figures
PAPER_SCENARIOS = frozenset({"fixed-contact", "moving-contact", "gain-study", "transition",
                             "transition-slow-thrusters"})
REF_STYLE = {"linestyle": "--", "linewidth": 1.2, "color": "0.25"}
BLEND_STYLE = {"color": "#f5d76e", "alpha": 0.35, "linewidth": 0}
#: line styles of the runs of a comparison, in their order: widest first, so that each drawn later, narrower
#: and above it, never hides one under another
RUN_STYLES = ({"color": "tab:blue", "linestyle": "-", "linewidth": 2.6},
              {"color": "tab:red", "linestyle": "--", "linewidth": 1.7},
              {"color": "tab:green", "linestyle": ":", "linewidth": 1.6},
              {"color": "tab:purple", "linestyle": "-.", "linewidth": 1.2},
              {"color": "tab:brown", "linestyle": (0, (1, 1)), "linewidth": 1.0})
#: colours and line styles of the stack's events, in their order
EVENT_STYLES = (("tab:purple", ":"), ("tab:olive", "--"), ("tab:cyan", "-."), ("tab:pink", ":"),
                ("tab:gray", "--"), ("tab:brown", "-."))


class PlotError(RunFileError):
    """A run lacks what a plot needs (the message names the channel)."""


@functools.cache
def _matplotlib() -> tuple[Any, Any, Any]:
    """matplotlib, its Figure and the Agg canvas, imported once per process."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    return matplotlib, Figure, FigureCanvasAgg


F = TypeVar("F", bound=Callable[..., Any])
_FULL = contextvars.ContextVar("full_resolution", default=False)


@contextmanager
def full_resolution() -> Iterator[None]:
    """Lines drawn from every sample (no :func:`decimate`) while in effect (``uvms-wbc plot --full``)."""
    token = _FULL.set(True)
    try:
        yield
    finally:
        _FULL.reset(token)


def warm_up() -> None:
    """Import matplotlib and fill its caches once per process (the fonts, the mathtext of log tick labels, the
    Agg canvas): a small figure with a log axis and a legend, drawn and dropped."""
    _, Figure, FigureCanvasAgg = _matplotlib()
    with _styled():
        fig = Figure(figsize=(2.0, 1.5), dpi=DPI)
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        ax.plot([0.0, 1.0], [1e-3, 1.0], label="x [m]")
        ax.set_yscale("log")
        ax.legend()
        fig.suptitle("warm-up — x")
        fig.canvas.draw()


def styled(draw: F) -> F:
    """``draw`` run with :data:`STYLE` in effect (matplotlib's own settings are left as they were)."""
    @functools.wraps(draw)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with _styled():
            return draw(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


@contextmanager
def _styled() -> Iterator[None]:
    matplotlib = _matplotlib()[0]
    with matplotlib.rc_context(STYLE):
        yield


def figure(rows: int, height: float = 2.3) -> tuple[Figure, list[Axes]]:
    """A figure :data:`WIDTH` inches wide on the Agg canvas with ``rows`` panels sharing the time axis."""
    _, Figure, FigureCanvasAgg = _matplotlib()
    fig = Figure(figsize=(WIDTH, 1.0 + height * rows))          # margins set by plot_layout.fit on saving
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, list(axes)


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG at :data:`DPI` (its folder made if needed), its margins fitted to its texts
    (:func:`uvms_wbc.viz.plot_layout.fit`); zlib level :data:`PNG_COMPRESSION`."""
    from uvms_wbc.viz.plot_layout import fit

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.set_dpi(DPI)
    fit(fig)
    fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESSION})
    return path


# ---------------------------------------------------------------------- decimation
def decimate(x: np.ndarray, y: np.ndarray, columns: int = COLUMNS) -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` reduced to at most about ``2 columns`` points (plus one per gap): in each of ``columns``
    equal stretches of ``x`` (increasing), the samples at ``y``'s minimum and maximum, in time order, and the
    first non-finite sample (a gap in the line). A series short enough is returned as it is."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = x.size
    if n <= 2 * columns or columns < 1 or not x[-1] > x[0]:
        return x, y
    edges = np.linspace(x[0], x[-1], columns + 1)
    column = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, columns - 1)
    finite = np.isfinite(y)
    starts = np.flatnonzero(np.concatenate([[True], column[1:] != column[:-1]]))
    low = np.lexsort((np.where(finite, y, np.inf), column))[starts]        # the minimum of each column
    high = np.lexsort((np.where(finite, -y, np.inf), column))[starts]      # and its maximum
    keep = [low, high, [0, n - 1]]
    if not finite.all():
        gaps = np.flatnonzero(~finite)
        keep.append(gaps[np.concatenate([[True], column[gaps][1:] != column[gaps][:-1]])])
    rows = np.unique(np.concatenate(keep).astype(int))
    return x[rows], y[rows]


def line(ax: Axes, x: np.ndarray, y: np.ndarray, **style: Any) -> Any:
    """``ax.plot`` of the decimated series (:func:`decimate`; every sample under :func:`full_resolution`);
    returns the line."""
    xd, yd = (np.asarray(x, float), np.asarray(y, float)) if _FULL.get() else decimate(x, y)
    return ax.plot(xd, yd, **style)[0]


# ---------------------------------------------------------------------- the stack's marks
def spans(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[(start, stop)]`` row ranges where ``mask`` is True (stop exclusive)."""
    edges = np.diff(np.concatenate([[0], np.asarray(mask).astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def blend_rows(run: ReplayRun) -> np.ndarray:
    """(K,) True where the stack blends: a level recorded ``blending``, or a finite ``alpha`` in a phase that
    is not HWBC's direct switch (run files written before the ``blending`` status)."""
    k = len(run.t)
    out = np.zeros(k, bool)
    status = run.get("level_status")
    if status is not None and status.ndim == 2 and status.shape[0] == k:
        out |= (status == 3).any(axis=1)
    alpha = run.get("alpha")
    if alpha is not None and alpha.ndim == 1 and alpha.shape[0] == k:
        moving = np.isfinite(alpha)
        phase, names = run.get("phase"), run.attrs.get("phase_names")
        if phase is not None and isinstance(names, list) and "direct" in names and phase.shape[0] == k:
            moving &= phase != names.index("direct")
        out |= moving
    return out


def shade_blends(ax: Axes, run: ReplayRun, label: bool = False) -> None:
    """Shade the rows where the stack blends (:func:`blend_rows`) on ``ax``."""
    t = run.t
    for i, (a, b) in enumerate(spans(blend_rows(run))):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], **BLEND_STYLE, label="blend" if label and i == 0 else None)


def events(run: ReplayRun) -> list[tuple[float, str]]:
    """The run's logged events (``events`` attribute) as ``(t [s], what)``."""
    raw = run.attrs.get("events")
    out = []
    for e in raw if isinstance(raw, list) else []:
        try:
            out.append((float(e["t"]), str(e.get("what", ""))))
        except (KeyError, TypeError, ValueError):
            continue
    return out


def mark_events(ax: Axes, run: ReplayRun, label: bool = False) -> None:
    """A vertical line at each of the run's events (one style each, named in the legend with ``label``)."""
    for i, (t, what) in enumerate(events(run)):
        color, style = EVENT_STYLES[i % len(EVENT_STYLES)]
        ax.axvline(t, color=color, linestyle=style, linewidth=1.4,
                   label=f"{what} ({t:.2f} s)" if label else None)


# ---------------------------------------------------------------------- names and titles
def controller_name(run: ReplayRun) -> str:
    """The run's controller in upper case, as the tables and the paper write it (``""`` if unknown)."""
    return str(run.attrs.get("controller") or "").upper()


def run_label(label: str, run: ReplayRun) -> str:
    """A comparison's name of one run: its controller in upper case, with the case's label when it differs
    (a gain study's ``case2 (CWBC)``)."""
    controller = controller_name(run)
    return controller if label.lower() == controller.lower() else f"{label} ({controller})" if controller else label


def scenario_name(run: ReplayRun) -> str:
    """The run's scenario name (its folder's name if the file does not say)."""
    return str(run.attrs.get("scenario_name") or run.path.parent.name)


def is_paper_scenario(run: ReplayRun) -> bool:
    """Whether the run is one of the paper's scenarios (:data:`PAPER_SCENARIOS`)."""
    return scenario_name(run) in PAPER_SCENARIOS


def title(run: ReplayRun, what: str, paper: str = "") -> str:
    """``what — scenario, CONTROLLER``, a line on an early stop, and ``[paper]`` on the paper's scenarios."""
    controller = controller_name(run)
    text = f"{what} — {scenario_name(run)}" + (f", {controller}" if controller else "")
    if not run.complete:
        text += f"\n(stopped early at t = {float(run.t[-1]):.2f} s: {run.stop_reason})"
    return f"{text}   [{paper}]" if paper and is_paper_scenario(run) else text


def need(run: ReplayRun, name: str, columns: int | None = None) -> np.ndarray:
    """Channel ``name`` of the run, with at least ``columns`` columns; :class:`PlotError` naming it if not."""
    a = run.get(name)
    if a is None:
        raise PlotError(f"{run.path}: channel '{name}' missing")
    if columns is not None and (a.ndim != 2 or a.shape[1] < columns):
        raise PlotError(f"{run.path}: channel '{name}' has shape {a.shape}, expected (rows, {columns})")
    return a


def with_unit(name: str, unit: str | None) -> str:
    """``name [unit]``, or ``name [-]`` without a unit (every axis carries one)."""
    return f"{name} [{unit or '-'}]"
