"""Scenario files: the shipped ones (:func:`builtin_scenarios`), one loaded by name or path
(:func:`load_scenario`) or read from its text (:func:`parse_scenario`), and ``extends``: a file built on
another, their tables merged (:func:`raw_scenario`), with ``[model]`` paths resolved against the folder of the
file that gives them.
"""

from __future__ import annotations

import os
import unicodedata
from pathlib import Path

from uvms_wbc.config_reader import decode_toml_text, is_file, loads_toml, read_bytes, show
from uvms_wbc.exceptions import ModelFileError, ParameterError
from uvms_wbc.model.loader import resolve_package_path
from uvms_wbc.package_data import scenarios_dir
from uvms_wbc.sim.scenario.parsing import file_label, parse_table
from uvms_wbc.sim.scenario.types import Scenario
from uvms_wbc.suggestions import did_you_mean
from uvms_wbc.tasks.plugins import is_file_entry


def builtin_scenarios() -> dict[str, Path]:
    """The shipped scenarios by name."""
    return {p.stem: p for p in sorted(scenarios_dir().glob("*.toml"))}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A shipped scenario by name (``fixed-contact``, ``moving-contact``, ``gain-study``, ``transition``, ...) or
    a TOML file by path."""
    if not isinstance(name_or_path, str | os.PathLike):
        raise ParameterError(f"load_scenario: expected a scenario name or a file path, got "
                             f"{type(name_or_path).__name__} {name_or_path!r:.60}")
    shipped = builtin_scenarios()
    if str(name_or_path) in shipped:
        path = shipped[str(name_or_path)]
    else:
        path = Path(name_or_path)
        if not is_file(path, "scenario file"):
            raise ModelFileError(f"no scenario {show(str(name_or_path))}{did_you_mean(str(name_or_path), shipped)}: "
                                 f"not a file, and not one of {', '.join(sorted(shipped))}")
    return parse_scenario(read_text(path), path)


#: how many files an ``extends`` chain may hold (a scenario, its parent, ...): our choice, far beyond any use
MAX_EXTENDS = 32


def read_text(path: Path) -> str:
    """The UTF-8 text of a scenario file; an unreadable or non-UTF-8 file raises :class:`ModelFileError` naming
    it (and the offset of the first bad byte)."""
    return decode_toml_text(read_bytes(path, "scenario file"), str(path))


#: Keys that say the same thing in other units: a child table giving one of a group replaces the parent's
#: others (a parent's ``joints_deg`` does not clash with the child's ``joints``).
ALTERNATIVE_KEYS: tuple[frozenset[str], ...] = (frozenset({"joints", "joints_deg"}),)


def _without_replaced_alternatives(base: dict, over: dict) -> dict:
    """``base`` without the keys that ``over`` replaces by giving an alternative of theirs."""
    drop = {k for group in ALTERNATIVE_KEYS if group & over.keys() for k in group - over.keys()}
    return {k: v for k, v in base.items() if k not in drop}


#: Keys sized for one robot that ``extends`` does not pass on: a scenario that wants them writes them itself
#: (the paper's 10 N end-effector disturbance would fling a 1 kg arm on a child that only changed the robot).
NOT_INHERITED: tuple[tuple[str, str], ...] = (("plant", "disturbance"),)


def _without_robot_specific(base: dict) -> dict:
    """The parent's table without the keys of :data:`NOT_INHERITED`."""
    out = dict(base)
    for table, key in NOT_INHERITED:
        if isinstance(out.get(table), dict) and key in out[table]:
            out[table] = {k: v for k, v in out[table].items() if k != key}
    return out


