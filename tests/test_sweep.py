"""Scenario overrides (`--set`) and sweeps (`uvms-wbc sweep`): seeds, case keys, the case file, statistics, and
the sweep on real dask clusters (a scheduler and two worker processes started here, all on 127.0.0.1)."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from scipy import stats

import uvms_wbc
from uvms_wbc.cli import main
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.sim.recorder import load_run
from uvms_wbc.sim.scenario import load_scenario, parse_assignment, parse_scenario, with_overrides
from uvms_wbc.sim.simulator import SimulationError
from uvms_wbc.sim.sweep import METRICS, ROW_METRICS, run_sweep, sweep_cases
from uvms_wbc.sim.sweep_stats import describe, median_interval, paired_ratios, summarize, t_interval
from uvms_wbc.sim.sweep_store import CaseStore, scenario_hash
from uvms_wbc.sweep_cli import parse_seeds

SHORT = 4.6      # [s] L_f enters at ~4.1 s: the force metrics exist
ROOT = Path(uvms_wbc.__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
       "MPLBACKEND": "Agg"}
TIMEOUT = 240    # [s] bound on any subprocess of these tests


def test_assignments_read_values_as_toml_does():
    assert parse_assignment("plant.force_filter_hz=0.4,5") == ("plant.force_filter_hz", [0.4, 5])
    assert parse_assignment("tasks.force_row=a_n,'tool'") == ("tasks.force_row", ["a_n", "tool"])
    assert parse_assignment("plant.disturbance=[10.0, 0.6],[0.0,0.6]") == ("plant.disturbance",
                                                                           [[10.0, 0.6], [0.0, 0.6]])
    assert parse_assignment("references.feedforward = true") == ("references.feedforward", [True])
    for bad in ("plant.force_filter_hz", "=3", "plant.disturbance=[1, 2", "x=1,,2"):
        with pytest.raises(ParameterError, match="--set"):
            parse_assignment(bad)


def test_overrides_go_through_the_scenario_checks():
    base = load_scenario("transition")
    sc = with_overrides(base, {"plant.force_filter_hz": 2.0, "tasks.L_f.gain": 0.001})
    assert (sc.plant.force_filter_hz, sc.gains["L_f"], sc.gains["L_q"]) == (2.0, 0.001, base.gains["L_q"])
    assert sc.overrides == (("plant.force_filter_hz", 2.0), ("tasks.L_f.gain", 0.001))
    assert with_overrides(base, {}) is base
    with pytest.raises(ParameterError, match=r"unknown key.*force_filter"):
        with_overrides(base, {"plant.force_filter": 2.0})
    with pytest.raises(ParameterError, match="row: must be one of"):
        with_overrides(base, {"tasks.L_f.row": "tip"})
    with pytest.raises(ParameterError, match="'duration' is a value"):
        with_overrides(base, {"duration.x": 1.0})


def test_run_with_set_records_the_overrides(tmp_path):
    code = main(["run", "transition", "--set", "plant.force_filter_hz=2", "--set", "tasks.L_f.row=a_n",
                 "--duration", "0.2", "--out", str(tmp_path), "--no-plots", "--no-replay", "--quiet"])
    assert code == 0
    run = load_run(tmp_path)
    assert run.attrs["overrides"] == {"plant.force_filter_hz": 2, "tasks.L_f.row": "a_n"}
    assert json.loads((tmp_path / "metrics.json").read_text())["overrides"]["tasks.L_f.row"] == "a_n"
    assert np.all(np.isfinite(run["force_measured"]))
    assert main(["run", "transition", "--set", "plant.force_filter_hz=1,2", "--out", str(tmp_path)]) == 2


# ---------------------------------------------------------------- seeds, cases, keys, the case file

def test_seeds_take_lists_and_inclusive_ranges():
    assert parse_seeds("1,5,9-12") == [1, 5, 9, 10, 11, 12]
    assert parse_seeds("1-100") == list(range(1, 101))
    assert parse_seeds(" 7 ") == [7]
    for bad, why in (("a,b", "'a' is not a seed"), ("1,,2", "'' is not"), ("5-1", "ranges run low-high"),
                     ("1-", "'1-' is not"), ("-3", "'-3' is not"), ("1,2,1-3", "seed 1 appears twice"),
                     ("1.5", "'1.5' is not")):
        with pytest.raises(ParameterError, match=why):
            parse_seeds(bad)


def test_the_cases_are_the_product_and_their_keys_name_what_decides_a_result():
    sc = load_scenario("transition")
    runs = sweep_cases(sc, {"plant.force_filter_hz": [0.4, 5.0]}, seeds=[1, 2])
    assert [(c.overrides["plant.force_filter_hz"], c.seed, c.label) for c in runs] == [
        (f, s, c) for f in (0.4, 5.0) for s in (1, 2) for c in sc.compare]
    assert runs[-1].scenario.plant.force_filter_hz == 5.0
    assert len({c.key for c in runs}) == len(runs)
    assert [c.key for c in sweep_cases(sc, {"plant.force_filter_hz": [0.4, 5.0]}, seeds=[1, 2])] == \
        [c.key for c in runs]                                      # the same sweep: the same keys
    assert sweep_cases(sc, seeds=[1], duration=SHORT)[0].key != sweep_cases(sc, seeds=[1])[0].key
    # no --set: the scenario as it is, over its own seed and its compare list
    assert [(c.overrides, c.seed, c.controller) for c in sweep_cases(sc)] == [({}, sc.seed, c) for c in sc.compare]
    gains = sweep_cases(load_scenario("gain-study"), controllers=["hwbc"])
    assert [c.label for c in gains] == ["case1", "case2", "case3"]
    # the scenario's hash follows its values, not its comments
    text = sc.source_text
    assert scenario_hash(parse_scenario(text + "\n# a comment\n")) == scenario_hash(sc)
    assert scenario_hash(parse_scenario(text.replace("force = 10.0", "force = 12.0", 1))) != scenario_hash(sc)
    with pytest.raises(ParameterError, match="appears twice"):
        sweep_cases(sc, seeds=[1, 1])


def test_the_case_file_keeps_whole_lines_and_skips_a_line_cut_short(tmp_path):
    store = CaseStore(tmp_path / "out")
    store.append({"key": "a", "status": "done", "x": 1.0})
    store.append({"key": "b", "status": "failed", "x": float("nan")})
    store.append({"key": "a", "status": "done", "x": 2.0})           # a later line of a key wins
    with store.path.open("a") as fh:
        fh.write('{"key": "c", "status": "do')                       # a write cut by a crash
    with pytest.warns(UserWarning, match="cut short"):
        records = store.load()
    assert set(records) == {"a", "b"} and records["a"]["x"] == 2.0 and np.isnan(records["b"]["x"])


# ---------------------------------------------------------------- statistics

def test_t_interval_is_students_and_covers_the_mean_95_percent_of_the_time():
    rng = np.random.default_rng(3)
    x = rng.normal(2.0, 0.5, 12)
    assert np.allclose(t_interval(x), stats.ttest_1samp(x, 0.0).confidence_interval(0.95))
    hits = 0
    for _ in range(4000):
        low, high = t_interval(rng.normal(3.0, 2.0, 6))
        hits += low <= 3.0 <= high
    assert 0.94 <= hits / 4000 <= 0.96
    assert t_interval([1.0]) is None
    d = describe([1.0, float("nan"), 3.0])                           # NaN = "never settled": not counted
    assert (d["n"], d["mean"], d["min"], d["max"]) == (2, 2.0, 1.0, 3.0) and d["std"] == pytest.approx(np.sqrt(2))


def test_median_interval_holds_the_median_and_narrows_with_more_seeds():
    rng = np.random.default_rng(4)
    few, many = rng.lognormal(2.0, 0.4, 10), rng.lognormal(2.0, 0.4, 200)
    for x in (few, many):
        low, high = median_interval(x)
        assert low <= np.median(x) <= high
    assert np.diff(median_interval(many))[0] < np.diff(median_interval(few))[0]
    assert median_interval([4.0, 4.0, 4.0]) == [4.0, 4.0]
    assert median_interval([4.0]) is None


def _row(seed, label, os_, status="done", **values):
    return {**values, "seed": seed, "label": label, "controller": label, "status": status,
            **dict.fromkeys(ROW_METRICS, 1.0), "overshoot": os_}


def test_ratios_pair_the_seeds_both_ran_and_groups_keep_their_values_apart():
    rows = [_row(1, "cwbc", 0.5, k=1), _row(2, "cwbc", 0.25, k=1), _row(3, "cwbc", 0.0, k=1),
            _row(4, "cwbc", 1.0, "failed", k=1),
            _row(2, "hwbc", 5.0, k=1), _row(3, "hwbc", 4.0, k=1), _row(4, "hwbc", 4.0, k=1), _row(5, "hwbc", 1.0, k=1),
            _row(1, "hwbc", 3.0, k=2), _row(1, "cwbc", 1.5, k=2)]
    paired = {(p["k"], p["metric"]): p for p in paired_ratios(rows, ["k"], ROW_METRICS)}
    os1 = paired[(1, "overshoot")]
    # seed 1: no hwbc; 3: zero denominator; 4: cwbc failed; 5: no cwbc -> only seed 2
    assert (os1["numerator"], os1["denominator"], os1["per_seed"]) == ("hwbc", "cwbc", [[2, 20.0]])
    assert paired[(2, "overshoot")]["per_seed"] == [[1, 2.0]]
    assert paired[(1, "rmse")]["per_seed"] == [[2, 1.0], [3, 1.0]]
    summary = {(g["k"], g["label"]): g for g in summarize(rows, ["k"], ROW_METRICS)}
    assert (summary[(1, "cwbc")]["n"], summary[(1, "cwbc")]["failed"]) == (3, 1)
    assert summary[(1, "hwbc")]["metrics"]["overshoot"]["mean"] == pytest.approx(3.5)
    assert summary[(2, "hwbc")]["seeds"] == [1]


# ---------------------------------------------------------------- the sweep loop, on an in-process cluster

class _FakeSimulation:
    """Stands in for the closed loop: seed 1 runs, seed 2 stops early (a named error), seed 3 hits a bug."""

    calls: ClassVar[list] = []

    def __init__(self, scenario, controller, seed, duration, robot=None):
        self.seed, self.controller = seed, controller
        self.metrics = {"complete": False, "force": {"rmse": 9.0}}

    def run(self):
        _FakeSimulation.calls.append((self.seed, self.controller))
        if self.seed == 2:
            raise SimulationError("t = 1.000 s: target lost from view")
        if self.seed == 3:
            raise RuntimeError("a bug")
        return type("R", (), {"metrics": {"complete": True, "force": {"rmse": 0.5, "overshoot": float(self.seed)},
                                          "force_mean_last_2s": 10.0}})()


def test_failed_cases_are_recorded_and_a_second_run_skips_what_is_there(tmp_path, monkeypatch):
    from distributed import Client, LocalCluster

    monkeypatch.setattr("uvms_wbc.sim.sweep.Simulation", _FakeSimulation)
    _FakeSimulation.calls = []
    sc = load_scenario("transition")
    lines = []
    with LocalCluster(n_workers=1, processes=False, dashboard_address="127.0.0.1:0") as cluster, \
            Client(cluster, set_as_default=False) as client:
        table = run_sweep(sc, seeds=[1, 2, 3], controllers=["hwbc"], out_dir=tmp_path, client=client)
        assert [(r["seed"], r["status"]) for r in table["rows"]] == [(1, "done"), (2, "failed"), (3, "failed")]
        assert table["rows"][1]["stop_reason"] == "SimulationError: t = 1.000 s: target lost from view"
        assert table["rows"][1]["rmse"] == 9.0                       # what the stopped run measured
        assert table["rows"][2]["stop_reason"] == "RuntimeError: a bug" and np.isnan(table["rows"][2]["rmse"])
        assert table["summary"][0]["n"] == 1 and table["summary"][0]["failed"] == 2
        # the unexpected error is tried twice (retries = 1), the named one once
        assert sorted(_FakeSimulation.calls) == [(1, "hwbc"), (2, "hwbc"), (3, "hwbc"), (3, "hwbc")]
        again = run_sweep(sc, seeds=[1, 2, 3, 4], controllers=["hwbc"], out_dir=tmp_path, client=client,
                          say=lines.append)
        assert _FakeSimulation.calls[4:] == [(4, "hwbc")] and again["counts"]["skipped"] == 3
        assert lines == [f"sweep: 3 of 4 cases already in {tmp_path / 'cases.jsonl'}: skipped"]
        run_sweep(sc, seeds=[1, 2, 3, 4], controllers=["hwbc"], out_dir=tmp_path, client=client, retry_failed=True)
        assert sorted(_FakeSimulation.calls[5:]) == [(2, "hwbc"), (3, "hwbc"), (3, "hwbc")]
    from uvms_wbc.viz.sweep_plots import plot_sweep

    plot_sweep(again, tmp_path)
    md = (tmp_path / "sweep.md").read_text()
    assert "4 cases: 2 done, 2 failed" in md and "no: RuntimeError: a bug" in md
    assert (tmp_path / "sweep_overshoot.png").stat().st_size > 1000
    saved = json.loads((tmp_path / "sweep.json").read_text())
    assert [r["seed"] for r in saved["rows"]] == [1, 2, 3, 4]
    assert saved["summary"][0]["metrics"]["overshoot"]["mean"] == pytest.approx(2.5)   # seeds 1 and 4
    _box_plots_in_the_workers_are_those_drawn_here(again, tmp_path)


def _box_plots_in_the_workers_are_those_drawn_here(table, tmp_path):
    """The box plots shared out between the figure workers: the same files as drawn in this process, in the
    metrics' order; a share whose worker job fails is drawn here, and said."""
    from concurrent.futures import Future

    from uvms_wbc.viz import figure_workers as workers
    from uvms_wbc.viz import outputs
    from uvms_wbc.viz.sweep_plots import plot_sweep, sweep_metrics

    here = [p.name for p in plot_sweep(table, tmp_path / "here")]
    assert here == [f"sweep_{m}.png" for m in sweep_metrics(table)] and len(here) >= 2
    assert workers.figure_workers() is not None and workers.running() is not None
    there = outputs.sweep_figures(table, tmp_path / "workers")
    assert [p.name for p in there] == here
    for name in here:
        assert (tmp_path / "workers" / name).stat().st_size > 1000

    class Failing:
        def submit(self, *args, **kwargs):
            job = Future()
            job.set_exception(RuntimeError("the worker died"))
            return job

    said = []
    kept, workers._POOL = workers._POOL, Failing()
    try:
        again = outputs.sweep_figures(table, tmp_path / "fallback", say=said.append)
    finally:
        workers._POOL = kept
    assert [p.name for p in again] == here and len(said) == workers.WORKERS
    assert all("redrawn here after a figure worker failed (RuntimeError: the worker died)" in s for s in said)


