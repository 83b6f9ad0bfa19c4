"""Preloaded into each worker process of a local sweep cluster (``dask_setup`` is distributed's preload hook).

Ctrl-C in a terminal sends SIGINT to the whole process group, the local cluster's worker processes included:
they ignore it, so that only the client stops (it cancels the cases in flight and closes the cluster) and the
workers do not each print a traceback.
"""

from __future__ import annotations

import signal
import threading


def dask_setup(worker: object) -> None:
    """Ignore SIGINT in this worker process (signals can only be set from the main thread)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
