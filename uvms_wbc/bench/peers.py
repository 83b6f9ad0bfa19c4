"""The peers our solvers are measured against, each solving the same problem from the same inputs.

Strict cascade (HWBC's problem, paper (42)): levels ``lower_k <= J_k zeta <= upper_k`` under hard variable
bounds, level k minimising its slack over what the levels above leave, then the minimum-norm point.

- :class:`QpsolversCascade`: the textbook cascade, one QP per level plus the final one, each posed in numpy
  and sent through :func:`qpsolvers.solve_qp` to a chosen back-end. Level k's QP is over ``x = (zeta, w)``
  (``w``: slacks of its inequality rows): ``min ||J_E zeta - b||^2 + ||w||^2 + eps ||zeta||^2`` subject to
  ``l_I <= J_I zeta - w <= u_I``, every row above at its optimum (equality rows ``J zeta = J zeta*``,
  inequality rows within their bounds relaxed by their optimal slack ``w*``) and the bounds. ``eps``
  (1e-8) makes the Hessian definite, as quadprog and DAQP require.
- :class:`CasadiCascade`: the same cascade as one CasADi function (the paper's tool): the whole chain of
  ``conic`` calls built once as an MX graph per stack structure, called each step with one parameter
  vector (the levels' J and bounds), so that CasADi's argument conversion is paid once per step.
- :class:`DaqpHierarchy`: DAQP's own hierarchical (lexicographic) mode, the whole cascade in one C call,
  the bounds as a first, hard level. DAQP has no final minimum-norm level: among the points that solve
  every level it returns its own choice, so its zeta can differ where the stack leaves freedom.

Weighted IK (OWBC's problem): :class:`PinkIK`, Pink's ``solve_ik`` on the same Pinocchio model with its own
tasks standing for ours (see the class).

Each peer keeps counting its failures (``failures``) and holds its previous answer on one, so a failed
solve is still timed and reported, never hidden. :func:`peer_availability` says which peers can run here,
and why not.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.metadata
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from uvms_wbc.solvers import Level

QPSOLVERS_BACKENDS = ("daqp", "quadprog", "proxqp", "clarabel")
"""qpsolvers back-ends tried, in order (others are slower or inexact at default tolerances on these sizes)."""
CASADI_PLUGINS = ("qpoases", "proxqp", "daqp")
"""CasADi ``conic`` plugins tried: qpOASES (CasADi's classic active-set QP) first."""

_NOT_BESIDE_PIN4 = {
    "tsid": "TSID: no wheel works beside pin 4.1 (and it has only two strict levels)",
    "placo": "PlaCo 0.10 pins pin==3.8.0, so it cannot share this environment with pin 4.1",
}


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence the C-level standard output (qpOASES prints its licence banner when a solver is made)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # captured by pytest or not a real file
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, fd)
        os.close(saved)


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def peer_availability() -> dict[str, dict[str, Any]]:
    """Every peer by name: ``{"available": bool, "version": str | None, "reason": str}``.

    ``reason`` says why a peer cannot run (empty when it can). The optional ones come with the
    project's ``bench`` extra (``pip install .[bench]``); TSID and PlaCo cannot be installed beside pin 4.1.
    """
    out: dict[str, dict[str, Any]] = {}

    def probe(name: str, module: str, dist: str, hint: str) -> None:
        try:
            importlib.import_module(module)
        except Exception as exc:  # ImportError, or a broken binary
            out[name] = {"available": False, "version": _version(dist),
                         "reason": f"{module} does not import ({type(exc).__name__}: {exc}); {hint}"}
            return
        out[name] = {"available": True, "version": _version(dist), "reason": ""}

    probe("qpsolvers", "qpsolvers", "qpsolvers", "a core dependency: reinstall the project")
    probe("casadi", "casadi", "casadi", "install the bench extra: pip install '.[bench]'")
    probe("daqp", "daqp", "daqp", "install the bench extra: pip install '.[bench]'")
    probe("pink", "pink", "pin-pink", "install the bench extra: pip install '.[bench]'")
    if out["qpsolvers"]["available"]:
        import qpsolvers

        for b in QPSOLVERS_BACKENDS:
            ok = b in qpsolvers.available_solvers
            out[f"qpsolvers/{b}"] = {"available": ok, "version": _version(b if b != "proxqp" else "proxsuite"),
                                     "reason": "" if ok else f"qpsolvers has no {b} back-end installed"}
    if out["casadi"]["available"]:
        import casadi

        for p in CASADI_PLUGINS:
            ok = bool(casadi.has_conic(p))
            out[f"casadi/{p}"] = {"available": ok, "version": out["casadi"]["version"],
                                  "reason": "" if ok else f"this CasADi build has no conic plugin {p!r}"}
    for name, why in _NOT_BESIDE_PIN4.items():
        try:
            importlib.import_module(name)
        except Exception:
            out[name] = {"available": False, "version": None, "reason": why}
        else:
            out[name] = {"available": False, "version": _version(name),
                         "reason": f"{name} imports, but no adapter is written for it here"}
    return out


