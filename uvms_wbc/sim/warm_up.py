"""Imports done ahead of need, on a background thread, while a sweep's process waits for something else.

A sweep's client spends its cases waiting for results: the modules it needs only at the end (the statistics,
the box plots: SciPy, Matplotlib, about 1.5 s) are imported then (:func:`import_in_background`). A local
cluster's worker is preloaded with this module (:func:`dask_setup`): it starts importing the simulator as soon as
it is up, while it registers with the scheduler and the client checks it, instead of in its first case.
An import that fails in the background is not reported there: the same import fails again, and is reported,
where the module is used.
"""

from __future__ import annotations

import importlib
import threading
from collections.abc import Sequence

WORKER_MODULES = ("uvms_wbc.sim.sweep",)
"""What a sweep worker imports before its first case (the simulator, the solvers, the compiled core)."""


def _import_all(names: Sequence[str]) -> None:
    for name in names:
        try:
            importlib.import_module(name)
        except Exception:  # reported where the module is used (see the module doc)
            pass


def import_in_background(names: Sequence[str]) -> threading.Thread:
    """Start importing the modules ``names`` (dotted) on a daemon thread; returns the thread (started)."""
    thread = threading.Thread(target=_import_all, args=(tuple(names),), name="uvms-wbc-imports", daemon=True)
    thread.start()
    return thread


def dask_setup(worker: object) -> None:
    """distributed's preload hook: start importing :data:`WORKER_MODULES` in this worker process."""
    import_in_background(WORKER_MODULES)
