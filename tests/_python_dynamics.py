"""Test oracle: the UVMS dynamics in Python, the formulation the compiled dynamics (uvms_wbc._sim.Dynamics, which
:meth:`uvms_wbc.model.robot.UVMS.dynamics` now calls) replaced. Kept only to check the compiled one against.

``M`` and ``n`` are Pinocchio's rigid-body ``crba`` and ``nonLinearEffects`` (Python bindings), minus the
generalized gravity of the displaced-water model (buoyancy), plus, per hydrodynamic element ``e`` (its body
Jacobian ``J_e``, twist ``nu_e = J_e v`` and acceleration ``a0_e`` at zero joint acceleration, all in the element
frame), ``J_e^T M_A J_e`` on ``M`` and ``J_e^T (M_A a0_e + nu_e x* (M_A nu_e) + (D_l + D_q |nu_e|) nu_e)`` on
``n``; the viscous joint friction last. Vectorised over the elements with numpy.

What it is checked against: it is what the compiled dynamics are compared with, to rounding, on random
states of several robots (M and n in tests/test_compiled_plant.py, the forward dynamics in
tests/test_model_dynamics.py) and, inside the Python plant and velocity-controller oracles, along trajectories.
The physics references (Fossen's added-mass Coriolis matrix, a rigid body's own dynamics, the damping law, the
energy balance, finite differences of the potential) check the compiled dynamics directly, through the public
API.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from uvms_wbc.model import hydrodynamics as hydro
from uvms_wbc.model.robot import UVMS

# --- vectorised spatial algebra over stacks of 6-vectors [linear; angular] ---------------------------------

# ``nu x*`` as a 6x6 matrix: entry (row, col) = sign * nu[component]. With nu = [v; w]:
# [[S(w), 0], [S(v), S(w)]], S(a) b = a x b.
_CRF_ROWS, _CRF_COLS, _CRF_COMP, _CRF_SIGN = (np.array(x) for x in zip(*[
    (r0 + i, c0 + j, off + k, sgn)
    for r0, c0, off in ((0, 0, 3), (3, 3, 3), (3, 0, 0))
    for (i, j, k, sgn) in ((0, 1, 2, -1.0), (0, 2, 1, 1.0), (1, 0, 2, 1.0),
                           (1, 2, 0, -1.0), (2, 0, 1, -1.0), (2, 1, 0, 1.0))
], strict=True))


def cross_force_matrix(nu: np.ndarray) -> np.ndarray:
    """(ne, 6, 6) matrices of ``nu x*`` (spatial cross product for forces) for a stack of twists."""
    out = np.zeros((nu.shape[0], 6, 6))
    out[:, _CRF_ROWS, _CRF_COLS] = nu[:, _CRF_COMP] * _CRF_SIGN
    return out


def added_mass_bias(added_mass: np.ndarray, nu: np.ndarray, a0: np.ndarray) -> np.ndarray:
    """``M_A a0 + nu x* (M_A nu)`` for each element: (ne, 6) wrenches the body must supply [N, N m]."""
    momentum = np.matmul(added_mass, nu[..., None])
    return np.matmul(added_mass, a0[..., None])[..., 0] + np.matmul(cross_force_matrix(nu), momentum)[..., 0]


def damping_wrench(linear: np.ndarray, quadratic: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """``(D_l + D_q |nu|) nu``: (ne, 6) resisting wrenches, so ``nu . w >= 0`` always."""
    return (linear + quadratic * np.abs(nu)) * nu


@dataclass(frozen=True)
class _Bookkeeping:
    """What the vectorised sums need of one robot, computed once."""

    joints: list[int]              # joints that carry elements, ascending
    slot: np.ndarray               # element -> index in joints
    action: np.ndarray             # (ne, 6, 6) joint-frame twist -> element-frame twist
    water: pin.Model               # the displaced water (buoyancy = minus its gravity)
    water_data: pin.Data
    lower: tuple[np.ndarray, np.ndarray]   # strictly lower triangle of (nv, nv)


_BOOKS: weakref.WeakKeyDictionary[UVMS, _Bookkeeping] = weakref.WeakKeyDictionary()


def _books(robot: UVMS) -> _Bookkeeping:
    if robot not in _BOOKS:
        el = robot.hydro
        joints = sorted(set(int(j) for j in el.joint))
        water = hydro.displaced_water_model(robot.model, el, robot.params.water_density)
        _BOOKS[robot] = _Bookkeeping(joints, np.array([joints.index(int(j)) for j in el.joint], dtype=int),
                                     el.action_stack(), water, water.createData(), np.tril_indices(robot.nv, -1))
    return _BOOKS[robot]


def python_dynamics(robot: UVMS, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unchecked ``(M (nv, nv), n (nv,))`` of ``robot`` at ``(q, v)``, as ``UVMS._dynamics`` computed them.
    Leaves ``robot.data`` with the joint placements and Jacobians at ``q``, so ``robot.frame_state`` can
    follow."""
    b = _books(robot)
    model, data, el, nv = robot.model, robot.data, robot.hydro, robot.nv
    pin.forwardKinematics(model, data, q, v, np.zeros(nv))
    acc = data.a
    a0_j = np.array([acc[j].vector for j in b.joints])
    M = pin.crba(model, data, q)
    M[b.lower] = M.T[b.lower]                                       # crba fills the upper triangle
    n = pin.nonLinearEffects(model, data, q, v) - pin.computeGeneralizedGravity(b.water, b.water_data, q)
    pin.computeJointJacobians(model, data, q)
    J_j = np.array([pin.getJointJacobian(model, data, j, pin.LOCAL) for j in b.joints])
    J_e = np.matmul(b.action, J_j[b.slot])                          # (ne, 6, nv) element body Jacobians
    nu = np.matmul(J_e, v)                                          # (ne, 6) element twists
    a0 = np.matmul(b.action, a0_j[b.slot][..., None])[..., 0]
    w = added_mass_bias(el.added_mass, nu, a0)
    if robot.damping_enabled:
        w += damping_wrench(el.linear_damping, el.quadratic_damping, nu)
    J_flat = J_e.reshape(-1, nv)
    M += J_flat.T @ np.matmul(el.added_mass, J_e).reshape(-1, nv)
    n += J_flat.T @ w.reshape(-1)
    if robot.friction_enabled:
        n[6:] += robot.joint_friction * v[6:]
    return M, n


def python_forward_dynamics(robot: UVMS, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                            f_ee: np.ndarray | None = None) -> np.ndarray:
    """``zeta_dot`` (nv,) from ``M zeta_dot + n = tau + J_m^I^T f_ee`` with :func:`python_dynamics`, E's
    LOCAL_WORLD_ALIGNED Jacobian read from the kinematics it leaves (the former ``UVMS.forward_dynamics``)."""
    M, n = python_dynamics(robot, q, v)
    rhs = np.asarray(tau, float) - n
    if f_ee is not None:
        rhs += robot.frame_state(robot.ee_frame_id)[1].T @ np.asarray(f_ee, float)
    return np.linalg.solve(M, rhs)