# ---------------------------------------------------------------------- the textbook cascade in numpy
class _Frozen:
    """The rows of the levels solved so far: equalities ``A zeta = b`` and inequalities ``lo <= G zeta <= hi``."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.A: list[np.ndarray] = []
        self.b: list[np.ndarray] = []
        self.G: list[np.ndarray] = []
        self.lo: list[np.ndarray] = []
        self.hi: list[np.ndarray] = []

    def freeze(self, level: Level, zeta: np.ndarray, tol: float) -> None:
        """Fix the level at its optimum ``zeta``."""
        eq = level.equality_rows
        if eq.any():
            JE = level.J[eq]
            self.A.append(JE)
            self.b.append(JE @ zeta)
        if not eq.all():
            JI, lI, uI = level.J[~eq], level.lower[~eq], level.upper[~eq]
            v = JI @ zeta
            w = v - np.clip(v, lI, uI)
            self.G.append(JI)
            self.lo.append(lI + w - tol)
            self.hi.append(uI + w + tol)

    def stacked(self) -> tuple[np.ndarray | None, ...]:
        n = self.n
        A = np.vstack(self.A) if self.A else None
        b = np.concatenate(self.b) if self.b else None
        G = np.vstack(self.G) if self.G else np.zeros((0, n))
        lo = np.concatenate(self.lo) if self.lo else np.zeros(0)
        hi = np.concatenate(self.hi) if self.hi else np.zeros(0)
        return A, b, G, lo, hi


class QpsolversCascade:
    """The textbook HWBC cascade through ``qpsolvers.solve_qp`` with back-end ``solver``.

    ``solve(levels) -> zeta`` (n,). Each level's QP is posed in numpy as in the module docstring and
    sent in qpsolvers' form (``G x <= h``, ``A x = b``, ``lb <= x <= ub``; two-sided rows become two).
    """

    def __init__(self, n: int, bounds: tuple[np.ndarray, np.ndarray] | None, solver: str, *,
                 regularization: float = 1e-8, tol: float = 1e-7) -> None:
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise ValueError(f"qpsolvers has no back-end {solver!r} here ({qpsolvers.available_solvers})")
        self._solve_qp = qpsolvers.solve_qp
        self.n, self.solver = int(n), solver
        self.lb = None if bounds is None else np.asarray(bounds[0], float)
        self.ub = None if bounds is None else np.asarray(bounds[1], float)
        self.eps, self.tol = float(regularization), float(tol)
        self.failures = 0
        self._last = np.zeros(self.n)

    def _qp(self, P: np.ndarray, q: np.ndarray, frozen: _Frozen, JI: np.ndarray | None,
            lI: np.ndarray | None, uI: np.ndarray | None) -> np.ndarray | None:
        n = self.n
        s = 0 if JI is None else JI.shape[0]
        nx = n + s
        A, b, G, lo, hi = frozen.stacked()
        if s:
            Gz = np.zeros((G.shape[0] + s, nx))
            Gz[: G.shape[0], :n] = G
            Gz[G.shape[0] :, :n] = JI
            Gz[G.shape[0] :, n:] = -np.eye(s)
            lo = np.concatenate((lo, lI))
            hi = np.concatenate((hi, uI))
            G = Gz
            if A is not None:
                A = np.hstack((A, np.zeros((A.shape[0], s))))
        up, dn = np.isfinite(hi), np.isfinite(lo)
        Gq = np.vstack((G[up], -G[dn])) if G.shape[0] else None
        hq = np.concatenate((hi[up], -lo[dn])) if G.shape[0] else None
        if Gq is not None and Gq.shape[0] == 0:
            Gq = hq = None
        lb = ub = None
        if self.lb is not None:
            lb = np.concatenate((self.lb, np.full(s, -np.inf)))
            ub = np.concatenate((self.ub, np.full(s, np.inf)))
        with warnings.catch_warnings():  # clarabel: "converted matrix to csc" on every call
            warnings.simplefilter("ignore")
            return self._solve_qp(P, q, Gq, hq, A, b, lb, ub, solver=self.solver)

    def solve(self, levels: Sequence[Level]) -> np.ndarray:
        """The cascade's zeta (n,); on a failed QP the previous answer, counted in ``failures``."""
        n = self.n
        frozen = _Frozen(n)
        zeta = np.zeros(n)
        for lev in levels:
            eq = lev.equality_rows
            JE, bE = lev.J[eq], lev.lower[eq]
            JI = lU = lL = None
            s = 0
            if not eq.all():
                JI, lL, lU = lev.J[~eq], lev.lower[~eq], lev.upper[~eq]
                s = JI.shape[0]
            P = np.zeros((n + s, n + s))
            P[:n, :n] = 2.0 * (JE.T @ JE)
            P[np.arange(n), np.arange(n)] += 2.0 * self.eps
            P[np.arange(n, n + s), np.arange(n, n + s)] = 2.0
            q = np.zeros(n + s)
            q[:n] = -2.0 * (JE.T @ bE)
            x = self._qp(P, q, frozen, JI, lL, lU)
            if x is None or not np.all(np.isfinite(x)):
                self.failures += 1
                return self._last
            zeta = x[:n]
            frozen.freeze(lev, zeta, self.tol)
        x = self._qp(2.0 * np.eye(n), np.zeros(n), frozen, None, None, None)
        if x is None or not np.all(np.isfinite(x)):
            self.failures += 1
            return self._last
        self._last = x[:n]
        return self._last


