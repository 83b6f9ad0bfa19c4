"""The process's figure workers: two processes that draw matplotlib figures (a run's, a comparison's, a
sweep's box plots) while this process goes on.

They come from a fork server (a fresh interpreter given this process's ``sys.path``, so the same ``uvms_wbc``,
that imports the figure modules once and forks the workers from that single-threaded state), never forked from
this process, which may hold threads. :func:`figure_workers` launches them from a thread, so that the fork
server's imports (about a second) do not hold up the caller; each worker sets matplotlib up once. Ctrl-C is
the parent's: the workers ignore it and the fork server starts with it blocked. They end with the process.
"""

from __future__ import annotations

import atexit
import os
import threading
from concurrent.futures import ProcessPoolExecutor

_POOL: ProcessPoolExecutor | None = None


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def _warm_up() -> None:
    """The worker's start: Ctrl-C left to the parent (a terminal sends it to the whole process group; the parent
    stops the run, keeps its file and shuts the workers down, which would otherwise each print a
    KeyboardInterrupt traceback), then matplotlib imported and set up once (backend, style, font cache)."""
    import signal

    from uvms_wbc.viz.plot_style import warm_up

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm_up()


WORKERS = 2
"""Figure workers (a run's figures split in two: the stack's and the paper's, about the same work each)."""
PRELOAD = ["uvms_wbc.viz.plots", "matplotlib.figure", "matplotlib.backends.backend_agg", "h5py"]
"""What the fork server imports once for every worker."""


def _pool() -> ProcessPoolExecutor | None:
    """The figure workers (launched on the first call), or None where they cannot start."""
    global _POOL
    if _POOL is None:
        import multiprocessing

        try:
            context = multiprocessing.get_context("forkserver")
            context.set_forkserver_preload(PRELOAD)
            _POOL = ProcessPoolExecutor(WORKERS, mp_context=context, initializer=_warm_up)
            # launched from a thread: launching a worker waits for the fork server's imports (about a second),
            # which the caller spends simulating instead; not a daemon: an exit waits for the launch to end (a
            # process that ended while a worker was being forked would leave that worker a traceback on stderr)
            threading.Thread(target=_start_workers, args=(_POOL,), name="uvms-wbc figure workers").start()
        except (OSError, RuntimeError, ValueError):
            _POOL = None
            return None
        atexit.register(_POOL.shutdown, wait=False, cancel_futures=True)
    return _POOL


def _start_workers(pool: ProcessPoolExecutor) -> None:
    """Launch the pool's workers (a job each). A pool that cannot start breaks, and a figure job then fails to
    be submitted or to run, and the caller draws those figures itself (:class:`uvms_wbc.viz.outputs.RunOutputs`,
    :func:`uvms_wbc.viz.outputs.sweep_figures`).

    SIGINT is blocked in this thread, and so in the fork server it starts and the workers that server forks
    (a signal mask is inherited through fork and exec): a Ctrl-C sent to the process group while the server
    imports the figure modules would end it with a traceback. The parent handles Ctrl-C."""
    import signal

    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        for _ in range(WORKERS):
            pool.submit(int)
    except (OSError, RuntimeError, ValueError):
        pass


def figure_workers() -> ProcessPoolExecutor | None:
    """The process's figure workers, launched now if they are not yet (from a thread: this returns at once), or
    ``None`` where they cannot start. The callers launch them on two cores or more (:func:`cores`): the run
    outputs when they draw in parallel, a sweep before its cases for its box plots."""
    return _pool()


def running() -> ProcessPoolExecutor | None:
    """The figure workers if :func:`figure_workers` launched them, else ``None`` (nothing is launched here)."""
    return _POOL
