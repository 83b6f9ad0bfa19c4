"""How a sweep runs its cases: a worker's reused set-ups (uvms_wbc.sim.case_setup) write the run file a fresh
process writes, every dataset bit for bit, for CWBC and HWBC; short cases batched per task, rows still per case."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import ClassVar

import h5py
import numpy as np
import pytest

import uvms_wbc
from uvms_wbc.model.loader import DEFAULT_PARAMETERS, model_dir
from uvms_wbc.sim import case_setup, warm_up
from uvms_wbc.sim.scenario import load_scenario, with_overrides
from uvms_wbc.sim.simulator import Simulation
from uvms_wbc.sim.sweep import chunk_size, run_case, run_chunk, run_sweep, sweep_cases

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


# ---------------------------------------------------------------- cases per task


def _cases(n: int, duration: float):
    sc = with_overrides(load_scenario("transition"), {"duration": duration})
    return sweep_cases(sc, seeds=list(range(1, n + 1)), controllers=["hwbc"])


def test_chunk_size_keeps_long_cases_alone_and_batches_short_ones():
    # 30 s cases: 1.2 s each by the estimate (0.04 s per simulated s), above the 1 s target: one per task
    assert chunk_size(_cases(8, 30.0), None, 1) == 1
    # 0.5 s cases: 0.02 s each, 50 fill a second; 100 cases on 2 workers keep 4 tasks each: 100 // 8 = 12
    assert chunk_size(_cases(100, 0.5), None, 2) == 12
    assert chunk_size(_cases(100, 0.5), 30.0, 2) == 1  # the sweep's --duration decides, not the scenario's
    assert chunk_size(_cases(3, 0.5), None, 4) == 1  # fewer cases than the workers want tasks
    assert chunk_size([], None, 1) == 1


class _Ordered:
    """Stands in for the closed loop; its n-th run waits until the client has written n - 1 rows (so a batch
    that sent its rows only at its end would stall here), seed 4 raises a bug every time."""

    folder: Path
    calls: ClassVar[list] = []
    sizes: ClassVar[list] = []

    def __init__(self, scenario, controller, seed, duration, robot=None):
        self.seed = seed
        self.metrics = {}

    def run(self):
        before = len(_Ordered.calls)
        _Ordered.calls.append(self.seed)
        path = _Ordered.folder / "cases.jsonl"
        deadline = time.monotonic() + 60.0
        while (len(path.read_text().splitlines()) if path.exists() else 0) < len(
            set(_Ordered.calls[:before]) - {self.seed}
        ):
            if time.monotonic() > deadline:
                raise RuntimeError("the rows before this case never reached the client")
            time.sleep(0.01)
        if self.seed == 4:
            raise RuntimeError("a bug")
        return type("R", (), {"metrics": {"complete": True, "force": {"rmse": float(self.seed)}}})()


def test_short_cases_run_batched_with_their_rows_written_one_by_one(tmp_path, monkeypatch):
    from distributed import Client, LocalCluster

    monkeypatch.setattr("uvms_wbc.sim.sweep.Simulation", _Ordered)
    _Ordered.folder, _Ordered.calls = tmp_path, []
    _Ordered.sizes = []

    def counted(cases, *args):  # (pickled by value: it writes to the class, not to a local list)
        _Ordered.sizes.append(len(cases))
        return run_chunk(cases, *args)

    monkeypatch.setattr("uvms_wbc.sim.sweep.run_chunk", counted)
    sc = load_scenario("transition")
    seeds = list(range(1, 13))
    assert chunk_size(sweep_cases(sc, seeds=seeds, controllers=["hwbc"], duration=0.5), 0.5, 1) == 3
    with (
        LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0") as cl,
        Client(cl, set_as_default=False) as client,
    ):
        table = run_sweep(sc, seeds=seeds, controllers=["hwbc"], duration=0.5, out_dir=tmp_path, client=client)
    assert _Ordered.sizes == [3, 3, 3, 3]  # 4 tasks of 3 cases
    lines = (tmp_path / "cases.jsonl").read_text().splitlines()
    assert len(lines) == 12 and len({json.loads(line)["key"] for line in lines}) == 12
    assert _Ordered.calls == [*range(1, 5), 4, *range(5, 13)]  # seed 4 tried twice (RETRIES = 1), in its task
    assert [(r["seed"], r["status"]) for r in table["rows"]] == [(s, "failed" if s == 4 else "done") for s in seeds]
    assert table["rows"][3]["stop_reason"] == "RuntimeError: a bug"
    assert [r["rmse"] for r in table["rows"] if r["seed"] != 4] == [float(s) for s in seeds if s != 4]


# ---------------------------------------------------------------- the bench's timeline of one sweep command


def test_the_timeline_table_shares_the_wall_time_and_draws_every_case(tmp_path):
    from uvms_wbc.bench.sweep_timeline import format_timeline, plot_timeline

    phases = {
        "interpreter start": 0.5,
        "imports, case list": 1.5,
        "cluster start": 2.0,
        "cases: run in the worker": 12.0,
        "cases: the rest": 0.5,
        "end: cluster closed, table, box plots": 3.0,
        "exit": 0.5,
    }
    cases = [
        {"label": "cwbc", "seed": 1, "run_s": 6.0, "gap_s": 0.4},
        {"label": "hwbc", "seed": 1, "run_s": 6.0, "gap_s": 0.1},
    ]
    result = {
        "command": "uvms-wbc sweep x",
        "wall_s": 20.0,
        "simulated_s": 60.0,
        "sim_s_per_wall_s": 3.0,
        "phases": phases,
        "cases": cases,
    }
    text = format_timeline(result)
    assert "60 simulated s in 20.0 s: **3.0 simulated s per wall s**" in text
    assert "| cases: run in the worker | 12.00 | 60 % |" in text and "| cluster start | 2.00 | 10 % |" in text
    assert "0.40 s after its run time" in text and "each later one 100 ms" in text
    png = plot_timeline(result, tmp_path / "t.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_the_sweep_command_timeline_adds_up_to_its_wall_time():
    from uvms_wbc.bench.sweep_timeline import measure_command

    r = measure_command(quick=True)
    assert len(r["cases"]) == 4 and r["simulated_s"] == 12.0
    assert sum(r["phases"].values()) == pytest.approx(r["wall_s"], rel=1e-9)
    assert all(s >= 0.0 for s in r["phases"].values())
    assert r["phases"]["cases: run in the worker"] == pytest.approx(sum(c["run_s"] for c in r["cases"]))
    assert r["sim_s_per_wall_s"] == pytest.approx(12.0 / r["wall_s"])


class _Quick:
    """A run that ends at once with one metric."""

    def __init__(self, scenario, controller, seed, duration, robot=None):
        self.seed = seed

    def run(self):
        return type("R", (), {"metrics": {"complete": True, "force": {"rmse": float(self.seed)}}})()


def test_a_row_an_event_cannot_carry_still_comes_back_with_the_task(monkeypatch):
    import distributed

    sent = []

    class Worker:
        def log_event(self, topic, msg):
            if any(isinstance(v, np.integer) for v in msg["row"].get("quantities", {}).values()):
                raise TypeError("Message must be msgpack serializable")
            sent.append((topic, msg["key"]))

    monkeypatch.setattr("uvms_wbc.sim.sweep.Simulation", _Quick)
    monkeypatch.setattr(distributed, "get_worker", lambda: Worker())
    sc = load_scenario("transition")
    cases = [("a", sc, "hwbc", 1), ("b", sc, "hwbc", 2)]
    rows = run_chunk(cases, 0.5, _seed_quantity, "topic")
    assert sent == [("topic", "a")]  # seed 2's quantity is a numpy integer: no event, but its row is returned
    assert rows["b"]["quantities"] == {"n": 2} and rows["a"]["rmse"] == 1.0 and rows["b"]["status"] == "done"


def _seed_quantity(result) -> dict:
    rmse = result.metrics["force"]["rmse"]
    return {"n": np.int64(rmse) if rmse == 2.0 else int(rmse)}
