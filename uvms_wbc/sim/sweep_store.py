"""The cases of a sweep on disk: one JSON line per finished case in ``cases.jsonl``, written the moment the case
ends (append, flush, fsync), so that an interrupt, a killed client or a crashed machine loses only the cases in
flight. A case is known by its key: a hash of the scenario's parameters, the overrides, the seed, the run label
(controller or gain case) and the simulated duration; running the same sweep again skips every key already there.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from uvms_wbc import strict_json
from uvms_wbc.sim.scenario import Scenario

CASES_FILE = "cases.jsonl"
_NOT_PARAMETERS = ("source_text", "source", "overrides", "description")
"""Scenario fields that do not change a run (the text is represented by what it resolves to)."""


def _plain(x: Any) -> Any:
    """A JSON-able copy of a scenario field (arrays as lists, dataclasses as dicts)."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.floating | np.integer):
        return x.item()
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    return x


def scenario_hash(scenario: Scenario) -> str:
    """16 hex digits of the SHA-256 of every parameter of ``scenario`` as its file (and any file it extends)
    resolves them, and of its plugin files' bytes: an edit to either that changes a value, or to a plugin,
    changes the hash; a comment in the scenario does not."""
    params = {f.name: _plain(getattr(scenario, f.name)) for f in dataclasses.fields(scenario)
              if f.name not in _NOT_PARAMETERS}
    # keys added later enter only when used, so that the cases of a scenario without them keep their keys
    if scenario.plugins:
        params["plugin_files"] = [_file_digest(p) for p in scenario.plugins if p.endswith(".py")]
    else:
        del params["plugins"]
    for task in params["tasks"]:
        if task.get("tolerance") is None:
            task.pop("tolerance", None)
    return hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()[:16]


def _file_digest(path: str) -> str:
    """The SHA-256 of a plugin file's bytes (an edit to the task's code changes the cases' keys); "" if it
    cannot be read here (the case then fails on its worker, naming the file)."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ""


def case_key(scenario_digest: str, overrides: Mapping[str, Any], seed: int, label: str,
             duration: float | None) -> str:
    """The identity of one case: what decides its result (``duration`` None = the scenario's own)."""
    ident = {"scenario": scenario_digest, "overrides": sorted((k, _plain(v)) for k, v in overrides.items()),
             "seed": int(seed), "label": label, "duration": None if duration is None else float(duration)}
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:20]


class CaseStore:
    """``cases.jsonl`` in a sweep's folder: :meth:`append` one record (a dict with ``key``), :meth:`load` all."""

    def __init__(self, folder: str | Path):
        self.path = Path(folder) / CASES_FILE

    def append(self, record: Mapping[str, Any]) -> None:
        """Write one record as one line and make it durable before returning."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        line = strict_json.dumps(dict(record)) + "\n"
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())

    def load(self) -> dict[str, dict]:
        """The records by key (a later line of the same key wins). A line cut short by a crash during its write
        is skipped with a warning (its case runs again)."""
        if not self.path.is_file():
            return {}
        records: dict[str, dict] = {}
        for number, line in enumerate(self.path.read_text(encoding="utf-8").splitlines(), 1):
            if not line.strip():
                continue
            try:
                record = strict_json.loads(line)
                records[record["key"]] = record
            except (json.JSONDecodeError, KeyError, TypeError):
                warnings.warn(f"{self.path}:{number}: not a whole case record (cut short?); that case runs again",
                              stacklevel=2)
        return records


def finished(records: Mapping[str, dict], keys: Iterable[str], retry_failed: bool = False) -> set[str]:
    """The keys among ``keys`` that need not run again: recorded, and done (or failed, unless ``retry_failed``)."""
    return {k for k in keys if k in records and (records[k].get("status") == "done" or not retry_failed)}
