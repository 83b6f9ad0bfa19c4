"""Run files: an HDF5 file written incrementally during a run, and its reader.

Layout of ``run.h5`` (every dataset has one row per recorded step; ``K`` rows):

- datasets named by the channels the simulator declares (``t``, ``q``, ``v``, ``zeta_ref``, ``tau``,
  ``thrust``, ``s``, ``s_ref``, ``force_true``, ``force_measured``, ``alpha``, ...), each ``(K, *shape)``,
  chunked and resizable, each chunk with a Fletcher-32 checksum (HDF5's ``fletcher32`` filter: a damaged
  file is refused by :func:`load_run`, naming the dataset, instead of being read as numbers), flushed to disk
  every ``flush_every`` rows, so a run that stops early (or dies) keeps what it had recorded up to the last
  flush;
- file attributes: ``schema`` (this format's version), ``complete`` (a boolean, False until the run ends normally),
  ``stop_reason`` (why it ended), and whatever metadata the simulator passes (scenario text, seed,
  package version, ...), JSON-encoded when not a plain string or number.

No pickle anywhere: every value is an array or a string.

:func:`load_run` refuses, with a :class:`RunFileError` naming the file and the problem, what the recorder never
writes: a channel that is a scalar or not real numbers, channels of different lengths beyond what a run
stopped while writing a flush leaves (see :func:`load_run`), a ``t`` that is not finite, a
``complete`` attribute that is not a boolean (and, for the replay and the plots, a ``t`` that does not increase:
:func:`check_time`).

A write that fails (disk full, quota, I/O error) raises :class:`RunFileWriteError` naming the cause; the
datasets are cut back to the rows of the last good flush and the file is closed with ``complete = False``
and that cause as ``stop_reason``. So that this last write has room on a full disk, the recorder keeps a
small reserve file beside the run file (``RESERVE_BYTES``), removed when it closes or when a write fails.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uvms_wbc.exceptions import UvmsWbcError

SCHEMA = "uvms_wbc.run/1"
RESERVE_BYTES = 1 << 20     # room for the closing metadata of a run file on a disk that filled up


class RunFileError(UvmsWbcError):
    """A run file (or folder) is missing, unreadable, damaged, or lacks what the reader needs."""


class RunFileWriteError(RunFileError):
    """A run file could not be written (disk full, I/O error): what was flushed before is kept."""


def _encode(value: Any) -> Any:
    if isinstance(value, str | int | float | bool | np.integer | np.floating):
        return value
    if isinstance(value, np.ndarray):
        return json.dumps(value.tolist())
    return json.dumps(value)


class RunRecorder:
    """Append rows of named channels to an HDF5 file; ``channels`` maps name -> (shape per row, dtype)."""

    def __init__(self, path: str | Path, channels: dict[str, tuple[tuple[int, ...], str]],
                 attrs: dict[str, Any] | None = None, flush_every: int = 250):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.failure: str | None = None
        import h5py  # here, not at import: h5py costs ~0.2 s, and a run without a file never needs it

        try:
            self._file = h5py.File(self.path, "w")
        except BlockingIOError:
            raise RunFileError(f"{self.path} is open in another process (a run writing into the same folder?)") \
                from None
        self._reserve = self.path.with_name(f".{self.path.name}.reserve")
        try:
            self._reserve.write_bytes(bytes(RESERVE_BYTES))
        except OSError as exc:
            self._release_reserve()
            self._file.close()
            raise RunFileWriteError(f"cannot write in {self.path.parent}: {exc.strerror or exc}") from None
        self._file.attrs["schema"] = SCHEMA
        self._file.attrs["complete"] = False
        self._file.attrs["stop_reason"] = "running"
        for key, value in (attrs or {}).items():
            self._file.attrs[key] = _encode(value)
        self._dsets = {}
        for name, (shape, dtype) in channels.items():
            chunk = (max(1, min(flush_every, 4096)), *shape)
            self._dsets[name] = self._file.create_dataset(
                name, shape=(0, *shape), maxshape=(None, *shape), dtype=dtype, chunks=chunk, fletcher32=True)
        # the rows since the last flush, in arrays of one flush's rows (a row is copied in, converted to the
        # channel's dtype as the dataset would convert it)
        self._buffer: dict[str, np.ndarray] = {name: np.empty((max(1, flush_every), *shape), dtype)
                                               for name, (shape, dtype) in channels.items()}
        self._flush_every = max(1, flush_every)
        self._pending = 0
        self.rows = 0

    @property
    def flush_every(self) -> int:
        """Rows per write to disk."""
        return self._flush_every

    def set_attr(self, key: str, value: Any) -> None:
        """Set the file attribute ``key`` (non-scalar values stored as JSON)."""
        self._file.attrs[key] = _encode(value)

    def append(self, **row: Any) -> None:
        """One row: a value for every declared channel (missing or extra names are an error)."""
        self._check_channels(row, "row")
        i = self._pending
        buffer = self._buffer
        for name, value in row.items():
            buffer[name][i] = value
        self.rows += 1
        self._pending += 1
        if self._pending >= self._flush_every:
            self.flush()

    def append_rows(self, columns: Mapping[str, np.ndarray]) -> None:
        """Rows already laid out by channel (each ``(count, *shape)``, ``count`` the same for every channel),
        written and flushed to disk at once: what :meth:`append` row by row and a :meth:`flush` do, without
        copying each row into the buffer first (the simulator keeps every row of a run anyway)."""
        self._check_channels(columns, "rows")
        counts = {len(block) for block in columns.values()}
        if len(counts) > 1:
            raise RunFileError(f"recorder rows: the channels have different row counts {sorted(counts)}")
        if self._pending:
            self.flush()
        count = counts.pop() if counts else 0
        self._write(columns, count)
        self.rows += count

    def _check_channels(self, given: Mapping[str, Any], what: str) -> None:
        """``given`` names every declared channel and no other (else :class:`RunFileError` naming both sides)."""
        if given.keys() != self._buffer.keys():
            missing = sorted(set(self._buffer) - set(given))
            extra = sorted(set(given) - set(self._buffer))
            raise RunFileError(f"recorder {what}: missing channels {missing}, unknown channels {extra}")

    def flush(self) -> None:
        """Write the buffered rows and flush the file to disk; on a failed write, cut every dataset back to
        the last good flush and raise :class:`RunFileWriteError` (the file stays open for :meth:`close`)."""
        self._write(self._buffer, self._pending)
        self._pending = 0

    def _write(self, columns: Mapping[str, np.ndarray], count: int) -> None:
        """The first ``count`` rows of every channel in ``columns`` written at the datasets' ends, the file
        flushed to disk; a failed write as :meth:`flush` says."""
        if self.failure is not None:
            raise RunFileWriteError(self.failure)
        kept = {name: ds.shape[0] for name, ds in self._dsets.items()}
        try:
            for name, rows in columns.items():
                if not count:
                    continue
                block = rows[:count]
                ds = self._dsets[name]
                start = ds.shape[0]
                ds.resize(start + block.shape[0], axis=0)
                ds[start:] = block
            self._file.flush()
        except (OSError, RuntimeError) as exc:      # h5py: OSError from a write, RuntimeError from a flush
            self._fail(exc, kept)
        except BaseException:
            # an interrupt (Ctrl-C) between two channels' writes: every channel back to the last flush (else the
            # closed file would hold channels a flush apart, one of them with a row resized but never written)
            self._cut_back(kept)
            raise

    def _cut_back(self, kept: dict[str, int]) -> None:
        """Every dataset back to its row count in ``kept`` (as far as the file still lets it be resized)."""
        for name, ds in self._dsets.items():
            with contextlib.suppress(OSError, RuntimeError, ValueError):
                ds.resize(kept[name], axis=0)

    def _fail(self, exc: Exception, kept: dict[str, int]) -> None:
        """After a failed write: free the reserve, drop the rows that did not make it, raise the cause."""
        self._release_reserve()
        cause = _write_cause(exc)
        rows = min(kept.values()) if kept else 0
        kept_t = ""
        if rows and "t" in self._dsets:
            with contextlib.suppress(OSError, RuntimeError, ValueError):
                kept_t = f", up to t = {float(self._dsets['t'][rows - 1]):.2f} s"
        self.failure = f"cannot write {self.path}: {cause}; the {rows} rows flushed before are kept{kept_t}"
        for ds in self._dsets.values():
            with contextlib.suppress(OSError, RuntimeError, ValueError):
                ds.resize(rows, axis=0)
        self._pending = 0
        raise RunFileWriteError(self.failure) from None

    def _release_reserve(self) -> None:
        with contextlib.suppress(OSError):
            self._reserve.unlink()

    def close(self, complete: bool, reason: str) -> None:
        """Flush, mark the run complete (or not) with the reason it stopped, and close the file. After a failed
        write the run is marked incomplete with that failure as the reason, whatever ``reason`` says."""
        if not self._file.id.valid:
            return
        try:
            if self.failure is None:
                try:
                    self.flush()
                except RunFileWriteError:
                    pass
            if self.failure is not None:
                complete, reason = False, self.failure
            self._release_reserve()
            self._file.attrs["complete"] = bool(complete)
            self._file.attrs["stop_reason"] = reason
        finally:
            self._release_reserve()
            try:
                self._file.close()
            except (OSError, RuntimeError) as exc:
                raise RunFileWriteError(f"cannot close {self.path}: {_write_cause(exc)}") from None

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is not None:
            self.close(False, f"{type(exc).__name__}: {exc}")
        else:
            self.close(True, "finished")


def _write_cause(exc: Exception) -> str:
    """The operating system's reason inside an h5py write error ("No space left on device" ...)."""
    text = str(exc)
    for errno_, name in ((28, "No space left on device (the disk is full)"), (122, "Disk quota exceeded"),
                         (5, "Input/output error")):
        if getattr(exc, "errno", None) == errno_ or f"errno = {errno_}," in text:
            return name
    return text.splitlines()[0] if text else type(exc).__name__


