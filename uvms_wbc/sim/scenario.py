"""Scenarios: everything one experiment needs, read from a TOML file with every key checked.

The paper's four experiments ship inside the package (``uvms_wbc/scenarios/*.toml``); a user passes a file
of their own with the same keys. Unknown or missing keys, wrong types and bad values raise
:class:`~uvms_wbc.exceptions.ParameterError` naming the file and the key.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from uvms_wbc.config_reader import Section
from uvms_wbc.contact import ContactChange
from uvms_wbc.exceptions import ModelFileError, ParameterError
from uvms_wbc.tasks.normal_force_task import ROWS as FORCE_ROWS

TASK_NAMES = ("L_c", "L_f", "L_q", "L_pn", "L_ps", "L_pr", "L_jl")


@dataclass(frozen=True)
class Scenario:
    """One experiment (see ``uvms_wbc/scenarios/transition.toml`` for every key with its meaning)."""

    name: str
    description: str
    duration: float                      # [s]
    seed: int
    controller: str                      # default controller
    compare: tuple[str, ...]             # controllers `uvms-wbc compare` runs
    # rates [Hz]
    plant_rate: float
    control_rate: float
    stack_rate: float
    record_rate: float
    integrator: str
    # plant and sensing
    model_error: float
    disturbance_amplitude: float         # [N]
    disturbance_frequency: float         # [rad/s]
    snr_db: float
    force_filter_hz: float               # 0 = none
    thruster_lag: float | None           # [s] overrides the model's thruster time constant
    contact_change: ContactChange | None
    # initial state
    initial_features: np.ndarray         # (3,)
    initial_joints: np.ndarray           # (n,) [rad]
    # references
    force_ref: float                     # [N]
    features_ref: np.ndarray             # (3,) centre of the tangential reference, a_n*
    circle_radius: float                 # [m] 0 for a fixed contact
    circle_rate: float                   # [rad/s]
    circle_phase: float                  # [rad]
    ee_quaternion_ref: np.ndarray        # (4,) w, x, y, z
    attitude_ref: np.ndarray             # (2,) roll, pitch [rad]
    feedforward: bool
    # tasks and stack
    gains: dict[str, float]
    weights: dict[str, float]
    max_rates: dict[str, float]
    fov_buffer: float
    force_row: str                       # L_f's row: "a_n" (the paper's) or "tool" (the tool tip's normal rate)
    initial_stack: tuple[str, ...]
    insert_task: str | None
    insert_index: int
    insert_trigger_a_n: float            # [m]: insert when a_n falls below
    transition_duration: float           # [s]
    activation: str
    solver_damping: float
    velocity_cost: np.ndarray | None     # (nv,) cost of each zeta component in the final min-norm choice
    # velocity controller
    velocity_omega: float                # [rad/s] vehicle axes
    velocity_omega_joints: float         # [rad/s] joints
    velocity_model_rate: float           # [Hz] how often the controller evaluates its model
    # a gain study repeats the run with the force gain times each factor
    gain_factors: tuple[float, ...] = ()
    source_text: str = ""
    source: Path | None = None
    overrides: tuple[tuple[str, object], ...] = ()   # (dotted key, value) applied on top of the file's text

    def features_reference(self, t: float) -> np.ndarray:
        """``s*(t)``: the paper's circle ``x_n* = c_x + r sin(w t + phi)``, ``y_n* = c_y + r cos(w t + phi)``."""
        c, r, w, phi = self.features_ref, self.circle_radius, self.circle_rate, self.circle_phase
        return np.array([c[0] + r * np.sin(w * t + phi), c[1] + r * np.cos(w * t + phi), c[2]])

    def features_reference_rate(self, t: float) -> np.ndarray:
        r, w, phi = self.circle_radius, self.circle_rate, self.circle_phase
        return np.array([r * w * np.cos(w * t + phi), -r * w * np.sin(w * t + phi), 0.0])

    def with_gain(self, task: str, factor: float) -> Scenario:
        """A copy with one task's gain multiplied by ``factor``."""
        gains = dict(self.gains)
        gains[task] *= factor
        return replace(self, gains=gains)