# ---------------------------------------------------------------------- the same cascade as one CasADi function
class CasadiCascade:
    """The textbook HWBC cascade as one CasADi ``Function`` of the levels' data, per stack structure.

    The structure (row count and equality mask of every level) selects a function built on first use:
    an MX graph chaining one ``casadi.conic`` (``plugin``) per level and the final minimum-norm QP, with
    the same QPs as :class:`QpsolversCascade` (two-sided rows natively). ``solve(levels) -> zeta`` packs
    the levels' J and bounds into one vector and calls it. ``build_count`` counts functions built;
    ``recoveries`` counts calls that failed hot and were solved again on a freshly built function (its
    build time included in the call's time).
    """

    def __init__(self, n: int, bounds: tuple[np.ndarray, np.ndarray] | None, plugin: str = "qpoases", *,
                 regularization: float = 1e-8, tol: float = 1e-7) -> None:
        import casadi

        if not casadi.has_conic(plugin):
            raise ValueError(f"CasADi has no conic plugin {plugin!r}")
        self._ca = casadi
        self.n, self.plugin = int(n), plugin
        big = np.inf
        self.lb = np.full(self.n, -big) if bounds is None else np.asarray(bounds[0], float)
        self.ub = np.full(self.n, big) if bounds is None else np.asarray(bounds[1], float)
        self.eps, self.tol = float(regularization), float(tol)
        self._fns: dict[tuple, Any] = {}
        self.build_count = 0
        self.recoveries = 0
        self.failures = 0
        self._last = np.zeros(self.n)

    def _options(self) -> dict[str, Any]:
        opts: dict[str, Any] = {"error_on_fail": False}
        if self.plugin == "qpoases":
            opts["printLevel"] = "none"
        return opts

    def _build(self, structure: tuple[tuple[bool, ...], ...]) -> Any:
        ca = self._ca
        n = self.n
        sizes = [len(eq) for eq in structure]
        p = ca.MX.sym("p", sum(m * n + 2 * m for m in sizes))
        frozen_J: list[Any] = []   # rows above as MX blocks, with their bounds
        frozen_lo: list[Any] = []
        frozen_hi: list[Any] = []
        off = 0
        zeta = None
        for eq in structure:
            m = len(eq)
            J = ca.reshape(p[off : off + m * n], n, m).T  # row-major J packed
            off += m * n
            lo = p[off : off + m]
            off += m
            hi = p[off : off + m]
            off += m
            ie = [i for i in range(m) if eq[i]]
            ii = [i for i in range(m) if not eq[i]]
            s = len(ii)
            nx = n + s
            H = ca.MX.zeros(nx, nx)
            g = ca.MX.zeros(nx, 1)
            if ie:
                JE = J[ie, :]
                H[:n, :n] = 2.0 * ca.mtimes(JE.T, JE)
                g[:n] = -2.0 * ca.mtimes(JE.T, lo[ie])
            H[:n, :n] = H[:n, :n] + 2.0 * self.eps * ca.DM.eye(n)
            if s:
                H[n:, n:] = 2.0 * ca.DM.eye(s)
            blocks, lba, uba = [], [], []
            for Jf, lf, hf in zip(frozen_J, frozen_lo, frozen_hi, strict=True):
                blocks.append(ca.horzcat(Jf, ca.MX.zeros(Jf.shape[0], s)) if s else Jf)
                lba.append(lf)
                uba.append(hf)
            if s:
                JI = J[ii, :]
                blocks.append(ca.horzcat(JI, -ca.DM.eye(s)))
                lba.append(lo[ii])
                uba.append(hi[ii])
            x = self._conic(H, g, blocks, lba, uba, nx, s)
            zeta = x[:n]
            if ie:
                JE = J[ie, :]
                v = ca.mtimes(JE, zeta)
                frozen_J.append(JE)
                frozen_lo.append(v)
                frozen_hi.append(v)
            if s:
                JI = J[ii, :]
                v = ca.mtimes(JI, zeta)
                w = v - ca.fmin(ca.fmax(v, lo[ii]), hi[ii])
                frozen_J.append(JI)
                frozen_lo.append(lo[ii] + w - self.tol)
                frozen_hi.append(hi[ii] + w + self.tol)
        H = 2.0 * ca.DM.eye(n)
        g = ca.MX.zeros(n, 1)
        x = self._conic(H, g, list(frozen_J), frozen_lo, frozen_hi, n, 0)
        self.build_count += 1
        return ca.Function("cascade", [p], [x[:n]])

    def _conic(self, H: Any, g: Any, blocks: list[Any], lba: list[Any], uba: list[Any], nx: int, s: int) -> Any:
        ca = self._ca
        lbx = np.concatenate((self.lb, np.full(s, -np.inf)))
        ubx = np.concatenate((self.ub, np.full(s, np.inf)))
        if blocks:
            A = ca.vertcat(*blocks)
            la, ua = ca.vertcat(*lba), ca.vertcat(*uba)
        else:
            A = ca.MX.zeros(0, nx)
            la = ua = ca.MX.zeros(0, 1)
        sp = {"h": ca.Sparsity.dense(nx, nx), "a": ca.Sparsity.dense(A.shape[0], nx)}
        solver = ca.conic(f"level{len(self._fns)}_{nx}_{A.shape[0]}", self.plugin, sp, self._options())
        r = solver(h=H, g=g, a=A, lba=la, uba=ua, lbx=ca.DM(lbx), ubx=ca.DM(ubx))
        return r["x"]

    def solve(self, levels: Sequence[Level]) -> np.ndarray:
        """The cascade's zeta (n,); a non-finite answer counts in ``failures`` and returns the previous one."""
        structure = tuple(tuple(bool(e) for e in lev.equality_rows) for lev in levels)
        fn = self._fns.get(structure)
        parts = []
        for lev in levels:
            parts += [lev.J.ravel(), lev.lower, lev.upper]
        p = np.concatenate(parts)
        if fn is None:
            with _quiet_stdout():
                fn = self._fns[structure] = self._build(structure)
        try:
            z = np.asarray(fn(p)).ravel()
        except RuntimeError:
            # qpOASES's hot start (homotopy from the previous QP) can stop on "QP is infeasible" when the
            # data moved: recover on a freshly built (cold) function, which becomes the one hot-started next.
            self.recoveries += 1
            try:
                with _quiet_stdout():
                    fn = self._fns[structure] = self._build(structure)
                    z = np.asarray(fn(p)).ravel()
            except RuntimeError:
                self.failures += 1
                return self._last
        if not np.all(np.isfinite(z)):
            self.failures += 1
            return self._last
        self._last = z
        return z


