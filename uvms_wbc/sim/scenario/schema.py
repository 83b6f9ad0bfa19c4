"""The scenario file's schema: every key a scenario may hold, table by table (:data:`ROOT_KEYS`,
:data:`SECTIONS`, :data:`TASK_KEYS`, :data:`EVENT_KEYS`, :data:`OBSTACLE_KEYS`; a task type's own keys are its
class's ``keys``), each with its kind, default and description, in one place for the parser and for the
documentation; and what a ``when`` condition may read (:data:`SIGNALS`) and compare with (:data:`OPS`).
"""

from __future__ import annotations

import numpy as np

from uvms_wbc.config_reader import Key, above, within
from uvms_wbc.control.modes import MODES
from uvms_wbc.model.obstacles import SHAPES
from uvms_wbc.sim.scenario.limits import GAIN, MAX_SEED, MAX_TASKS, RATE, RUN_TIME, TRANSITION_TIME
from uvms_wbc.solvers.activation import ACTIVATIONS
from uvms_wbc.tasks.frame_position_task import POSITION
from uvms_wbc.tasks.normal_moment_task import NORMAL_MOMENT
from uvms_wbc.tasks.posture_task import JOINT_ANGLE, JOINT_ANGLE_DEG, MAX_JOINTS
from uvms_wbc.tasks.tangential_moments_task import TANGENTIAL_MOMENT

#: how many plugins a scenario may list (our choice, far beyond any use)
MAX_PLUGINS = 32

#: the top-level keys of a scenario file
ROOT_KEYS = (
    Key("name", "name", doc="the scenario's name (run folders are named after it); default: the file's stem"),
    Key("description", "string", default="", doc="one line shown nowhere but in the file and the run file"),
    Key("duration", "number", range=above(0.0, unit="s"),
        doc="simulated time [s]; at most what the record can hold (2 GiB of rows at rates.record)"),
    Key("seed", "integer", default=0, range=within(0, MAX_SEED),
        doc="seed of the model error and the sensor noise (it and seed + 1 are 32-bit)"),
    Key("controller", "string", default="cwbc", choices=MODES, doc="the controller `uvms-wbc run` uses"),
    Key("compare", "strings", default=("cwbc", "hwbc", "owbc"), min_len=1, max_len=len(MODES),
        doc="the controllers `uvms-wbc compare` runs, each once"),
    Key("plugins", "strings", default=(), max_len=MAX_PLUGINS,
        doc="task plugins loaded before the tasks are read: `.py` files (relative to this file) or module names "
        "(`mypackage.tasks`) that register task types (docs/guide/own-task.md); a file that extends another "
        "adds its plugins to the other's"),
)

