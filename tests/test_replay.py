"""Replay of recorded runs: what the animation holds, the offline HTML file rendered by a real headless
Chromium (the scene, the overlay in step with the clock), the live server on loopback, the CLI, and the
named errors of missing, partial and corrupt run folders."""

from __future__ import annotations

import argparse
import contextlib
import ipaddress
import json
import os
import re
import shutil
import urllib.request

import matplotlib.image as mpimg
import meshcat
import numpy as np
import pytest
from _synthetic_run import LEVEL_NAMES, make_synthetic_run

from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.replay_cli import add_replay_parser
from uvms_wbc.sim.recorder import RunFileError, RunRecorder
from uvms_wbc.viz import build_replay, frame_rows, load_replay_run, serve_replay, stack_state, write_replay_html
from uvms_wbc.viz.overlay import DATA_ID
from uvms_wbc.viz.scene_capture import POSITION_STEP, UNIT_STEP
from uvms_wbc.viz.screenshot import dump_dom, find_chromium, replay_url, screenshot

DURATION, DT = 6.0, 0.01
T_CONTACT_VIEW = 5.5        # [s] a time in contact (force about 10 N)
T_TRANSITION_VIEW = 3.0     # [s] a time inside the S1 -> S2 transition (2.7 .. 3.6 s)


class RecordingWindow:
    """A stand-in for meshcat's ViewerWindow that keeps the lowered commands (no server)."""

    def __init__(self) -> None:
        self.commands: list[dict] = []

    def send(self, command) -> None:
        self.commands.append(command.lower())


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, robot):
    return make_synthetic_run(tmp_path_factory.mktemp("run") / "fixed", duration=DURATION, dt=DT, robot=robot)


@pytest.fixture(scope="module")
def stopped_dir(tmp_path_factory, robot):
    return make_synthetic_run(tmp_path_factory.mktemp("run") / "stopped", duration=DURATION, dt=DT,
                              complete=False, stop_at=3.2, robot=robot)


@pytest.fixture(scope="module")
def html(run_dir):
    return write_replay_html(run_dir)


@pytest.fixture(scope="module")
def stopped_html(stopped_dir):
    return write_replay_html(stopped_dir)


@pytest.fixture(scope="module")
def chromium():
    exe = find_chromium()
    if exe is None:
        reason = "Chromium not found on PATH (apt-get install chromium; .ci/run installs it)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI must run the browser tests: {reason}")
        print(f"SKIPPED browser tests: {reason}")
        pytest.skip(reason)
    return exe


def _payload(page: str) -> dict:
    m = re.search(rf'<script type="application/json" id="{DATA_ID}">(.*?)</script>', page, re.S)
    assert m, "the overlay data is missing from the page"
    return json.loads(m.group(1).replace("<\\/", "</"))


def _overlay_text(dom: str) -> str:
    m = re.search(r'<div id="uvms-overlay"[^>]*>(.*?)</div>\s*<script', dom, re.S)
    assert m, "the overlay panel is missing from the DOM"
    return re.sub(r"<[^>]+>", "", m.group(1)).replace("&gt;", ">").replace("&lt;", "<").replace("&amp;", "&")


def _steps(keys: list[dict], n_frames: int) -> np.ndarray:
    """Per-frame values of a discrete (boolean) track whose keys sit where the value changes."""
    out = np.empty(n_frames, dtype=object)
    for a, b in zip(keys, [*keys[1:], {"time": n_frames}], strict=True):
        out[a["time"]:b["time"]] = a["value"]
    return out.astype(bool)


# ---------------------------------------------------------------------- data, no browser
def test_frames_are_subsampled_to_the_frame_rate():
    t = np.arange(0.0, 6.0 + 1e-9, 0.01)
    rows = frame_rows(t, 30.0)
    assert len(rows) == 181 and rows[0] == 0 and rows[-1] == len(t) - 1
    assert np.all(np.diff(rows) > 0)
    assert np.all(np.abs(t[rows] - np.arange(181) / 30.0) <= 0.01 + 1e-12)
    assert len(frame_rows(t[:1], 30.0)) == 1


