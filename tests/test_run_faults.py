"""Runs that end badly lose nothing: Ctrl-C, a disk that fills up, a second run into the same folder, an
output folder that already holds a run."""

from __future__ import annotations

import errno
import os
import re
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest
from _cli_process import run_cli, start_cli

from uvms_wbc.cli import main
from uvms_wbc.sim.recorder import RunFileWriteError, RunRecorder, load_run

pytestmark = pytest.mark.slow   # real processes, signals and a filling disk

WAIT = 300.0        # [s] patience for a subprocess to reach a state (not a measured time)


def _rows_written(run_file) -> int:
    """How many rows the run file holds now, read beside the process writing it (0 while it cannot be read: the
    file is created, its datasets made and its rows flushed in steps, and a read between two may fail). The
    file's size is no such sign: it grows when the datasets are made, before any row."""
    try:
        with h5py.File(run_file, "r", locking=False) as f:
            return int(f["t"].shape[0]) if "t" in f else 0
    except Exception:                  # (h5py's errors on a file another process is writing: try again)
        return 0


def _wait_for_rows(run_file, proc) -> None:
    """Until the run file holds rows (one flush done)."""
    deadline = time.monotonic() + WAIT
    while time.monotonic() < deadline and proc.poll() is None:
        if run_file.is_file() and _rows_written(run_file) > 0:
            return
        time.sleep(0.05)
    raise AssertionError(f"the run never wrote rows (exit {proc.poll()}): {proc.stderr.read() if proc.stderr else ''}")


@pytest.mark.parametrize("group", [False, True], ids=["the-process", "its-process-group"])
def test_ctrl_c_stops_the_run_cleanly_and_marks_the_file_interrupted(tmp_path, group):
    """SIGINT to the run's process, and to its whole process group as a terminal's Ctrl-C sends it (the figure
    workers get it too and leave it to the run: no traceback of theirs)."""
    out = tmp_path / "run"
    proc = start_cli("run", "transition", "--duration", "300", "--out", str(out), "--quiet", cwd=tmp_path,
                     new_session=group)
    _wait_for_rows(out / "run.h5", proc)
    if group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=WAIT)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1
    match = re.fullmatch(r"uvms-wbc: interrupted at t = (\d+\.\d\d) s; the partial run is in (.+)", stderr.strip())
    assert match and match.group(2) == str(out), stderr
    run = load_run(out)
    assert not run.complete and run.attrs["stop_reason"] == "interrupted"
    assert 0 < len(run) < 30000 and abs(run["t"][-1] - float(match.group(1))) < 0.006
    assert np.isfinite(run["q"]).all()
    assert not (out / "replay.html").exists()       # an interrupted run writes no extras


def test_a_second_run_into_a_folder_in_use_is_refused_and_the_first_is_intact(tmp_path):
    out = tmp_path / "run"
    # 600 s: long enough to be still running when the second command has started and been refused (a 300 s run
    # takes about 12 s at 25x real time, and on a loaded machine it once finished first)
    first = start_cli("run", "transition", "--duration", "600", "--out", str(out), "--quiet", "--no-plots",
                      "--no-replay", cwd=tmp_path)
    try:
        _wait_for_rows(out / "run.h5", first)
        second = run_cli("run", "fixed-contact", "--duration", "0.5", "--out", str(out), "--quiet", cwd=tmp_path)
        assert second.returncode == 2
        assert second.stderr.strip().splitlines() == [
            f"uvms-wbc: error: the folder {out} is in use by another uvms-wbc run: wait for it to end or choose "
            "another --out"]
        assert first.poll() is None                  # the first run goes on
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=WAIT)
    run = load_run(out)
    assert run.attrs["scenario_name"] == "transition" and run.attrs["stop_reason"] == "interrupted"
    assert len(run) >= 250 and np.isfinite(run["q"]).all()


def test_an_existing_run_folder_is_replaced_and_the_user_told(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["run", "transition", "--duration", "0.2", "--out", str(out), "--quiet", "--no-replay"]
    assert main(args) == 0
    assert (out / "joint_velocity.png").is_file()
    (out / "notes.txt").write_text("mine\n")
    capsys.readouterr()
    assert main([*args, "--no-plots", "--seed", "3"]) == 0
    err = capsys.readouterr().err
    assert f"replacing the previous outputs in {out}: " in err and "run.h5" in err and "joint_velocity.png" in err
    assert not (out / "joint_velocity.png").exists()            # no stale figure of the previous run
    assert load_run(out).attrs["seed"] == 3
    assert (out / "notes.txt").read_text() == "mine\n"          # not ours: left alone


@pytest.fixture
def small_filesystem(tmp_path):
    """A 1.5 MB tmpfs (we are root in CI's container; skipped where mounting is not possible)."""
    folder = tmp_path / "small"
    folder.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1500k", "tmpfs", str(folder)], capture_output=True,
                          check=False)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    yield folder
    subprocess.run(["umount", str(folder)], check=True)


def test_a_disk_that_fills_up_during_a_run_stops_it_cleanly_and_keeps_the_flushed_rows(tmp_path, small_filesystem):
    """Fault injection on a real file system: a 30 s run needs about 2.5 MB, the tmpfs has 1.5 MB."""
    out = small_filesystem / "run"
    done = run_cli("run", "transition", "--duration", "30", "--out", str(out), "--quiet", "--no-plots",
                   "--no-replay", cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert "No space left on device" in done.stderr and "stopped early" in done.stderr
    run = load_run(out)
    assert not run.complete and "No space left on device" in run.attrs["stop_reason"]
    assert run.attrs["stop_reason"] != "running"
    assert 0 < len(run) < 3000 and len(run) % 250 == 0           # whole flushes only
    assert np.all(np.diff(run["t"]) > 0) and np.isfinite(run["q"]).all()
    assert not list(out.glob(".*reserve"))


def test_an_injected_write_error_keeps_the_rows_of_the_last_flush(tmp_path, monkeypatch):
    """The same fault without a file system to fill: the third flush raises ENOSPC."""
    rec = RunRecorder(tmp_path / "run.h5", {"t": ((), "f8"), "x": ((2,), "f8")}, flush_every=10)
    calls = {"n": 0}
    original = h5py.Dataset.__setitem__

    def failing(self, key, value):
        calls["n"] += 1
        if calls["n"] > 4:                      # two channels per flush: the third flush fails
            raise OSError(errno.ENOSPC, "No space left on device")
        return original(self, key, value)

    monkeypatch.setattr(h5py.Dataset, "__setitem__", failing)
    with pytest.raises(RunFileWriteError, match=r"No space left on device.*20 rows flushed before are kept, up to "
                                                r"t = 1\.90 s"):
        for k in range(100):
            rec.append(t=0.1 * k, x=[k, -k])
    rec.close(True, "finished")
    monkeypatch.undo()
    run = load_run(tmp_path / "run.h5")
    assert len(run) == 20 and np.array_equal(run["x"][:, 0], np.arange(20))
    assert not run.complete and "No space left" in run.attrs["stop_reason"]
