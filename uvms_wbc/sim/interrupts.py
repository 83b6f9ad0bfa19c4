"""Ctrl-C held back while a run's files are being closed, so that they are closed whole."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Hold SIGINT (Ctrl-C) while the block runs and deliver it when the block ends.

    Without it a Ctrl-C that lands while a run file is being closed (the last rows, the stop reason, the
    metrics) leaves the file saying the run is still "running". Only the main thread can set signal handlers:
    elsewhere (a sweep's worker thread) the block runs as is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught:
            if callable(previous):
                previous(signal.SIGINT, None)         # Python's default handler raises KeyboardInterrupt
            elif previous == signal.SIG_DFL:
                raise KeyboardInterrupt