# ---------------------------------------------------------------------- DAQP's hierarchical mode
class DaqpHierarchy:
    """The strict cascade in DAQP's hierarchical mode: one ``daqp.solve`` with break points.

    The variable bounds are the first level, of hard rows (``sense`` 0); every task row is soft (8), so
    DAQP minimises each level's violation in priority order. Infinite bounds are passed as +-1e30.

    ``primal_tol`` defaults to 1e-10, as accurate as our cascade: DAQP's own default (1e-6) left level
    residuals up to ~5e-6 on stacks whose levels can all be met exactly, at about the same speed.
    """

    BIG = 1e30

    def __init__(self, n: int, bounds: tuple[np.ndarray, np.ndarray] | None, primal_tol: float = 1e-10) -> None:
        import daqp

        self._solve = daqp.solve
        self.primal_tol = float(primal_tol)
        self.n = int(n)
        self.bounds = bounds
        self.failures = 0
        self._last = np.zeros(self.n)
        self._cache: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}

    def solve(self, levels: Sequence[Level]) -> np.ndarray:
        """DAQP's zeta (n,); on exitflag < 0 the previous answer, counted in ``failures``."""
        n = self.n
        Js = [lev.J for lev in levels]
        los = [lev.lower for lev in levels]
        his = [lev.upper for lev in levels]
        sizes = tuple(lev.rows for lev in levels)
        if self.bounds is not None:
            Js.insert(0, np.eye(n))
            los.insert(0, np.asarray(self.bounds[0], float))
            his.insert(0, np.asarray(self.bounds[1], float))
            sizes = (n, *sizes)
        cached = self._cache.get(sizes)
        if cached is None:
            bp = np.cumsum(sizes).astype(np.int32)
            sense = np.full(int(bp[-1]), 8, dtype=np.int32)
            if self.bounds is not None:
                sense[:n] = 0
            cached = self._cache[sizes] = (bp, sense)
        bp, sense = cached
        A = np.vstack(Js)
        lo = np.clip(np.concatenate(los), -self.BIG, self.BIG)
        hi = np.clip(np.concatenate(his), -self.BIG, self.BIG)
        x, _, flag, _ = self._solve(None, None, A, hi, lo, sense.copy(), bp, primal_tol=self.primal_tol)
        if flag < 0 or not np.all(np.isfinite(x)):
            self.failures += 1
            return self._last
        self._last = np.asarray(x, float)
        return self._last


