"""What the command line writes next to a run file: the figures and the offline replay (callbacks for
:func:`uvms_wbc.sim.experiments.run_one` and :func:`~uvms_wbc.sim.experiments.compare`), and a sweep's box plots
(:func:`sweep_figures`), drawn on the process's figure workers (:mod:`uvms_wbc.viz.figure_workers`).

With both wanted and two cores or more, a run's figures are drawn in the two workers (the stack's figures in
one, the paper's in the other) while this process writes ``replay.html`` (matplotlib is not thread-safe across
figures, so processes, not threads). The workers are launched when :func:`run_outputs` is called, before the
run, and set matplotlib up while the run is simulated; they are kept for the next run of the process (a
comparison's) and end with it.
"""

from __future__ import annotations

import sys
import time
import warnings
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

from uvms_wbc.viz import figure_workers as workers
from uvms_wbc.viz.plots import FIGURES, PAPER_FIGURES, STACK_FIGURES, plot_comparisons, plot_run
from uvms_wbc.viz.replay import write_replay_html

GROUPS = (tuple(STACK_FIGURES), tuple(PAPER_FIGURES))
"""The figures each worker draws (by file name)."""


def _figures_in_worker(run_dir: Path, only: tuple[str, ...] | None = None
                       ) -> tuple[list[Path], list[str], str | None, float]:
    """``plot_run(run_dir, only=only)`` in a worker: the paths, the warnings' messages, the error (or None)
    and the time it took [s]."""
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            paths = plot_run(run_dir, only=only)
        except Exception as exc:          # reported by the parent, as a failure in the parent would be
            return [], [str(w.message) for w in caught], f"{type(exc).__name__}: {exc}", time.perf_counter() - start
    return paths, [str(w.message) for w in caught], None, time.perf_counter() - start


def _size(nbytes: int) -> str:
    return f"{nbytes / 1e6:.1f} MB" if nbytes >= 1e5 else f"{nbytes / 1e3:.0f} kB"


def warn(message: str) -> None:
    """One line on stderr: an output that could not be written (the run itself is complete)."""
    print(f"uvms-wbc: warning: {message}", file=sys.stderr)


class RunOutputs:
    """Writes a run folder's PNG figures and/or ``replay.html`` when called with it (see :func:`run_outputs`).

    ``defer``: the call starts the figures in the workers, writes the replay and returns; :meth:`finish` waits for
    them and reports. A comparison so draws one run's figures while the next run is simulated. Without
    ``defer`` each call finishes its outputs before it returns."""

    def __init__(self, plots: bool, replay: bool, say: Callable[[str], None], report: Callable[[str], None] | None,
                 pool: ProcessPoolExecutor | None, defer: bool = False):
        self.plots, self.replay, self.say, self.report = plots, replay, say, report
        self._pool = pool
        self.defer = defer
        self._open: list[_Started] = []

    def __call__(self, run_dir: Path) -> None:
        self._open.append(self._start(Path(run_dir)))
        if not self.defer:
            self.finish()

    def finish(self) -> None:
        """Wait for every started output (in the order of the runs) and report each run's line."""
        while self._open:
            self._end(self._open.pop(0))

    def _start(self, run_dir: Path) -> _Started:
        started = _Started(run_dir, time.perf_counter())
        if self.plots and self._pool is not None:
            try:
                # absolute: the workers were started earlier and need not share this process's folder
                folder = run_dir.resolve()
                started.pending = [self._pool.submit(_figures_in_worker, folder, group) for group in GROUPS]
            except RuntimeError:            # the workers are gone (shut down or broken): draw them here
                started.pending = []
            for job in started.pending:     # when each was done (a deferred one is collected later)
                job.add_done_callback(lambda _, done=started.done: done.append(time.perf_counter()))
        if self.plots and not started.pending:
            began = time.perf_counter()
            try:
                started.figures = plot_run(run_dir)
            except Exception as exc:          # any failure of an output: the run and its other outputs stand
                self.say(f"{run_dir}: the figures not written ({type(exc).__name__}: {exc})")
            started.took["figures"] = time.perf_counter() - began
        if self.replay:
            began = time.perf_counter()
            try:
                started.page = write_replay_html(run_dir)
            except Exception as exc:
                self.say(f"{run_dir}: replay.html not written ({type(exc).__name__}: {exc})")
            started.took["replay"] = time.perf_counter() - began
        started.done.append(time.perf_counter())
        return started

    def _end(self, started: _Started) -> None:
        run_dir, took = started.run_dir, started.took
        figures = started.figures
        if started.pending:
            figures, messages, errors, times = [], [], [], []
            for job, group in zip(started.pending, GROUPS, strict=True):
                try:
                    paths, said, error, took_s = job.result()
                except Exception as exc:          # the worker died: draw its figures here
                    paths, said, error, took_s = [], [], None, float("nan")
                    try:
                        paths = plot_run(run_dir, only=group)
                    except Exception as inner:
                        error = f"{type(inner).__name__}: {inner} (after the figure worker failed: {exc})"
                    started.done.append(time.perf_counter())
                figures += paths
                messages += [m for m in said if m not in messages]
                errors += [error] if error is not None and error not in errors else []
                times.append(took_s)
            took["figures"] = max(times)
            figures = sorted(figures, key=lambda p: list(FIGURES).index(p.name) if p.name in FIGURES else 99)
            for message in messages:
                warnings.warn(message, RuntimeWarning, stacklevel=2)
            for error in errors:
                self.say(f"{run_dir}: the figures not written ({error})")
        if self.report is not None:
            parts = [f"{len(figures)} figures ({took['figures']:.2f} s)"] if self.plots else []
            page = started.page
            if isinstance(page, Path) and page.is_file():
                parts.append(f"replay.html {_size(page.stat().st_size)} ({took['replay']:.2f} s)")
            if parts:       # from the call to the last output written (not to this report, which may come later)
                self.report(f"outputs: {', '.join(parts)} in {max(started.done) - started.start:.2f} s")


