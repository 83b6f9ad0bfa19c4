"""A sweep worker's reused set-ups (uvms_wbc.sim.case_setup): a case run on a robot that other cases have run
on writes the run file a fresh process writes for it, every dataset bit for bit, for CWBC and HWBC."""

import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import uvms_wbc
from uvms_wbc.model.loader import DEFAULT_PARAMETERS, model_dir
from uvms_wbc.sim import case_setup, warm_up
from uvms_wbc.sim.scenario import load_scenario, with_overrides
from uvms_wbc.sim.simulator import Simulation
from uvms_wbc.sim.sweep import run_case

DURATION = 4.6  # [s] L_f enters at ~4.1 s: the transition, the contact and the force sensor are all exercised
ROOT = Path(uvms_wbc.__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]), "MPLBACKEND": "Agg"}
FRESH = """
import sys
from uvms_wbc.sim.scenario import load_scenario
from uvms_wbc.sim.simulator import Simulation
Simulation(load_scenario("transition"), controller=sys.argv[1], seed=int(sys.argv[2]),
           duration=float(sys.argv[3])).run(sys.argv[4])
"""


def _datasets(path: Path) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return out


def _attributes(path: Path) -> dict[str, object]:
    out: dict[str, object] = {}
    with h5py.File(path, "r") as f:

        def visit(name, obj):
            for key, value in obj.attrs.items():  # a run file holds no wall-clock attribute: all compared
                out[f"{name}@{key}"] = value

        visit("/", f)
        f.visititems(visit)
    return out


def _same(a: object, b: object) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize(("controller", "other"), [("cwbc", "hwbc"), ("hwbc", "cwbc")])
def test_a_case_on_a_reused_setup_writes_the_fresh_run_file(tmp_path, controller, other):
    fresh = tmp_path / "fresh"
    subprocess.run(
        [sys.executable, "-c", FRESH, controller, "3", str(DURATION), str(fresh)], env=ENV, check=True, timeout=240
    )
    sc = load_scenario("transition")
    case_setup.clear_setups()
    before = case_setup.setup_counts()
    # another controller and seed first, on the same robot: whatever a run leaves behind would show below
    Simulation(sc, other, 7, DURATION, robot=case_setup.cached_robot(sc)).run()
    sim = Simulation(sc, controller, 3, DURATION, robot=case_setup.cached_robot(sc))
    after = case_setup.setup_counts()
    assert (after["built"] - before["built"], after["reused"] - before["reused"]) == (1, 1)
    reused = tmp_path / "reused"
    result = sim.run(reused)
    assert result.complete
    a, b = _datasets(fresh / "run.h5"), _datasets(reused / "run.h5")
    assert sorted(a) == sorted(b) and len(a) > 20
    differ = [name for name in a if not _same(a[name], b[name])]
    assert differ == [], f"channels that differ on a reused set-up: {differ}"
    assert {"force_measured", "q", "zeta_ref", "level_status"} <= set(a)
    # the noise and the model error are drawn: a different seed gives another run file
    assert not _same(a["force_measured"], _datasets_of_seed(tmp_path, sc, controller, 4)["force_measured"])
    attrs_a, attrs_b = _attributes(fresh / "run.h5"), _attributes(reused / "run.h5")
    assert sorted(attrs_a) == sorted(attrs_b) and {"/@seed", "/@events", "/@controller"} <= set(attrs_a)
    assert [k for k in attrs_a if not _same(attrs_a[k], attrs_b[k])] == []


def _datasets_of_seed(tmp_path: Path, sc, controller: str, seed: int) -> dict[str, np.ndarray]:
    out = tmp_path / f"seed{seed}"
    Simulation(sc, controller, seed, DURATION, robot=case_setup.cached_robot(sc)).run(out)
    return _datasets(out / "run.h5")


def test_run_case_rows_do_not_depend_on_what_ran_before(tmp_path):
    sc = load_scenario("transition")
    case_setup.clear_setups()
    first = run_case(sc, "hwbc", 2, DURATION)
    run_case(sc, "cwbc", 5, DURATION)
    again = run_case(sc, "hwbc", 2, DURATION)
    assert case_setup.setup_counts()["reused"] >= 2
    for key in ("rmse", "overshoot", "settling_time", "force_mean_last_2s", "complete", "status"):
        assert _same(first[key], again[key]), key
    assert np.isfinite(first["rmse"])


def test_the_robot_is_kept_per_model_file(tmp_path):
    sc = load_scenario("transition")
    case_setup.clear_setups()
    robot = case_setup.cached_robot(sc)
    tuned = with_overrides(sc, {"plant.force_filter_hz": 2.0})
    assert case_setup.cached_robot(tuned) is robot  # another [plant], the same [model]
    params = tmp_path / "params.toml"
    params.write_text((model_dir() / DEFAULT_PARAMETERS).read_text())
    other = with_overrides(sc, {"model.params": str(params)})
    mine = case_setup.cached_robot(other)
    assert mine is not robot and case_setup.cached_robot(other) is mine
    os.utime(params, ns=(params.stat().st_atime_ns, params.stat().st_mtime_ns + 10**9))  # edited: read again
    assert case_setup.cached_robot(other) is not mine
    case_setup.clear_setups()
    assert case_setup.cached_robot(sc) is not robot


def test_background_imports_import_and_swallow_a_missing_module():
    name = "uvms_wbc.sim.schema_doc"
    sys.modules.pop(name, None)
    thread = warm_up.import_in_background(["uvms_wbc.no_such_module", name])
    thread.join(60)
    assert not thread.is_alive() and thread.daemon
    assert name in sys.modules  # the one after the missing one was still imported
    assert "uvms_wbc.no_such_module" not in sys.modules
