"""Replay a recorded run in meshcat: live (:func:`serve_replay`) or as one offline HTML file
(:func:`write_replay_html`).

What is drawn (node names under ``/meshcat/replay``):

- ``robot``: the UVMS from the run's ``urdf`` attribute (Pinocchio's ``MeshcatVisualizer``, VISUAL geometry);
- ``wall``: a thin box on the wall plane (``wall_point_I``, ``wall_normal_I``); ``targets``: the target points;
- ``camera``: the camera's field of view, lines from the optical centre through the image corners, placed at
  ``T_I_C = T_I_E * T_E_C`` each frame (``camera``, ``camera_l_c_E``, ``camera_quaternion_E_C`` attributes);
- ``force``: the contact force on the tool, an arrow from the tool tip along ``-wall_normal_I``,
  ``FORCE_SCALE`` m per N of ``force_true``, hidden while the force is zero;
- ``tool_path`` / ``tool_ref_path``: line strips of ``p_tool`` and ``p_tool_ref``; ``tool_ref``: a marker at
  the current reference;
- ``labels``: the active stack and the level in transition as text sprites (the only text the live viewer
  shows); the static file adds an HTML panel in step with the animation clock (:mod:`uvms_wbc.viz.overlay`).

Playback is one meshcat animation (:class:`~uvms_wbc.viz.scene_capture.Tracks`): one frame every ``1 / fps`` s
of sim time, so the time slider reads sim time from the first row; positions are kept to 0.1 mm and quaternions
and scales to 1e-5 (:mod:`uvms_wbc.viz.scene_capture`). Every animated node has its pose set inside
``Tracks.at_frame`` (``MeshcatVisualizer.display`` inside a frame records nothing).

The offline file is written without a meshcat server: the scene's commands are captured in this process
(:class:`~uvms_wbc.viz.scene_capture.CaptureWindow`) and the page is built from them as meshcat's server
builds its static page; only the live replay (:func:`serve_replay`) starts a server.

Viewer frame V: meshcat is z-up, the run's frame I is NED (z down) unless its ``world_frame`` attribute is
``"ENU"``. The root node maps I into V with ``p_V = R_V_I (p_I - c_I)``, ``R_V_I = diag(1, -1, -1)`` for NED,
where ``c_I`` is the centre of the scene, so the viewer's orbit target (V's origin) is the scene's middle.
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.sim.recorder import RunFileError
from uvms_wbc.viz import scene_geometry as geo
from uvms_wbc.viz.meshcat_server import start_visualizer
from uvms_wbc.viz.overlay import inject_overlay, overlay_payload
from uvms_wbc.viz.run_data import ReplayRun, RobotModels, check_positions, frame_rows, load_replay_run
from uvms_wbc.viz.scene_capture import AnimationCommand, CaptureWindow, Tracks, TrackValueError
from uvms_wbc.viz.stack_state import StackState, stack_state

DEFAULT_FPS = 30.0
MAX_FPS = 100.0             # the default record rate: more frames would only repeat rows
MAX_FRAMES = 6000           # about 2 MB of HTML (a 30 s run at 30 fps has 901 frames): longer runs get a lower fps
FORCE_SCALE = 0.02          # [m / N] arrow length per newton
FORCE_MIN = 1e-6            # [N] below this the arrow is hidden
ROOT = "replay"
MAX_LABELS = 24             # distinct stack / transition labels drawn as sprites
ALPHA_STEPS = 10            # the transition sprite gives alpha to 1 / ALPHA_STEPS
VIEW_DIRECTION = np.array([0.05, -1.0, 0.55])    # from the scene centre to the viewer's camera, in V
BACKGROUND_TOP, BACKGROUND_BOTTOM = [0.62, 0.78, 0.88], [0.10, 0.22, 0.36]


@dataclass
class Replay:
    """A run drawn into a meshcat visualizer: ``rows[k]`` is the run's row shown at frame ``k`` (animation
    time ``k / fps`` s after the first row); ``payload`` is the overlay data of the static file."""

    run: ReplayRun
    rows: np.ndarray
    fps: float
    vis: meshcat.Visualizer
    visualizer: MeshcatVisualizer
    state: StackState | None
    payload: dict
    R_V_I: np.ndarray
    centre_I: np.ndarray

    @property
    def duration(self) -> float:
        """Animation length [s]."""
        return (len(self.rows) - 1) / self.fps


def viewer_frame(run: ReplayRun, points_I: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(R_V_I, c_I)``: the rotation from I to the z-up viewer frame and the scene centre in I [m] (the
    middle of the bounding box of ``points_I``)."""
    frame = str(run.attrs.get("world_frame", "NED")).upper()
    R = np.eye(3) if frame == "ENU" else np.diag([1.0, -1.0, -1.0])
    P = points_I[np.isfinite(points_I).all(axis=1)]
    centre = 0.5 * (P.min(axis=0) + P.max(axis=0))
    return R, centre


