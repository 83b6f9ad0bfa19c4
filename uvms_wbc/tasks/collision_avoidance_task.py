"""collision_avoidance: the robot's collision geometry kept clear of obstacles and of itself, as an inequality
task (one row per pair of geometries)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import coal
import numpy as np
import pinocchio as pin

from uvms_wbc.config_reader import Key, above, within
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.obstacles import Obstacle, collision_model
from uvms_wbc.observation import KinematicObservation, KinematicObserver
from uvms_wbc.suggestions import did_you_mean
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import Task, TaskContext

if TYPE_CHECKING:
    from uvms_wbc.model import UVMS

#: the tolerance of coal's GJK and EPA iterations [m]
GJK_TOLERANCE = 1e-10
#: the same for a pair with a mesh's convex hull [m]
HULL_TOLERANCE = 1e-8
#: a clearance [m]: at most 10 m (beyond, an obstacle is no obstacle to an arm)
CLEARANCE = within(0.0, 10.0, "m")


@register_task("collision_avoidance")
class CollisionAvoidanceTask(Task):
    """One row ``d_dot_k = J_k zeta >= lower_k`` per pair ``k`` of geometries, ``d_k`` their signed distance [m]
    (negative when they overlap), a velocity damper on it:

        lower_k = -lambda (d_k - d_s)     for d_k < d_i,     lower_k = -inf (the row open) for d_k >= d_i,

    ``d_s = min_distance``, ``d_i = influence_distance``, ``lambda = gain`` [1/s], the upper bound always +inf.
    Why: the distance may fall no faster than at a rate proportional to what is left of the margin ``d - d_s``,
    so ``d(t) >= d_s + (d(t0) - d_s) exp(-lambda (t - t0))``: it approaches ``d_s`` at most exponentially and
    never crosses it (in continuous time, with the row satisfied). It is the classic damper
    ``d_dot >= -xi (d - d_s) / (d_i - d_s)`` (Faverjon and Tournassoud's) with ``xi = lambda (d_i - d_s)``, the
    approach speed [m/s] allowed at the influence distance; beyond ``d_i`` the pair does not constrain the
    motion at all (its row is open, ``-inf <= J zeta <= +inf``, with a zero Jacobian row). Inside ``d_s`` the
    bound turns positive and asks the pair apart at ``lambda (d_s - d)``, capped at ``max_rate`` [m/s] when one
    is given.

    The Jacobian: coal gives the witness points ``p_1`` (on the robot's geometry) and ``p_2`` (on the obstacle
    or the other link) and the unit normal ``n`` from the first to the second, with ``d = n . (p_2 - p_1)``. To
    first order the witness points and the normal move with the bodies without changing ``d`` beyond the motion
    of the points themselves (the distance is the minimum over the pairs of points: the envelope theorem), so
    ``d_dot = n . (v_2 - v_1)`` with ``v_i`` the velocity of the point fixed to body ``i`` at ``p_i``:
    ``J = n^T (J_p2 - J_p1)`` in the robot's velocity coordinates zeta (an obstacle's ``J_p2`` is zero). This
    holds where the witness points are unique (smooth convex shapes, or a box's face against a point).

    The pairs: every robot geometry (on ``links`` when given, else every link with a ``<collision>`` element)
    with every obstacle of ``obstacles``; with ``self_pairs``, also every pair of the robot's geometries, one of
    them on ``links``, that are not adjacent (on the same joint's body or on a joint and its parent joint) and
    do not already overlap at the robot's neutral configuration (as an SRDF's "default" pairs, left out: the
    paper's arm has cylinders that overlap across its short wrist links whatever the angles). A link with no
    collision geometry (the paper's tool, whose link ``E`` has only a visual) is in no pair.
    """

    summary = (
        "the collision geometry kept clear of obstacles and itself: a velocity damper on each distance "
        "(inequality, one row per pair)"
    )
    level_unit = "m/s"

    keys = (
        Key(
            "obstacles", "strings", default=(), max_len=1000, doc="names of obstacles of [[obstacles]] to keep clear of"
        ),
        Key(
            "self",
            "flag",
            default=False,
            doc="also keep the robot's own non-adjacent links apart (pairs that overlap at the neutral "
            "configuration left out)",
        ),
        Key(
            "links",
            "strings",
            default=None,
            min_len=1,
            max_len=1000,
            doc="only these links' collision geometry (default: every link that has some)",
        ),
        Key("min_distance", "number", default=0.05, range=CLEARANCE, doc="d_s [m], the clearance each pair keeps"),
        Key(
            "influence_distance",
            "number",
            default=0.3,
            range=above(0.0, 10.0, "m"),
            doc="d_i [m] > d_s: a pair farther apart than this does not constrain the motion",
        ),
    )

    def __init__(
        self,
        robot: UVMS,
        obstacles: Sequence[Obstacle] = (),
        self_pairs: bool = False,
        links: Sequence[str] | None = None,
        min_distance: float = 0.05,
        influence_distance: float = 0.3,
        gain: float = 1.0,
        max_rate: float | None = None,
        weight: float = 1.0,
        name: str = "collision_avoidance",
    ):
        super().__init__(name, gain, max_rate, weight)
        self.min_distance = _number(min_distance, f"task {name!r}: min_distance")
        self.influence_distance = _number(influence_distance, f"task {name!r}: influence_distance")
        if not (math.isfinite(self.min_distance) and self.min_distance >= 0.0):
            raise ParameterError(f"task {name!r}: min_distance must be finite and >= 0, got {min_distance}")
        if not (math.isfinite(self.influence_distance) and self.influence_distance > self.min_distance):
            raise ParameterError(
                f"task {name!r}: influence_distance ({influence_distance}) must be finite and "
                f"> min_distance ({min_distance})"
            )
        self.robot = robot
        self.obstacles = tuple(obstacles)
        gm = collision_model(robot)
        mine = _selected_geometries(robot, gm, links, name)
        model = robot.model
        own = list(range(gm.ngeoms))
        pairs = []
        for ob in self.obstacles:
            if not isinstance(ob, Obstacle):
                raise ParameterError(f"task {name!r}: obstacles must be Obstacle objects, got {ob!r}")
            k = gm.addGeometryObject(ob.geometry_object())
            pairs += [(g, k) for g in mine]
        if self_pairs:
            pairs += _self_pairs(model, gm, mine, own)
        if not pairs:
            raise ParameterError(f"task {name!r}: no pair to keep apart (give obstacles, or self = true)")
        for a, b in pairs:
            gm.addCollisionPair(pin.CollisionPair(a, b))
        self.geometry_model = gm
        self.geometry_data = pin.GeometryData(gm)
        for request, (a, b) in zip(self.geometry_data.distanceRequests, pairs, strict=True):
            # our choice: GJK's and EPA's default tolerance (1e-6) moves the witness points enough to put the
            # Jacobian of a flat-faced pair (box, cylinder) off by a few percent; at 1e-10 it matches the finite
            # differences of the distance to 1e-5 (tests/test_collision_avoidance.py). On a mesh's convex hull GJK
            # can stall short of 1e-10 (a centimetre off on the Falcon's floaters): 1e-8 there.
            hull = any(isinstance(gm.geometryObjects[i].geometry, coal.ConvexBase) for i in (a, b))
            request.gjk_tolerance = request.epa_tolerance = HULL_TOLERANCE if hull else GJK_TOLERANCE
        #: the pairs' labels, ``"link2_0 / obstacle:rock"``, in row order
        self.pair_names = [f"{gm.geometryObjects[a].name} / {gm.geometryObjects[b].name}" for a, b in pairs]
        self._joints = [
            (int(gm.geometryObjects[a].parentJoint), int(gm.geometryObjects[b].parentJoint)) for a, b in pairs
        ]
        self._last: tuple[KinematicObservation, np.ndarray, np.ndarray] | None = None

    @classmethod
    def build(cls, context: TaskContext, *, name: str, gain: float, max_rate: float | None, **values: Any) -> Task:
        known: Mapping[str, Obstacle] = context.obstacles
        chosen = []
        for ob in values["obstacles"]:
            if ob not in known:
                listed = ", ".join(known) or "none"
                raise ParameterError(f"unknown obstacle {ob!r}{did_you_mean(ob, list(known))} (obstacles: {listed})")
            chosen.append(known[ob])
        return cls(
            context.robot,
            chosen,
            self_pairs=values["self"],
            links=values["links"],
            min_distance=values["min_distance"],
            influence_distance=values["influence_distance"],
            gain=gain,
            max_rate=max_rate,
            name=name,
        )

    # ------------------------------------------------------------------ distances
    def distances(self, obs: KinematicObservation) -> tuple[np.ndarray, np.ndarray]:
        """Each pair's signed distance ``d`` (P,) [m] and its Jacobian ``J`` (P, nv), ``d_dot = J zeta``, computed
        once per observation; the rows of the pairs at or beyond the influence distance are left zero (their
        level rows are open)."""
        last = self._last
        if last is not None and last[0] is obs:
            return last[1], last[2]
        gm, gd = self.geometry_model, self.geometry_data
        obs.update_geometry(gm, gd)
        d = np.empty(len(self._joints))
        J = np.zeros((d.size, self.robot.nv))
        far = self.influence_distance
        for k, (j1, j2) in enumerate(self._joints):
            res = pin.computeDistance(gm, gd, k)
            d[k] = res.min_distance
            if d[k] >= far:
                continue
            n = res.normal
            J[k] = obs.point_rate_row(j1, res.getNearestPoint1(), -n)
            if j2 != 0:
                J[k] += obs.point_rate_row(j2, res.getNearestPoint2(), n)
        self._last = (obs, d, J)
        return d, J

    def compute_jacobian(self, obs: KinematicObservation) -> np.ndarray:
        """(P, nv): ``n^T (J_p2 - J_p1)`` for the pairs within the influence distance, zero rows for the others."""
        return self.distances(obs)[1]

    def bounds(self, obs: KinematicObservation, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of ``d_dot`` [m/s]: the damper's lower bound within the influence distance, -inf
        beyond; the upper bound +inf."""
        d, _ = self.distances(obs)
        lower = -self.gain * (d - self.min_distance)
        if self.max_rate is not None:
            lower = np.minimum(lower, self.max_rate)
        lower[d >= self.influence_distance] = -np.inf
        return lower, np.full(d.size, np.inf)

    def clearance(self, obs: KinematicObservation) -> float:
        """The smallest signed distance over the pairs [m] (negative: two geometries overlap)."""
        return float(self.distances(obs)[0].min())

    def distances_along(self, q: np.ndarray) -> np.ndarray:
        """(K, P) every pair's signed distance [m] at each configuration of ``q`` (K, nq), e.g. a run's
        ``arrays["q"]`` (its own observer: the task's per-step cache is left alone)."""
        rows = np.atleast_2d(np.asarray(q, dtype=float))
        observer, zero = KinematicObserver(self.robot), np.zeros(self.robot.nv)
        last, out = self._last, np.empty((rows.shape[0], len(self._joints)))
        for i, row in enumerate(rows):
            out[i] = self.distances(observer.observe(row, zero))[0]
        self._last = last
        return out


def _number(x: object, what: str) -> float:
    """``x`` as a float; anything that is not a number raises :class:`ParameterError` naming ``what``."""
    try:
        return float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"{what}: expected a number, got {x!r}") from None


def _selected_geometries(robot: UVMS, gm: pin.GeometryModel, links: Sequence[str] | None, name: str) -> list[int]:
    """The robot's geometry indices on ``links`` (all when ``None``); a name that is no link, or a link with no
    collision geometry, raises :class:`ParameterError` listing the links that have some."""
    model = robot.model
    link_of = [model.frames[go.parentFrame].name for go in gm.geometryObjects]
    with_geometry = list(dict.fromkeys(link_of))
    if links is None:
        if not link_of:
            raise ParameterError(f"task {name!r}: the robot's URDF has no <collision> geometry")
        return list(range(gm.ngeoms))
    bodies = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    out = []
    for link in links:
        if link not in bodies:
            raise ParameterError(
                f"task {name!r}: unknown link {link!r}{did_you_mean(link, sorted(bodies))} "
                f"(links with collision geometry: {', '.join(with_geometry)})"
            )
        if link not in with_geometry:
            raise ParameterError(
                f"task {name!r}: link {link!r} has no <collision> geometry in the URDF (links "
                f"with some: {', '.join(with_geometry)})"
            )
        out += [i for i, ln in enumerate(link_of) if ln == link and i not in out]
    return out


def _self_pairs(model: pin.Model, gm: pin.GeometryModel, mine: list[int], own: list[int]) -> list[tuple[int, int]]:
    """The robot's own pairs ``(a, b)``, ``a`` in ``mine``: not on the same or adjacent joints, and apart at the
    neutral configuration."""
    gd = pin.GeometryData(gm)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateGeometryPlacements(model, data, gm, gd)
    out: list[tuple[int, int]] = []
    seen: set[tuple[int, int]] = set()
    for a in mine:
        for b in own:
            key = (min(a, b), max(a, b))
            ja, jb = int(gm.geometryObjects[a].parentJoint), int(gm.geometryObjects[b].parentJoint)
            if a == b or key in seen or ja == jb or model.parents[ja] == jb or model.parents[jb] == ja:
                continue
            seen.add(key)
            if _distance(gm, gd, a, b) > 0.0:
                out.append((a, b))
    return out


def _distance(gm: pin.GeometryModel, gd: pin.GeometryData, a: int, b: int) -> float:
    """The signed distance [m] of geometries ``a`` and ``b`` where ``gd`` places them."""
    Ta, Tb = gd.oMg[a], gd.oMg[b]
    return coal.distance(
        gm.geometryObjects[a].geometry,
        coal.Transform3s(Ta.rotation, Ta.translation),
        gm.geometryObjects[b].geometry,
        coal.Transform3s(Tb.rotation, Tb.translation),
        coal.DistanceRequest(),
        coal.DistanceResult(),
    )