def test_stack_state_names_the_level_in_transition(run_dir):
    run = load_replay_run(run_dir)
    state = stack_state(run)
    assert [state.order_text(i) for i in range(len(state.orders))] == [
        "L_c > L_q > L_pn > L_ps > L_pr", "L_c > L_f > L_q > L_pn > L_ps > L_pr"]
    assert state.transitions[1:] == [(LEVEL_NAMES.index("L_f"),)]
    row = int(np.searchsorted(run.t, T_TRANSITION_VIEW))
    assert "L_f in transition, alpha = 0.33" in state.describe(row)
    assert "transition" not in state.describe(0) and "transition" not in state.describe(len(run.t) - 1)


def test_a_level_placed_in_the_stack_at_the_start_of_its_transition_is_named_too(tmp_path, run_dir):
    q0 = load_replay_run(run_dir)["q"][0]
    inside = [0, 1, 2, 3, 4, 5]
    before = [0, -1, 1, 2, 3, 4]
    channels = {"t": ((), "f8", lambda k: 0.1 * k), "q": ((13,), "f8", lambda k: q0),
                "alpha": ((), "f8", lambda k: (k - 3) / 4 if 3 <= k < 7 else np.nan),
                "level_position": ((6,), "i1", lambda k: inside if k >= 3 else before)}
    run = load_replay_run(_write_run(tmp_path / "early", channels, 10, {"level_names": LEVEL_NAMES}))
    state = stack_state(run)
    assert state.transitions[1:] == [(1,)] and "L_f in transition, alpha = 0.50" in state.describe(5)
    from uvms_wbc.viz.plots import insertion_times

    assert insertion_times(run) == [pytest.approx(0.3)]


def test_the_animation_records_every_moving_part(run_dir):
    window = RecordingWindow()
    replay = build_replay(run_dir, meshcat.Visualizer(window=window), fps=30)
    anim = next(c for c in window.commands if c["type"] == "set_animation")["animations"]
    tracks = {a["path"]: {tr["name"]: tr["keys"] for tr in a["clip"]["tracks"]} for a in anim}
    n_frames = len(replay.rows)
    robot_nodes = [p for p in tracks if p.startswith("/meshcat/replay/robot/visuals/")]
    assert len(robot_nodes) == 8                       # hull, six links, tool rod
    for path in [*robot_nodes, "/meshcat/replay/camera", "/meshcat/replay/tool_ref"]:
        assert len(tracks[path][".position"]) == n_frames and len(tracks[path][".quaternion"]) == n_frames
    # the hull moves with q: its first and last positions are the run's first and last vehicle positions
    run = replay.run
    hull = tracks["/meshcat/replay/robot/visuals/base_link_0"][".position"]
    assert np.allclose(hull[0]["value"], run["q"][0, :3], atol=0.3)
    assert np.linalg.norm(np.subtract(hull[-1]["value"], hull[0]["value"])) > 0.3
    # the force arrow: hidden before contact, 0.02 m per N in contact, tail at the tool tip
    force = tracks["/meshcat/replay/force"]
    f = run["force_true"][replay.rows]
    visible = _steps(force[".visible"], n_frames)
    assert not visible[0] and visible[-1] and np.array_equal(visible, f > 1e-6)
    # (to the replay's precision: positions rounded to 0.1 mm, scales to 1e-5)
    assert force[".scale"][-1]["value"][1] == pytest.approx(0.02 * f[-1], abs=0.5 * UNIT_STEP + 1e-12)
    assert np.allclose(force[".position"][-1]["value"], run["p_tool"][-1], rtol=0, atol=0.5 * POSITION_STEP + 1e-12)
    # the stack sprites: one per order, switched where the stack changes; alpha to 0.1 while in transition
    stacks = [_steps(tracks[f"/meshcat/replay/labels/stack{i}"][".visible"], n_frames) for i in range(2)]
    state = replay.state
    assert np.array_equal(stacks[1], state.order[replay.rows] == 1) and np.array_equal(stacks[0], ~stacks[1])
    k = round(T_TRANSITION_VIEW * 30)
    assert _steps(tracks["/meshcat/replay/labels/transition1_3"][".visible"], n_frames)[k]
    assert len(tracks["/meshcat/replay/labels/transition1_3"][".visible"]) < 5
    # the camera frustum ends near the wall: uniform scale track
    assert len(tracks["/meshcat/replay/camera"][".scale"]) == n_frames
    assert "set_animation" in [c["type"] for c in window.commands][-1]


