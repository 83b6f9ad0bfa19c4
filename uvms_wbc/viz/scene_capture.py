"""A meshcat scene kept in this process: the commands a ``meshcat.Visualizer`` sends, captured without a server,
and the offline page built from them.

meshcat's Python ``Visualizer`` lowers each drawing command (``set_object``, ``set_transform``,
``set_property``, ``set_animation``, ``delete``) to a dictionary and sends it, msgpack-packed, through its
window. Its server keeps a tree of the last command of each kind per node and writes the static page as
meshcat's viewer script followed by one ``viewer.handle_command_bytearray`` call per kept command (each
command base64-encoded in a ``data:`` URL). :class:`CaptureWindow` is a window that keeps the same tree with
the same rules in this process, so a replay's page is written with no server subprocess to start.

:class:`Tracks` records an animation as meshcat's ``Animation`` does (``at_frame(vis, k)``, then
``frame[path].set_transform(T)`` / ``set_property(name, jstype, value)``) but keeps the samples as arrays; its
command (:class:`AnimationCommand`) lowers to meshcat's dictionaries, sent as they are to a server window and
packed by the C ``msgpack`` library for :class:`CaptureWindow` (the animation is nearly all of a replay).

Precision of the animation (what a browser shows, at a tenth of the file): positions are rounded to
:data:`POSITION_STEP` (0.1 mm), quaternions and every other vector (scales) to :data:`UNIT_STEP` (1e-5), and
the keys' values are packed as float32 (7 significant digits, below either step up to 100 m).
"""

from __future__ import annotations

import base64
from collections import defaultdict
from importlib import resources
from typing import Any

import msgpack
import numpy as np
import umsgpack

POSITION_STEP = 1e-4
"""[m] the positions of the animation's keys are rounded to this step (0.1 mm)."""
UNIT_STEP = 1e-5
"""[-] quaternions, scales and other vectors of the animation are rounded to this step."""
MAX_KEY_VALUE = 1e12
"""Every value of the animation's vector keys is finite and within this (positions within 10 km, quaternions and
scales of order 1): beyond it, :class:`TrackValueError` (rounding would overflow, float32 would hold inf)."""


class TrackValueError(ValueError):
    """A vector key of an animation is not finite or beyond :data:`MAX_KEY_VALUE` (damaged input drawn)."""


class _Keys:
    """The keys ``[{"time": frame, "value": [v0, v1, ...]}]`` of one track, kept as arrays: frames (K,) and
    values (K, d) until the command is lowered."""

    def __init__(self, frames: np.ndarray, values: np.ndarray, exact: bool = False) -> None:
        self.frames, self.values, self.exact = frames, values, exact

    def lower(self) -> list[dict]:
        """meshcat's ``[{"time": frame, "value": [...]}]``."""
        return [{"time": f, "value": v} for f, v in zip(self.frames.tolist(), self.values.tolist(), strict=True)]


# ---------------------------------------------------------------------- animation
def _quaternions(R: np.ndarray) -> np.ndarray:
    """(K, 4) unit quaternions (x, y, z, w), three.js order, of the rotation matrices ``R`` (K, 3, 3)."""
    tr = np.trace(R, axis1=1, axis2=2)
    cand = np.stack([1 + tr, 1 + 2 * R[:, 0, 0] - tr, 1 + 2 * R[:, 1, 1] - tr, 1 + 2 * R[:, 2, 2] - tr], axis=1)
    pick = np.argmax(cand, axis=1)  # the largest component: no division by a small number
    s = np.sqrt(np.maximum(cand[np.arange(len(R)), pick], 1e-300)) * 2  # 4 |component|
    w = np.choose(
        pick, [s / 4, (R[:, 2, 1] - R[:, 1, 2]) / s, (R[:, 0, 2] - R[:, 2, 0]) / s, (R[:, 1, 0] - R[:, 0, 1]) / s]
    )
    x = np.choose(
        pick, [(R[:, 2, 1] - R[:, 1, 2]) / s, s / 4, (R[:, 0, 1] + R[:, 1, 0]) / s, (R[:, 0, 2] + R[:, 2, 0]) / s]
    )
    y = np.choose(
        pick, [(R[:, 0, 2] - R[:, 2, 0]) / s, (R[:, 0, 1] + R[:, 1, 0]) / s, s / 4, (R[:, 1, 2] + R[:, 2, 1]) / s]
    )
    z = np.choose(
        pick, [(R[:, 1, 0] - R[:, 0, 1]) / s, (R[:, 0, 2] + R[:, 2, 0]) / s, (R[:, 1, 2] + R[:, 2, 1]) / s, s / 4]
    )
    q = np.stack([x, y, z, w], axis=1)
    q *= np.where(q[:, 3:] < 0, -1.0, 1.0)  # w >= 0, as meshcat's own conversion gives
    return q / np.linalg.norm(q, axis=1, keepdims=True)


