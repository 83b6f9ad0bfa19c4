"""PNG figures of a run (the stack's for every run, the paper's Figs. 4-16 for its set-up): written, not blank,
labelled with units; comparisons of runs; decimation keeps each pixel column's envelope; missing channels skip
one figure with a warning; bad run folders raise RunFileError."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest
from _synthetic_run import make_synthetic_run
from matplotlib.figure import Figure

from uvms_wbc.sim.recorder import RunFileError, RunRecorder
from uvms_wbc.viz import load_replay_run, plot_style
from uvms_wbc.viz.plot_style import COLUMNS, decimate
from uvms_wbc.viz.plots import ee_velocity_normal, insertion_times, plot_comparison, plot_comparisons, plot_run

STACK = ["task_errors.png", "level_residuals.png", "commands.png"]
PAPER = ["tangential_moments.png", "ee_quaternion.png", "normal_moment_force.png", "vehicle_velocity.png",
         "joint_velocity.png", "ee_velocity_x.png"]
FIGURES = STACK + PAPER


@pytest.fixture(scope="module")
def runs(tmp_path_factory, robot):
    base = tmp_path_factory.mktemp("runs")
    return {
        "CWBC": make_synthetic_run(base / "cwbc", controller="cwbc", robot=robot, blending_status=True),
        "HWBC": make_synthetic_run(base / "hwbc", controller="hwbc", force_ripple=6.0, seed=1, robot=robot),
        "stopped": make_synthetic_run(base / "stopped", complete=False, stop_at=4.5, robot=robot),
        "paper": make_synthetic_run(base / "paper", robot=robot, scenario_name="transition"),
    }


def _not_blank(path, min_std=0.04, min_ink=0.02) -> tuple[float, float]:
    img = mpimg.imread(path)[..., :3]
    grey = img.mean(axis=2)
    ink = float((grey < 0.9).mean())
    assert grey.std() > min_std and ink > min_ink, f"{path.name} looks blank (std {grey.std():.3f}, ink {ink:.3f})"
    return float(grey.std()), ink


def _copy_without(src, dst, drop: str):
    run = load_replay_run(src)
    arrays = {n: a for n, a in run.run.arrays.items() if n != drop}
    attrs = {k: v for k, v in run.attrs.items() if k not in ("schema", "complete", "stop_reason")}
    rec = RunRecorder(dst / "run.h5", {n: (a.shape[1:], a.dtype.str) for n, a in arrays.items()}, attrs)
    for k in range(len(run.t)):
        rec.append(**{n: a[k] for n, a in arrays.items()})
    rec.close(True, "finished")
    return dst


def test_plot_run_writes_the_stack_and_the_paper_figures(runs):
    paths = plot_run(runs["CWBC"])
    assert [p.name for p in paths] == FIGURES
    for p in paths:
        assert p.parent == runs["CWBC"] and p.stat().st_size > 10_000
        _not_blank(p)


def test_the_blank_check_catches_a_blank_figure(tmp_path):
    path = tmp_path / "blank.png"
    Figure(figsize=(8, 5)).savefig(path, dpi=120)
    with pytest.raises(AssertionError, match="looks blank"):
        _not_blank(path)


def test_axes_carry_units_and_titles_name_the_run(runs, monkeypatch, tmp_path):
    figures: list[Figure] = []
    monkeypatch.setattr(plot_style, "save", lambda fig, path: figures.append(fig) or path)
    plot_run(runs["stopped"], out_dir=tmp_path)
    assert len(figures) == len(FIGURES)
    for fig in figures:
        title = fig.get_suptitle()
        assert "synthetic_fixed_contact, CWBC" in title and "paper Fig" not in title    # not the paper's scenario
        assert "stopped early at t = 4.50 s" in title
        for ax in fig.axes:
            assert "[" in ax.get_ylabel() and ax.get_ylabel().endswith("]"), ax.get_ylabel()
        assert fig.axes[-1].get_xlabel() == "time [s]"
    figures.clear()
    plot_run(runs["paper"], out_dir=tmp_path)
    titles = [fig.get_suptitle() for fig in figures]
    assert all("[paper Fig" in title for title in titles[len(STACK):])       # the paper's scenario: its numbers
    assert not any("paper" in title for title in titles[: len(STACK)])


def test_the_stack_figures_mark_the_events_and_the_blend(runs, monkeypatch, tmp_path):
    figures = {}
    monkeypatch.setattr(plot_style, "save", lambda fig, path: figures.setdefault(path.name, fig) and path)
    plot_run(runs["CWBC"], out_dir=tmp_path)
    for name in STACK:
        fig = figures[name]
        labels = [t.get_text() for legend in fig.legends for t in legend.get_texts()]
        assert "blend" in labels and any(label.startswith("L_f inserted") for label in labels), (name, labels)
        assert all(ax.get_xlim()[0] <= 2.7 <= ax.get_xlim()[1] for ax in fig.axes)
    errors = figures["task_errors.png"]
    assert [ax.get_ylabel() for ax in errors.axes] == ["L_q ||e|| [rad]", "L_pn ||e|| [m]", "L_ps ||e|| [m]"]
    assert all(ax.get_yscale() == "log" for ax in errors.axes)
    residuals = figures["level_residuals.png"]
    assert residuals.axes[1].get_ylabel() == "L_f [m/s]"
    assert "blending" in [line.get_label() for line in residuals.axes[1].get_lines()]       # L_f's blend
    assert "blending" in [t.get_text() for t in residuals.legends[0].get_texts()]


def test_insertion_time_and_end_effector_velocity(runs):
    run = load_replay_run(runs["CWBC"])
    assert insertion_times(run) == [pytest.approx(2.7)]
    vel, how = ee_velocity_normal(run)
    assert "J_m^I zeta" in how and "wall normal" in how
    fd = np.gradient(run["p_ee"] @ np.asarray(run.attrs["wall_normal_I"]), run.t)
    assert np.abs(vel - fd)[2:-2].max() < 2e-3 and np.abs(vel).max() > 0.03


def test_the_comparisons_name_the_controllers_in_upper_case_and_hide_no_run(runs, monkeypatch, tmp_path):
    figures = {}
    monkeypatch.setattr(plot_style, "save", lambda fig, path: figures.setdefault(path.name, fig) and path)
    paths = plot_comparisons({"cwbc": runs["CWBC"], "hwbc": runs["HWBC"]}, tmp_path)
    assert [p.name for p in paths] == ["task_errors_comparison.png", "force_comparison.png"]
    for name, fig in figures.items():
        lines = [line for line in fig.axes[0].get_lines() if line.get_label() in ("CWBC", "HWBC")]
        assert [line.get_label() for line in lines] == ["CWBC", "HWBC"], name
        first, second = lines
        assert first.get_linestyle() != second.get_linestyle() and first.get_color() != second.get_color()
        assert first.get_linewidth() > second.get_linewidth() and first.get_zorder() < second.get_zorder()
        assert "CWBC, HWBC" in fig.get_suptitle()
    assert "[paper Figs. 14, 15]" not in figures["force_comparison.png"].get_suptitle()


def test_decimation_keeps_every_pixel_columns_extrema():
    rng = np.random.default_rng(4)
    x = np.sort(rng.uniform(0.0, 30.0, 50_000))
    y = np.cumsum(rng.normal(size=x.size)) + 40.0 * (rng.random(x.size) < 1e-3)       # a walk with spikes
    y[12_000:12_050] = np.nan                                                          # and a gap
    xd, yd = decimate(x, y)
    assert xd.size <= 2 * COLUMNS + 60 and xd[0] == x[0] and xd[-1] == x[-1]
    assert np.all(np.diff(xd) > 0)                                                     # in time order
    edges = np.linspace(x[0], x[-1], COLUMNS + 1)
    column = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, COLUMNS - 1)
    column_d = np.clip(np.searchsorted(edges, xd, side="right") - 1, 0, COLUMNS - 1)
    for c in range(COLUMNS):
        full, kept = y[column == c], yd[column_d == c]
        if np.isfinite(full).any():
            assert np.nanmin(kept) == np.nanmin(full) and np.nanmax(kept) == np.nanmax(full), c
        assert np.isnan(kept).any() == np.isnan(full).any(), c                         # the gap stays a gap
    short = np.arange(10.0)
    assert decimate(short, short)[0].size == 10                                        # short enough as it is


def test_plot_comparison_overlays_runs(runs, tmp_path):
    out = plot_comparison({k: runs[k] for k in ("CWBC", "HWBC")}, tmp_path / "force.png")
    assert out.is_file()
    _not_blank(out)
    out = plot_comparison(runs, tmp_path / "sub" / "vel.png", quantity="ee_velocity_x")
    _not_blank(out)
    with pytest.raises(ValueError, match="unknown quantity 'torque'"):
        plot_comparison(runs, tmp_path / "x.png", quantity="torque")
    with pytest.raises(ValueError, match="at least one run"):
        plot_comparison({}, tmp_path / "x.png")


def test_a_missing_channel_skips_its_figure(runs, tmp_path):
    lean = _copy_without(runs["CWBC"], tmp_path / "lean", "quat_ee")
    with pytest.warns(RuntimeWarning, match=r"ee_quaternion.png not drawn: .*channel 'quat_ee' missing"):
        paths = plot_run(lean)
    assert [p.name for p in paths] == [f for f in FIGURES if f != "ee_quaternion.png"]
    # without v, the end-effector velocity comes from finite differences of p_ee
    no_v = _copy_without(runs["CWBC"], tmp_path / "no_v", "v")
    with pytest.warns(RuntimeWarning) as caught:
        paths = plot_run(no_v)
    assert sorted(str(w.message).split(" not drawn")[0] for w in caught) == ["joint_velocity.png",
                                                                            "vehicle_velocity.png"]
    assert "ee_velocity_x.png" in [p.name for p in paths]
    assert "finite differences" in ee_velocity_normal(load_replay_run(no_v))[1]


def test_bad_run_folders_raise_named_errors(tmp_path):
    with pytest.raises(RunFileError, match="run folder not found"):
        plot_run(tmp_path / "missing")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "run.h5").write_bytes(b"\x00" * 512)
    with pytest.raises(RunFileError, match="unreadable run file"):
        plot_comparison({"a": tmp_path / "junk"}, tmp_path / "x.png")


def test_the_figures_draw_the_runs_own_samples_decimated(tmp_path, robot, monkeypatch):
    """A run of 6000 rows: each line of commands.png holds only samples of the run (its times and values at
    those times), at most two per pixel column, with each column's minimum and maximum of the run's channel;
    ``full=True`` draws every row."""
    run_dir = make_synthetic_run(tmp_path / "long", duration=30.0, dt=0.005, robot=robot)
    run = load_replay_run(run_dir)
    figures: dict[str, Figure] = {}
    monkeypatch.setattr(plot_style, "save", lambda fig, path: figures.setdefault(path.name, fig) and path)
    plot_run(run_dir, out_dir=tmp_path / "figs")
    zeta = run["zeta_ref"]
    assert len(run.t) > 4 * COLUMNS
    lines = {ln.get_label(): ln for ln in figures["commands.png"].axes[0].get_lines()}
    edges = np.linspace(run.t[0], run.t[-1], COLUMNS + 1)
    column = np.clip(np.searchsorted(edges, run.t, side="right") - 1, 0, COLUMNS - 1)
    for i, name in enumerate(("u", "v", "w")):
        x, y = lines[name].get_xdata(), lines[name].get_ydata()
        rows = np.searchsorted(run.t, x)
        assert np.array_equal(run.t[rows], x) and np.array_equal(zeta[rows, i], y)      # the run's own samples
        assert len(x) <= 2 * COLUMNS + 2
        col = column[rows]
        for c in np.unique(column):
            assert y[col == c].min() == zeta[column == c, i].min()
            assert y[col == c].max() == zeta[column == c, i].max()
    figures.clear()
    plot_run(run_dir, out_dir=tmp_path / "full", full=True)
    u = next(ln for ln in figures["commands.png"].axes[0].get_lines() if ln.get_label() == "u")
    assert np.array_equal(u.get_xdata(), run.t) and np.array_equal(u.get_ydata(), zeta[:, 0])


def test_the_workers_write_every_figure_of_the_run_beside_the_replay(runs, tmp_path):
    """run_outputs in parallel (figures in the worker processes, the replay here): every figure and replay.html
    are written, and the one report line names them."""
    import shutil

    from uvms_wbc.viz.outputs import run_outputs

    folder = tmp_path / "copy"
    shutil.copytree(runs["CWBC"], folder)
    lines: list[str] = []
    said: list[str] = []
    run_outputs(plots=True, replay=True, say=said.append, report=lines.append, parallel=True)(folder)
    assert said == []
    assert sorted(p.name for p in folder.glob("*.png")) == sorted(FIGURES)
    for name in FIGURES:
        _not_blank(folder / name)
    assert (folder / "replay.html").stat().st_size > 0.5e6
    assert len(lines) == 1 and lines[0].startswith(f"outputs: {len(FIGURES)} figures (") and "replay.html" in lines[0]


def test_deferred_outputs_finish_in_the_runs_order_and_a_comparison_waits_for_them(runs, tmp_path, monkeypatch):
    """run_outputs(defer=True): each call writes the replay and leaves the figures to the workers; finish()
    waits for them and reports one line per run, in the order of the calls; without workers it finishes at
    once. compare() finishes a deferred writer before it returns, also when a run raises."""
    import shutil

    from uvms_wbc.sim import experiments
    from uvms_wbc.sim.scenario import load_scenario
    from uvms_wbc.viz.outputs import run_outputs

    folders = [tmp_path / "first", tmp_path / "second"]
    for folder in folders:
        shutil.copytree(runs["CWBC"], folder)
        for png in folder.glob("*.png"):
            png.unlink()
    lines: list[str] = []
    writer = run_outputs(plots=True, replay=True, say=lines.append, report=lines.append, parallel=True, defer=True)
    assert writer.defer
    for folder in folders:
        writer(folder)
        assert (folder / "replay.html").stat().st_size > 0.5e6        # written in this process, before returning
    writer.finish()
    assert len(lines) == 2 and all(line.startswith(f"outputs: {len(FIGURES)} figures (") for line in lines)
    for folder in folders:
        assert sorted(p.name for p in folder.glob("*.png")) == sorted(FIGURES)
    assert not run_outputs(plots=True, replay=True, parallel=False, defer=True).defer    # nothing to wait for

    calls: list[str] = []

    class Writer:
        def __call__(self, run_dir):
            calls.append("started")

        def finish(self):
            calls.append("finished")

    def failing_run(*args, **kwargs):
        raise RuntimeError("a bug in a run")

    monkeypatch.setattr(experiments, "run_one", failing_run)
    with pytest.raises(RuntimeError, match="a bug in a run"):
        experiments.compare(load_scenario("transition"), tmp_path / "cmp", figures=Writer())
    assert calls == ["finished"]
