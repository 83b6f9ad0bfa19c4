"""What a run is made of, built from its scenario in one place (:func:`build_components`): the robot and the
controller's perturbed copy of it, the paper's set-up when a task needs it (camera, target, wall, force
sensor), the tasks, the whole-body and velocity controllers, the plant, and the few scenario values the loop,
the record and the metrics need (rates, the stack's events, the disturbance, the contact change).

Only this module reads the scenario's sections: the rest of the simulator reads :class:`RunComponents`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from uvms_wbc.contact import ContactChange
from uvms_wbc.control import VelocityController, perturbed_model
from uvms_wbc.control.modes import mode as as_mode
from uvms_wbc.control.whole_body import ACTUATION, WholeBodyController
from uvms_wbc.exceptions import ParameterError, UvmsWbcError
from uvms_wbc.force_sensor import ForceSensor
from uvms_wbc.model import UVMS, load_uvms
from uvms_wbc.observation import KinematicObservation, KinematicObserver
from uvms_wbc.scene import Scene
from uvms_wbc.sim.plant import Plant
from uvms_wbc.sim.scenario import Event, Scenario
from uvms_wbc.sim.scenario.limits import MAX_SEED
from uvms_wbc.tasks import Task, TaskContext
from uvms_wbc.tasks.plugins import load_plugins
from uvms_wbc.validation import as_count, as_scalar

#: the reference force [N] the sensor's SNR refers to when no force task sets one (the paper's f*)
DEFAULT_SNR_REFERENCE = 10.0


@dataclass(frozen=True)
class RunComponents:
    """The wired parts of one run and the scenario values they are run with.

    Identity: ``name``, ``controller`` (``owbc``, ``hwbc`` or ``cwbc``), ``seed``, ``duration`` [s],
    ``source_text`` (the scenario file's text) and ``overrides`` (dotted key, value). Rates: ``dt`` [s], the
    plant step, and the plant steps per control, stack and record step. ``contact_change`` is ``None``
    without the paper's set-up (there is no wall to change)."""

    name: str
    controller: str
    seed: int
    duration: float
    source_text: str
    overrides: tuple[tuple[str, object], ...]
    robot: UVMS
    model: UVMS                             # the controller's model: the robot with the model error
    scene: Scene | None
    observer: KinematicObserver
    tasks: dict[str, Task]
    force_task: str | None                  # the first normal-force task, by name
    force_ref: float                        # its reference f* [N] (NaN without one)
    sensor: ForceSensor | None
    wbc: WholeBodyController
    level_names: list[str]                  # the record's per-level columns: the actuation level, every task
    velocity: VelocityController
    plant: Plant
    dt: float
    every_control: int
    every_stack: int
    every_record: int
    initial_stack: tuple[str, ...]
    events: tuple[Event, ...]
    disturbance: tuple[float, float]        # f_d's amplitude A [N] and angular frequency w [rad/s]
    contact_change: ContactChange | None
    #: the scenario's own settling bands by task name (``[[tasks]] tolerance``; the others: the types' defaults)
    tolerances: Mapping[str, float] = field(default_factory=dict)

    def observe(self, q: np.ndarray, v: np.ndarray, force: float | None = None) -> KinematicObservation:
        """The observation the tasks read at ``(q, v)``: kinematic, or the paper's vision/force one (with the
        measured normal force ``force`` [N]) when the set-up exists."""
        base = self.observer.observe(q, v)
        return base if self.scene is None else self.scene.extend(base, force)


def load_robot(scenario: Scenario) -> UVMS:
    """The scenario's robot: ``[model]`` urdf and params (the paper's UVMS when none is given)."""
    return load_uvms(scenario.model.urdf, scenario.model.params)


def build_tasks(scenario: Scenario, robot: UVMS, scene: Callable[[], Scene | None] | None = None
                ) -> dict[str, Task]:
    """The tasks the scenario's stack uses, by name, made by their registered classes from their keys. ``scene``
    (the paper's set-up) is a function that returns it, called only if a task needs it."""
    load_plugins(scenario.plugins)
    context = TaskContext(robot, scene if scene is not None else (lambda: None),
                          {o.name: o for o in scenario.obstacles})
    where = _where(scenario)
    out = {}
    for spec in scenario.used_tasks:
        if spec.instance is not None:          # made in Python: used as it is, its frame checked here
            _check_frame(robot, spec, where)
            out[spec.name] = spec.instance
            continue
        try:
            out[spec.name] = spec.cls.build(context, name=spec.name, gain=spec.gain, max_rate=spec.max_rate,
                                            **spec.values)
            out[spec.name].weight = spec.weight        # the file's OWBC weight, on the object too
        except UvmsWbcError as exc:
            raise ParameterError(f"{where}.tasks '{spec.name}' ({spec.type}): {exc}") from exc
    return out


def build_components(scenario: Scenario, controller: str | None = None, seed: int | None = None,
                     duration: float | None = None, *, robot: UVMS | None = None) -> RunComponents:
    """Every part of a run of ``scenario``: ``controller``, ``seed`` and ``duration`` [s] override the
    scenario's; ``robot`` the UVMS to simulate (default: the scenario's ``[model]``)."""
    sc = scenario
    load_plugins(sc.plugins)          # their task types, in this process too (a sweep's worker, say)
    mode = as_mode(controller or sc.controller).value
    # checked as the file's seed and duration are (the scenario's schema): the same errors as the command line's
    seed = sc.seed if seed is None else as_count(seed, "Simulation: seed", low=0, high=MAX_SEED)
    duration = sc.duration if duration is None else sc.check_duration(
        as_scalar(duration, "Simulation: duration"), "Simulation: duration")
    robot = robot if robot is not None else load_robot(sc)
    model = perturbed_model(robot, sc.plant.model_error, seed=seed)
    scene = _make_scene(sc, robot) if sc.needs_vision else None
    rates = sc.rates
    dt = 1.0 / rates.plant
    every_control = round(rates.plant / rates.control)
    tasks = build_tasks(sc, robot, lambda: scene)
    force_task = next((t.name for t in sc.used_tasks if t.type == "normal_force"), None)
    force_ref = _force_reference(sc, force_task) if force_task else float("nan")
    sensor = None
    if scene is not None:
        reference = force_ref if force_task else DEFAULT_SNR_REFERENCE
        sensor = ForceSensor(snr_db=sc.plant.snr_db, reference_force=reference, seed=seed + 1,
                             cutoff_hz=sc.plant.force_filter_hz or None, dt=every_control * dt)
    wbc = _whole_body(sc, robot, tasks, mode)
    vc = sc.velocity_controller
    model_rate = vc.model_rate if vc.model_rate is not None else rates.control
    velocity = VelocityController(model, omega=vc.omega, omega_joints=vc.omega_joints,
                                  model_every=round(rates.control / model_rate))
    observer = KinematicObserver(robot)
    q0 = scene.initial_configuration() if scene is not None else _initial_configuration(sc, robot)
    thrusters = robot.thrusters
    lag = sc.plant.thruster_lag
    if lag is None:
        lag = thrusters.layout.time_constant if thrusters is not None else 0.0
    plant = Plant(robot, q0, np.zeros(robot.nv), rates.integrator, thruster_lag=lag)
    A, w = sc.plant.disturbance
    return RunComponents(
        name=sc.name, controller=mode, seed=seed, duration=duration, source_text=sc.source_text,
        overrides=tuple(sc.overrides), robot=robot, model=model, scene=scene, observer=observer, tasks=tasks,
        force_task=force_task, force_ref=force_ref, sensor=sensor, wbc=wbc,
        level_names=([ACTUATION] if wbc.has_actuation_level else []) + list(tasks), velocity=velocity,
        plant=plant, dt=dt, every_control=every_control, every_stack=round(rates.plant / rates.stack),
        every_record=round(rates.plant / rates.record), initial_stack=tuple(sc.stack.initial),
        events=tuple(sc.stack.events), disturbance=(float(A), float(w)),
        contact_change=sc.contact_change if scene is not None else None, tolerances=sc.tolerances)


def _whole_body(sc: Scenario, robot: UVMS, tasks: Mapping[str, Task], mode: str) -> WholeBodyController:
    """The stack's solver: the scenario's initial stack, weights and settings, the robot's velocity bounds, and
    a top level on the directions the thrusters cannot push (when there are any)."""
    return WholeBodyController.for_robot(robot, tasks, sc.stack.initial, mode, weights=sc.weights,
                                         transition_duration=sc.stack.transition_duration,
                                         activation=sc.stack.activation, velocity_cost=sc.stack.velocity_cost,
                                         damping=sc.stack.solver_damping)


def _make_scene(sc: Scenario, robot: UVMS) -> Scene:
    """The paper's set-up for this robot: its vision file, and the start seeing ``[initial]``'s features."""
    ini = sc.initial
    joints = ini.joints if ini.joints is not None else np.zeros(robot.n_joints)
    return Scene.default(robot, vision=sc.model.vision, initial_features=ini.features, initial_joints=joints,
                         initial_position=ini.position, initial_rpy=ini.rpy)


def _initial_configuration(sc: Scenario, robot: UVMS) -> np.ndarray:
    """``[initial]``'s configuration (nq,) without the paper's set-up: position [m], roll-pitch-yaw [rad],
    joints [rad]."""
    ini = sc.initial
    joints = ini.joints if ini.joints is not None else np.zeros(robot.n_joints)
    if joints.size != robot.n_joints:
        raise ParameterError(f"{_where(sc)}.initial.joints: {joints.size} angles for a robot with "
                             f"{robot.n_joints} joints")
    position = ini.position if ini.position is not None else np.zeros(3)
    return robot.configuration(position=position, rpy=ini.rpy, joints=joints)


def _check_frame(robot: UVMS, spec, where: str) -> None:
    """A task made in Python that names a frame: the frame is the robot's (else a named error, before the run)."""
    frame = getattr(spec.instance, "frame", None)
    if isinstance(frame, str | int):
        try:
            robot.frame_id(frame)
        except UvmsWbcError as exc:
            raise ParameterError(f"{where}.tasks '{spec.name}' ({spec.type}): {exc}") from exc


def _force_reference(sc: Scenario, name: str) -> float:
    """The force task's f* [N]: its ``force`` key, or for a task made in Python its reference at t = 0."""
    spec = sc.task(name)
    if spec.instance is not None:
        return float(spec.instance.reference(0.0)[0])
    return float(spec.values["force"])


def _where(sc: Scenario) -> str:
    """The scenario's file name (or its name) for error messages."""
    return sc.source.name if sc.source else sc.name
