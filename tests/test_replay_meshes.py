"""Replay of a robot with real URDF meshes: example-robot-data's Falcon + Bravo 7 run through the command line,
its replay.html holding every STL mesh of the URDF's visual geometry (none drawn as a stand-in box), and the
page rendered in headless Chromium with the hull in view."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest
from _cli_process import run_cli

from uvms_wbc.viz import load_replay_run
from uvms_wbc.viz.scene_capture import decode_page
from uvms_wbc.viz.screenshot import find_chromium, replay_url, screenshot

pytestmark = [pytest.mark.slow, pytest.mark.browser]


@pytest.fixture(scope="module")
def falcon_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("falcon") / "run"
    done = run_cli("run", "falcon-bravo7", "--controller", "hwbc", "--duration", "1", "--out", str(out),
                   "--no-plots", "--quiet", cwd=out.parent)
    assert done.returncode == 0, done.stderr
    return out, done


def test_the_page_holds_every_mesh_of_the_urdf(falcon_run):
    out, done = falcon_run
    assert "could not be found" not in done.stderr + done.stdout
    run = load_replay_run(out)
    meshes = {g.name for g in run.robot_models().visual_model.geometryObjects if g.meshPath.endswith(".stl")}
    assert len(meshes) >= 15                                 # hull, chassis, floaters, propellers, arm links
    drawn = {c["path"].rsplit("/", 1)[-1] for c in decode_page((out / "replay.html").read_text())
             if c["type"] == "set_object" and any(g.get("format") == "stl" for g in c["object"].get("geometries", []))}
    assert meshes <= drawn, f"meshes not drawn as meshes: {sorted(meshes - drawn)}"
    # a kinematic run: nothing of a wall, target or camera to miss, so no note about them
    assert not [n for n in run.notes if "wall" in n or "target" in n]


def test_the_falcon_renders_with_its_meshes_in_headless_chromium(falcon_run, tmp_path):
    if find_chromium() is None:
        pytest.skip("Chromium not found on PATH (apt-get install chromium; .ci/run installs it)")
    html = falcon_run[0] / "replay.html"
    full = mpimg.imread(screenshot(replay_url(html, 0.5), tmp_path / "full.png"))[..., :3]
    bare = mpimg.imread(screenshot(replay_url(html, 0.5, hide=("robot",)), tmp_path / "bare.png"))[..., :3]
    robot = np.abs(full - bare).max(axis=2) > 0.1
    assert robot.mean() > 0.03, f"the robot covers only {100 * robot.mean():.2f} % of the view"
    rows, cols = np.nonzero(robot)
    assert 150 < rows.mean() < 620 and 150 < cols.mean() < 870, "the robot is not in the middle of the view"
    r, g, b = (full[..., i] for i in range(3))
    orange = (r > 0.8) & (g > 0.2) & (g < 0.6) & (b < 0.25)      # the floaters' orange (URDF material)
    light = (r > 0.7) & (g > 0.7) & (b > 0.7)                      # the white hull and frame
    assert orange[robot].mean() > 0.02 and light[robot].mean() > 0.2
    assert orange[~robot].mean() < 0.002
