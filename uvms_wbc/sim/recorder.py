"""Run files: an HDF5 file written incrementally during a run, and its reader.

Layout of ``run.h5`` (every dataset has one row per recorded step; ``K`` rows):

- datasets named by the channels the simulator declares (``t``, ``q``, ``v``, ``zeta_ref``, ``tau``,
  ``thrust``, ``s``, ``s_ref``, ``force_true``, ``force_measured``, ``alpha``, ...), each ``(K, *shape)``,
  chunked and resizable, flushed to disk every ``flush_every`` rows, so a run that stops early (or dies)
  keeps what it had recorded up to the last flush;
- file attributes: ``schema`` (this format's version), ``complete`` (False until the run ends normally),
  ``stop_reason`` (why it ended), and whatever metadata the simulator passes (scenario text, seed,
  package version, ...), JSON-encoded when not a plain string or number.

No pickle anywhere: every value is an array or a string.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from uvms_wbc.exceptions import UvmsWbcError

SCHEMA = "uvms_wbc.run/1"


class RunFileError(UvmsWbcError):
    """A run file (or folder) is missing, unreadable, or lacks what the reader needs."""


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
        self._file = h5py.File(self.path, "w")
        self._file.attrs["schema"] = SCHEMA
        self._file.attrs["complete"] = False
        self._file.attrs["stop_reason"] = "running"
        for key, value in (attrs or {}).items():
            self._file.attrs[key] = _encode(value)
        self._shapes = {name: tuple(shape) for name, (shape, _) in channels.items()}
        self._dsets = {}
        for name, (shape, dtype) in channels.items():
            chunk = (max(1, min(flush_every, 4096)), *shape)
            self._dsets[name] = self._file.create_dataset(
                name, shape=(0, *shape), maxshape=(None, *shape), dtype=dtype, chunks=chunk)
        self._buffer: dict[str, list] = {name: [] for name in channels}
        self._flush_every = flush_every
        self._pending = 0
        self.rows = 0

    def set_attr(self, key: str, value: Any) -> None:
        self._file.attrs[key] = _encode(value)

    def append(self, **row: Any) -> None:
        """One row: a value for every declared channel (missing or extra names are an error)."""
        if row.keys() != self._buffer.keys():
            missing = sorted(set(self._buffer) - set(row))
            extra = sorted(set(row) - set(self._buffer))
            raise RunFileError(f"recorder row: missing channels {missing}, unknown channels {extra}")
        for name, value in row.items():
            self._buffer[name].append(value)
        self.rows += 1
        self._pending += 1
        if self._pending >= self._flush_every:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows and flush the file to disk."""
        for name, rows in self._buffer.items():
            if not rows:
                continue
            block = np.asarray(rows, dtype=self._dsets[name].dtype).reshape(len(rows), *self._shapes[name])
            ds = self._dsets[name]
            start = ds.shape[0]
            ds.resize(start + block.shape[0], axis=0)
            ds[start:] = block
            rows.clear()
        self._pending = 0
        self._file.flush()

    def close(self, complete: bool, reason: str) -> None:
        """Flush, mark the run complete (or not) with the reason it stopped, and close the file."""
        if not self._file.id.valid:
            return
        self.flush()
        self._file.attrs["complete"] = bool(complete)
        self._file.attrs["stop_reason"] = reason
        self._file.close()

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is not None:
            self.close(False, f"{type(exc).__name__}: {exc}")
        else:
            self.close(True, "finished")


@dataclass
class Run:
    """A run file read back: ``arrays`` by channel name, ``attrs`` (JSON values decoded), ``path``."""

    path: Path
    arrays: dict[str, np.ndarray]
    attrs: dict[str, Any]

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.arrays[name]
        except KeyError:
            raise RunFileError(f"{self.path}: no channel '{name}' (has {', '.join(sorted(self.arrays))})") from None

    @property
    def complete(self) -> bool:
        return bool(self.attrs.get("complete", False))

    def __len__(self) -> int:
        return int(self.arrays["t"].shape[0]) if "t" in self.arrays else 0


def load_run(path: str | Path, require: tuple[str, ...] = ("t",)) -> Run:
    """Read a run file (or the ``run.h5`` inside a run folder); ``require`` names channels that must exist.
    Rows are truncated to the shortest channel, so a run that stopped mid-flush still reads consistently."""
    path = Path(path)
    if path.is_dir():
        path = path / "run.h5"
    if not path.is_file():
        raise RunFileError(f"run file not found: {path}")
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("schema") != SCHEMA:
                raise RunFileError(f"{path}: not a uvms_wbc run file (schema {f.attrs.get('schema')!r})")
            arrays = {name: f[name][()] for name in f if isinstance(f[name], h5py.Dataset)}
            attrs = {key: _decode(value) for key, value in f.attrs.items()}
    except (OSError, KeyError) as exc:
        raise RunFileError(f"{path}: unreadable run file: {exc}") from exc
    missing = [name for name in require if name not in arrays]
    if missing:
        raise RunFileError(f"{path}: missing channel(s) {', '.join(missing)}")
    if arrays:
        k = min(a.shape[0] for a in arrays.values())
        arrays = {name: a[:k] for name, a in arrays.items()}
    return Run(path, arrays, attrs)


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