def _camera_mount(run: ReplayRun) -> tuple[pin.SE3 | None, tuple[float, float, float, float] | None]:
    """``T_E_C`` and the normalized image bounds from the run's camera attributes (None when absent)."""
    l_c = run.position_attr("camera_l_c_E")
    quat = run.quaternion_attr("camera_quaternion_E_C")
    cam = run.attrs.get("camera")
    if l_c is None or quat is None:
        return None, None
    if not isinstance(cam, dict):
        run.notes.append("attribute 'camera' missing: field of view not drawn")
        return None, None
    from uvms_wbc.vision import PinholeCamera

    try:
        camera = PinholeCamera(*(float(cam[k]) for k in ("fx", "fy", "cx", "cy", "width", "height")))
    except (KeyError, TypeError, ValueError) as exc:
        run.notes.append(f"attribute 'camera' is not a pinhole camera ({exc}): field of view not drawn")
        return None, None
    w, x, y, z = quat / np.linalg.norm(quat)
    return pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), l_c), camera.normalized_bounds


def _tool_positions(run: ReplayRun, robot: RobotModels, q: np.ndarray) -> np.ndarray | None:
    """(K, 3) tool-tip positions in I: the ``p_tool`` channel, else the tool frame's placement."""
    p = run.get("p_tool")
    if p is not None and p.shape == (len(q), 3):
        return p
    if robot.tool_frame_id is None:
        run.notes.append("no 'p_tool' channel and no tool frame: tool path and force arrow not drawn")
        return None
    if run.has_vision:
        run.notes.append("no 'p_tool' channel: tool tip taken from the robot's tool frame")
    data = robot.model.createData()
    out = np.empty((len(q), 3))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(robot.model, data, qk)
        out[k] = data.oMf[robot.tool_frame_id].translation
    return out