# ---------------------------------------------------------------- the command line: bad input

@pytest.mark.parametrize("args, names", [
    (["--seeds", "a,b"], "--seeds 'a,b'"),
    (["--seeds", "3-1"], "--seeds '3-1'"),
    (["--jobs", "0"], "--jobs '0'"),
    (["--jobs", "two"], "--jobs 'two'"),
    (["--duration", "-1"], "--duration: must be a finite number of seconds > 0, got '-1'"),
    (["--out", "a-file"], "a-file is a file, not a folder"),
    (["--scheduler", "nonsense"], "--scheduler 'nonsense'"),
    (["--scheduler", "tcp://127.0.0.1:1"], "nothing answers there"),
    (["--scheduler", "tcp://127.0.0.1:8786", "--jobs", "2"], "--jobs is for the local cluster"),
    (["--set", "plant.force_filter=1,2"], "unknown key"),
    (["--controllers", "hwbc,xwbc"], "--controllers: 'xwbc'"),
])
@pytest.mark.slow
def test_bad_sweep_input_is_one_line_and_exit_2(tmp_path, args, names):
    out = tmp_path / "out"
    if "--out" in args:                                      # an output "folder" that is a file
        out = tmp_path / args[args.index("--out") + 1]
        out.write_text("not a folder")
    p = subprocess.run([sys.executable, "-m", "uvms_wbc.cli", "sweep", "transition", "--out", str(out), *args],
                       capture_output=True, text=True, timeout=TIMEOUT, env=ENV, cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr, p.stderr
    assert re.match(r"uvms-wbc( sweep)?: error: ", p.stderr) and names in p.stderr
    assert not out.exists() or out.read_text() == "not a folder"


# ---------------------------------------------------------------- real clusters on 127.0.0.1

def _start(cmd: list[str]) -> subprocess.Popen:
    return subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    """End a process and everything it started (its own session), waiting a bounded time."""
    for sig, wait in ((signal.SIGTERM, 20), (signal.SIGKILL, 10)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait)
            time.sleep(0.5)                                            # let its children go
        except subprocess.TimeoutExpired:
            continue


def _group_alive(pgid: int, wait: float = 20.0) -> bool:
    """Whether a process of group ``pgid`` still runs after up to ``wait`` seconds (zombies, which only wait
    for a parent to collect their exit status, do not count)."""
    deadline = time.monotonic() + wait
    while not Path("/proc").is_dir():                        # not Linux: zombies count
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return False
        if time.monotonic() > deadline:
            return True
        time.sleep(0.5)
    while True:
        alive = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                alive.append(stat.parent.name)
        if not alive or time.monotonic() > deadline:
            return bool(alive)
        time.sleep(0.5)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """A `dask scheduler` and two `dask worker` processes (one single-threaded worker each), on 127.0.0.1."""
    from distributed import Client

    folder = tmp_path_factory.mktemp("cluster")
    file = folder / "scheduler.json"
    dask_cli = [sys.executable, "-m", "dask"]
    procs = [_start([*dask_cli, "scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address",
                     "127.0.0.1:0", "--scheduler-file", str(file)])]
    try:
        deadline = time.monotonic() + 60
        while not file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        for _ in range(2):
            procs.append(_start([*dask_cli, "worker", address, "--nworkers", "1", "--nthreads", "1", "--host",
                                 "127.0.0.1", "--no-dashboard", "--death-timeout", "60"]))
        with Client(address, timeout=30, set_as_default=False) as client:
            client.wait_for_workers(2, timeout=120)
            yield address, client
    finally:
        for p in reversed(procs):
            _stop(p)
        assert not any(_group_alive(p.pid) for p in procs), "a dask process outlived the tests"


def _sweep_cmd(out: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "uvms_wbc.cli", "sweep", "transition", "--duration", str(SHORT), "--quiet",
            "--out", str(out), *args]


def _cases(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "cases.jsonl").read_text().splitlines()]


