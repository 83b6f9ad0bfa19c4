"""Damaged or inconsistent run files are refused with a named error (:class:`RunFileError`, naming the file and
the problem; the CLI exits 2 with one line), never read with a traceback, a silent truncation or NaN drawn:
channels of very different lengths, a scalar or non-numeric or non-finite ``t``, a ``complete`` attribute that
is not a boolean, a zero wall normal, a non-unit base quaternion, positions beyond 10 km. A run cut mid-flush
(channels one flush apart) still reads, truncated to the rows every channel has."""

from __future__ import annotations

import re
import shutil
import warnings

import h5py
import numpy as np
import pytest
from _cli_process import run_cli

import uvms_wbc
from uvms_wbc.sim.recorder import RunFileError, RunRecorder, load_run
from uvms_wbc.viz.replay import write_replay_html
from uvms_wbc.viz.run_data import load_replay_run

ROWS = 30                       # a 0.3 s run recorded at 100 Hz


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("good") / "run"
    uvms_wbc.Simulation(uvms_wbc.load_scenario("transition"), duration=0.3).run(out)
    return out


def _damaged(good_run, tmp_path, edit) -> object:
    """A copy of the good run folder whose ``run.h5`` ``edit(f)`` changed (``f``: the file open read-write)."""
    folder = tmp_path / "damaged"
    shutil.copytree(good_run, folder)
    with h5py.File(folder / "run.h5", "r+") as f:
        edit(f)
    return folder


def _replace(f: h5py.File, name: str, data) -> None:
    del f[name]
    f.create_dataset(name, data=data)


