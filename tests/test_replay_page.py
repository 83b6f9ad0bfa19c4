"""The offline replay page written without a meshcat server: it holds the commands meshcat's own server page
holds for the same scene, and its animation holds the run's recorded poses at the chosen frame rate, to the
documented precision (or unrounded at full resolution)."""

from __future__ import annotations

import re

import meshcat
import numpy as np
import pytest
from _synthetic_run import make_synthetic_run

from uvms_wbc.viz import build_replay, load_replay_run
from uvms_wbc.viz.scene_capture import POSITION_STEP, UNIT_STEP


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, robot):
    return make_synthetic_run(tmp_path_factory.mktemp("run") / "fixed", duration=6.0, dt=0.01, robot=robot)


def _no_uuids(obj, seen: dict):
    """``obj`` with meshcat's random uuids renamed in order of appearance (two drawings of one scene differ
    only there)."""
    if isinstance(obj, dict):
        return {k: _no_uuids(v, seen) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_no_uuids(v, seen) for v in obj]
    if isinstance(obj, str) and re.fullmatch(r"[0-9a-f]{8}(-[0-9a-f]{4}){3}-[0-9a-f]{12}", obj):
        return seen.setdefault(obj, f"uuid{len(seen)}")
    return obj


def test_the_page_without_a_server_holds_the_commands_the_server_page_holds(run_dir):
    """The same scene drawn into meshcat's own server (its static page) and captured in this process: the same
    commands in the same order, the same objects, the same animation tracks and key times; the key values
    agree to float32 (the captured page packs them as float32)."""
    from uvms_wbc.viz.meshcat_server import start_visualizer
    from uvms_wbc.viz.replay import _stop_visualizer
    from uvms_wbc.viz.scene_capture import CaptureWindow, decode_page

    run = load_replay_run(run_dir)
    vis = start_visualizer()
    try:
        build_replay(run, vis, fps=30)
        served = decode_page(vis.static_html())
    finally:
        _stop_visualizer(vis)
    capture = meshcat.Visualizer(window=CaptureWindow())
    build_replay(load_replay_run(run_dir), capture, fps=30)
    captured = decode_page(capture.window.static_html())
    assert len(captured) == len(served) > 20
    assert [(c["type"], c.get("path")) for c in captured] == [(c["type"], c.get("path")) for c in served]
    for a, b in zip(captured, served, strict=True):
        if a["type"] != "set_animation":
            assert _no_uuids(a, {}) == _no_uuids(b, {}), a.get("path")
    anim_a, anim_b = (next(c for c in cs if c["type"] == "set_animation") for cs in (captured, served))
    assert anim_a["options"] == anim_b["options"]
    assert [a["path"] for a in anim_a["animations"]] == [b["path"] for b in anim_b["animations"]]
    for a, b in zip(anim_a["animations"], anim_b["animations"], strict=True):
        assert a["clip"]["fps"] == b["clip"]["fps"] == 30
        assert [(t["name"], t["type"]) for t in a["clip"]["tracks"]] == [
            (t["name"], t["type"]) for t in b["clip"]["tracks"]
        ]
        for ta, tb in zip(a["clip"]["tracks"], b["clip"]["tracks"], strict=True):
            assert [k["time"] for k in ta["keys"]] == [k["time"] for k in tb["keys"]]
            va, vb = ([k["value"] for k in t["keys"]] for t in (ta, tb))
            if ta["type"] == "boolean":
                assert va == vb
            else:
                assert np.allclose(va, vb, rtol=1e-6, atol=1e-6)


def test_the_page_holds_the_runs_poses_at_the_frame_rate(run_dir):
    """Decoded from the written file: one key per frame at frame k = k / fps s of sim time (the row nearest
    it), the force arrow's tail at the recorded tool tip and the reference marker at the recorded reference,
    to 0.1 mm; the hull's quaternion is a unit quaternion to 1e-5."""
    from uvms_wbc.viz.scene_capture import decode_page

    fps = 20.0
    page = replay_module_html(run_dir, fps)
    anim = next(c for c in decode_page(page) if c["type"] == "set_animation")["animations"]
    tracks = {a["path"]: {t["name"]: t["keys"] for t in a["clip"]["tracks"]} for a in anim}
    run = load_replay_run(run_dir)
    frames = np.arange(int(np.floor((run.t[-1] - run.t[0]) * fps + 1e-9)) + 1)
    rows = np.array([int(np.argmin(np.abs(run.t - run.t[0] - k / fps))) for k in frames])
    assert all(a["clip"]["fps"] == fps for a in anim)
    ref = tracks["/meshcat/replay/tool_ref"][".position"]
    assert [k["time"] for k in ref] == list(frames)
    tol = 0.5 * POSITION_STEP + 1e-6  # the rounding, and float32 at a metre
    assert np.abs(np.array([k["value"] for k in ref]) - run["p_tool_ref"][rows]).max() <= tol
    force = tracks["/meshcat/replay/force"][".position"]
    assert np.abs(np.array([k["value"] for k in force]) - run["p_tool"][rows]).max() <= tol
    quat = np.array([k["value"] for k in tracks["/meshcat/replay/robot/visuals/base_link_0"][".quaternion"]])
    assert np.abs(np.linalg.norm(quat, axis=1) - 1.0).max() < 5 * UNIT_STEP


def replay_module_html(run_dir, fps: float, exact: bool = False) -> str:
    from uvms_wbc.viz.replay import replay_html

    return replay_html(run_dir, fps=fps, exact=exact)


def test_the_full_resolution_page_keeps_the_values_unrounded(run_dir):
    from uvms_wbc.viz.scene_capture import decode_page

    def keys(page):
        anim = next(c for c in decode_page(page) if c["type"] == "set_animation")["animations"]
        return {a["path"]: {t["name"]: t["keys"] for t in a["clip"]["tracks"]} for a in anim}

    exact = keys(replay_module_html(run_dir, 100.0, exact=True))["/meshcat/replay/tool_ref"][".position"]
    run = load_replay_run(run_dir)
    assert len(exact) == len(run.t)  # 100 fps: every recorded row (dt = 0.01 s)
    assert np.array_equal(np.array([k["value"] for k in exact]), run["p_tool_ref"])  # float64, unrounded