def builtin_scenarios() -> dict[str, Path]:
    """The shipped scenarios by name."""
    folder = resources.files("uvms_wbc") / "scenarios"
    return {Path(str(p)).stem: Path(str(p)) for p in folder.iterdir() if str(p).endswith(".toml")}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A shipped scenario by name (``fixed-contact``, ``moving-contact``, ``gain-study``, ``transition``) or
    a TOML file by path."""
    shipped = builtin_scenarios()
    if str(name_or_path) in shipped:
        path = shipped[str(name_or_path)]
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise ModelFileError(f"no scenario '{name_or_path}': not a file, and not one of "
                                 f"{', '.join(sorted(shipped))}")
    return parse_scenario(path.read_text(), path)


def _merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``, tables merged key by key, everything else replaced."""
    out = dict(base)
    for key, value in over.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _raw_scenario(text: str, path: Path | None, seen: tuple[str, ...] = ()) -> dict:
    """The TOML table of a scenario, with ``extends = "<name or file>"`` resolved (tables merged)."""
    where = path.name if path else "<scenario>"
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{where}: malformed TOML: {exc}") from exc
    base_name = raw.pop("extends", None)
    if base_name is None:
        return raw
    if not isinstance(base_name, str):
        raise ParameterError(f"{where}.extends: expected a scenario name or file, got {base_name!r}")
    if base_name in seen:
        raise ParameterError(f"{where}.extends: a cycle through '{base_name}'")
    shipped = builtin_scenarios()
    base_path = shipped.get(base_name) or ((path.parent if path else Path.cwd()) / base_name)
    if not base_path.is_file():
        raise ModelFileError(f"{where}.extends: no scenario '{base_name}'")
    return _merge(_raw_scenario(base_path.read_text(), base_path, (*seen, base_name)), raw)


def parse_scenario(text: str, path: Path | None = None) -> Scenario:
    """A scenario from its TOML text (``path`` only names it in errors and resolves ``extends``)."""
    return _parse_raw(_raw_scenario(text, path), text, path)


def _parse_raw(raw: dict, text: str, path: Path | None) -> Scenario:
    """A scenario from its merged TOML table; ``text`` and ``path`` are kept as its source."""
    where = path.name if path else "<scenario>"
    root = Section(raw, where)
    name = root.string("name")
    description = root.string("description", default="")
    duration = root.number("duration", positive=True)
    seed = root.integer("seed", default=0, nonnegative=True)
    controller = root.string("controller", default="cwbc", choices=("owbc", "hwbc", "cwbc"))
    compare = tuple(root.strings("compare")) if root.has("compare") else ("cwbc", "hwbc", "owbc")
    for c in compare:
        if c not in ("owbc", "hwbc", "cwbc"):
            raise ParameterError(f"{where}.compare: unknown controller '{c}'")

    rates = root.section("rates")
    plant_rate = rates.number("plant", positive=True)
    control_rate = rates.number("control", positive=True)
    stack_rate = rates.number("stack", positive=True)
    record_rate = rates.number("record", positive=True)
    integrator = rates.string("integrator", default="semi-implicit-euler", choices=("semi-implicit-euler", "rk4"))
    rates.finish()
    for label, rate in (("control", control_rate), ("stack", stack_rate), ("record", record_rate)):
        ratio = plant_rate / rate
        if rate > plant_rate or abs(ratio - round(ratio)) > 1e-9:
            raise ParameterError(f"{where}.rates.{label}: {rate} Hz must divide the plant rate {plant_rate} Hz")

    plant = root.section("plant")
    model_error = plant.number("model_error", nonnegative=True)
    dist = plant.vector("disturbance", 2)
    snr = plant.number("snr_db")
    filt = plant.number("force_filter_hz", nonnegative=True)
    lag = plant.number("thruster_lag", nonnegative=True) if plant.has("thruster_lag") else None
    plant.finish()

    change = None
    cc = root.section("contact_change", required=False)
    if cc is not None:
        change = ContactChange(cc.number("time", nonnegative=True), cc.number("x_e"),
                                   cc.number("stiffness", positive=True), cc.number("damping", nonnegative=True))
        cc.finish()

    init = root.section("initial")
    s0 = init.vector("features", 3)
    joints = np.deg2rad(init.vector("joints_deg"))
    init.finish()

    ref = root.section("references")
    force_ref = ref.number("force")
    s_ref = ref.vector("features", 3)
    circle = ref.section("circle", required=False)
    radius = rate_c = phase = 0.0
    if circle is not None:
        radius = circle.number("radius", nonnegative=True)
        rate_c = circle.number("rate")
        phase = circle.number("phase")
        circle.finish()
    quat = ref.vector("ee_quaternion", 4)
    if abs(np.linalg.norm(quat) - 1.0) > 1e-3:
        raise ParameterError(f"{where}.references.ee_quaternion: not a unit quaternion (norm {np.linalg.norm(quat)})")
    attitude = ref.vector("attitude", 2)
    feedforward = ref.flag("feedforward", default=False)
    ref.finish()

    tasks = root.section("tasks")
    gains_sec = tasks.section("gains")
    gains = {k: gains_sec.number(k, nonnegative=True) for k in TASK_NAMES if gains_sec.has(k)}
    gains_sec.finish()
    weights_sec = tasks.section("weights")
    weights = {k: weights_sec.number(k, positive=True) for k in TASK_NAMES if weights_sec.has(k)}
    weights_sec.finish()
    rates_sec = tasks.section("max_rates", required=False)
    max_rates = {}
    if rates_sec is not None:
        max_rates = {k: rates_sec.number(k, positive=True) for k in TASK_NAMES if rates_sec.has(k)}
        rates_sec.finish()
    fov_buffer = tasks.number("fov_buffer", nonnegative=True)
    force_row = tasks.string("force_row", default="a_n", choices=FORCE_ROWS)
    tasks.finish()

    stack = root.section("stack")
    initial_stack = tuple(stack.strings("initial"))
    insert_task = stack.string("insert", default="") or None
    insert_index = int(stack.number("insert_index", default=1, nonnegative=True))
    trigger = stack.number("trigger_a_n", default=0.0, nonnegative=True)
    transition = stack.number("transition_duration", default=1.0, positive=True)
    activation = stack.string("activation", default="cosine")
    solver_damping = stack.number("solver_damping", default=0.0, nonnegative=True)
    velocity_cost = stack.vector("velocity_cost") if stack.has("velocity_cost") else None
    stack.finish()
    for task in (*initial_stack, *([insert_task] if insert_task else [])):
        if task not in TASK_NAMES:
            raise ParameterError(f"{where}.stack: unknown task '{task}' (tasks: {', '.join(TASK_NAMES)})")

    vc = root.section("velocity_controller")
    omega = vc.number("omega", positive=True)
    omega_joints = vc.number("omega_joints", positive=True)
    model_rate = vc.number("model_rate", default=control_rate, positive=True)
    vc.finish()
    ratio = control_rate / model_rate
    if model_rate > control_rate or abs(ratio - round(ratio)) > 1e-9:
        raise ParameterError(f"{where}.velocity_controller.model_rate: {model_rate} Hz must divide the control "
                             f"rate {control_rate} Hz")

    factors: tuple[float, ...] = ()
    study = root.section("study", required=False)
    if study is not None:
        factors = tuple(float(x) for x in study.vector("gain_factors"))
        study.finish()
    root.finish()
    return Scenario(
        name=name, description=description, duration=duration, seed=seed, controller=controller,
        compare=compare, plant_rate=plant_rate, control_rate=control_rate, stack_rate=stack_rate,
        record_rate=record_rate, integrator=integrator, model_error=model_error,
        disturbance_amplitude=float(dist[0]), disturbance_frequency=float(dist[1]), snr_db=snr,
        force_filter_hz=filt, thruster_lag=lag, contact_change=change, initial_features=s0, initial_joints=joints,
        force_ref=force_ref, features_ref=s_ref, circle_radius=radius, circle_rate=rate_c, circle_phase=phase,
        ee_quaternion_ref=quat / np.linalg.norm(quat), attitude_ref=attitude, feedforward=feedforward,
        gains=gains, weights=weights, max_rates=max_rates, fov_buffer=fov_buffer, force_row=force_row,
        initial_stack=initial_stack,
        insert_task=insert_task, insert_index=insert_index, insert_trigger_a_n=trigger,
        transition_duration=transition, activation=activation, solver_damping=solver_damping,
        velocity_cost=velocity_cost,
        velocity_omega=omega, velocity_omega_joints=omega_joints, velocity_model_rate=model_rate, gain_factors=factors,
        source_text=text, source=path,
    )