def test_a_run_that_stopped_early_replays_its_rows(stopped_html):
    data = _payload(stopped_html.read_text())
    assert data["complete"] is False and "stopped early at t = 3.20 s" in data["status"]
    assert "solver fallback" in data["status"]
    assert data["t"][-1] == pytest.approx(3.2) and len(data["t"]) == 97


def test_the_html_file_is_self_contained(html):
    page = html.read_text()
    assert html.name == "replay.html" and 0.5e6 < len(page) < 20e6
    assert not re.search(r"<script[^>]+src=", page) and not re.search(r"<link[^>]+href=", page)
    assert "viewer.handle_command_bytearray" in page and 'id="uvms-overlay"' in page
    data = _payload(page)
    assert data["levels"] == LEVEL_NAMES and len(data["t"]) == 181 and data["complete"] is True


def test_the_legend_names_the_colours_the_paths_are_drawn_in(html, run_dir):
    legend = {entry["text"]: entry["color"] for entry in _payload(html.read_text())["legend"]}
    vis = meshcat.Visualizer(window=_NoServer())
    build_replay(run_dir, vis, fps=5)
    drawn = {path: obj["object"]["materials"][0]["color"] for path, obj in vis.window.objects.items()
             if path.endswith(("tool_path", "tool_ref_path"))}
    as_hex = {path: f"#{color:06x}" for path, color in drawn.items()}
    assert as_hex["/meshcat/replay/tool_path"] == legend["tool tip path (p_tool)"]
    assert as_hex["/meshcat/replay/tool_ref_path"] == legend["tool tip reference, path and marker (p_tool_ref)"]


def test_the_frame_rate_and_the_file_size_are_bounded(run_dir, monkeypatch):
    import uvms_wbc.viz.replay as replay_module
    from uvms_wbc import replay_cli

    assert replay_cli.MAX_FPS == replay_module.MAX_FPS
    with pytest.raises(UvmsWbcError, match="fps must be in"):
        build_replay(run_dir, meshcat.Visualizer(window=_NoServer()), fps=replay_module.MAX_FPS * 10)
    monkeypatch.setattr(replay_module, "MAX_FRAMES", 50)           # a 6 s run at 30 fps would have 181
    replay = build_replay(run_dir, meshcat.Visualizer(window=_NoServer()), fps=30)
    assert len(replay.rows) <= 50 and replay.fps < 30
    assert any("50 frames at most" in note for note in replay.run.notes)


class _NoServer:
    """A meshcat window that keeps the objects it is sent (no server: what a replay would draw)."""

    def __init__(self) -> None:
        self.objects: dict[str, dict] = {}

    def send(self, command) -> None:
        data = command.lower()
        if data.get("type") == "set_object":
            self.objects[data["path"]] = data


# ---------------------------------------------------------------------- errors
def _write_run(path, channels, rows, attrs=None):
    rec = RunRecorder(path / "run.h5", {n: (shape, dt) for n, (shape, dt, _) in channels.items()}, attrs or {})
    for k in range(rows):
        rec.append(**{n: f(k) for n, (_, _, f) in channels.items()})
    rec.close(True, "finished")
    return path