@dataclass
class Run:
    """A run file read back: ``arrays`` by channel name, ``attrs`` (JSON values decoded), ``path``."""

    path: Path
    arrays: dict[str, np.ndarray]
    attrs: dict[str, Any]
    #: what the reader noticed and worked round (channels cut to the rows every channel has)
    notes: list[str] = field(default_factory=list)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.arrays[name]
        except KeyError:
            raise RunFileError(f"{self.path}: no channel '{name}' (has {', '.join(sorted(self.arrays))})") from None

    @property
    def complete(self) -> bool:
        """Whether the run reached its end (the file's ``complete`` attribute; absent: False)."""
        return complete_flag(self.path, self.attrs)

    def __len__(self) -> int:
        return int(self.arrays["t"].shape[0]) if "t" in self.arrays else 0


def load_run(path: str | Path, require: tuple[str, ...] = ("t",)) -> Run:
    """Read a run file (or the ``run.h5`` inside a run folder); ``require`` names channels that must exist.

    A run stopped while it wrote a flush (killed between two channels' writes) has channels one flush apart:
    those written have the flush's rows, the others end at the flush before. It reads truncated to the rows
    every channel has, with a note in :attr:`Run.notes` (see :func:`_common_rows`).

    Raises:
        RunFileError: the file is missing, not a run file, unreadable or damaged (checksum), a required channel
            is missing, a channel is a scalar or not real numbers, a channel's length is off by more than that
            flush, ``t`` is not one finite value per row (that it increases is :func:`check_time`'s, for the
            replay and the plots), or ``complete`` is not a boolean. The message names the file and the channel
            or attribute.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "run.h5"
    if not path.is_file():
        raise RunFileError(f"run file not found: {path}")
    import h5py  # as in RunRecorder: only where a file is read

    flush_rows: dict[str, int] = {}
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("schema") != SCHEMA:
                raise RunFileError(f"{path}: not a uvms_wbc run file (schema {f.attrs.get('schema')!r})")
            arrays = {}
            for name in f:
                if isinstance(f[name], h5py.Dataset):
                    ds = f[name]
                    try:
                        arrays[name] = ds[()]
                    except OSError as exc:
                        text = str(exc).lower()         # HDF5: "filter returned failure during read"
                        damaged = "fletcher32" in text or "filter returned failure" in text
                        what = "checksum mismatch" if damaged else str(exc).splitlines()[0]
                        raise RunFileError(f"{path}: dataset '{name}' is damaged ({what}): the file cannot be "
                                           "trusted; run it again") from None
                    # the recorder's datasets are resizable along the rows, in chunks of one flush's rows
                    resizable = ds.chunks is not None and ds.ndim > 0 and ds.maxshape[0] is None
                    flush_rows[name] = int(ds.chunks[0]) if resizable else 0
            attrs = {key: _decode(value) for key, value in f.attrs.items()}
    except (OSError, KeyError) as exc:
        raise RunFileError(f"{path}: unreadable run file: {exc}") from exc
    missing = [name for name in require if name not in arrays]
    if missing:
        raise RunFileError(f"{path}: missing channel(s) {', '.join(missing)}")
    for name, a in arrays.items():
        if a.ndim == 0:
            raise RunFileError(f"{path}: channel '{name}' is a scalar (shape ()): a channel has one row per "
                               "recorded step")
        kinds = "iuf" if name == "t" else "biuf"
        if a.dtype.kind not in kinds:
            raise RunFileError(f"{path}: channel '{name}' holds {a.dtype} values, not real numbers")
    notes: list[str] = []
    if arrays:
        k = _common_rows(path, arrays, flush_rows, notes)
        arrays = {name: a[:k] for name, a in arrays.items()}
    if "t" in arrays:
        check_time(path, arrays["t"], increasing=False)     # any numbers round-trip; a replay needs them to rise
    complete_flag(path, attrs)
    return Run(path, arrays, attrs, notes)


def _common_rows(path: Path, arrays: dict[str, np.ndarray], flush_rows: dict[str, int], notes: list[str]) -> int:
    """The rows every channel has, when the channels' lengths are those a run stopped mid-flush leaves (a note
    in ``notes`` then); else :class:`RunFileError` naming the odd channel and both lengths.

    The recorder writes a flush channel by channel (:meth:`RunRecorder._write`), each in whole flushes of
    ``flush_every`` rows (the datasets' chunk rows; only the last flush of a run, at its end, is shorter). A
    run killed during a write leaves each channel at the flush before or after it: lengths at most one flush
    apart, the shorter ones ending on a whole flush. Anything else (a channel cut short, a stray dataset, a
    dataset not written by the recorder of a different length) is damage, not a truncated run."""
    ref = "t" if "t" in arrays else max(arrays, key=lambda name: arrays[name].shape[0])
    rows = arrays[ref].shape[0]
    block = flush_rows.get(ref, 0)
    lengths = {name: a.shape[0] for name, a in arrays.items()}
    hi, lo = max(lengths.values()), min(lengths.values())
    for name, n in lengths.items():
        short, far = min(n, rows), abs(n - rows)
        cut_mid_flush = block > 0 and flush_rows.get(name) == block and far <= block and short % block == 0
        if n != rows and not (cut_mid_flush and hi - lo <= block):
            slack = (f"one flush, {block} rows, apart, the shorter ending on a whole flush" if block else
                     "no rows apart: its datasets are not the recorder's")
            raise RunFileError(f"{path}: channel '{name}' has {n} rows but '{ref}' has {rows} (a run stopped "
                               f"while writing a flush leaves its channels {slack})")
    if hi != lo:
        shorter = [name for name, n in lengths.items() if n == lo]
        longer = "t" if lengths.get("t") == hi else next(name for name, n in lengths.items() if n == hi)
        names = ", ".join(f"'{name}'" for name in shorter)
        notes.append(f"channel{'s' if len(shorter) > 1 else ''} {names} "
                     f"{'have' if len(shorter) > 1 else 'has'} {lo} rows, '{longer}' has {hi}: the run stopped "
                     f"while writing a flush; read to row {lo}")
    return lo


def check_time(path: str | Path, t: np.ndarray, increasing: bool = True) -> None:
    """``t`` is one finite value per row and, with ``increasing``, each above the one before (as the simulator
    writes it, what a replay or a plot needs), else :class:`RunFileError` naming the file and the first bad
    row."""
    if t.ndim != 1:
        raise RunFileError(f"{path}: channel 't' has shape {t.shape}, expected (rows,)")
    finite = np.isfinite(t)
    if not finite.all():
        bad = int(np.argmin(finite))
        raise RunFileError(f"{path}: channel 't' is not finite at row {bad} ({t[bad]})")
    rises = np.diff(t) > 0
    if increasing and not rises.all():
        bad = int(np.argmin(rises))
        raise RunFileError(f"{path}: channel 't' does not increase at row {bad + 1} "
                           f"({t[bad]:.6g} s then {t[bad + 1]:.6g} s)")


def complete_flag(path: str | Path, attrs: Mapping[str, Any]) -> bool:
    """The ``complete`` attribute (False when absent): a boolean, as the recorder writes it, else
    :class:`RunFileError` (an array, a string such as ``"yes"``, a number)."""
    value = attrs.get("complete", False)
    if not isinstance(value, bool | np.bool_):
        shown = repr(value) if len(repr(value)) <= 60 else f"{repr(value)[:57]}..."
        raise RunFileError(f"{path}: attribute 'complete' is {shown} ({type(value).__name__}), not a boolean")
    return bool(value)


def _decode(value: Any) -> Any:
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, str) and value[:1] in "[{":
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    if isinstance(value, np.bool_):
        return bool(value)
    return value