def _cli_refuses(args, tmp_path, *fragments) -> str:
    """``uvms-wbc ARGS`` exits 2 with one stderr line holding every fragment, and no traceback."""
    done = run_cli(*args, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


def test_the_good_run_reads_whole(good_run):
    run = load_run(good_run)
    assert len(run) == ROWS and run.complete is True and run.notes == []
    assert all(len(a) == ROWS for a in run.arrays.values())
    assert load_replay_run(good_run).rows == ROWS


# ---------------------------------------------------------------------- 1. rows and t
def test_a_stray_short_dataset_is_refused_naming_it_and_both_lengths(good_run, tmp_path):
    folder = _damaged(good_run, tmp_path, lambda f: f.create_dataset("stray", data=np.zeros(2)))
    with pytest.raises(RunFileError, match=rf"damaged/run\.h5: channel 'stray' has 2 rows but 't' has {ROWS}"):
        load_run(folder)


def test_a_channel_cut_short_is_refused_naming_it_and_both_lengths(good_run, tmp_path):
    folder = _damaged(good_run, tmp_path, lambda f: f["q"].resize(2, axis=0))
    with pytest.raises(RunFileError, match=rf"channel 'q' has 2 rows but 't' has {ROWS}"):
        load_run(folder)
    longer = tmp_path / "longer"
    shutil.copytree(good_run, longer)
    with h5py.File(longer / "run.h5", "r+") as f:
        f["t"].resize(2, axis=0)
    with pytest.raises(RunFileError, match=r"channel '\w+' has 30 rows but 't' has 2"):
        load_run(longer)


@pytest.mark.parametrize("flush_every, cut", [(1, 1), (4, 2), (4, 4)])
def test_a_run_cut_mid_flush_still_reads_to_the_rows_every_channel_has(tmp_path, flush_every, cut):
    """A run killed while it wrote a flush: the channels written before the kill have the flush's rows, the
    others end at the flush before (the recorder writes a flush channel by channel). Emulated by cutting the
    later channels of a good file back to the last whole flush."""
    path = tmp_path / "run.h5"
    channels = {"t": ((), "f8"), "q": ((3,), "f8"), "status": ((2,), "i1")}
    rows = 8 + cut if flush_every == 4 else 10
    with RunRecorder(path, channels, flush_every=flush_every) as rec:
        for k in range(rows):
            rec.append(t=0.1 * k, q=[k, k, k], status=[k % 2, 1])
    with h5py.File(path, "r+") as f:
        f["q"].resize(rows - cut, axis=0)
        f["status"].resize(rows - cut, axis=0)
    run = load_run(path)
    assert len(run) == rows - cut and all(len(a) == rows - cut for a in run.arrays.values())
    np.testing.assert_allclose(run["t"], 0.1 * np.arange(rows - cut))
    assert len(run.notes) == 1 and f"channels 'q', 'status' have {rows - cut} rows, 't' has {rows}" in run.notes[0]


def test_a_cut_that_is_no_flush_is_refused(tmp_path):
    """With flushes of 4 rows, a channel 1 row short of the others did not stop at a flush: damaged."""
    path = tmp_path / "run.h5"
    with RunRecorder(path, {"t": ((), "f8"), "q": ((3,), "f8")}, flush_every=4) as rec:
        for k in range(10):
            rec.append(t=0.1 * k, q=[k, k, k])
    with h5py.File(path, "r+") as f:
        f["q"].resize(9, axis=0)
    with pytest.raises(RunFileError, match=r"channel 'q' has 9 rows but 't' has 10 \(.*one flush, 4 rows"):
        load_run(path)


def test_an_interrupt_in_the_middle_of_a_flush_leaves_every_channel_at_the_last_flush(tmp_path, monkeypatch):
    """Ctrl-C while a flush is written channel by channel (after 't', before 'q' is filled): the recorder cuts
    every channel back to the last whole flush, and closing writes the buffered rows once, so the file has no
    channel longer than the others and no row resized but never written (zeros read as data)."""
    path = tmp_path / "run.h5"
    channels = {"t": ((), "f8"), "q": ((3,), "f8"), "status": ((2,), "i1")}
    original = h5py.Dataset.__setitem__
    fired = []

    def interrupted(self, key, value):
        if self.name == "/q" and self.shape[0] > 4 and not fired:
            fired.append(True)
            raise KeyboardInterrupt
        return original(self, key, value)

    with pytest.raises(KeyboardInterrupt):
        with RunRecorder(path, channels, flush_every=4) as rec:
            for k in range(10):
                rec.append(t=0.1 * k, q=[k, k, k], status=[k % 2, 1])
                if k == 3:
                    monkeypatch.setattr(h5py.Dataset, "__setitem__", interrupted)
    monkeypatch.undo()
    assert fired
    with h5py.File(path, "r") as f:
        assert {f[name].shape[0] for name in f} == {8}
    run = load_run(path)
    assert not run.complete and run.attrs["stop_reason"] == "KeyboardInterrupt: " and run.notes == []
    np.testing.assert_allclose(run["t"], 0.1 * np.arange(8))
    np.testing.assert_array_equal(run["q"][:, 0], np.arange(8))


@pytest.mark.parametrize("channel", ["t", "q"])
def test_a_scalar_channel_is_refused(good_run, tmp_path, channel):
    folder = _damaged(good_run, tmp_path, lambda f: _replace(f, channel, 0.5))
    with pytest.raises(RunFileError, match=rf"run\.h5: channel '{channel}' is a scalar \(shape \(\)\)"):
        load_run(folder)


def test_a_t_of_strings_is_refused_by_the_reader_the_plots_and_the_replay(good_run, tmp_path):
    folder = _damaged(good_run, tmp_path, lambda f: _replace(f, "t", np.array([b"x"] * ROWS)))
    with pytest.raises(RunFileError, match=r"run\.h5: channel 't' holds \|S1 values, not real numbers"):
        load_run(folder)
    for args in (("plot", str(folder)), ("replay", str(folder), "--html", str(tmp_path / "r.html"))):
        _cli_refuses(args, tmp_path, "run.h5: channel 't' holds |S1 values, not real numbers")
    assert not (tmp_path / "r.html").exists()


def test_a_nan_in_t_is_refused_naming_the_row(good_run, tmp_path):
    def edit(f):
        t = f["t"][()]
        t[2] = np.nan
        f["t"][...] = t

    folder = _damaged(good_run, tmp_path, edit)
    with pytest.raises(RunFileError, match=r"run\.h5: channel 't' is not finite at row 2 \(nan\)"):
        load_run(folder)
    with pytest.raises(RunFileError, match="channel 't' is not finite at row 2"):
        load_replay_run(folder)


def test_a_t_that_goes_back_is_refused_by_the_replay_and_the_plots(good_run, tmp_path):
    """The reader reads any finite ``t`` back (a recorder round-trips any numbers); the replay and the plots,
    which need time to go forward, refuse it with the message they always gave."""
    def edit(f):
        t = f["t"][()]
        t[5] = t[4] - 1.0
        f["t"][...] = t

    folder = _damaged(good_run, tmp_path, edit)
    assert len(load_run(folder)) == ROWS
    message = "channel 't' does not increase at row 5 (0.04 s then -0.96 s)"
    with pytest.raises(RunFileError, match=re.escape(message)):
        load_replay_run(folder)
    _cli_refuses(("plot", str(folder)), tmp_path, message)


# ---------------------------------------------------------------------- 2. complete
@pytest.mark.parametrize("value", [np.array([True, False]), "yes", 1, np.int64(0), 0.0])
def test_a_complete_attribute_that_is_no_boolean_is_refused(good_run, tmp_path, value):
    folder = _damaged(good_run, tmp_path, lambda f: f.attrs.__setitem__("complete", value))
    with pytest.raises(RunFileError, match=r"run\.h5: attribute 'complete' is .*, not a boolean"):
        load_run(folder)


@pytest.mark.parametrize("value, complete", [(np.True_, True), (False, False)])
def test_a_boolean_complete_attribute_reads_as_it_is(good_run, tmp_path, value, complete):
    folder = _damaged(good_run, tmp_path, lambda f: f.attrs.__setitem__("complete", value))
    assert load_run(folder).complete is complete


# ---------------------------------------------------------------------- 3. what the replay draws
@pytest.mark.parametrize("normal", ["[0.0, 0.0, 0.0]", "[1e-13, 0.0, 0.0]"])
def test_a_zero_wall_normal_is_refused(good_run, tmp_path, normal):
    folder = _damaged(good_run, tmp_path, lambda f: f.attrs.__setitem__("wall_normal_I", normal))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)              # no "invalid value encountered in divide"
        with pytest.raises(RunFileError, match=r"run\.h5: attribute 'wall_normal_I' .* has norm .*: not a direction"):
            write_replay_html(folder, tmp_path / "r.html")
    assert not (tmp_path / "r.html").exists()