#: every section of a scenario but [[tasks]] and [[stack.events]], with its keys; a section not given takes
#: these defaults (those marked required must be given when the section is)
SECTIONS: dict[str, tuple[Key, ...]] = {
    "model": (
        Key("urdf", "path", default=None, doc="URDF of the vehicle and arm, relative to the scenario file or "
            "package://uvms_wbc/models/<file>, package://example-robot-data/<path> "
            "(default: the paper's UVMS, models/uvms.urdf)"),
        Key("params", "path", default=None, doc="its parameter file (hydrodynamics, thrusters, frames: what "
            "load_uvms reads), relative to the scenario file or package://... as urdf "
            "(default: models/uvms.toml with the paper's URDF, "
            "the parameter defaults with another URDF)"),
        Key("vision", "path", default=None, doc="camera, target, wall: only read when a vision/force task is "
            "used (default: models/vision.toml)"),
    ),
    "rates": (
        Key("plant", "number", default=1000.0, range=RATE, doc="the plant's fixed step rate [Hz] (at most "
            "100 kHz: the step stays far above the compiled loop's time resolution)"),
        Key("control", "number", default=1000.0, range=RATE,
            doc="velocity controller rate [Hz], the plant's divided by a whole number"),
        Key("stack", "number", default=100.0, range=RATE,
            doc="task stack and whole-body solve rate [Hz], the plant's divided by a whole number"),
        Key("record", "number", default=100.0, range=RATE,
            doc="rows written to run.h5 [Hz], the plant's divided by a whole number"),
        Key("integrator", "string", default="semi-implicit-euler", choices=("semi-implicit-euler", "rk4"),
            doc="the plant's integrator"),
    ),
    "plant": (
        Key("model_error", "number", default=0.0, range=within(0.0, 0.9),
            doc="relative error of every parameter of the controller's model (0.1 = 10 % off; at most 0.9: "
            "an error of 1 could make a mass or an inertia zero)"),
        Key("disturbance", "vector", default=(0.0, 0.0), size=2,
            range=(within(-1e4, 1e4, "N"), within(-1e3, 1e3, "rad/s")),
            doc="f_d = [0, A sin(w t), A cos(w t), 0, 0, 0] on E in I: A [N] (within 10 kN, far beyond what the "
            "thrusters hold), w [rad/s] (within 1000 rad/s, which a 1 kHz plant still resolves); sized for one robot, "
            "so not passed on by `extends`: a scenario that wants one writes it"),
        Key("snr_db", "number", default=10.0, range=within(-60.0, 200.0, "dB"),
            doc="force-sensor noise [dB] (only with the vision/force set-up): -60 dB is noise 1000 times the "
            "signal, 200 dB none to double precision"),
        Key("force_filter_hz", "number", default=0.0, range=within(0.0, 5e4, "Hz"),
            doc="first-order low-pass on the measured force [Hz]; 0 = none (at most half the highest rate)"),
        Key("thruster_lag", "number", default=None, range=within(0.0, 10.0, "s"),
            doc="[s] overrides the model's thruster time constant (0: none; real thrusters: 0.05-0.2 s)"),
    ),
    "initial": (
        Key("position", "vector", default=None, size=3, range=POSITION,
            doc="vehicle B in I [m], each coordinate within 10 km of the origin (default: the origin; with "
            "`features`, the paper's placement: 2 m below the surface, moved along the wall's normal until the "
            "camera sees a_n). Given with `features`, the vehicle starts here and the wall is moved along its "
            "normal to lie a_n in front of the camera"),
        Key("rpy_deg", "vector", default=(0.0, 0.0, 0.0), size=3, range=within(-360.0, 360.0, "deg"),
            doc="vehicle roll, pitch, yaw [deg] (ZYX)"),
        Key("joints", "vector", default=None, range=JOINT_ANGLE, min_len=1, max_len=MAX_JOINTS,
            doc="joint angles [rad] (default: zeros; within two turns, 4 pi, either way)"),
        Key("joints_deg", "vector", default=None, range=JOINT_ANGLE_DEG, min_len=1, max_len=MAX_JOINTS,
            doc="the same in degrees (give one of the two)"),
        Key("features", "vector", default=None, size=3, range=(TANGENTIAL_MOMENT, TANGENTIAL_MOMENT, NORMAL_MOMENT),
            doc="the features (x_n, y_n, a_n) seen at t = 0 (vision set-up only): they place the target, and the "
            "vehicle or the wall (see `position`); x_n, y_n within 100 m, a_n > 0 (the wall in front "
            "of the camera) and at most 100 m"),
    ),
    "stack": (
        Key("initial", "strings", min_len=1, max_len=MAX_TASKS,
            doc="the stack at t = 0, task names, highest priority first"),
        Key("transition_duration", "number", default=1.0, range=TRANSITION_TIME,
            doc="[s] an event's CWBC transition time when it gives none"),
        Key("activation", "string", default="cosine", choices=tuple(ACTIVATIONS),
            doc="alpha(t) profile of CWBC transitions"),
        Key("solver_damping", "number", default=0.0, range=within(0.0, 1.0),
            doc="damping of the cascade's solves (its weight on the squared norm of zeta in every level's "
            "objective; above 1 it outweighs a task's unit error)"),
        Key("velocity_cost", "vector", default=None, range=above(0.0, 1e6), min_len=1, max_len=6 + MAX_JOINTS,
            doc="(nv,) cost of each zeta component in the final minimum-norm choice"),
    ),
    "velocity_controller": (
        Key("omega", "number", default=6.5, range=above(0.0, 1e3, "rad/s"),
            doc="[rad/s] vehicle axes: K_p = 2 omega, K_i = omega^2 (the paper's scenarios' value); a loop "
            "faster than 1000 rad/s is beyond any control rate here"),
        Key("omega_joints", "number", default=20.0, range=above(0.0, 1e3, "rad/s"), doc="[rad/s] joints"),
        Key("model_rate", "number", default=None, range=RATE,
            doc="[Hz] how often the controller evaluates its model (default: the control rate, which it divides)"),
    ),
    "contact_change": (
        Key("time", "number", range=RUN_TIME, doc="[s] when the wall changes (vision set-up only), within the run"),
        Key("x_e", "number", range=within(-100.0, 100.0, "m"),
            doc="[m] the wall's new offset along its normal (as a_n: within 100 m)"),
        Key("stiffness", "number", range=above(0.0, 1e6, "N/m"),
            doc="[N/m] its new stiffness (at most 1 MN/m: stiffer, a contact on a few kg at the tool oscillates "
            "within a few 1 ms plant steps)"),
        Key("damping", "number", range=within(0.0, 1e5, "N s/m"), doc="[N s/m] its new damping"),
    ),
    "study": (
        Key("task", "name", default="L_f", doc="the task whose gain a gain study multiplies"),
        Key("gain_factors", "vector", range=above(0.0, 100.0), min_len=1, max_len=100,
            doc="one run per factor (`uvms-wbc compare`), each > 0 and at most 100; the gains they give stay "
            "within a task's gain range"),
    ),
}
#: sections that are absent unless given (no defaults apply)
OPTIONAL_SECTIONS = ("contact_change", "study")

