"""A scenario's ``[[obstacles]]`` tables (:data:`~uvms_wbc.sim.scenario.schema.OBSTACLE_KEYS`) read into
:class:`~uvms_wbc.model.obstacles.Obstacle` objects, each table's keys checked against its shape, and the
obstacle names that tasks give (a task key ``obstacles``) checked against them."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from uvms_wbc.config_reader import Section, show
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.obstacles import Obstacle
from uvms_wbc.sim.scenario.schema import OBSTACLE_KEYS, OBSTACLE_SHAPE_KEYS
from uvms_wbc.suggestions import did_you_mean

#: how many obstacles a scenario may hold: our choice (each is one row per robot geometry and task)
MAX_OBSTACLES = 1000


def parse_obstacles(root: Section) -> tuple[Obstacle, ...]:
    """The ``[[obstacles]]`` of a scenario, in the order given; a second obstacle of the same name, a key its
    shape does not take or a missing one raises :class:`ParameterError` naming the table and the key."""
    tables = root.tables("obstacles")
    if len(tables) > MAX_OBSTACLES:
        raise ParameterError(f"{root.at('obstacles')}: {len(tables)} obstacles, at most {MAX_OBSTACLES}")
    out: dict[str, Obstacle] = {}
    for sec in tables:
        v = sec.read_all(OBSTACLE_KEYS)
        sec.finish()
        name, shape = v["name"], v["shape"]
        if name in out:
            raise ParameterError(f"{sec.at('name')}: a second obstacle named {show(name)}")
        required, optional = OBSTACLE_SHAPE_KEYS[shape]
        for key in required:
            if v[key] is None:
                raise ParameterError(f"{sec.where} ({show(name)}): a {shape} needs `{key}`")
        for key, value in v.items():
            if value is not None and key not in ("name", "shape", *required, *optional):
                raise ParameterError(
                    f"{sec.at(key)}: a {shape} takes no `{key}` (its keys: {', '.join((*required, *optional))})"
                )
        try:
            out[name] = _obstacle(name, shape, v, sec)
        except ParameterError as exc:
            raise ParameterError(f"{sec.where} ({show(name)}): {exc}") from None
    return tuple(out.values())


def _obstacle(name: str, shape: str, v: dict, sec: Section) -> Obstacle:
    if shape == "sphere":
        return Obstacle.sphere(name, v["position"], v["radius"])
    if shape == "plane":
        return Obstacle.plane(name, v["normal"], v["offset"])
    if v["rpy_deg"] is not None and v["quaternion"] is not None:
        raise ParameterError("give the box's attitude as rpy_deg or quaternion, not both")
    R = None
    if v["rpy_deg"] is not None:
        R = pin.rpy.rpyToMatrix(*np.deg2rad(v["rpy_deg"]))
    elif v["quaternion"] is not None:
        w, x, y, z = v["quaternion"]
        length = float(np.linalg.norm(v["quaternion"]))
        if length < 1e-6:
            raise ParameterError(f"{sec.at('quaternion')}: a quaternion must not be zero")
        R = pin.Quaternion(w / length, x / length, y / length, z / length).toRotationMatrix()
    return Obstacle.box(name, v["position"], v["size"], R)


def check_obstacle_names(tasks: Mapping[str, object], obstacles: tuple[Obstacle, ...], where: str) -> None:
    """Every obstacle a task names (its key ``obstacles``) is one of ``obstacles``; else
    :class:`ParameterError` naming the task."""
    known = [o.name for o in obstacles]
    for task_name, spec in tasks.items():
        for name in spec.values.get("obstacles") or ():
            if name not in known:
                raise ParameterError(
                    f"{where}.tasks ({show(task_name)}).obstacles: unknown obstacle {show(name)}"
                    f"{did_you_mean(name, known)} (obstacles: {', '.join(known) or 'none'})"
                )