def build_replay(run: str | Path | ReplayRun, vis: meshcat.Visualizer, fps: float = DEFAULT_FPS,
                 force_scale: float = FORCE_SCALE, play: bool = True, exact: bool = False) -> Replay:
    """Draw ``run`` (a run folder, its ``run.h5`` or a loaded :class:`ReplayRun`) into ``vis`` and load its
    animation (``exact``: values unrounded, see :mod:`uvms_wbc.viz.scene_capture`).

    Raises :class:`RunFileError` for a missing, partial or corrupt run (see
    :func:`~uvms_wbc.viz.run_data.load_replay_run`)."""
    if not 0 < fps <= MAX_FPS:
        raise ParameterError(f"fps must be in (0, {MAX_FPS:g}], got {fps}")
    run = run if isinstance(run, ReplayRun) else load_replay_run(run)
    span_t = float(run.t[-1] - run.t[0])
    if span_t * fps + 1 > MAX_FRAMES:
        fps = (MAX_FRAMES - 1) / span_t
        run.notes.append(f"{span_t:.0f} s of run: replayed at {fps:.2f} frames per second "
                         f"({MAX_FRAMES} frames at most)")
    robot = run.robot_models()
    state = stack_state(run)
    q = run["q"]
    rows = frame_rows(run.t, fps)
    tool = _tool_positions(run, robot, q)
    tool_ref = run.get("p_tool_ref")
    if tool_ref is not None and tool_ref.shape != (len(q), 3):
        run.notes.append(f"channel 'p_tool_ref' has shape {tool_ref.shape}: reference path not drawn")
        tool_ref = None
    elif tool_ref is None and run.has_vision:
        run.notes.append("channel 'p_tool_ref' missing: reference path not drawn")
    wall_point = run.position_attr("wall_point_I")
    wall_normal = run.direction_attr("wall_normal_I")        # unit; a zero normal is RunFileError
    targets = None
    if "target_points_I" in run.attrs:
        try:
            targets = np.asarray(run.attrs["target_points_I"], float).reshape(-1, 3)
        except (TypeError, ValueError):
            run.notes.append("attribute 'target_points_I' is not an (N, 3) list: targets not drawn")
        if targets is not None and not np.isfinite(targets).all():
            run.notes.append("attribute 'target_points_I' is not finite: targets not drawn")
            targets = None
        elif targets is not None:
            check_positions(run.path, "attribute 'target_points_I'", targets, rows=False)
    elif run.has_vision:
        run.notes.append("attribute 'target_points_I' missing: targets not drawn")
    T_E_C, bounds = _camera_mount(run)

    extent = [q[:, :3]] + [a for a in (tool, targets) if a is not None]
    R_V_I, centre = viewer_frame(run, np.vstack(extent))
    root = vis[ROOT]
    root.set_transform(geo.homogeneous(R_V_I, -R_V_I @ centre))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Background"].set_property("top_color", BACKGROUND_TOP)
    vis["/Background"].set_property("bottom_color", BACKGROUND_BOTTOM)
    span = float(np.ptp(np.vstack(extent)[np.isfinite(np.vstack(extent)).all(axis=1)], axis=0).max())
    distance = 1.1 + 0.9 * span
    offset_V = distance * VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset_V[0]), float(offset_V[2]), float(-offset_V[1])])

    visualizer = MeshcatVisualizer(robot.model, robot.visual_model, robot.visual_model)
    visualizer.initViewer(viewer=vis)
    visualizer.loadViewerModel(rootNodeName=f"{ROOT}/robot")
    visualizer.display(q[rows[0]])

    up_I = R_V_I.T @ np.array([0.0, 0.0, 1.0])
    if wall_point is not None and wall_normal is not None:
        wall_centre = targets.mean(axis=0) if targets is not None and len(targets) else centre
        geo.draw_wall(root["wall"], wall_point, wall_normal, wall_centre)
    if targets is not None and len(targets):
        geo.draw_target_points(root["targets"], targets)
    if tool is not None:
        geo.draw_path(root["tool_path"], tool, geo.TOOL_PATH_COLOR)
    if tool_ref is not None:
        geo.draw_path(root["tool_ref_path"], tool_ref, geo.TOOL_REF_PATH_COLOR)
        geo.draw_marker(root["tool_ref"], 0.012, geo.TOOL_REF_PATH_COLOR)
    frustum_length = 0.45
    draw_camera = T_E_C is not None and robot.ee_frame_id is not None
    if draw_camera:
        if wall_point is not None and wall_normal is not None:
            data = robot.model.createData()
            pin.framesForwardKinematics(robot.model, data, q[0])
            p_C = (data.oMf[robot.ee_frame_id] * T_E_C).translation
            frustum_length = float(np.clip(wall_normal @ (wall_point - p_C), 0.15, 1.0))
        geo.draw_frustum(root["camera"], bounds, frustum_length)
    elif T_E_C is not None:
        run.notes.append("the robot has no end-effector frame named by 'ee_frame': field of view not drawn")
    force = run.get("force_true")
    show_force = force is not None and tool is not None and wall_normal is not None and force.ndim == 1
    if force is None and run.has_vision:
        run.notes.append("channel 'force_true' missing: no force arrow")
    if show_force:
        geo.draw_force_arrow(root["force"])

    labels = _draw_labels(root["labels"], run, state, centre, up_I, span)

    anim = Tracks(fps, exact=exact)
    model, data = robot.model, robot.model.createData()
    vmodel, vdata = robot.visual_model, robot.visual_model.createData()
    names = [visualizer.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in vmodel.geometryObjects]
    R_force = geo.arrow_rotation(-wall_normal) if show_force else None
    switch = _Switch()
    for k, r in enumerate(rows):
        pin.forwardKinematics(model, data, q[r])
        pin.updateGeometryPlacements(model, data, vmodel, vdata)
        with anim.at_frame(vis, k) as frame:
            for i, name in enumerate(names):
                frame[name].set_transform(vdata.oMg[i].homogeneous)
            if draw_camera:
                pin.updateFramePlacement(model, data, robot.ee_frame_id)
                T_I_C = data.oMf[robot.ee_frame_id] * T_E_C
                frame[f"{ROOT}/camera"].set_transform(T_I_C.homogeneous)
                if wall_point is not None and wall_normal is not None:
                    frame[f"{ROOT}/camera"].set_property("scale", "vector3", [_frustum_scale(
                        T_I_C, wall_point, wall_normal, frustum_length)] * 3)
            if show_force:
                f = float(force[r]) if np.isfinite(force[r]) else 0.0
                on = abs(f) > FORCE_MIN
                frame[f"{ROOT}/force"].set_transform(geo.homogeneous(R_force, tool[r]))
                frame[f"{ROOT}/force"].set_property("scale", "vector3", [1.0, max(abs(f) * force_scale, 1e-4), 1.0])
                switch.set(frame, f"{ROOT}/force", bool(on))
            if tool_ref is not None and np.all(np.isfinite(tool_ref[r])):
                frame[f"{ROOT}/tool_ref"].set_transform(geo.homogeneous(p=tool_ref[r]))
            labels.animate(frame, r)
    try:
        vis.window.send(AnimationCommand(anim, play=play, repetitions=1))
    except TrackValueError as exc:          # a value the checks of load_replay_run do not bound (a force ...)
        raise RunFileError(f"{run.path}: cannot be replayed: {exc}") from None
    drawn = {geo.TOOL_PATH_COLOR: tool is not None, geo.TOOL_REF_PATH_COLOR: tool_ref is not None,
             geo.FORCE_COLOR: show_force, geo.FRUSTUM_COLOR: draw_camera,
             geo.TARGET_COLOR: targets is not None and len(targets) > 0}
    payload = overlay_payload(run, state, rows, fps, legend=[c for c, on in drawn.items() if on])
    return Replay(run, rows, fps, vis, visualizer, state, payload, R_V_I, centre)