#: the keys every [[tasks]] table has, beside its type's own (``uvms_wbc.tasks.TASK_TYPES[type].keys``)
TASK_KEYS = (
    Key("name", "name", doc="the task's name in the stack, the events and the run file"),
    Key("type", "name", doc="its type (uvms_wbc.tasks.TASK_TYPES)"),
    Key("gain", "number", default=1.0, range=GAIN,
        doc="lambda [1/s] (at most 1000: a gain far above the stack rate only overshoots)"),
    Key("max_rate", "number", default=None, range=above(0.0, 1e3),
        doc="cap on the norm of lambda e (the task's unit / s)"),
    Key("weight", "number", default=1.0, range=above(0.0, 1e8),
        doc="its weight under OWBC (at most 1e8: the QP's actuation level weighs 1000 times the largest, and "
        "double precision resolves little beyond 1e12)"),
    Key("tolerance", "number", default=None, range=above(0.0, 1e4),
        doc="the band on the norm of the task's error, in its unit (m, rad, ...), within which the run's metrics "
        "count it as settled (`tasks.<name>.settling_time`); default: its type's band (the figures-and-metrics "
        "page lists them; a type without one gets no settling time); equality tasks only; at most 1e4, far beyond "
        "any error a task of a UVMS settles in"),
)

#: what an event may do to the stack
ACTIONS = ("add", "remove", "swap")
#: the keys of a [[stack.events]] table
EVENT_KEYS = (
    Key("at", "number", default=None, range=RUN_TIME, doc="[s] the event's time (with `when`: not before), "
        "within the run"),
    Key("when", "string", default=None, nonempty=True,
        doc="a condition `signal op number`, op one of <, <=, >, >= (signals below), the number finite"),
    Key("action", "string", choices=ACTIONS, doc="what happens to the stack"),
    Key("task", "string", default=None, doc="add, remove: the task"),
    Key("tasks", "strings", default=None, doc="swap: the two tasks"),
    Key("index", "integer", default=None, range=within(0, MAX_TASKS - 1),
        doc="add: its priority after the insertion (0 = top; default: the bottom)"),
    Key("duration", "number", default=None, range=TRANSITION_TIME,
        doc="[s] CWBC transition time (default: [stack] transition_duration; HWBC switches at once)"),
)

#: the signals a `when` condition may read: name -> (description, needs the vision/force set-up)
SIGNALS: dict[str, tuple[str, bool]] = {
    "a_n": ("the normal image moment, the camera's distance to the wall [m]", True),
    "x_n": ("the tangential image moment x_n [m]", True),
    "y_n": ("the tangential image moment y_n [m]", True),
    "force": ("the measured (filtered) normal contact force [N]", True),
    "<task>.error": ("the norm of a task's error e = x* - x (any equality task of [[tasks]], in the stack or "
                     "not; its unit)", False),
}
#: the comparisons a `when` condition may make: operator -> the numpy comparison
OPS = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal}

#: the keys of an [[obstacles]] table: a fixed solid in I that a collision_avoidance task names
OBSTACLE_KEYS = (
    Key("name", "name", doc="the obstacle's name, as a collision_avoidance task's `obstacles` names it"),
    Key("shape", "string", choices=SHAPES, doc="sphere (radius), box (size, at position and attitude) or plane "
        "(normal, offset: the half-space behind it)"),
    Key("position", "vector", default=None, size=3, range=POSITION,
        doc="sphere, box: the centre in I [m] (required), within 10 km of the origin"),
    Key("rpy_deg", "vector", default=None, size=3, range=within(-360.0, 360.0, "deg"),
        doc="box: its attitude in I, roll, pitch, yaw [deg] (ZYX), as [initial]'s (default: I's axes)"),
    Key("quaternion", "vector", default=None, size=4, range=within(-1.0, 1.0),
        doc="box: its attitude in I as a quaternion (w, x, y, z), normalized (give rpy_deg or quaternion)"),
    Key("radius", "number", default=None, range=above(0.0, 1e3, "m"), doc="sphere: its radius [m] (required)"),
    Key("size", "vector", default=None, size=3, range=above(0.0, 1e3, "m"),
        doc="box: its edge lengths along its own axes [m] (required), as a URDF box"),
    Key("normal", "vector", default=None, size=3, range=within(-1.0, 1.0),
        doc="plane: the direction in I out of the solid, into the water (required, not zero; normalized)"),
    Key("offset", "number", default=None, range=within(-1e4, 1e4, "m"),
        doc="plane: the solid is n . p <= offset [m] with n the unit normal (required), e.g. a sea floor 10 m "
        "deep in NED: normal = [0, 0, -1], offset = -10"),
)
#: which of an obstacle's keys each shape takes (required ones first; the others refused)
OBSTACLE_SHAPE_KEYS = {"sphere": (("position", "radius"), ()),
                       "box": (("position", "size"), ("rpy_deg", "quaternion")),
                       "plane": (("normal", "offset"), ())}
