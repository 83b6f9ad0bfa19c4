"""What the command line changes on a scenario: ``--set KEY=VALUE[,VALUE...]`` (:func:`parse_assignment`,
:func:`parse_value`), applied to the scenario's text and read again through every check
(:func:`with_overrides`), ``--urdf/--params/--vision``, another robot for the same scenario
(:func:`with_model`), and ``--plugin``, task plugins on top of the file's (:func:`with_plugins`).
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

from uvms_wbc.config_reader import is_file
from uvms_wbc.exceptions import ModelFileError, ParameterError
from uvms_wbc.sim.scenario.files import raw_scenario
from uvms_wbc.sim.scenario.parsing import parse_table
from uvms_wbc.sim.scenario.types import ModelSection, Scenario
from uvms_wbc.tasks.plugins import load_plugins


def parse_value(text: str) -> object:
    """A value given on the command line, read as TOML reads one (a number, ``true``/``false``, a quoted string,
    an array); anything else is taken as a bare string (``tool`` = ``"tool"``)."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def parse_assignment(text: str) -> tuple[str, list]:
    """``"plant.force_filter_hz=0.4,5"`` -> ``("plant.force_filter_hz", [0.4, 5.0])``: a dotted key of the
    scenario file and one or more comma-separated values (commas inside ``[...]`` or quotes do not split)."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise ParameterError(f"--set {text!r}: expected KEY=VALUE[,VALUE...] with a dotted key of the scenario "
                             "file, e.g. plant.force_filter_hz=0.4")
    parts, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(values):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(values[start:i])
            start = i + 1
    parts.append(values[start:])
    if depth != 0 or quote or any(not v.strip() for v in parts):
        raise ParameterError(f"--set {text!r}: unbalanced brackets or quotes, or an empty value")
    return key, [parse_value(v.strip()) for v in parts]


def _apply_override(raw: dict, key: str, value: object) -> None:
    """Set the dotted ``key`` in the raw table; ``tasks.<name>.<key>`` addresses a [[tasks]] table by name and
    ``stack.events.<i>.<key>`` an event by its index."""
    *tables, leaf = key.split(".")
    table: Any = raw
    for i, part in enumerate(tables):
        if isinstance(table, list):
            if part.isdigit() and int(part) < len(table):
                table = table[int(part)]
                continue
            named = [t for t in table if isinstance(t, dict) and t.get("name") == part]
            if not named:
                names = [t.get("name") for t in table if isinstance(t, dict)]
                raise ParameterError(f"--set {key}: no entry '{part}' in {'.'.join(tables[:i])} "
                                     f"({', '.join(str(n) for n in names)})")
            table = named[0]
            continue
        nxt = table.setdefault(part, {})
        if not isinstance(nxt, dict | list):
            raise ParameterError(f"--set {key}: '{part}' is a value in the scenario, not a table")
        table = nxt
    if isinstance(table, list):
        raise ParameterError(f"--set {key}: '{tables[-1]}' is a list of tables; name one entry "
                             f"({tables[-1]}.<name>.{leaf})")
    table[leaf] = value


def with_overrides(scenario: Scenario, overrides: dict[str, object]) -> Scenario:
    """The scenario re-read from its TOML text with ``overrides`` (dotted key -> value, e.g.
    ``{"plant.force_filter_hz": 5.0, "tasks.L_f.row": "a_n"}``) set on top, through the same checks as a file's
    keys: a misspelled key or a bad value raises :class:`ParameterError` naming the override (``--set KEY``).
    Changes made to the object in code (not in its text) are not kept."""
    if not overrides:
        return scenario
    if not scenario.source_text:
        raise ParameterError(f"scenario {scenario.name!r} has no source text to apply overrides to")
    raw = raw_scenario(scenario.source_text, scenario.source)
    # The text is the file as written: the overrides already applied to ``scenario`` go on again first, so
    # overriding an overridden scenario keeps both sets (a later value of the same key wins).
    keys = tuple(scenario.overrides) + tuple(overrides.items())
    for key, value in keys:
        _apply_override(raw, key, value)
    parsed = parse_table(raw, scenario.source_text, scenario.source, overridden=tuple(k for k, _ in keys))
    plugins = tuple(dict.fromkeys(parsed.plugins + scenario.plugins))   # --plugin's survive the re-read
    return replace(parsed, model=_keep_model(parsed.model, scenario.model), overrides=keys, plugins=plugins)


def with_plugins(scenario: Scenario, entries: Iterable[str], base: Path | None = None) -> Scenario:
    """The scenario with the task plugins ``entries`` (the command line's ``--plugin``: ``.py`` files relative
    to ``base``, default the working folder, or module names) loaded here and added to its own, so that every
    process that builds its runs loads them too. Load them before the scenario's file is read when its tasks
    need them (:func:`uvms_wbc.tasks.plugins.load_plugins`)."""
    added = load_plugins(entries, base, "--plugin")
    if not added:
        return scenario
    return replace(scenario, plugins=tuple(dict.fromkeys(scenario.plugins + added)))


def _keep_model(parsed: ModelSection, given: ModelSection) -> ModelSection:
    """A model chosen with :func:`with_model` survives a re-read from the text."""
    return given if given != ModelSection() and parsed == ModelSection() else parsed


def with_model(scenario: Scenario, urdf: str | Path | None = None, params: str | Path | None = None,
               vision: str | Path | None = None) -> Scenario:
    """The scenario on another robot: ``urdf``/``params``/``vision`` replace those of ``[model]`` (the
    command line's ``--urdf/--params``; paths relative to the working folder). A URDF given without params
    drops the scenario's params (they belong to its robot)."""
    m = scenario.model
    if urdf is not None:
        m = replace(m, urdf=Path(urdf).resolve(), params=None)
    if params is not None:
        m = replace(m, params=Path(params).resolve())
    if vision is not None:
        m = replace(m, vision=Path(vision).resolve())
    for label, p in (("--urdf", m.urdf), ("--params", m.params), ("--vision", m.vision)):
        if p is not None and not is_file(p, f"{label}:"):
            raise ModelFileError(f"{label}: no file {p}")
    return replace(scenario, model=m)
