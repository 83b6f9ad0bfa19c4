"""The scenario file's schema: every key a scenario may hold, table by table (:data:`ROOT_KEYS`,
:data:`SECTIONS`, :data:`TASK_KEYS`, :data:`EVENT_KEYS`; a task type's own keys are its class's ``keys``), each
with its kind, default and description, in one place for the parser and for the documentation; and what a
``when`` condition may read (:data:`SIGNALS`) and compare with (:data:`OPS`).
"""

from __future__ import annotations

import numpy as np

from uvms_wbc.config_reader import Key
from uvms_wbc.control.modes import MODES

#: the top-level keys of a scenario file
ROOT_KEYS = (
    Key("name", "string", doc="the scenario's name (run folders are named after it); default: the file's stem"),
    Key("description", "string", default="", doc="one line shown nowhere but in the file and the run file"),
    Key("duration", "number", positive=True, doc="simulated time [s]"),
    Key("seed", "integer", default=0, nonnegative=True, doc="seed of the model error and the sensor noise"),
    Key("controller", "string", default="cwbc", choices=MODES, doc="the controller `uvms-wbc run` uses"),
    Key("compare", "strings", default=("cwbc", "hwbc", "owbc"), doc="the controllers `uvms-wbc compare` runs"),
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
        Key("plant", "number", default=1000.0, positive=True, doc="the plant's fixed step rate [Hz]"),
        Key("control", "number", default=1000.0, positive=True, doc="velocity controller rate [Hz]"),
        Key("stack", "number", default=100.0, positive=True, doc="task stack and whole-body solve rate [Hz]"),
        Key("record", "number", default=100.0, positive=True, doc="rows written to run.h5 [Hz]"),
        Key("integrator", "string", default="semi-implicit-euler", choices=("semi-implicit-euler", "rk4"),
            doc="the plant's integrator"),
    ),
    "plant": (
        Key("model_error", "number", default=0.0, nonnegative=True,
            doc="relative error of every parameter of the controller's model (0.1 = 10 % off)"),
        Key("disturbance", "vector", default=(0.0, 0.0), size=2,
            doc="f_d = [0, A sin(w t), A cos(w t), 0, 0, 0] on E in I: A [N], w [rad/s]"),
        Key("snr_db", "number", default=10.0, doc="force-sensor noise [dB] (only with the vision/force set-up)"),
        Key("force_filter_hz", "number", default=0.0, nonnegative=True,
            doc="first-order low-pass on the measured force [Hz]; 0 = none"),
        Key("thruster_lag", "number", default=None, nonnegative=True,
            doc="[s] overrides the model's thruster time constant"),
    ),
    "initial": (
        Key("position", "vector", default=(0.0, 0.0, 0.0), size=3, doc="vehicle B in I [m]"),
        Key("rpy_deg", "vector", default=(0.0, 0.0, 0.0), size=3, doc="vehicle roll, pitch, yaw [deg] (ZYX)"),
        Key("joints", "vector", default=None, doc="joint angles [rad] (default: zeros)"),
        Key("joints_deg", "vector", default=None, doc="the same in degrees (give one of the two)"),
        Key("features", "vector", default=None, size=3, doc="the paper's start: the features (x_n, y_n, a_n) "
            "seen at t = 0 place the vehicle and the target (vision set-up only; position is then ignored)"),
    ),
    "stack": (
        Key("initial", "strings", doc="the stack at t = 0, task names, highest priority first"),
        Key("transition_duration", "number", default=1.0, nonnegative=True,
            doc="[s] an event's CWBC transition time when it gives none"),
        Key("activation", "string", default="cosine", doc="alpha(t) profile of CWBC transitions"),
        Key("solver_damping", "number", default=0.0, nonnegative=True, doc="damping of the cascade's solves"),
        Key("velocity_cost", "vector", default=None,
            doc="(nv,) cost of each zeta component in the final minimum-norm choice"),
    ),
    "velocity_controller": (
        Key("omega", "number", default=6.5, positive=True,
            doc="[rad/s] vehicle axes: K_p = 2 omega, K_i = omega^2 (the paper's scenarios' value)"),
        Key("omega_joints", "number", default=20.0, positive=True, doc="[rad/s] joints"),
        Key("model_rate", "number", default=None, positive=True,
            doc="[Hz] how often the controller evaluates its model (default: the control rate)"),
    ),
    "contact_change": (
        Key("time", "number", nonnegative=True, doc="[s] when the wall changes (vision set-up only)"),
        Key("x_e", "number", doc="[m] the wall's new offset along its normal"),
        Key("stiffness", "number", positive=True, doc="[N/m] its new stiffness"),
        Key("damping", "number", nonnegative=True, doc="[N s/m] its new damping"),
    ),
    "study": (
        Key("task", "string", default="L_f", doc="the task whose gain a gain study multiplies"),
        Key("gain_factors", "vector", doc="one run per factor (`uvms-wbc compare`)"),
    ),
}
#: sections that are absent unless given (no defaults apply)
OPTIONAL_SECTIONS = ("contact_change", "study")

#: the keys every [[tasks]] table has, beside its type's own (``uvms_wbc.tasks.TASK_TYPES[type].keys``)
TASK_KEYS = (
    Key("name", "string", doc="the task's name in the stack, the events and the run file"),
    Key("type", "string", doc="its type (uvms_wbc.tasks.TASK_TYPES)"),
    Key("gain", "number", default=1.0, nonnegative=True, doc="lambda [1/s]"),
    Key("max_rate", "number", default=None, positive=True, doc="cap on the norm of lambda e (the task's unit / s)"),
    Key("weight", "number", default=1.0, positive=True, doc="its weight under OWBC"),
)

#: what an event may do to the stack
ACTIONS = ("add", "remove", "swap")
#: the keys of a [[stack.events]] table
EVENT_KEYS = (
    Key("at", "number", default=None, nonnegative=True, doc="[s] the event's time (with `when`: not before)"),
    Key("when", "string", default=None, doc="a condition `signal op number`, op one of <, <=, >, >= (signals below)"),
    Key("action", "string", choices=ACTIONS, doc="what happens to the stack"),
    Key("task", "string", default=None, doc="add, remove: the task"),
    Key("tasks", "strings", default=None, doc="swap: the two tasks"),
    Key("index", "integer", default=None, nonnegative=True, doc="add: its priority after the insertion (0 = top; "
        "default: the bottom)"),
    Key("duration", "number", default=None, nonnegative=True,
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
