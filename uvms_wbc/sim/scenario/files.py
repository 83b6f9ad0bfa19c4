"""Scenario files: the shipped ones (:func:`builtin_scenarios`), one loaded by name or path
(:func:`load_scenario`) or read from its text (:func:`parse_scenario`), and ``extends``: a file built on
another, their tables merged (:func:`raw_scenario`), with ``[model]`` paths resolved against the folder of the
file that gives them.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from uvms_wbc.exceptions import ModelFileError, ParameterError
from uvms_wbc.model.loader import resolve_package_path
from uvms_wbc.package_data import scenarios_dir
from uvms_wbc.sim.scenario.parsing import parse_table
from uvms_wbc.sim.scenario.types import Scenario
from uvms_wbc.suggestions import did_you_mean


def builtin_scenarios() -> dict[str, Path]:
    """The shipped scenarios by name."""
    return {p.stem: p for p in sorted(scenarios_dir().glob("*.toml"))}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A shipped scenario by name (``fixed-contact``, ``moving-contact``, ``gain-study``, ``transition``, ...) or
    a TOML file by path."""
    shipped = builtin_scenarios()
    if str(name_or_path) in shipped:
        path = shipped[str(name_or_path)]
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise ModelFileError(f"no scenario '{name_or_path}'{did_you_mean(str(name_or_path), shipped)}: not a "
                                 f"file, and not one of {', '.join(sorted(shipped))}")
    return parse_scenario(path.read_text(), path)


def _merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``: tables merged key by key; ``[[tasks]]`` merged by task name (a child's table
    with a parent's name changes that task's keys, a new name adds a task); anything else replaced (so a child's
    ``[[stack.events]]`` replaces the parent's list)."""
    out = dict(base)
    for key, value in over.items():
        old = out.get(key)
        if key == "tasks" and isinstance(value, list) and isinstance(old, list):
            merged = [dict(t) for t in old]
            names = [t.get("name") for t in merged]
            for t in value:
                if isinstance(t, dict) and t.get("name") in names:
                    i = names.index(t["name"])
                    merged[i] = {**merged[i], **t}
                else:
                    merged.append(t)
            out[key] = merged
        else:
            out[key] = _merge(old, value) if isinstance(value, dict) and isinstance(old, dict) else value
    return out


def raw_scenario(text: str, path: Path | None, seen: tuple[str, ...] = ()) -> dict:
    """The TOML table of a scenario, with ``extends = "<name or file>"`` resolved (tables merged). A file that
    extends another without a ``name`` of its own is named after its file (never after its parent). Relative
    ``[model]`` paths are resolved against the folder of the file that gives them."""
    where = path.name if path else "<scenario>"
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{where}: malformed TOML: {exc}") from exc
    model = raw.get("model")
    if isinstance(model, dict) and path is not None:
        for key in ("urdf", "params", "vision"):
            if isinstance(model.get(key), str):
                shipped = resolve_package_path(model[key])
                model[key] = str(shipped if shipped is not None else (path.parent / model[key]).resolve())
    base_name = raw.pop("extends", None)
    if base_name is None:
        return raw
    if not isinstance(base_name, str):
        raise ParameterError(f"{where}.extends: expected a scenario name or file, got {base_name!r}")
    if base_name in seen:
        raise ParameterError(f"{where}.extends: a cycle through '{base_name}'")
    shipped = builtin_scenarios()
    base_path = shipped.get(base_name) or ((path.parent if path else Path.cwd()) / base_name)
    if not base_path.is_file():
        hint = did_you_mean(base_name, shipped)
        raise ModelFileError(f"{where}.extends: no scenario '{base_name}'{hint}: not a file next to it, and not "
                             f"one of the shipped {', '.join(sorted(shipped))}")
    if "name" not in raw:
        raw["name"] = path.stem if path is not None else f"{base_name}-variant"
    return _merge(raw_scenario(base_path.read_text(), base_path, (*seen, base_name)), raw)


def parse_scenario(text: str, path: Path | None = None) -> Scenario:
    """A scenario from its TOML text (``path`` names it in errors, resolves ``extends`` and ``[model]``)."""
    return parse_table(raw_scenario(text, path), text, path)
