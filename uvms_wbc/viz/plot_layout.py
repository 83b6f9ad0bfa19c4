"""The margins of a run's figure, set from a few measured texts instead of matplotlib's constrained layout.

Constrained layout finds the margins by laying out every tick of every panel before the figure is drawn (and
drawing lays them out again): on a run's figures it took about a third of the time. Our figures have one
shape (panels stacked in one column, sharing the time axis, a title above, an optional figure legend below),
so :func:`fit` needs only: the widest y tick label and the y axis label of each panel (left margin), the title
(top), the x tick labels, the x axis label and the figure legend (bottom). Each is measured once with the Agg
renderer (text extents, no tick objects made); the figure legend is put at the bottom centre, in fewer columns
where it would be wider than the figure.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.font_manager import FontProperties

PAD = 0.06
"""[in] space between the measured pieces and around the figure's edge."""
RIGHT = 0.18
"""[in] right margin (the last x tick label reaches past the panel's edge)."""
MINOR_DECADES = 4.0
"""A log axis spanning more decades than this gets no minor ticks (unlabelled, 8 per decade: noise)."""
SPACE = 0.15
"""[in] vertical space between two panels."""


def _text_size(fig: Figure, text: str, props: FontProperties, renderer: Any) -> tuple[float, float]:
    """(width, height) [in] of ``text`` (lines 1.2 font sizes apart) in font ``props``, mathtext where a line
    has two ``$``."""
    if not text:
        return 0.0, 0.0
    sizes = [
        renderer.get_text_width_height_descent(line or " ", props, ismath=line.count("$") >= 2)[:2]
        for line in text.split("\n")
    ]
    w = max(s[0] for s in sizes)
    h = sum(s[1] for s in sizes) + (len(sizes) - 1) * 0.2 * props.get_size_in_points() * fig.dpi / 72.0
    return w / fig.dpi, h / fig.dpi


def _tick_font(axis: str) -> FontProperties:
    """The font of the ``axis`` ("x" or "y") tick labels in the current style."""
    from matplotlib import rcParams
    from matplotlib.font_manager import FontProperties

    return FontProperties(size=rcParams[f"{axis}tick.labelsize"])


def _tick_labels(ax: Axes, axis: str) -> list[str]:
    """The major tick labels ``axis`` ("x" or "y") of ``ax`` will draw at its current limits."""
    which = ax.xaxis if axis == "x" else ax.yaxis
    lo, hi = sorted(ax.get_xlim() if axis == "x" else ax.get_ylim())
    locs = [v for v in which.get_major_locator()() if lo - 1e-12 * abs(hi - lo) <= v <= hi + 1e-12 * abs(hi - lo)]
    return [s for s in which.get_major_formatter().format_ticks(locs) if s]


def _ylabel_extent(fig: Figure, label: Any, renderer: Any) -> float:
    """Extent [in] of a y axis label away from its axis (its height when vertical, its width when not)."""
    w, h = _text_size(fig, label.get_text(), label.get_fontproperties(), renderer)
    return w if abs(label.get_rotation() % 180.0 - 90.0) > 45.0 else h


def _trim_minor_ticks(ax: Axes) -> None:
    """No minor ticks on a log y axis spanning more than :data:`MINOR_DECADES` decades."""
    import math

    from matplotlib.ticker import NullLocator

    if ax.get_yscale() != "log":
        return
    lo, hi = sorted(ax.get_ylim())
    if lo > 0 and math.log10(hi / lo) > MINOR_DECADES:
        ax.yaxis.set_minor_locator(NullLocator())


def _points(name: str) -> float:
    """An rcParams length [pt] in inches."""
    from matplotlib import rcParams

    return float(rcParams[name]) / 72.0


def fit(fig: Figure) -> None:
    """Set the margins of ``fig`` (panels in one column) so its tick labels, axis labels, title and figure
    legend all show, and put the figure legend at the bottom centre."""
    renderer = fig.canvas.get_renderer()
    width, height = fig.get_size_inches()
    axes = [ax for ax in fig.axes if ax.get_visible()]
    for ax in axes:
        _trim_minor_ticks(ax)
    ytick = _points("ytick.major.size") + _points("ytick.major.pad")
    left = PAD
    for ax in axes:
        ticks = max((_text_size(fig, s, _tick_font("y"), renderer)[0] for s in _tick_labels(ax, "y")), default=0.0)
        label = _ylabel_extent(fig, ax.yaxis.label, renderer)
        left = max(left, PAD + label + (_points("axes.labelpad") if label else 0.0) + ticks + ytick)
    top = PAD
    title = fig._suptitle
    if title is not None and title.get_text():
        top += (1.0 - title.get_position()[1]) * height
        top += _text_size(fig, title.get_text(), title.get_fontproperties(), renderer)[1] + PAD
    bottom = PAD
    for i, legend in enumerate(list(fig.legends)):
        legend.set_loc("lower center")
        legend.set_bbox_to_anchor((0.5, 0.0), transform=fig.transFigure)
        ncols = legend._ncols
        while ncols > 1 and legend.get_window_extent(renderer).width / fig.dpi > width - 2 * PAD:
            ncols -= 1  # wider than the figure: the same entries in fewer columns (a legend is laid out once)
            handles, labels = legend.legend_handles, [t.get_text() for t in legend.get_texts()]
            legend.remove()
            legend = fig.legend(
                handles,
                labels,
                loc="lower center",
                ncols=ncols,
                bbox_to_anchor=(0.5, 0.0),
                bbox_transform=fig.transFigure,
            )
            fig.legends.insert(i, fig.legends.pop())
        bottom = max(bottom, legend.get_window_extent(renderer).y1 / fig.dpi + PAD)
    if axes:
        last = axes[-1]
        ticks = max((_text_size(fig, s, _tick_font("x"), renderer)[1] for s in _tick_labels(last, "x")), default=0.0)
        bottom += ticks + _points("xtick.major.size") + _points("xtick.major.pad") + 0.02
        xlabel = last.xaxis.label
        if xlabel.get_text():
            bottom += _text_size(fig, xlabel.get_text(), xlabel.get_fontproperties(), renderer)[1]
            bottom += _points("axes.labelpad") + 0.02
    rows = max(len(axes), 1)
    panel = max(height - top - bottom - SPACE * (rows - 1), 0.3 * rows) / rows
    fig.subplots_adjust(
        left=min(left / width, 0.6),
        right=1.0 - RIGHT / width,
        top=1.0 - top / height,
        bottom=min(bottom / height, 0.6),
        hspace=SPACE / panel,
    )