def _metrics(row: dict) -> list[float]:
    return [row[m] for m in ROW_METRICS]


@pytest.mark.slow
def test_the_cluster_sweep_matches_the_local_one_and_single_runs(tmp_path, scheduler):
    address, _ = scheduler
    on_cluster, local = tmp_path / "cluster", tmp_path / "local"
    for out, where in ((on_cluster, ["--scheduler", address]), (local, ["--jobs", "2"])):
        p = subprocess.run(_sweep_cmd(out, "--seeds", "1,2", *where), capture_output=True, text=True, env=ENV,
                           timeout=TIMEOUT, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
    a = json.loads((on_cluster / "sweep.json").read_text())["rows"]
    b = json.loads((local / "sweep.json").read_text())["rows"]
    assert [(r["seed"], r["label"]) for r in a] == [(1, "cwbc"), (1, "hwbc"), (2, "cwbc"), (2, "hwbc")]
    np.testing.assert_array_equal([_metrics(r) for r in a], [_metrics(r) for r in b])
    for r in a:                                   # each case as `uvms-wbc run` gives it with that seed
        run = tmp_path / f"run-{r['label']}-{r['seed']}"
        assert main(["run", "transition", "--controller", r["label"], "--seed", str(r["seed"]), "--duration",
                     str(SHORT), "--out", str(run), "--no-plots", "--no-replay", "--quiet"]) == 0
        m = json.loads((run / "metrics.json").read_text())
        np.testing.assert_array_equal([*(m["force"][k] for k in METRICS), m["force_mean_last_2s"]], _metrics(r))
    hwbc = [r["overshoot"] for r in a if r["label"] == "hwbc"]
    assert hwbc[0] != hwbc[1]                     # the seeds differ (noise, the model error's signs)


def _wait_for_lines(out: Path, n: int, proc: subprocess.Popen, timeout: float = TIMEOUT) -> None:
    deadline = time.monotonic() + timeout
    path = out / "cases.jsonl"
    while time.monotonic() < deadline and proc.poll() is None:
        if path.is_file() and len(path.read_text().splitlines()) >= n:
            return
        time.sleep(0.1)
    raise AssertionError(f"{path}: fewer than {n} lines while the sweep ran")


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_and_ends_with_every_case_once(tmp_path, scheduler):
    address, _ = scheduler
    out = tmp_path / "out"
    seeds = ["--seeds", "1-3"]
    # a local cluster, interrupted (Ctrl-C) after its first case: exit 130, no process left behind
    proc = subprocess.Popen(_sweep_cmd(out, *seeds, "--jobs", "2"), env=ENV, cwd=tmp_path, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        _wait_for_lines(out, 1, proc)
        os.killpg(proc.pid, signal.SIGINT)                 # Ctrl-C: the whole process group gets SIGINT
        _, err = proc.communicate(timeout=60)
        leaked = _group_alive(proc.pid)
    finally:
        _stop(proc)
    assert proc.returncode == 130, err
    assert "run the same command again to resume" in err and "Traceback" not in err, err
    assert not leaked, "the local cluster outlived its sweep"
    first = _cases(out)
    assert 1 <= len(first) < 6
    # the same sweep again, now on the running cluster: only the missing cases run
    p = subprocess.run(_sweep_cmd(out, *seeds, "--scheduler", address), capture_output=True, text=True, env=ENV,
                       timeout=TIMEOUT, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert f"{len(first)} of 6 cases already in" in p.stdout
    lines = _cases(out)
    assert lines[: len(first)] == first and len(lines) == 6 and len({r["key"] for r in lines}) == 6
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert sorted((r["seed"], r["label"]) for r in rows) == [(s, c) for s in (1, 2, 3) for c in ("cwbc", "hwbc")]


@pytest.mark.slow
def test_a_killed_worker_costs_a_retry_not_the_sweep(tmp_path, scheduler):
    address, client = scheduler
    out = tmp_path / "out"
    proc = subprocess.Popen(_sweep_cmd(out, "--seeds", "1,2", "--scheduler", address), env=ENV, cwd=tmp_path,
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline, killed = time.monotonic() + TIMEOUT, None
        while killed is None and time.monotonic() < deadline and proc.poll() is None:
            busy = [w for w, tasks in client.processing().items() if tasks]
            if busy:
                pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                os.kill(pid, signal.SIGKILL)                # mid-case: its worker process dies
                killed = busy[0]
            time.sleep(0.2)
        assert killed is not None, "no case was seen running"
        _, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    assert proc.returncode == 0, err
    rows = _cases(out)
    assert sorted((r["seed"], r["label"], r["status"]) for r in rows) == [
        (s, c, "done") for s in (1, 2) for c in ("cwbc", "hwbc")]
    client.wait_for_workers(2, timeout=120)                  # the nanny started a new worker process
    reference = {(r["seed"], r["label"]): _metrics(r) for r in sweep_reference(tmp_path, address)}
    for r in rows:
        np.testing.assert_array_equal(_metrics(r), reference[(r["seed"], r["label"])])


@pytest.mark.slow
def test_workers_of_another_version_are_refused_before_any_case(tmp_path, scheduler, monkeypatch):
    from uvms_wbc.sim.cluster import ClusterError

    _, client = scheduler
    monkeypatch.setattr("uvms_wbc.sim.cluster.__version__", "9.9.9")
    with pytest.raises(ClusterError, match=r"another uvms_wbc than this client's 9.9.9: tcp://127.0.0.1:\d+ has"):
        run_sweep(load_scenario("transition"), seeds=[1], duration=SHORT, out_dir=tmp_path, client=client)
    assert not (tmp_path / "cases.jsonl").exists()


def sweep_reference(tmp_path: Path, address: str) -> list[dict]:
    """The same four cases, undisturbed, on the same cluster."""
    out = tmp_path / "reference"
    p = subprocess.run(_sweep_cmd(out, "--seeds", "1,2", "--scheduler", address), capture_output=True, text=True,
                       env=ENV, timeout=TIMEOUT, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    return _cases(out)


@pytest.mark.slow
def test_the_bench_section_times_a_serial_sweep_no_faster_than_its_cases():
    from uvms_wbc.bench.sweep_throughput import format_section, measure

    one = measure(1, 2, 0.3)
    assert one["done"] == 2
    # one worker runs the cases one after the other: the sweep takes at least the sum of their run times
    assert one["wall_s"] >= 2 * one["case_run_s"] and one["overhead_per_case_s"] >= 0.0
    assert one["cases_per_min"] == pytest.approx(60.0 * 2 / one["wall_s"])
    result = {"cases": 2, "duration": 0.3, "scenario": "transition", "controller": "hwbc",
              "configs": {"1": one, "2": {**one, "workers": 2}}, "parallel_efficiency": 0.5}
    md = format_section(result)
    assert "## Sweep throughput" in md and "efficiency with 2 workers: **50 %**" in md


@pytest.mark.slow
def test_a_plugin_given_on_the_command_line_reaches_the_workers_of_a_running_cluster(tmp_path, scheduler):
    """The `dask worker` processes never read the scenario: they load the plugin from the cases they get."""
    address, _ = scheduler
    example = ROOT / "examples" / "task_plugin"
    scenario = tmp_path / "floor.toml"                   # the example without its `plugins` key
    scenario.write_text((example / "half_space.toml").read_text().replace('plugins = ["half_space.py"]', ""))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "uvms_wbc.cli", "sweep", str(scenario), "--plugin",
                        str(example / "half_space.py"), "--scheduler", address, "--seeds", "1,2", "--controllers",
                        "hwbc", "--duration", "1", "--quiet", "--out", str(out)],
                       capture_output=True, text=True, timeout=TIMEOUT, env=ENV, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    rows = _cases(out)
    assert sorted(r["seed"] for r in rows) == [1, 2] and all(r["status"] == "done" for r in rows)
    assert all(r["levels.floor.max_residual"] < 1e-6 and r["tasks.reach.final_error"] > 0 for r in rows)