def test_missing_partial_and_corrupt_runs_are_named(tmp_path, run_dir):
    with pytest.raises(RunFileError, match="run folder not found"):
        load_replay_run(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "metrics.json").write_text("{}")
    with pytest.raises(RunFileError, match=r"no run.h5 in the run folder \(it holds: metrics.json\)"):
        write_replay_html(tmp_path / "empty")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "run.h5").write_bytes(b"this is not HDF5" * 100)
    with pytest.raises(RunFileError, match="unreadable run file"):
        load_replay_run(tmp_path / "junk")
    (tmp_path / "cut").mkdir()
    blob = (run_dir / "run.h5").read_bytes()
    (tmp_path / "cut" / "run.h5").write_bytes(blob[: len(blob) // 3])
    with pytest.raises(RunFileError, match=r"cut/run\.h5: unreadable run file"):
        load_replay_run(tmp_path / "cut")
    no_q = _write_run(tmp_path / "no_q", {"t": ((), "f8", float)}, 5)
    with pytest.raises(RunFileError, match=r"missing channel\(s\) q"):
        load_replay_run(no_q)
    q0 = load_replay_run(run_dir)["q"][0]
    none = _write_run(tmp_path / "none", {"t": ((), "f8", float), "q": ((13,), "f8", lambda k: q0)}, 0)
    with pytest.raises(RunFileError, match="no recorded rows"):
        load_replay_run(none)
    narrow = _write_run(tmp_path / "narrow", {"t": ((), "f8", float), "q": ((10,), "f8", lambda k: q0[:10])}, 3,
                        {"urdf": load_replay_run(run_dir).attrs["urdf"]})
    with pytest.raises(RunFileError, match=r"'q' has 10 columns but the robot .* has nq = 13"):
        load_replay_run(narrow).robot_models()
    bad_urdf = _write_run(tmp_path / "bad_urdf", {"t": ((), "f8", float), "q": ((13,), "f8", lambda k: q0)}, 3,
                          {"urdf": "<robot name='x'><link name='a'"})
    with pytest.raises(RunFileError, match="attribute 'urdf' is not a usable URDF"):
        write_replay_html(bad_urdf)
    backwards = _write_run(tmp_path / "backwards", {"t": ((), "f8", lambda k: [0, 1, 1][k]),
                                                    "q": ((13,), "f8", lambda k: q0)}, 3)
    with pytest.raises(RunFileError, match="'t' does not increase at row 2"):
        load_replay_run(backwards)


def test_a_diverged_tail_is_cut_and_optional_parts_are_noted(tmp_path, run_dir):
    src = load_replay_run(run_dir)
    q = src["q"][:50].copy()
    q[40:] = np.nan
    channels = {"t": ((), "f8", lambda k: src.t[k]), "q": ((13,), "f8", lambda k: q[k])}
    bare = _write_run(tmp_path / "bare", channels, 50)        # no urdf, wall, camera, force, stack
    run = load_replay_run(bare)
    assert run.rows == 40 and run.rows_recorded == 50 and "non-finite q" in run.notes[0]
    window = RecordingWindow()
    replay = build_replay(run, meshcat.Visualizer(window=window))
    notes = " | ".join(replay.run.notes)
    for what in ("'urdf' missing: drawing the default robot", "'level_position' missing"):
        assert what in notes
    # a run without the vision set-up has no wall, target or force to miss: no note on them, none in the legend
    for what in ("wall_point_I", "target_points_I", "force_true", "p_tool_ref", "camera"):
        assert what not in notes
    assert [item["text"] for item in replay.payload["legend"]] == ["tool tip path (p_tool)"]
    assert replay.payload["order"] is None and replay.run["q"].shape == (40, 13)
    # with a force channel the run had the vision/force set-up: what of it is missing is noted
    force = src["force_true"][:50]
    channels["force_true"] = ((), "f8", lambda k: force[k])
    vision = _write_run(tmp_path / "vision", channels, 50)
    notes = " | ".join(build_replay(load_replay_run(vision), meshcat.Visualizer(window=RecordingWindow())).run.notes)
    for what in ("'wall_point_I' missing", "'target_points_I' missing", "'p_tool_ref' missing"):
        assert what in notes


# ---------------------------------------------------------------------- live server, CLI
def _listening_sockets(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket in state LISTEN that process ``pid`` holds, from
    /proc/PID/fd (socket inodes) and /proc/net/tcp, tcp6 (IPv4 and IPv6 addresses in kernel hex)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        with contextlib.suppress(OSError):
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
            if link.startswith("socket:["):
                inodes.add(link[8:-1])
    found = []
    for table, width in (("/proc/net/tcp", 4), ("/proc/net/tcp6", 16)):
        with open(table) as fh:
            for line in fh.readlines()[1:]:
                fields = line.split()
                local, state, inode = fields[1], fields[3], fields[9]
                if state != "0A" or inode not in inodes:          # 0A = LISTEN
                    continue
                hex_addr, hex_port = local.split(":")
                raw = bytes.fromhex(hex_addr)
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))   # host-order words
                found.append((str(ipaddress.ip_address(words)) if width == 4 else
                              str(ipaddress.IPv6Address(words)), int(hex_port, 16)))
    return found


def test_serve_replay_listens_on_loopback_only(run_dir, capsys):
    """Every listening socket of the server process (the web page and the ZeroMQ command port) is bound to
    127.0.0.1, read from the kernel's socket table, not from the URL we print."""
    server = serve_replay(run_dir, block=False)
    try:
        assert server.url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(server.url, timeout=10) as response:
            assert response.status == 200 and b"meshcat" in response.read().lower()
        out = capsys.readouterr().out
        assert server.url in out and "complete run" in out
        proc = server.replay.vis.window.server_proc
        sockets = _listening_sockets(proc.pid)
        web_port = int(server.url.split(":")[2].split("/")[0])
        zmq_port = int(server.replay.vis.window.zmq_url.rsplit(":", 1)[1])
        assert {port for _, port in sockets} == {web_port, zmq_port}
        assert all(address == "127.0.0.1" for address, _ in sockets), sockets
        assert "orange = tool tip path" in out                 # the live viewer's legend of colours
    finally:
        server.close()
    assert proc.poll() is not None


def test_replay_cli_writes_the_file_and_names_errors(run_dir, tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="uvms-wbc")
    add_replay_parser(parser.add_subparsers(dest="command", required=True))
    out = tmp_path / "cli.html"
    args = parser.parse_args(["replay", str(run_dir), "--html", str(out), "--fps", "10", "--no-serve"])
    assert args.func(args) == 0 and out.is_file()
    assert len(_payload(out.read_text())["t"]) == 61                 # 6 s at 10 fps
    assert f"wrote {out}" in capsys.readouterr().out
    assert args.func(args) == 0 and f"replaced {out}" in capsys.readouterr().out      # never silently
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    args = parser.parse_args(["replay", str(copy), "--no-serve"])
    assert args.func(args) == 0 and (copy / "replay.html").is_file()
    args = parser.parse_args(["replay", str(tmp_path / "missing"), "--no-serve"])
    assert args.func(args) == 2
    assert "run folder not found" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parser.parse_args(["replay", str(run_dir), "--fps", "0"])


def test_replay_html_writes_the_file_and_exits_unless_asked_to_serve(run_dir, tmp_path, monkeypatch, capsys):
    import uvms_wbc.viz.replay as replay

    served = []
    monkeypatch.setattr(replay, "serve_replay", lambda *a, **k: served.append(a))
    parser = argparse.ArgumentParser(prog="uvms-wbc")
    add_replay_parser(parser.add_subparsers(dest="command", required=True))
    out = tmp_path / "only.html"
    args = parser.parse_args(["replay", str(run_dir), "--html", str(out), "--fps", "10"])
    assert args.func(args) == 0 and out.is_file() and served == []     # the file the user asked for, no server
    args = parser.parse_args(["replay", str(run_dir), "--html", str(out), "--fps", "10", "--serve"])
    assert args.func(args) == 0 and len(served) == 1
    args = parser.parse_args(["replay", str(run_dir)])                  # no file asked for: the live viewer
    assert args.func(args) == 0 and len(served) == 2
    with pytest.raises(SystemExit):
        parser.parse_args(["replay", str(run_dir), "--serve", "--no-serve"])
    capsys.readouterr()


# ---------------------------------------------------------------------- a real browser
@pytest.mark.slow
@pytest.mark.browser
def test_the_scene_renders_in_headless_chromium(chromium, html, tmp_path):
    full = mpimg.imread(screenshot(replay_url(html, T_CONTACT_VIEW), tmp_path / "full.png"))[..., :3]
    bare = mpimg.imread(screenshot(replay_url(html, T_CONTACT_VIEW, hide=("robot",)), tmp_path / "bare.png"))
    bare = bare[..., :3]
    assert full.shape == (768, 1024, 3)
    assert full.std() > 0.05, "the page is blank"
    # the robot's pixels: where hiding the robot changes the picture
    changed = np.abs(full - bare).max(axis=2) > 0.1
    assert changed.mean() > 0.03, f"the robot covers only {100 * changed.mean():.2f} % of the view"
    rows, cols = np.nonzero(changed)
    assert 150 < rows.mean() < 620 and 150 < cols.mean() < 870, "the robot is not in the middle of the view"
    # and they hold the hull's colour (URDF rgba 0.95, 0.75, 0.10, lit): yellow, absent without the robot
    def yellow(img):
        return (img[..., 0] > 0.7) & (img[..., 1] > 0.5) & (img[..., 2] < 0.35)
    assert yellow(full)[changed].mean() > 0.5 and yellow(bare).mean() < 0.002


@pytest.mark.slow
@pytest.mark.browser
def test_the_overlay_follows_the_animation_clock(chromium, html, stopped_html):
    text = _overlay_text(dump_dom(replay_url(html, T_TRANSITION_VIEW), budget_ms=1500))
    assert "t = 3.00 s" in text and "phase: insert" in text and "1. L_c" in text and "2. L_q  (inaccurate)" in text
    assert re.search(r"~ L_f in transition, alpha = 0\.33 .*outside the strict order", text)
    text = _overlay_text(dump_dom(replay_url(html, T_CONTACT_VIEW), budget_ms=1500))
    assert "t = 5.50 s" in text and "phase: steady" in text and "in transition" not in text
    assert "2. L_f  (solved)" in text
    assert "contact force: 10.00 N" in text
    # playing (no fragment), the clock moves the overlay on (how far depends on the machine's load: Chromium's
    # virtual time budget does not pin the animation clock)
    dom = dump_dom(replay_url(stopped_html), budget_ms=3000)
    frame = int(re.search(r'id="uvms-overlay" data-frame="(\d+)"', dom).group(1))
    assert frame > 0, "the overlay did not move with the animation"
    # a run that stopped early: the slider ends at its last row (t = 3.2 s), and the panel says so
    text = _overlay_text(dump_dom(replay_url(stopped_html, 10.0), budget_ms=1500))
    assert "run stopped early at t = 3.20 s" in text and "t = 3.20 s" in text


@pytest.mark.slow
@pytest.mark.browser
def test_the_live_viewer_renders_in_headless_chromium(chromium, run_dir, tmp_path):
    server = serve_replay(run_dir, block=False)
    try:
        shot = mpimg.imread(screenshot(server.url, tmp_path / "live.png", budget_ms=3000))[..., :3]
    finally:
        server.close()
    hull = (shot[..., 0] > 0.7) & (shot[..., 1] > 0.5) & (shot[..., 2] < 0.35)
    assert shot.std() > 0.05 and hull[150:620, 150:870].mean() > 0.05, "the live viewer shows no robot"

