"""What the replay draws besides the robot: the wall, the target points, the camera's field of view, the
contact-force arrow, the tool paths and text labels; as meshcat objects under a given node.

Every function takes coordinates in the run's inertial frame I [m]; the caller puts the nodes under one
root whose transform maps I into the viewer's frame (see :mod:`uvms_wbc.viz.replay`).

meshcat 0.3.2's Python side has no text object, but its viewer (``main.min.js``) turns a texture of type
``"_text"`` into a canvas with the text drawn on it; :class:`TextTexture` emits that texture and
:class:`Sprite` shows it on a three.js sprite (a square that always faces the viewer's camera).
"""

from __future__ import annotations

from collections.abc import Sequence

import meshcat
import meshcat.geometry as mg
import numpy as np

#: Colours (0xRRGGBB).
WALL_COLOR = 0xB8C4CC
TARGET_COLOR = 0x202020
FRUSTUM_COLOR = 0x00B7FF
FORCE_COLOR = 0xE000E0      # magenta: the tool rod is red
TOOL_PATH_COLOR = 0xFF8C00
TOOL_REF_PATH_COLOR = 0x18A018
ALPHA_BAR_COLOR = 0xF0C000

#: What each colour of the replay means (colour, its name, what it draws): the legend of the HTML panel and
#: of the live viewer's console.
LEGEND = (
    (TOOL_PATH_COLOR, "orange", "tool tip path (p_tool)"),
    (TOOL_REF_PATH_COLOR, "green", "tool tip reference, path and marker (p_tool_ref)"),
    (FORCE_COLOR, "magenta", "contact force on the tool (force_true)"),
    (FRUSTUM_COLOR, "cyan", "camera field of view"),
    (TARGET_COLOR, "black", "target points on the wall"),
)


def color_name(color: int) -> str:
    """``0xFF8C00`` -> ``"#ff8c00"``."""
    return f"#{color:06x}"

#: Arrow glyph: shaft and head as fractions of the arrow length, radii [m].
ARROW_SHAFT, ARROW_SHAFT_RADIUS, ARROW_HEAD_RADIUS = 0.75, 0.006, 0.016


class TextTexture(mg.Texture):
    """A texture the meshcat viewer draws text on (its ``"_text"`` special texture: a 256 x 256 px canvas,
    one line, centred; the viewer shrinks the font until the line fits the width)."""

    def __init__(self, text: str, font_size: int = 40, font_face: str = "sans-serif") -> None:
        super().__init__()
        self.text, self.font_size, self.font_face = str(text), int(font_size), str(font_face)

    def lower(self, object_data: dict) -> dict:
        """The texture as meshcat's JSON object data."""
        return {"uuid": self.uuid, "type": "_text", "text": self.text, "font_size": self.font_size,
                "font_face": self.font_face}


class SpriteMaterial(mg.GenericMaterial):
    """three.js ``SpriteMaterial``."""

    _type = "SpriteMaterial"


class Sprite(mg.Object):
    """three.js ``Sprite``: a unit square facing the camera (its geometry entry is unused by three.js)."""

    _type = "Sprite"