def _frustum_scale(T_I_C: pin.SE3, wall_point_I: np.ndarray, wall_normal_I: np.ndarray, length: float) -> float:
    """Scale of the field-of-view lines so they end where the optical axis meets the wall (kept within
    0.2 .. 3 times ``length`` [m]; unscaled when the camera does not face the wall)."""
    z_C = T_I_C.rotation[:, 2]
    facing = float(wall_normal_I @ z_C)
    if facing < 0.2:
        return 1.0
    depth = float(wall_normal_I @ (wall_point_I - T_I_C.translation)) / facing
    return float(np.clip(depth / length, 0.2, 3.0))


class _Switch:
    """``visible`` keyframes written only where the value changes (three.js holds a boolean key until the
    next one), so a long run does not carry one key per frame and per label."""

    def __init__(self) -> None:
        self._last: dict[str, bool] = {}

    def set(self, frame: Any, path: str, value: bool) -> None:
        if self._last.get(path) is not value:
            self._last[path] = value
            frame[path].set_property("visible", "boolean", value)


class _Labels:
    """Text sprites under ``labels``: one per distinct stack order and one per (transition, alpha to 0.1),
    each shown only while current, and an alpha bar. They are the live viewer's only text."""

    def __init__(self, state: StackState | None, order_nodes: list[str],
                 transition_nodes: dict[tuple[int, int], str], bar: str | None) -> None:
        self.state, self.order_nodes, self.transition_nodes, self.bar = state, order_nodes, transition_nodes, bar
        self.switch = _Switch()

    def animate(self, frame: Any, row: int) -> None:
        if self.state is None:
            return
        base = f"{ROOT}/labels"
        order = min(int(self.state.order[row]), len(self.order_nodes) - 1)
        for i, name in enumerate(self.order_nodes):
            self.switch.set(frame, f"{base}/{name}", i == order)
        moving = int(self.state.in_transition[row])
        alpha = float(self.state.alpha[row])
        step = round(float(np.clip(alpha, 0.0, 1.0)) * ALPHA_STEPS) if np.isfinite(alpha) else -1
        for (i, d), name in self.transition_nodes.items():
            self.switch.set(frame, f"{base}/{name}", i == moving and d == step)
        if self.bar is not None:
            a = alpha if np.isfinite(alpha) else 0.0
            frame[f"{base}/{self.bar}"].set_property("scale", "vector3", [max(a, 1e-3), 1.0, 1.0])
            self.switch.set(frame, f"{base}/{self.bar}", bool(np.isfinite(alpha)))


