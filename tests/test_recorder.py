"""Run files: rows written incrementally, metadata, and what survives a run that fails."""

import numpy as np
import pytest

from uvms_wbc.sim.recorder import RunFileError, RunRecorder, load_run

CHANNELS = {"t": ((), "f8"), "q": ((3,), "f8"), "status": ((2,), "i1")}


def test_rows_and_attributes_round_trip(tmp_path):
    path = tmp_path / "run.h5"
    with RunRecorder(path, CHANNELS, {"seed": 3, "scenario": "a = 1", "names": ["L_c", "L_q"]},
                     flush_every=4) as rec:
        for k in range(10):
            rec.append(t=0.1 * k, q=np.arange(3) + k, status=[k % 2, 1])
    run = load_run(tmp_path)
    assert run.complete and run.attrs["stop_reason"] == "finished"
    assert run.attrs["seed"] == 3 and run.attrs["names"] == ["L_c", "L_q"] and run.attrs["scenario"] == "a = 1"
    np.testing.assert_allclose(run["t"], 0.1 * np.arange(10))
    np.testing.assert_allclose(run["q"][7], [7, 8, 9])
    assert run["status"].dtype == np.int8 and len(run) == 10


def test_a_failing_run_keeps_what_it_recorded(tmp_path):
    path = tmp_path / "run.h5"
    with pytest.raises(RuntimeError, match="diverged"):
        with RunRecorder(path, CHANNELS, flush_every=3) as rec:
            for k in range(7):
                rec.append(t=float(k), q=np.zeros(3), status=[0, 0])
            raise RuntimeError("diverged at t = 7")
    run = load_run(path)
    assert not run.complete and "diverged at t = 7" in run.attrs["stop_reason"]
    assert len(run) == 7


def test_bad_rows_and_bad_files_are_named(tmp_path):
    rec = RunRecorder(tmp_path / "run.h5", CHANNELS)
    with pytest.raises(RunFileError, match=r"missing channels \['status'\]"):
        rec.append(t=0.0, q=np.zeros(3))
    rec.close(True, "finished")
    with pytest.raises(RunFileError, match="run file not found"):
        load_run(tmp_path / "nothing")
    with pytest.raises(RunFileError, match="missing channel"):
        load_run(tmp_path / "run.h5", require=("t", "force_true"))
    with pytest.raises(RunFileError, match="no channel 'x'"):
        load_run(tmp_path / "run.h5")["x"]
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    with pytest.raises(RunFileError, match="unreadable"):
        load_run(tmp_path / "junk.h5")


def test_rows_written_by_channel_read_back_as_rows_appended_one_by_one(tmp_path):
    """``append_rows`` (a block per channel, the simulator's path) and ``append`` (row by row) give the same
    file: the same datasets, dtypes and values, rows buffered by ``append`` kept in order before the block."""
    rng = np.random.default_rng(4)
    t, q, status = rng.normal(size=9), rng.normal(size=(9, 3)), rng.integers(-3, 3, size=(9, 2))
    with RunRecorder(tmp_path / "a" / "run.h5", CHANNELS, flush_every=4) as rec:
        for k in range(9):
            rec.append(t=t[k], q=q[k], status=status[k])
    with RunRecorder(tmp_path / "b" / "run.h5", CHANNELS, flush_every=4) as rec:
        rec.append(t=t[0], q=q[0], status=status[0])
        rec.append_rows({"t": t[1:5], "q": q[1:5], "status": status[1:5]})
        rec.append_rows({"t": t[5:], "q": q[5:], "status": status[5:]})
        assert rec.rows == 9
    a, b = load_run(tmp_path / "a"), load_run(tmp_path / "b")
    for name in CHANNELS:
        assert a[name].dtype == b[name].dtype
        np.testing.assert_array_equal(a[name], b[name])


def test_blocks_of_rows_with_missing_channels_or_unequal_lengths_are_refused(tmp_path):
    rec = RunRecorder(tmp_path / "run.h5", CHANNELS)
    with pytest.raises(RunFileError, match=r"missing channels \['status'\]"):
        rec.append_rows({"t": np.zeros(2), "q": np.zeros((2, 3))})
    with pytest.raises(RunFileError, match=r"different row counts \[2, 3\]"):
        rec.append_rows({"t": np.zeros(2), "q": np.zeros((3, 3)), "status": np.zeros((2, 2))})
    rec.close(True, "finished")
    assert len(load_run(tmp_path)) == 0
