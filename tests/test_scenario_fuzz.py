"""Fuzzing the scenario reader: the shipped scenarios, mutated (a value replaced by an extreme or a wrong-typed
one, a key dropped, a table declared twice, bad bytes, a deep ``extends`` chain, deep nesting), and ``--set``
overrides of any schema key. Each file either reads as a :class:`Scenario` or raises a :class:`UvmsWbcError`
subclass with a one-line message; never another exception."""

from __future__ import annotations

import json
import re
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.sim.scenario import (
    SECTIONS,
    TASK_KEYS,
    Scenario,
    builtin_scenarios,
    load_scenario,
    parse_scenario,
    with_overrides,
)
from uvms_wbc.sim.scenario.files import MAX_EXTENDS

SHIPPED = {name: path.read_text() for name, path in builtin_scenarios().items()}
#: a value after `key = ` on a line of its own (numbers, strings, arrays, booleans)
VALUE = re.compile(r"(?m)^(\s*[A-Za-z_][\w]*\s*=\s*)(\S[^#\n]*?)(\s*(?:#.*)?)$")
KEY_LINE = re.compile(r"(?m)^\s*[A-Za-z_][\w]*\s*=.*$\n?")
HEADER = re.compile(r"(?m)^\[[^\[\]\n]+\]\s*$")

EXTREMES = ["1e308", "-1e308", "0", "-0.0", "-1", "1e-308", "5e-324", "nan", "inf", "-inf", "+inf",
            "1180591620717411303424", "-9223372036854775809", "1" + "0" * 400, "true", "false", '""', '"x"',
            '"../../etc/x"', '"a\\nb"', '"\\u0000"', '"\\u2028"', "[]", "[1e308]", "[0, 0]", "[nan, 1]", '["a"]',
            "[[1, 2], [3]]", "{}", "{a = 1}", "1979-05-27", "07:32:00", '"' + "y" * 500 + '"',
            "[" * 60 + "]" * 60, "0x7fffffffffffffff", "1_000_000"]

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers().map(str))
strings = st.text(max_size=30).map(json.dumps)          # a TOML basic string (JSON's escapes are TOML's)
values = st.one_of(st.sampled_from(EXTREMES), numbers, strings)


def _check(read) -> None:
    """``read()`` gives a Scenario or a named one-line error."""
    try:
        result = read()
    except UvmsWbcError as exc:
        message = str(exc)
        assert type(exc) is not UvmsWbcError and message, repr(exc)
        assert len(message.splitlines()) == 1 and "\r" not in message and "\n" not in message, message
        assert len(message) < 2000, message
        return
    assert isinstance(result, Scenario)


def _replace_value(text: str, index: int, new: str) -> str:
    matches = list(VALUE.finditer(text))
    if not matches:
        return text + f"\nduration = {new}\n"
    m = matches[index % len(matches)]
    return text[: m.start(2)] + new + text[m.end(2):]


def _read_text(folder: Path, text: str | bytes, name: str = "mutant.toml"):
    path = folder / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return lambda: load_scenario(path)


mutation = st.one_of(
    st.tuples(st.just("value"), st.integers(0, 10_000), values),
    st.tuples(st.just("drop"), st.integers(0, 10_000), st.none()),
    st.tuples(st.just("twice"), st.integers(0, 10_000), st.none()),
    st.tuples(st.just("bytes"), st.integers(0, 100_000), st.binary(min_size=1, max_size=6)),
    st.tuples(st.just("extends"), st.integers(MAX_EXTENDS - 3, MAX_EXTENDS + 3), st.none()),
    st.tuples(st.just("nest"), st.integers(1, 4000), st.none()),
)


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(sorted(SHIPPED)), mutations=st.lists(mutation, min_size=1, max_size=3))
def test_a_mutated_shipped_scenario_reads_or_fails_by_name(name, mutations):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        text: str | bytes = SHIPPED[name]
        for kind, where, new in mutations:
            data = text if isinstance(text, str) else text.decode("utf-8", "replace")
            if kind == "value":
                text = _replace_value(data, where, new)
            elif kind == "drop":
                lines = list(KEY_LINE.finditer(data))
                if lines:
                    m = lines[where % len(lines)]
                    text = data[: m.start()] + data[m.end():]
            elif kind == "twice":
                headers = HEADER.findall(data) or ["[rates]"]
                text = data + "\n" + headers[where % len(headers)] + "\n"
            elif kind == "bytes":
                raw = data.encode("utf-8")
                at = where % (len(raw) + 1)
                text = raw[:at] + new + raw[at:]
            elif kind == "extends":
                for i in range(where):
                    parent = f"c{i + 1}.toml" if i < where - 1 else name
                    (folder / f"c{i}.toml").write_text(f'extends = "{parent}"\nseed = {i}\n')
                text = 'extends = "c0.toml"\n'
            else:                                   # an array nested `where` deep as a vector's value
                text = _replace_value(data, 3, "[" * where + "1.0" + "]" * where)
        _check(_read_text(folder, text))


SCHEMA_KEYS = sorted({f"{section}.{key.name}" for section, keys in SECTIONS.items() for key in keys}
                     | {f"tasks.L_f.{key.name}" for key in TASK_KEYS}
                     | {"duration", "seed", "name", "compare", "controller", "tasks.L_f.force", "tasks.L_pn.a_n",
                        "tasks.L_ps.center", "tasks.L_ps.phase", "stack.events.0.when", "stack.events.0.index",
                        "stack.events.0.at", "tasks.L_c.buffer", "tasks.L_q.quaternion"})
TRANSITION = load_scenario("transition")


@settings(max_examples=150, deadline=None)
@given(key=st.sampled_from(SCHEMA_KEYS), value=values)
def test_an_override_of_any_key_reads_or_fails_by_name(key, value):
    from uvms_wbc.sim.scenario import parse_value

    _check(lambda: with_overrides(TRANSITION, {key: parse_value(value)}))


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_read_or_fail_by_name(data):
    with tempfile.TemporaryDirectory() as tmp:
        _check(_read_text(Path(tmp), data))


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text_reads_or_fails_by_name(text):
    _check(lambda: parse_scenario(text))