class _Frame:
    """One frame of :class:`Tracks` at node ``path`` (meshcat's ``AnimationFrameVisualizer`` calls)."""

    __slots__ = ("frame", "path", "tracks")

    def __init__(self, tracks: Tracks, path: str, frame: int) -> None:
        self.tracks, self.path, self.frame = tracks, path, frame

    def __getitem__(self, name: str) -> _Frame:
        path = name if name.startswith("/") else f"{self.path.rstrip('/')}/{name}"
        return _Frame(self.tracks, path, self.frame)

    def __enter__(self) -> _Frame:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def set_transform(self, matrix: np.ndarray) -> None:
        """The node's pose (4x4 homogeneous, in its parent's frame) at this frame."""
        self.tracks.poses[self.path].append((self.frame, np.asarray(matrix, float)))

    def set_property(self, prop: str, jstype: str, value: Any) -> None:
        """A property's key at this frame (``jstype``: three.js track type, e.g. vector3, boolean)."""
        self.tracks.properties[self.path].setdefault(prop, (jstype, []))[1].append((self.frame, value))


class Tracks:
    """An animation at ``fps`` frames per second: per node, its poses and property keys by frame; ``exact``
    keeps the values unrounded, packed as float64 (the full-resolution replay)."""

    def __init__(self, fps: float, exact: bool = False) -> None:
        self.fps, self.exact = fps, exact
        self.poses: dict[str, list[tuple[int, np.ndarray]]] = defaultdict(list)
        self.properties: dict[str, dict[str, tuple[str, list]]] = defaultdict(dict)

    def at_frame(self, vis: Any, frame: int) -> _Frame:
        """Keys of frame ``frame`` under the visualizer ``vis``'s node."""
        return _Frame(self, vis.path.lower(), frame)

    def clips(self) -> list[dict]:
        """meshcat's lowered animation: ``[{"path", "clip": {"fps", "name", "tracks"}}]`` with the keys as
        :class:`_Keys` (rounded, see the module doc)."""
        out = []
        for path in list(dict.fromkeys([*self.poses, *self.properties])):
            tracks = []
            if self.poses.get(path):
                frames = np.array([f for f, _ in self.poses[path]], int)
                T = np.stack([m for _, m in self.poses[path]])
                tracks.append(self._track(path, "position", "vector3", frames, T[:, :3, 3], POSITION_STEP))
                self._check(path, "rotation", frames, T[:, :3, :3].reshape(len(frames), 9))
                tracks.append(
                    self._track(path, "quaternion", "quaternion", frames, _quaternions(T[:, :3, :3]), UNIT_STEP)
                )
            for prop, (jstype, keys) in self.properties.get(path, {}).items():
                frames = np.array([f for f, _ in keys], int)
                values = [v for _, v in keys]
                if jstype == "boolean" or not isinstance(values[0], list | tuple | np.ndarray):
                    tracks.append(
                        {
                            "name": f".{prop}",
                            "type": jstype,
                            "keys": [{"time": int(f), "value": v} for f, v in zip(frames, values, strict=True)],
                        }
                    )
                else:
                    tracks.append(self._track(path, prop, jstype, frames, np.asarray(values, float), UNIT_STEP))
            out.append({"path": path, "clip": {"fps": self.fps, "name": "default", "tracks": tracks}})
        return out

    def _track(self, path: str, prop: str, jstype: str, frames: np.ndarray, values: np.ndarray, step: float) -> dict:
        """A track of vector keys, rounded to ``step`` unless exact (values checked first, :meth:`_check`)."""
        self._check(path, prop, frames, values)
        values = values if self.exact else np.round(values / step) * step
        return {"name": f".{prop}", "type": jstype, "keys": _Keys(frames, values, self.exact)}

    @staticmethod
    def _check(path: str, prop: str, frames: np.ndarray, values: np.ndarray) -> None:
        """Every value finite and within :data:`MAX_KEY_VALUE`, else :class:`TrackValueError` naming the node,
        the property and the first bad frame."""
        values = values.reshape(len(frames), -1)
        bad = ~(np.abs(values) <= MAX_KEY_VALUE).all(axis=1)  # NaN compares False: bad too
        if bad.any():
            i = int(np.argmax(bad))
            raise TrackValueError(
                f"node {path} {prop} at frame {int(frames[i])} is {values[i].tolist()}: not "
                f"finite within {MAX_KEY_VALUE:g}"
            )