def parse_value(text: str) -> object:
    """A value given on the command line, read as TOML reads one (a number, ``true``/``false``, a quoted string,
    an array); anything else is taken as a bare string (``tool`` = ``"tool"``)."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def parse_assignment(text: str) -> tuple[str, list]:
    """``"plant.force_filter_hz=0.4,5"`` -> ``("plant.force_filter_hz", [0.4, 5.0])``: a dotted key of the
    scenario file and one or more comma-separated values (commas inside ``[...]`` or quotes do not split)."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise ParameterError(f"--set {text!r}: expected KEY=VALUE[,VALUE...] with a dotted key of the scenario "
                             "file, e.g. plant.force_filter_hz=0.4")
    parts, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(values):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(values[start:i])
            start = i + 1
    parts.append(values[start:])
    if depth != 0 or quote or any(not v.strip() for v in parts):
        raise ParameterError(f"--set {text!r}: unbalanced brackets or quotes, or an empty value")
    return key, [parse_value(v.strip()) for v in parts]


def with_overrides(scenario: Scenario, overrides: dict[str, object]) -> Scenario:
    """The scenario re-read from its TOML text with ``overrides`` (dotted key -> value, e.g.
    ``{"plant.force_filter_hz": 5.0}``) set on top, through the same checks as a file's keys: a misspelled key or
    a bad value raises :class:`ParameterError` naming it. Changes made to the object in code (not in its
    text) are not kept."""
    if not overrides:
        return scenario
    if not scenario.source_text:
        raise ParameterError(f"scenario {scenario.name!r} has no source text to apply overrides to")
    raw = _raw_scenario(scenario.source_text, scenario.source)
    for key, value in overrides.items():
        *tables, leaf = key.split(".")
        table = raw
        for name in tables:
            table = table.setdefault(name, {})
            if not isinstance(table, dict):
                raise ParameterError(f"--set {key}: '{name}' is a value in the scenario, not a table")
        table[leaf] = value
    parsed = _parse_raw(raw, scenario.source_text, scenario.source)
    return replace(parsed, overrides=tuple(scenario.overrides) + tuple(overrides.items()))
