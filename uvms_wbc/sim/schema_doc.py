"""The scenario schema as Markdown, generated from the parser tables (:mod:`uvms_wbc.sim.scenario.schema`) and
the task registry: the README's schema tables are this text, and a test keeps them equal."""

from __future__ import annotations

from collections.abc import Iterable

from uvms_wbc.config_reader import MAX_NAME_LENGTH, Key
from uvms_wbc.sim.scenario.schema import (
    EVENT_KEYS,
    OBSTACLE_KEYS,
    OBSTACLE_SHAPE_KEYS,
    OPTIONAL_SECTIONS,
    ROOT_KEYS,
    SECTIONS,
    SIGNALS,
    TASK_KEYS,
)
from uvms_wbc.tasks import TASK_TYPES


def _default(key: Key) -> str:
    if key.required:
        return "required"
    if key.default is None:
        return "-"
    value = key.default
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(f'"{v}"' if isinstance(v, str) else f"{v:g}" for v in value) + "]"
    return f"{value:g}"


def _kind(key: Key) -> str:
    kind = key.kind if key.size is None else f"{key.kind} ({key.size})"
    return kind + (f": {' / '.join(key.choices)}" if key.choices else "")


def _range(key: Key) -> str:
    """The values a key allows, as the table shows them: its range (each entry's, for a vector), its length, a
    name's rules; ``-`` when only its kind and choices restrict it."""
    parts = []
    if isinstance(key.range, tuple):
        parts.append("; ".join(f"[{i}] {r.phrase()}" for i, r in enumerate(key.range)))
    elif key.range is not None:
        parts.append(("each " if key.kind == "vector" else "") + key.range.phrase())
    lo, hi = key.min_len, key.max_len
    if lo is not None or hi is not None:
        parts.append(f"{lo or 0} to {hi} entries" if hi is not None else f"at least {lo} entries")
    if key.kind == "name":
        parts.append(f"non-empty, at most {MAX_NAME_LENGTH} characters, no `/`, `\\`, `..`, leading `.` or "
                     "control character")
    elif key.nonempty:
        parts.append("non-empty")
    return ", ".join(parts).replace("|", "\\|") or "-"


def _table(keys: Iterable[Key]) -> list[str]:
    lines = ["| key | kind | default | allowed | meaning |", "|---|---|---|---|---|"]
    lines += [f"| `{k.name}` | {_kind(k)} | {_default(k)} | {_range(k)} | {k.doc} |" for k in keys]
    return lines


def schema_markdown() -> str:
    """Every key of a scenario file: the top level, each section, ``[[tasks]]`` with each type's own keys,
    ``[[obstacles]]``, ``[[stack.events]]`` and the ``when`` signals."""
    out = ["**Top level**", "", *_table(ROOT_KEYS), "",
           "`extends = \"<shipped scenario or file>\"`: start from another scenario (tables merged key by key, "
           "`[[tasks]]` by task name, `[[stack.events]]` replaced)."]
    for name, keys in SECTIONS.items():
        note = " (absent unless given)" if name in OPTIONAL_SECTIONS else ""
        out += ["", f"**`[{name}]`**{note}", "", *_table(keys)]
    out += ["", "**`[[tasks]]`**: these keys, then the type's own", "", *_table(TASK_KEYS), ""]
    for type_name in sorted(TASK_TYPES):
        cls = TASK_TYPES[type_name]
        doc = cls.summary or (cls.__doc__ or "").strip().splitlines()[0]
        keys = ", ".join(f"`{k.name}` ({_default(k)}" + ("" if _range(k) == "-" else f"; {_range(k)}") + f"): {k.doc}"
                         for k in cls.keys) or "none"
        out.append(f"- `{type_name}` ({cls.observation.__name__}): {doc}. Keys: {keys}.")
    shapes = "; ".join(f"{shape}: {', '.join(f'`{k}`' for k in req)}" + (f" (and {', '.join(f'`{k}`' for k in opt)})"
                                                                     if opt else "")
                       for shape, (req, opt) in OBSTACLE_SHAPE_KEYS.items())
    out += ["", "**`[[obstacles]]`** (fixed solids in I that a `collision_avoidance` task names; each shape takes "
            f"its own keys, the others are refused: {shapes})", "", *_table(OBSTACLE_KEYS)]
    out += ["", "**`[[stack.events]]`** (applied in the order listed, each once the one before it has happened)",
            "", *_table(EVENT_KEYS), "", "Signals of `when`:", ""]
    out += [f"- `{name}`: {doc}" + (" (vision/force set-up)" if vision else "") for name, (doc, vision)
            in SIGNALS.items()]
    return "\n".join(out) + "\n"