# ---------------------------------------------------------------------- Pink
class PinkIK:
    """Pink's ``solve_ik`` on the UVMS's Pinocchio model, with Pink's own tasks standing for the paper's.

    Equivalent tasks (OWBC's weights ``w`` become Pink costs ``sqrt(w)``, our gains ``lambda`` become
    Pink's ``gain = lambda dt`` so that ``J v = -lambda e`` as in our reference law):

    - ``L_q`` (E's orientation, 3 rows): ``FrameTask(ee_frame)`` with orientation cost only;
    - ``L_pn`` + ``L_ps`` (the three image moments, which fix the camera's position relative to the
      target): ``FrameTask(tool_frame)`` with position cost only (3 rows);
    - ``L_pr`` (vehicle roll and pitch, 2 rows): ``FrameTask(root body)`` with orientation cost on roll and
      pitch and none on yaw (its target keeps the current yaw);
    - hard velocity bounds: ``VelocityLimit`` with the same bounds (over the whole tangent space).

    Pink has no inequality task, so ``L_c`` (field of view, 8 two-sided rows) has no counterpart: Pink's QP
    is smaller than OWBC's. ``step(q, tool_target) -> v`` (nv,) body-frame velocity, as our zeta.
    """

    def __init__(self, robot: Any, *, weights: dict[str, float], gains: dict[str, float], ee_quaternion: Any,
                 dt: float = 0.01, solver: str = "daqp") -> None:
        import pink
        import pinocchio as pin
        from pink.limits import VelocityLimit
        from pink.tasks import FrameTask

        self._pin, self._pink = pin, pink
        self.model = robot.model.copy()
        self.data = self.model.createData()
        self.dt, self.solver = float(dt), solver
        names = [f.name for f in self.model.frames if f.parentJoint == 1]
        base = "base_link" if "base_link" in names else names[0]
        self.base_frame = base
        self.ee_task = FrameTask(robot.ee_frame, position_cost=0.0, orientation_cost=np.sqrt(weights["L_q"]),
                                 gain=gains["L_q"] * dt)
        w_pos = np.sqrt(max(weights["L_pn"], weights["L_ps"]))
        self.tool_task = FrameTask(robot.tool_frame, position_cost=w_pos, orientation_cost=0.0,
                                   gain=gains["L_ps"] * dt)
        w_att = np.sqrt(weights["L_pr"])
        self.base_task = FrameTask(base, position_cost=0.0, orientation_cost=[w_att, w_att, 0.0],
                                   gain=gains["L_pr"] * dt)
        w, x, y, z = (float(c) for c in ee_quaternion)
        self._R_ee = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        self.tasks = [self.ee_task, self.tool_task, self.base_task]
        self.limits = [VelocityLimit(self.model, velocity_limit=np.asarray(robot.bounds.velocity_upper, float))]
        q0 = pin.neutral(self.model)
        self.configuration = pink.Configuration(self.model, self.data, q0, copy_data=False)
        self.failures = 0
        self._last = np.zeros(self.model.nv)

    def step(self, q: np.ndarray, tool_target_I: np.ndarray) -> np.ndarray:
        """Pink's velocity (nv,) at ``q`` toward the tool-tip target [m] in I, E's reference attitude and a
        level vehicle."""
        pin = self._pin
        conf = self.configuration
        conf.update(q)
        self.ee_task.set_target(pin.SE3(self._R_ee, np.zeros(3)))
        self.tool_task.set_target(pin.SE3(np.eye(3), np.asarray(tool_target_I, float)))
        yaw = float(np.arctan2(2.0 * (q[6] * q[5] + q[3] * q[4]), 1.0 - 2.0 * (q[4] ** 2 + q[5] ** 2)))
        c, s = np.cos(yaw), np.sin(yaw)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.base_task.set_target(pin.SE3(Rz, np.asarray(q[:3], float)))
        try:
            v = self._pink.solve_ik(conf, self.tasks, self.dt, solver=self.solver, limits=self.limits,
                                    safety_break=False)
        except Exception:  # NoSolutionFound or a back-end error: count and hold
            self.failures += 1
            return self._last
        self._last = v
        return v