def _set_q(column: slice, value: float):
    def edit(f):
        q = f["q"][()]
        q[:, column] = value
        f["q"][...] = q

    return edit


@pytest.mark.parametrize("column, what", [
    (slice(None), r"channel 'q' row 0: base quaternion .* has norm inf, not 1"),
    (slice(3, 7), r"channel 'q' row 0: base quaternion .* has norm inf, not 1"),
    (slice(6, 7), r"channel 'q' row 0: base quaternion .* has norm 2(\.\d+)?, not 1"),
    (slice(0, 1), r"channel 'q' row 0: position \[1e\+308, .*\] m is beyond 10000 m"),
])
def test_a_non_unit_quaternion_or_a_far_position_in_q_is_refused(good_run, tmp_path, column, what):
    value = 2.0 if column == slice(6, 7) else 1e308
    folder = _damaged(good_run, tmp_path, _set_q(column, value))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)              # no "overflow encountered"
        with pytest.raises(RunFileError, match=rf"run\.h5: {what}"):
            load_replay_run(folder)


def test_a_far_tool_position_is_refused_naming_the_first_bad_row(good_run, tmp_path):
    def edit(f):
        p = f["p_tool"][()]
        p[7:, 2] = 1e308
        f["p_tool"][...] = p

    folder = _damaged(good_run, tmp_path, edit)
    with pytest.raises(RunFileError, match=r"channel 'p_tool' row 7: position .* m is beyond 10000 m"):
        load_replay_run(folder)


def test_a_zero_camera_quaternion_is_refused(good_run, tmp_path):
    folder = _damaged(good_run, tmp_path, lambda f: f.attrs.__setitem__("camera_quaternion_E_C", "[0, 0, 0, 0]"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(RunFileError, match=r"attribute 'camera_quaternion_E_C' \[0\.0, 0\.0, 0\.0, 0\.0\] has "
                                               r"norm 0, not 1"):
            write_replay_html(folder, tmp_path / "r.html")


def test_a_far_wall_point_is_refused(good_run, tmp_path):
    folder = _damaged(good_run, tmp_path, lambda f: f.attrs.__setitem__("wall_point_I", "[1e308, 0.0, 0.0]"))
    with pytest.raises(RunFileError, match=r"attribute 'wall_point_I' .* is beyond 10000 m"):
        write_replay_html(folder, tmp_path / "r.html")


@pytest.mark.parametrize("edit, fragment", [
    (lambda f: f.attrs.__setitem__("wall_normal_I", "[0.0, 0.0, 0.0]"), "attribute 'wall_normal_I'"),
    (_set_q(slice(None), 1e308), "channel 'q' row 0: base quaternion"),
    (_set_q(slice(0, 3), 1e308), "channel 'q' row 0: position"),
])
def test_the_replay_command_refuses_them_in_one_line(good_run, tmp_path, edit, fragment):
    folder = _damaged(good_run, tmp_path, edit)
    out = tmp_path / "r.html"
    line = _cli_refuses(("replay", str(folder), "--html", str(out)), tmp_path, fragment, "damaged/run.h5")
    assert line.startswith("uvms-wbc replay: error: ") and "RuntimeWarning" not in line
    assert not out.exists()


def test_a_value_no_check_bounds_is_refused_when_the_animation_is_built(good_run, tmp_path):
    """A force of 1e308 N (the arrow's length): the animation's keys are checked before rounding, so no
    overflow and no inf in the page, and the replay names the file and the node."""
    def edit(f):
        force = f["force_true"][()]
        force[10:] = 1e308
        f["force_true"][...] = force

    folder = _damaged(good_run, tmp_path, edit)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(RunFileError, match=r"damaged/run\.h5: cannot be replayed: node /meshcat/replay/force "
                                               r"scale at frame \d+ is \[1\.0, 2e\+306, 1\.0\]: not finite"):
            write_replay_html(folder, tmp_path / "r.html")
    assert not (tmp_path / "r.html").exists()
