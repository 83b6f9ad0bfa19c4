"""Scenario values are checked for their range, not only their type: each bad value is one named error
(:class:`ParameterError`, :class:`ModelFileError`) naming the key, and never a traceback later in the run."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uvms_wbc import cli
from uvms_wbc.config_reader import Key, Range, Section, above, name_problem, within
from uvms_wbc.exceptions import ModelFileError, ParameterError, UvmsWbcError
from uvms_wbc.sim.run_record import channels as run_channels
from uvms_wbc.sim.run_record import recorded_error_tasks
from uvms_wbc.sim.scenario import (
    EVENT_KEYS,
    ROOT_KEYS,
    SECTIONS,
    TASK_KEYS,
    builtin_scenarios,
    load_scenario,
    parse_scenario,
    with_overrides,
)
from uvms_wbc.sim.scenario.files import MAX_EXTENDS
from uvms_wbc.sim.scenario.limits import MEMORY_BUDGET, row_bytes
from uvms_wbc.sim.simulator import Simulation
from uvms_wbc.tasks import TASK_TYPES

DATA = Path(__file__).parent / "data"
TRANSITION = load_scenario("transition")


def _refused(overrides: dict, key: str, needle: str = "", error: type[UvmsWbcError] = ParameterError) -> str:
    """The one-line message of the error ``overrides`` raise, which names ``key`` (and holds ``needle``)."""
    with pytest.raises(error) as info:
        with_overrides(TRANSITION, overrides)
    message = str(info.value)
    assert "\n" not in message and key in message and needle in message, message
    return message


# ---------------------------------------------------------------------------------------------- the probes
@pytest.mark.parametrize(("overrides", "key", "needle"), [
    ({"seed": 1180591620717411303424}, "--set seed", "must be in [0, 4294967294], got 1180591620717411303424"),
    ({"rates.plant": 1e308}, "--set rates.plant", "must be in [1, 100000] Hz, got 1e+308"),
    ({"plant.snr_db": -1e308}, "--set plant.snr_db", "must be in [-60, 200] dB, got -1e+308"),
    ({"initial.features": [1e308, 0.5, 0.5]}, "initial.features[0]", "must be in [-100, 100] m, got 1e+308"),
    ({"initial.features": [0.3, 0.5, 0.0]}, "initial.features[2]", "must be in (0, 100] m, got 0"),
    ({"name": "../../etc/x"}, "--set name", "must not hold '/'"),
    ({"name": ""}, "--set name", "must not be empty"),
    ({"name": ".hidden"}, "--set name", "must not start with '.'"),
    ({"name": "a\nb"}, "--set name", "control characters"),
    ({"name": "x" * 101}, "--set name", "at most 100 characters"),
    ({"tasks.L_f.name": ""}, ".name", "must not be empty"),
    ({"tasks.L_f.force": -10}, "--set tasks.L_f.force", "must be in (0, 10000] N, got -10"),
    ({"tasks.L_pn.a_n": 0}, "--set tasks.L_pn.a_n", "must be in (0, 100] m, got 0"),
    ({"tasks.L_pn.a_n": -1}, "--set tasks.L_pn.a_n", "must be in (0, 100] m, got -1"),
    ({"tasks.L_q.gain": 1e308}, "--set tasks.L_q.gain", "must be in [0, 1000] 1/s, got 1e+308"),
    ({"compare": []}, "--set compare", "expected 1 to 3 entries, got 0"),
    ({"compare": ["cwbc", "cwbc"]}, "--set compare", "listed twice"),
    ({"stack.events.0.when": "a_n < 1e999"}, "events[0].when", "must be finite"),
    ({"duration": 1e15}, "--set duration", "the record would need at least 4.6e+10 GiB of memory (at most 2 GiB"),
    ({"duration": 1e308}, "--set duration", "the record would need at least 4.6e+303 GiB of memory"),
    ({"rates.plant": 10**400}, "--set rates.plant", "beyond the floating-point range"),
    ({"plant.model_error": 1.0}, "--set plant.model_error", "must be in [0, 0.9], got 1"),
    ({"tasks.L_pr.pitch": math.pi / 2}, "--set tasks.L_pr.pitch", "(-1.5708, 1.5708) rad"),
    ({"model.urdf": "a\x00b"}, "--set model.urdf", "control characters"),
])
def test_each_probe_is_one_named_error_naming_its_key(overrides, key, needle):
    _refused(overrides, key, needle)


@pytest.mark.parametrize(("factors", "needle"), [
    ("[]", "gain_factors: expected 1 to 100 entries, got 0"),
    ("[-1.0]", "gain_factors[0]: must be in (0, 100], got -1"),
    ("[1e6]", "gain_factors[0]: must be in (0, 100], got 1e+06"),
])
def test_a_gain_study_needs_factors_in_range(tmp_path, factors, needle):
    with pytest.raises(ParameterError, match=r"mine\.toml\.study\." + re.escape(needle)):
        parse_scenario(f'extends = "gain-study"\n[study]\ngain_factors = {factors}\n', tmp_path / "mine.toml")


def test_a_factor_that_takes_the_gain_out_of_range_is_refused(tmp_path):
    text = 'extends = "gain-study"\n[[tasks]]\nname = "L_f"\ngain = 20.0\n[study]\ngain_factors = [1.0, 80.0]\n'
    with pytest.raises(ParameterError, match=r"study\.gain_factors: 80 gives L_f the gain 1600, outside"):
        parse_scenario(text, tmp_path / "mine.toml")


def test_a_long_extends_chain_is_refused_by_name(tmp_path):
    n = 1200
    for i in range(n):
        parent = f"e{i + 1}.toml" if i < n - 1 else "transition"
        (tmp_path / f"e{i}.toml").write_text(f'extends = "{parent}"\n')
    with pytest.raises(ParameterError, match=rf"extends: a chain of more than {MAX_EXTENDS} files"):
        load_scenario(tmp_path / "e0.toml")
    (tmp_path / f"e{MAX_EXTENDS - 2}.toml").write_text('extends = "transition"\n')     # 32 files: fine
    assert load_scenario(tmp_path / "e0.toml").name == "e0"


@pytest.mark.parametrize("depth", [400, 5000])
def test_deeply_nested_arrays_are_one_error(tmp_path, depth):
    path = tmp_path / "deep.toml"
    path.write_text(f'extends = "transition"\n[plant]\ndisturbance = {"[" * depth}{"]" * depth}\n')
    with pytest.raises(UvmsWbcError) as info:
        load_scenario(path)
    assert "\n" not in str(info.value) and ("deep.toml" in str(info.value))


def test_tables_nested_too_deep_to_merge_are_one_error(tmp_path):
    path = tmp_path / "deep.toml"
    parent = tmp_path / "parent.toml"
    parent.write_text(TRANSITION.source_text + "\n[" + ".".join(["a"] * 3000) + "]\ny = 1\n")
    path.write_text('extends = "parent.toml"\n[' + ".".join(["a"] * 3000) + "]\nx = 1\n")
    with pytest.raises(UvmsWbcError, match=r"deep\.toml"):
        load_scenario(path)


@pytest.mark.parametrize("data", [b'name = "a"\n\xff\xfe rest', b"\x89PNG\r\n\x1a\n\x00\x00", b'name = "\xc3"\n'])
def test_bytes_that_are_not_utf8_name_the_file_and_the_offset(tmp_path, data):
    path = tmp_path / "binary.toml"
    path.write_bytes(data)
    pattern = r"binary\.toml: not UTF-8 text: the byte at offset \d+ \(0x[0-9a-f]{2}\)"
    with pytest.raises(ModelFileError, match=pattern) as info:
        load_scenario(path)
    assert "\n" not in str(info.value)


def test_a_nul_in_the_text_is_a_toml_error(tmp_path):
    path = tmp_path / "nul.toml"
    path.write_bytes(b'name = "a\x00"\n')
    with pytest.raises(ModelFileError, match=r"nul\.toml: malformed TOML"):
        load_scenario(path)


def test_a_file_stem_that_is_no_safe_name_is_refused(tmp_path):
    path = tmp_path / ".hidden.toml"
    path.write_text('extends = "transition"\n')
    with pytest.raises(ParameterError, match=r"\.hidden\.toml.name: a name must not start with '\.'"):
        load_scenario(path)
    path = tmp_path / "plain.toml"
    path.write_text(TRANSITION.source_text.replace('name = "transition"\n', ""))
    assert load_scenario(path).name == "plain"


def test_the_scenarios_with_duration_is_checked():
    with pytest.raises(ParameterError, match=r"scenario 'transition': duration: 1e\+15 s: the record would need"):
        TRANSITION.with_duration(1e15)
    with pytest.raises(ParameterError, match="must be a finite number of seconds > 0"):
        TRANSITION.with_duration(math.nan)
    assert TRANSITION.with_duration(2.0).duration == 2.0


def test_the_memory_check_follows_the_record_rate():
    """2 GiB of rows of at least 493 bytes (the transition's levels and vision channels, the smallest robot): about
    4.4e6 rows, 43 000 s at 100 Hz, 4 300 s at 1 kHz."""
    per_row = row_bytes(7, 6, 0, len(TRANSITION.used_tasks), True)
    longest = MEMORY_BUDGET / per_row / TRANSITION.rates.record
    assert TRANSITION.check_duration(0.99 * longest) == pytest.approx(0.99 * longest)
    with pytest.raises(ParameterError, match=r"--duration: .* s: the record would need at least 2 GiB"):
        TRANSITION.check_duration(1.01 * longest, "--duration")
    fast = with_overrides(TRANSITION, {"rates.record": 1000.0})
    with pytest.raises(ParameterError, match=r"x 1000 Hz \(rates\.record\) rows"):
        fast.check_duration(0.2 * longest)


@pytest.mark.parametrize(("scenario", "controller"), [("transition", "cwbc"), ("falcon-bravo7", "hwbc")])
def test_the_row_estimate_is_the_simulators_channel_layout(scenario, controller):
    sim = Simulation(load_scenario(scenario), controller, duration=0.01)
    channels = run_channels(sim.components)
    actual = sum(int(np.prod(shape)) * np.dtype(dtype).itemsize for shape, dtype in channels.values())
    r = sim.robot
    count = r.thrusters.count if r.thrusters is not None else 0
    errors = len(recorded_error_tasks(sim.components))
    assert row_bytes(r.nq, r.nv, count, len(sim.level_names), sim.scene is not None, errors) == actual
    assert len(sim.level_names) >= len(load_scenario(scenario).used_tasks)   # the estimate's levels: a lower bound


def test_the_box_arm_row_estimate_without_vision():
    sim = Simulation(load_scenario(DATA / "box_arm_reach.toml"), "hwbc", duration=0.01)
    actual = sum(int(np.prod(s)) * np.dtype(d).itemsize for s, d in run_channels(sim.components).values())
    count = sim.robot.thrusters.count if sim.robot.thrusters is not None else 0
    errors = len(recorded_error_tasks(sim.components))
    assert row_bytes(sim.robot.nq, sim.robot.nv, count, len(sim.level_names), False, errors) == actual


# ------------------------------------------------------------------------------------------- the command line
def _cli_error(capsys, argv) -> str:
    code = None
    try:
        code = cli.main(argv)
    except SystemExit as exc:            # argparse's own checks
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    return err


@pytest.mark.parametrize("value", ["1e15", "1e300", "1e308"])
def test_a_duration_no_record_can_hold_is_refused_by_the_parser(capsys, tmp_path, value):
    err = _cli_error(capsys, ["run", "transition", "--duration", value, "--out", str(tmp_path / "o")])
    assert f"argument --duration: {value}: the record would need at least" in err and "GiB" in err
    assert not (tmp_path / "o").exists()


def test_a_duration_the_scenarios_record_cannot_hold_is_refused(capsys, tmp_path):
    err = _cli_error(capsys, ["run", "transition", "--duration", "1e6", "--out", str(tmp_path / "o")])
    assert err.startswith("uvms-wbc: error: --duration: 1e+06 s: the record would need at least 46 GiB")
    assert not (tmp_path / "o").exists()


def test_a_set_name_with_a_path_is_refused(capsys, tmp_path):
    err = _cli_error(capsys, ["run", "transition", "--set", "name=../../etc/x", "--duration", "0.1"])
    assert "--set name: a name must not hold '/'" in err


def test_the_default_output_folder_stays_inside_runs(capsys, tmp_path, monkeypatch):
    """A scenario made in code (the parser never saw its name) still cannot write outside runs/."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(cli, "_scenario", lambda args: replace(TRANSITION, name="../../etc/x"))
    for argv in (["run", "transition", "--controller", "cwbc"], ["compare", "transition"]):
        err = _cli_error(capsys, [*argv, "--duration", "0.1", "--quiet", "--no-plots", "--no-replay"])
        assert "would not lie inside runs/" in err, err
    assert list(tmp_path.iterdir()) == []
    assert cli._default_out("transition-cwbc") == Path("runs") / "transition-cwbc"
    for bad in ("..", "../x", "/etc/x", "a/../../x", ""):
        with pytest.raises(ParameterError, match="inside runs/"):
            cli._default_out(bad)


# ------------------------------------------------------------------------------------------ the schema itself
def _numeric_keys():
    tables = {"(root)": ROOT_KEYS, "[[tasks]]": TASK_KEYS, "[[stack.events]]": EVENT_KEYS, **SECTIONS}
    tables.update({f"type {name}": cls.keys for name, cls in TASK_TYPES.items()})
    return [(label, key) for label, keys in tables.items() for key in keys
            if key.kind in ("number", "integer", "vector")]


@pytest.mark.parametrize(("label", "key"), _numeric_keys(), ids=lambda x: x if isinstance(x, str) else x.name)
def test_every_numeric_key_has_a_range_that_holds_its_default(label, key):
    assert key.range is not None, (label, key.name)
    ranges = key.range if isinstance(key.range, tuple) else (key.range,)
    if isinstance(key.range, tuple):
        assert key.size == len(key.range)
    for rng in ranges:
        finite = math.isfinite(rng.low) and math.isfinite(rng.high)
        assert finite or key.name in ("duration", "time", "at"), (label, key.name)   # bounded by the run's end
    if key.kind == "vector" and key.size is None:
        assert key.max_len is not None, (label, key.name)
    if key.default not in (None,) and not key.required:
        values = np.atleast_1d(np.asarray(key.default, dtype=float))
        for i, x in enumerate(values):
            assert x in ranges[i if isinstance(key.range, tuple) else 0], (label, key.name, x)


def test_the_shipped_scenarios_are_within_the_ranges():
    for name in builtin_scenarios():
        sc = load_scenario(name)
        assert sc.name == name and sc.duration > 0


def test_ranges_read_as_intervals():
    assert str(above(0.0, 1e5, "Hz")) == "(0, 100000] Hz"
    assert str(within(0, 2**32 - 2)) == "[0, 4294967294]"
    assert str(Range(0.0, unit="s")) == ">= 0 s" and Range(0.0, unit="s").phrase() == ">= 0 s"
    assert above(0.0, 1e6).phrase() == "in (0, 1e+06]"
    assert 0.0 not in above(0.0, 1.0) and 1.0 in above(0.0, 1.0) and 0.5 in Range(0, 1, True, True)
    assert name_problem("L_f") is None and name_problem("transition-cwbc") is None
    assert all(name_problem(bad) for bad in ("", ".", "..", "a/b", "a\\b", "a..b", "\x00", "a\u2028b", "x" * 101))


def test_a_vector_key_checks_its_length_and_each_entry():
    key = Key("v", "vector", range=within(-1.0, 1.0, "m"), min_len=1, max_len=3, doc="d")
    assert list(Section({"v": [0.5, -1.0]}, "f.toml").read(key)) == [0.5, -1.0]
    with pytest.raises(ParameterError, match=r"^f\.toml\.v\[1\]: must be in \[-1, 1\] m, got 2$"):
        Section({"v": [0.5, 2.0]}, "f.toml").read(key)
    with pytest.raises(ParameterError, match=r"^f\.toml\.v: expected 1 to 3 entries, got 4$"):
        Section({"v": [0, 0, 0, 0]}, "f.toml").read(key)
    with pytest.raises(ParameterError, match=r"f\.toml\.v: expected a list of finite numbers"):
        Section({"v": [10**400]}, "f.toml").read(key)
    with pytest.raises(ParameterError, match=r"f\.toml\.v: expected a list of numbers, got '12'"):
        Section({"v": "12"}, "f.toml").read(key)


def test_overriding_an_overridden_scenario_keeps_both_sets_of_keys():
    once = with_overrides(TRANSITION, {"plant.force_filter_hz": 5.0, "seed": 2})
    twice = with_overrides(once, {"seed": 3})
    assert twice.plant.force_filter_hz == 5.0 != TRANSITION.plant.force_filter_hz
    assert twice.seed == 3
    assert dict(twice.overrides) == {"plant.force_filter_hz": 5.0, "seed": 3}


def test_a_file_name_too_long_for_the_system_is_one_named_error(tmp_path, capsys):
    """A name part over 255 bytes makes the lookup itself fail (ENAMETOOLONG): a named error, not an OSError."""
    with pytest.raises(ModelFileError, match=r"scenario file y+\.\.\.: cannot look it up: File name too long"):
        load_scenario("y" * 300)
    path = tmp_path / "long.toml"
    path.write_text(f'extends = "{"x" * 300}.toml"\n')
    assert cli.main(["run", str(path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "long.toml.extends:" in err and "File name too long" in err and "\n" not in err