def _merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``: tables merged key by key; ``[[tasks]]`` merged by task name (a child's table
    with a parent's name changes that task's keys, a new name adds a task), ``[[obstacles]]`` by obstacle name
    likewise; anything else replaced (so a child's ``[[stack.events]]`` replaces the parent's list). A key of
    :data:`ALTERNATIVE_KEYS` replaces its alternatives: a child's ``joints`` drops the parent's ``joints_deg``."""
    out = _without_replaced_alternatives(base, over)
    for key, value in over.items():
        old = out.get(key)
        if key in ("tasks", "obstacles") and isinstance(value, list) and isinstance(old, list):
            merged = [dict(t) if isinstance(t, dict) else t for t in old]
            names = [t.get("name") if isinstance(t, dict) else None for t in merged]
            for t in value:
                if isinstance(t, dict) and t.get("name") is not None and t.get("name") in names:
                    i = names.index(t["name"])
                    merged[i] = {**_without_replaced_alternatives(merged[i], t), **t}
                else:
                    merged.append(t)
            out[key] = merged
        else:
            out[key] = _merge(old, value) if isinstance(value, dict) and isinstance(old, dict) else value
    return out


def raw_scenario(text: str, path: Path | None, seen: tuple[str, ...] = ()) -> dict:
    """The TOML table of a scenario, with ``extends = "<name or file>"`` resolved (tables merged; a chain of at
    most :data:`MAX_EXTENDS` files). A file that extends another without a ``name`` of its own is named after
    its file (never after its parent). Relative ``[model]`` paths are resolved against the folder of the file
    that gives them."""
    where = file_label(path)
    raw = loads_toml(text, where)
    model = raw.get("model")
    if isinstance(model, dict) and path is not None:
        for key in ("urdf", "params", "vision"):
            if isinstance(model.get(key), str):
                _check_file_name(model[key], f"{where}.model.{key}")
                shipped = resolve_package_path(model[key])
                model[key] = str(shipped if shipped is not None else (path.parent / model[key]).resolve())
    plugins = raw.get("plugins")
    if isinstance(plugins, list):         # .py files relative to the file that lists them (checked when read)
        folder = path.parent if path is not None else None
        raw["plugins"] = [str(_plugin_path(p, folder)) if isinstance(p, str) and is_file_entry(p.strip()) else p
                          for p in plugins]
    base_name = raw.pop("extends", None)
    if base_name is None:
        return raw
    if not isinstance(base_name, str):
        raise ParameterError(f"{where}.extends: expected a scenario name or file, got {show(base_name)}")
    _check_file_name(base_name, f"{where}.extends")
    if base_name in seen:
        raise ParameterError(f"{where}.extends: a cycle through {show(base_name)}")
    if len(seen) + 1 >= MAX_EXTENDS:
        raise ParameterError(f"{where}.extends: a chain of more than {MAX_EXTENDS} files, each extending the next "
                             f"(at {show(base_name)})")
    shipped = builtin_scenarios()
    base_path = shipped.get(base_name) or ((path.parent if path else Path.cwd()) / base_name)
    if not is_file(base_path, f"{where}.extends:"):
        hint = did_you_mean(base_name, shipped)
        raise ModelFileError(f"{where}.extends: no scenario {show(base_name)}{hint}: not a file next to it, and not "
                             f"one of the shipped {', '.join(sorted(shipped))}")
    if "name" not in raw:
        raw["name"] = path.stem if path is not None else f"{base_name}-variant"
    base = _without_robot_specific(raw_scenario(read_text(base_path), base_path, (*seen, base_name)))
    try:
        merged = _merge(base, raw)
    except RecursionError:
        raise ParameterError(f"{where}: tables nested too deep to merge with {show(base_name)}") from None
    if isinstance(base.get("plugins"), list) and isinstance(raw.get("plugins"), list):
        merged["plugins"] = base["plugins"] + [p for p in raw["plugins"] if p not in base["plugins"]]
    return merged


def _plugin_path(entry: str, folder: Path | None) -> Path:
    """A plugin file's path, relative ones against the folder of the scenario file that lists it."""
    p = Path(entry.strip()).expanduser()
    return (p if p.is_absolute() else (folder if folder is not None else Path.cwd()) / p).resolve()


def _check_file_name(text: str, where: str) -> None:
    """Refuse an empty file name or one with control characters (a NUL cannot name a file)."""
    if not text.strip() or any(unicodedata.category(c) == "Cc" for c in text):
        raise ParameterError(f"{where}: expected a file name, got {show(text)}")


def parse_scenario(text: str, path: Path | None = None) -> Scenario:
    """A scenario from its TOML text (``path`` names it in errors, resolves ``extends`` and ``[model]``)."""
    if not isinstance(text, str):
        raise ParameterError(f"parse_scenario: expected the TOML text as a str, got {type(text).__name__}")
    return parse_table(raw_scenario(text, path), text, path)
