"""Output folders of runs and comparisons: claimed by one process at a time, and never overwritten silently.

:func:`claim` takes an exclusive lock on the folder (``flock`` on the folder itself, so no lock file is
left behind; released when the process ends, however it ends). A second ``uvms-wbc run`` or ``compare``
into a folder in use stops at once with :class:`FolderInUseError`, before it writes anything, so the first
run is untouched.

Our choice for a folder that already holds outputs: replace them, and say so. The outputs of the previous
run (or comparison) that the new one would write are removed first, so no figure or replay of the old run
is left beside the new run file (``--no-plots`` would otherwise keep stale figures); the caller prints the
list :func:`claim` returns. Files that are not ours are left alone.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.sim.recorder import load_run

try:
    import fcntl
except ImportError:  # pragma: no cover - not on Windows: no locking there
    fcntl = None

RUN_OUTPUTS = ("run.h5", "metrics.json", "replay.html", "*.png", ".run.h5.reserve")
"""What a run writes into its folder (glob patterns; the recorder's reserve is left only by a killed run)."""
COMPARISON_OUTPUTS = ("table.json", "table.md", "force_comparison.png", "task_errors_comparison.png")
"""What a comparison writes besides its run folders."""


class OutputFolderError(UvmsWbcError):
    """An output folder cannot be created or written."""


class FolderInUseError(OutputFolderError):
    """Another uvms-wbc process is writing into the output folder."""


def previous_outputs(folder: Path, runs: Iterable[str] = ("",)) -> list[Path]:
    """Our outputs already in ``folder``: the run files of each sub-folder in ``runs`` (``""`` = ``folder``
    itself) and, for a comparison, its table and figure."""
    found: list[Path] = []
    for sub in runs:
        base = folder / sub
        for pattern in RUN_OUTPUTS:
            found += sorted(p for p in base.glob(pattern) if p.is_file())
    if tuple(runs) != ("",):
        found += [folder / name for name in COMPARISON_OUTPUTS if (folder / name).is_file()]
    return found


@contextlib.contextmanager
def claim(folder: Path, runs: Iterable[str] = ("",)) -> Iterator[list[Path]]:
    """Create ``folder``, lock it for this process and remove the previous outputs (see the module doc);
    yields the removed paths. Raises :class:`FolderInUseError` if another process holds it."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder, os.O_RDONLY)
    except OSError as exc:
        raise OutputFolderError(f"cannot create the output folder {folder}: {exc.strerror or exc}") from None
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise FolderInUseError(f"the folder {folder} is in use by another uvms-wbc run: wait for it to "
                                       "end or choose another --out") from None
        old = previous_outputs(folder, list(runs))
        for path in old:
            path.unlink()
        yield old
    finally:
        os.close(fd)


def describe(removed: list[Path], folder: Path) -> str:
    """One line naming what :func:`claim` replaced in ``folder``."""
    names = [str(p.relative_to(folder)) for p in removed]
    shown = ", ".join(names[:6]) + (f" and {len(names) - 6} more" if len(names) > 6 else "")
    return f"replacing the previous outputs in {folder}: {shown}"


def last_time(folder: Path) -> float:
    """The last time [s] in the run file of ``folder`` (NaN if it cannot be read): what an interrupted run
    kept, even when the interrupt came between a row's bookkeeping and its write."""
    try:
        t = load_run(folder)["t"]
    except (UvmsWbcError, OSError, KeyError):
        return float("nan")
    return float(t[-1]) if len(t) else float("nan")