def _draw_labels(node: meshcat.Visualizer, run: ReplayRun, state: StackState | None, centre_I: np.ndarray,
                 up_I: np.ndarray, span: float) -> _Labels:
    """Sprites above the scene: the active stack, the level in transition with alpha (to 0.1) and an alpha
    bar, and a line saying the run stopped early when it did."""
    width = 0.35 + 0.5 * span
    top = centre_I + up_I * (0.5 * span + 0.35)
    line = 0.11 * width
    if not run.complete:
        geo.draw_label(node["stopped"], f"stopped early at t = {float(run.t[-1]):.2f} s",
                       top + 2 * line * up_I, width)
    if state is None:
        return _Labels(None, [], {}, None)
    order_nodes = []
    for i in range(min(len(state.orders), MAX_LABELS)):
        name = f"stack{i}"
        text = state.order_text(i) if i < MAX_LABELS - 1 or len(state.orders) <= MAX_LABELS else "(other stacks)"
        geo.draw_label(node[name], text, top + line * up_I, width)
        node[name].set_property("visible", i == int(state.order[0]))
        order_nodes.append(name)
    transition_nodes = {}
    for i in range(1, min(len(state.transitions), MAX_LABELS)):
        who = state.transition_text(i) or "a level"
        for d in range(ALPHA_STEPS + 1):
            name = f"transition{i}_{d}"
            geo.draw_label(node[name], f"{who} in transition, alpha = {d / ALPHA_STEPS:.1f}", top, width)
            node[name].set_property("visible", False)
            transition_nodes[(i, d)] = name
    bar = None
    if len(state.transitions) > 1:
        bar = "alpha"
        geo.draw_bar(node[bar], 0.5 * width, 0.02 * width, geo.ALPHA_BAR_COLOR)
        node[bar].set_transform(geo.homogeneous(p=top - 0.5 * line * up_I))
        node[bar].set_property("visible", False)
    return _Labels(state, order_nodes, transition_nodes, bar)


# ---------------------------------------------------------------------- servers and files
def _start_visualizer() -> meshcat.Visualizer:
    """A meshcat server of our own: a subprocess whose web and ZeroMQ sockets listen on 127.0.0.1 only."""
    return start_visualizer()