def _frame(x_axis: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose first column is ``x_axis`` (normalized)."""
    x = np.asarray(x_axis, float) / np.linalg.norm(x_axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def homogeneous(R: np.ndarray | None = None, p: Sequence[float] | np.ndarray | None = None,
                scale: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
    """4 x 4 matrix ``[R diag(scale), p; 0, 1]``."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if scale is not None:
        T[:3, :3] = T[:3, :3] @ np.diag(np.asarray(scale, float))
    if p is not None:
        T[:3, 3] = p
    return T


def arrow_rotation(direction_I: np.ndarray) -> np.ndarray:
    """Rotation taking the arrow's local +y axis (meshcat's cylinder axis) to ``direction_I``."""
    d = np.asarray(direction_I, float) / np.linalg.norm(direction_I)
    F = _frame(d)                      # right-handed columns (d, e1, e2)
    return np.column_stack([F[:, 1], d, -F[:, 2]])


def draw_wall(node: meshcat.Visualizer, point_I: np.ndarray, normal_I: np.ndarray, centre_I: np.ndarray,
              size: tuple[float, float] = (1.4, 1.4), thickness: float = 0.02) -> None:
    """The wall: a thin box whose front face lies on the plane through ``point_I`` with unit normal
    ``normal_I`` (pointing into the wall), centred on ``centre_I`` projected onto the plane."""
    n = np.asarray(normal_I, float) / np.linalg.norm(normal_I)
    c = np.asarray(centre_I, float)
    on_plane = c - float(n @ (c - point_I)) * n
    R = _frame(n)
    node.set_object(mg.Box([thickness, size[0], size[1]]),
                    mg.MeshLambertMaterial(color=WALL_COLOR, opacity=0.85))
    node.set_transform(homogeneous(R, on_plane + 0.5 * thickness * n))


def draw_target_points(node: meshcat.Visualizer, points_I: np.ndarray, radius: float = 0.012) -> None:
    """One small sphere per target point (``points_I``: (N, 3) in I)."""
    for i, p in enumerate(np.asarray(points_I, float)):
        child = node[f"p{i}"]
        child.set_object(mg.Sphere(radius), mg.MeshLambertMaterial(color=TARGET_COLOR))
        child.set_transform(homogeneous(p=p))


def frustum_segments(bounds: tuple[float, float, float, float], length: float) -> np.ndarray:
    """(3, 16) line-segment end points in the camera frame C: four rays from the optical centre through
    the image corners (normalized ``bounds = (x_min, x_max, y_min, y_max)``) out to depth ``length`` [m],
    and the rectangle joining their ends."""
    x0, x1, y0, y1 = bounds
    corners = [np.array([x, y, 1.0]) * length for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
    segments = []
    for i, c in enumerate(corners):
        segments += [np.zeros(3), c, c, corners[(i + 1) % 4]]
    return np.array(segments, dtype=np.float32).T


def draw_frustum(node: meshcat.Visualizer, bounds: tuple[float, float, float, float], length: float) -> None:
    """The camera's field of view as lines in the node's frame (the node is placed at C each frame)."""
    node["rays"].set_object(mg.LineSegments(mg.PointsGeometry(frustum_segments(bounds, length)),
                                            mg.LineBasicMaterial(color=FRUSTUM_COLOR)))
    node["axis"].set_object(mg.LineSegments(
        mg.PointsGeometry(np.array([[0, 0, 0], [0, 0, 0.6 * length]], dtype=np.float32).T),
        mg.LineBasicMaterial(color=0x0050A0)))


def draw_force_arrow(node: meshcat.Visualizer) -> None:
    """A unit-length arrow along the node's +y axis (shaft then head); the replay animates the node's
    pose (tail at the tool tip), its ``scale`` (length = the force times the scale factor) and ``visible``."""
    shaft = mg.Cylinder(ARROW_SHAFT, ARROW_SHAFT_RADIUS)
    head = mg.Cylinder(1.0 - ARROW_SHAFT, radiusTop=0.0, radiusBottom=ARROW_HEAD_RADIUS)
    material = mg.MeshLambertMaterial(color=FORCE_COLOR)
    node["shaft"].set_object(shaft, material)
    node["shaft"].set_transform(homogeneous(p=[0.0, 0.5 * ARROW_SHAFT, 0.0]))
    node["head"].set_object(head, material)
    node["head"].set_transform(homogeneous(p=[0.0, 0.5 * (1.0 + ARROW_SHAFT), 0.0]))


def draw_path(node: meshcat.Visualizer, points_I: np.ndarray, color: int) -> None:
    """A line strip through ``points_I`` (K, 3); rows with a NaN are dropped."""
    P = np.asarray(points_I, float)
    P = P[np.isfinite(P).all(axis=1)]
    if P.shape[0] < 2:
        return
    node.set_object(mg.Line(mg.PointsGeometry(P.T.astype(np.float32)), mg.LineBasicMaterial(color=color)))


def draw_marker(node: meshcat.Visualizer, radius: float, color: int) -> None:
    """A small sphere (the replay moves it each frame)."""
    node.set_object(mg.Sphere(radius), mg.MeshLambertMaterial(color=color))


def draw_label(node: meshcat.Visualizer, text: str, position: np.ndarray, width: float,
               font_size: int = 40) -> None:
    """A text sprite ``width`` [m] wide (and high: the canvas is square) centred at ``position``."""
    material = SpriteMaterial(map=TextTexture(text, font_size), transparent=True, depthTest=False)
    node.set_object(Sprite(mg.Box([1e-3, 1e-3, 1e-3]), material))
    node.set_transform(homogeneous(p=position, scale=[width, width, width]))


def draw_bar(node: meshcat.Visualizer, length: float, height: float, color: int) -> None:
    """A flat bar of ``length`` [m] along the node's x axis starting at its origin (for alpha)."""
    node["bar"].set_object(mg.Box([length, 0.004, height]), mg.MeshBasicMaterial(color=color))
    node["bar"].set_transform(homogeneous(p=[0.5 * length, 0.0, 0.0]))