class AnimationCommand:
    """meshcat's ``set_animation`` command of :class:`Tracks`: ``lower()`` gives meshcat's dictionary (plain
    lists, for any window), ``packed()`` the same in msgpack."""

    def __init__(self, tracks: Tracks, play: bool = True, repetitions: int = 1) -> None:
        self.tracks, self.play, self.repetitions = tracks, play, repetitions

    def _data(self) -> dict:
        return {
            "type": "set_animation",
            "animations": self.tracks.clips(),
            "options": {"play": self.play, "repetitions": self.repetitions},
            "path": "",
        }

    def lower(self) -> dict:
        """The command with every key list lowered to meshcat's ``[{"time", "value"}]``."""
        data = self._data()
        for anim in data["animations"]:
            for track in anim["clip"]["tracks"]:
                if isinstance(track["keys"], _Keys):
                    track["keys"] = track["keys"].lower()
        return data

    def packed(self) -> bytes:
        """The lowered command in msgpack (the C ``msgpack`` library: the animation is nearly all of a replay),
        its floats as float32 unless the tracks are exact."""
        return msgpack.packb(self.lower(), use_single_float=not self.tracks.exact)


# ---------------------------------------------------------------------- window and page
class _Node(defaultdict):
    """A node of the scene tree: the last object, transform and animation sent to it, its properties."""

    def __init__(self) -> None:
        super().__init__(_Node)
        self.object: bytes | None = None
        self.transform: bytes | None = None
        self.animation: bytes | None = None
        self.properties: list[bytes] = []


class CaptureWindow:
    """A meshcat window with no server: keeps the scene as meshcat's server does (per node the last object,
    transform and animation, the properties set since its object; a ``delete`` drops the subtree)."""

    server_proc = None
    web_url = None

    def __init__(self) -> None:
        self.tree = _Node()

    def send(self, command: Any) -> None:
        """Keep ``command`` (a meshcat command or :class:`AnimationCommand`)."""
        if isinstance(command, AnimationCommand):
            kind, path, data = "set_animation", "", command.packed()
        else:
            lowered = command.lower()
            kind, path, data = lowered["type"], lowered["path"], umsgpack.packb(lowered)
        parts = [p for p in path.split("/") if p]
        node = self.tree
        if kind == "delete":
            for p in parts[:-1]:
                node = node[p]
            if parts:
                node.pop(parts[-1], None)
            else:
                self.tree = _Node()
            return
        for p in parts:
            node = node[p]
        if kind == "set_object":
            node.object, node.properties = data, []
        elif kind == "set_transform":
            node.transform = data
        elif kind == "set_property":
            node.properties.append(data)
        elif kind == "set_animation":
            node.animation = data

    def commands(self) -> list[bytes]:
        """The kept commands (msgpack) in the order the page replays them: depth first, per node its object,
        properties, transform, animation."""
        out: list[bytes] = []
        stack = [self.tree]
        while stack:
            node = stack.pop()
            out += [c for c in (node.object, *node.properties, node.transform, node.animation) if c is not None]
            stack.extend(reversed(list(node.values())))
        return out

    def static_html(self) -> str:
        """The offline page: meshcat's viewer script inlined, then the kept commands."""
        script = resources.files("meshcat").joinpath("viewer/dist/main.min.js").read_text(encoding="utf-8")
        calls = "".join(
            f'fetch("data:application/octet-binary;base64,{base64.b64encode(c).decode("ascii")}")\n'
            "    .then(res => res.arrayBuffer())\n"
            "    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));\n"
            for c in self.commands()
        )
        return (
            "<!DOCTYPE html>\n<html>\n<head> <meta charset=utf-8> <title>MeshCat</title> </head>\n<body>\n"
            '<div id="meshcat-pane"></div>\n'
            f"<script>\n{script}\n</script>\n"
            '<script>\nvar viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
            f"{calls}</script>\n"
            "<style> body { margin: 0; } #meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }"
            " </style>\n</body>\n</html>\n"
        )


def decode_page(page: str) -> list[dict]:
    """The commands of an offline meshcat page, decoded (for checks: what a viewer would be sent)."""
    import re

    return [
        umsgpack.unpackb(base64.b64decode(m))
        for m in re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"', page)
    ]