class _Started:
    """The outputs of one run folder under way: the figure jobs, what was written here, the times [s]."""

    def __init__(self, run_dir: Path, start: float):
        self.run_dir, self.start = run_dir, start
        self.pending: list[Future] = []
        self.figures: list[Path] = []
        self.page: Path | None = None
        self.took = {"figures": float("nan"), "replay": float("nan")}
        self.done: list[float] = []     # perf_counter() as each part was written (the figure jobs, this process)


def run_outputs(plots: bool = True, replay: bool = True, say: Callable[[str], None] = warn,
                report: Callable[[str], None] | None = print, parallel: bool | None = None, *,
                defer: bool = False) -> RunOutputs | None:
    """``f(run_dir)`` writing the PNG figures and/or ``replay.html`` (``None`` if neither is wanted), and
    reporting one line through ``report`` (what was written, the replay's size, the time it took from the
    call).

    ``parallel`` (default: with both outputs and two cores or more) draws the figures in worker processes while
    the replay is written (the module doc); ``defer`` (with them) leaves the figures drawing when the call
    returns, until :meth:`RunOutputs.finish`. The run file is the result: an output that fails is reported
    through ``say`` (one line naming the output and the error) and the others are still written; nothing is
    raised."""
    if not plots and not replay:
        return None
    if parallel is None:
        parallel = plots and replay and workers.cores() >= 2
    pool = workers.figure_workers() if parallel else None
    return RunOutputs(plots, replay, say, report, pool, defer=defer and pool is not None)


def comparison_output(plots: bool = True, say: Callable[[str], None] = warn
                      ) -> Callable[[dict[str, Path], Path], object] | None:
    """``f({label: run_dir}, out_dir)`` writing the comparison's figures into ``out_dir`` (``None`` without
    plots): the task errors overlaid for every scenario, the contact force where the runs press on a wall
    (:func:`~uvms_wbc.viz.plots.plot_comparisons`). A figure that fails is reported through ``say``."""
    if not plots:
        return None

    def write(runs: dict[str, Path], out_dir: Path) -> object:
        try:
            return plot_comparisons(runs, out_dir)
        except Exception as exc:          # the runs and their table stand
            say(f"{out_dir}: the comparison figures not written ({type(exc).__name__}: {exc})")
            return None

    return write


def sweep_figures(table: dict, out_dir: Path, say: Callable[[str], None] = warn) -> list[Path]:
    """A sweep's box plots (:func:`uvms_wbc.viz.sweep_plots.plot_sweep`) into ``out_dir``, the metrics shared
    out between the figure workers when they run (else drawn here); one that fails in a worker is drawn here.
    Returns the paths in the metrics' order."""
    from uvms_wbc.viz.sweep_plots import plot_sweep, sweep_metrics

    metrics = sweep_metrics(table)
    pool = workers.running()
    if pool is None or len(metrics) < 2:
        return plot_sweep(table, out_dir)
    shares = [metrics[i::workers.WORKERS] for i in range(workers.WORKERS)]
    try:
        jobs = [pool.submit(plot_sweep, table, Path(out_dir).resolve(), share) for share in shares]
    except RuntimeError:                  # the workers are gone: draw them here
        return plot_sweep(table, out_dir)
    paths: list[Path] = []
    for job, share in zip(jobs, shares, strict=True):
        try:
            paths += job.result()
        except Exception as exc:          # the worker died or failed: these figures here
            say(f"{out_dir}: box plots redrawn here after a figure worker failed ({type(exc).__name__}: {exc})")
            paths += plot_sweep(table, out_dir, share)
    order = {f"sweep_{m}.png": i for i, m in enumerate(metrics)}
    return sorted(paths, key=lambda p: order.get(Path(p).name, len(order)))