def _stop_visualizer(vis: meshcat.Visualizer) -> None:
    """Stop the server subprocess that :func:`_start_visualizer` started (meshcat 0.3.2 has no close)."""
    proc = getattr(vis.window, "server_proc", None)
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait(timeout=10)
    with contextlib.suppress(Exception):
        vis.window.zmq_socket.close(linger=0)


def replay_html(run: str | Path | ReplayRun, fps: float = DEFAULT_FPS, force_scale: float = FORCE_SCALE,
                exact: bool = False) -> str:
    """The replay of ``run`` as one self-contained HTML page (meshcat's viewer and the scene's commands, captured
    without a server, plus the overlay); ``exact``: the animation's values unrounded."""
    run = run if isinstance(run, ReplayRun) else load_replay_run(run)
    vis = meshcat.Visualizer(window=CaptureWindow())
    replay = build_replay(run, vis, fps=fps, force_scale=force_scale, exact=exact)
    return inject_overlay(vis.window.static_html(), replay.payload)


def write_replay_html(run_dir: str | Path, html_path: str | Path | None = None, fps: float = DEFAULT_FPS,
                      exact: bool = False) -> Path:
    """Write the replay of the run in ``run_dir`` to ``html_path`` (default ``RUN_DIR/replay.html``): one
    file that plays offline in a browser, with no server (the viewer's JavaScript is inlined). ``exact``: the
    animation's values unrounded (float64; with ``fps = MAX_FPS``, the full-resolution replay).

    Open ``replay.html#t=4.5`` to start paused at 4.5 s of sim time. A run that stopped early replays up to its
    last row and says so in the overlay. Raises :class:`RunFileError` for a missing, partial or corrupt run.
    """
    run = load_replay_run(run_dir)
    out = Path(html_path) if html_path is not None else run.path.parent / "replay.html"
    page = replay_html(run, fps=fps, exact=exact)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f".{out.name}.partial")
    try:                                     # written whole or not at all (a full disk leaves no torn file)
        partial.write_text(page, encoding="utf-8")
        os.replace(partial, out)
    except OSError:
        partial.unlink(missing_ok=True)
        raise
    return out


@dataclass
class ReplayServer:
    """A live replay: ``url`` of the meshcat viewer (on 127.0.0.1), the :class:`Replay`; :meth:`close` stops
    the server."""

    url: str
    replay: Replay

    def close(self) -> None:
        """Stop the meshcat server."""
        _stop_visualizer(self.replay.vis)


def serve_replay(run_dir: str | Path, open_browser: bool = False, fps: float = DEFAULT_FPS,
                 block: bool = True) -> ReplayServer:
    """Start a meshcat server on 127.0.0.1, play the run in it and print the viewer's URL.

    With ``block=True`` (the CLI) this waits until Ctrl-C, then stops the server; with ``block=False`` it
    returns at once and the caller must :meth:`ReplayServer.close` it. The live viewer shows the stack as
    text sprites in the scene; the HTML overlay panel exists only in :func:`write_replay_html`'s file.
    """
    run = load_replay_run(run_dir)
    vis = _start_visualizer()
    try:
        replay = build_replay(run, vis, fps=fps)
    except BaseException:
        _stop_visualizer(vis)
        raise
    server = ReplayServer(vis.url(), replay)
    print(f"replay of {run.path}: {run.title()}, {len(replay.rows)} frames, {replay.duration:.2f} s")
    print(run.status_line())
    print("colours: " + "; ".join(f"{name} = {text}" for _, name, text in geo.LEGEND))
    for note in run.notes:
        print(f"note: {note}")
    print(f"meshcat viewer (press play in the Animations panel): {server.url}")
    if open_browser:
        vis.open()
    if not block:
        return server
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("stopping the meshcat server")
    finally:
        server.close()
    return server
