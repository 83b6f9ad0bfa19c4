"""Every script in examples/ runs to the end (short durations) and prints what its docstring promises; and
``uvms-wbc examples`` names the folder and every script in it."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uvms_wbc.cli import main
from uvms_wbc.examples_cli import example_summaries, examples_dir

pytestmark = pytest.mark.slow   # each example script runs in a subprocess

ROOT = Path(__file__).resolve().parents[1]
# Extra arguments per script: the short run of each (a script without an entry runs as it is, in a few seconds).
ARGS = {"falcon_bravo7.py": ["{tmp}/falcon.png", "--duration", "0.5"], "collision_avoidance.py": ["--duration", "3"]}


_OUTPUTS: dict[str, str] = {}


@pytest.fixture(scope="module")
def tmp_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("examples")


def _run(name: str, tmp_path: Path) -> str:
    """The script's standard output (each script runs once per test session)."""
    if name in _OUTPUTS:
        return _OUTPUTS[name]
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    args = [a.format(tmp=tmp_path) for a in ARGS.get(name, [])]
    proc = subprocess.run([sys.executable, str(examples_dir() / name), *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    _OUTPUTS[name] = proc.stdout
    return proc.stdout


def test_the_examples_folder_is_the_repositorys_and_every_script_is_tested():
    assert examples_dir() == ROOT / "examples"
    assert set(ARGS) <= set(example_summaries())


@pytest.mark.parametrize("name", sorted(example_summaries()))
def test_each_example_runs(name, tmp_dir):
    assert _run(name, tmp_dir).strip()


def test_free_decay_loses_energy_and_keeps_it_without_dissipation(tmp_dir):
    out = _run("free_decay.py", tmp_dir)
    rows = [[float(x) for x in ln.split()] for ln in out.splitlines() if re.match(r"\s*\d+\.\d+\s+-?\d", ln)]
    assert rows[-1][3] < rows[0][3]                            # total energy falls with damping
    drift = float(re.search(r"energy drift over 2 s = (\S+) J", out).group(1))
    assert drift < 1e-4 * abs(rows[0][3])


def test_approach_wall_force_starts_at_contact_and_grows_with_stiffness(tmp_dir):
    out = _run("approach_wall.py", tmp_dir)
    rows = [[float(x) for x in ln.split()] for ln in out.splitlines() if re.match(r"\s+\d+\.\d+\s", ln)]
    advance, a_n, force = (np.array(c) for c in zip(*[(r[0], r[3], r[5]) for r in rows], strict=True))
    assert np.allclose(np.diff(a_n), -np.diff(advance), atol=2e-3)   # a_n falls one for one with the advance
    inside = force > 0
    assert not inside[0] and inside[-1]
    assert np.allclose(np.diff(force[inside]) / np.diff(advance[inside]), 1000.0, rtol=0.01)   # k_e [N/m]


def test_strict_priority_example_smooth_insertion_changes_zeta_less_than_a_switch(tmp_dir):
    out = _run("strict_priority_stack.py", tmp_dir)
    smooth = float(re.search(r"CWBC smooth: (\S+)", out).group(1))
    direct = float(re.search(r"direct switch: (\S+)", out).group(1))
    assert direct == pytest.approx(0.5, abs=1e-6) and smooth < 0.1 * direct


def test_falcon_example_writes_its_figure(tmp_dir):
    out = _run("falcon_bravo7.py", tmp_dir)
    assert "cwbc: complete True" in out and "hwbc: complete True" in out
    assert (tmp_dir / "falcon.png").stat().st_size > 10_000


def test_collision_example_keeps_clear_of_the_rock_only_with_avoidance(tmp_dir):
    out = _run("collision_avoidance.py", tmp_dir)
    rows = {ln.split("|")[0].strip(): [float(x) for x in ln.split("|")[1:]] for ln in out.splitlines()
            if ln.startswith(("with ", "without "))}
    assert rows["with avoidance"][0] >= 0.05 - 2e-3            # min_distance, less the velocity loop's lag
    assert rows["without avoidance"][0] < 0.0                   # inside the rock


def test_the_examples_command_lists_every_script(capsys):
    assert main(["examples"]) == 0
    out = capsys.readouterr().out
    assert str(examples_dir()) in out
    for name in sorted(p.name for p in (ROOT / "examples").glob("*.py")):
        assert name in out
    assert main(["examples", "--path"]) == 0
    assert capsys.readouterr().out.strip() == str(examples_dir())
