"""The compiled camera observation (:class:`uvms_wbc._sim.CameraObserver`, behind :meth:`Scene.extend`)
against the numpy code it replaced (tests/_python_observation.py): the same features, image points and
Jacobians to 1e-12 where the target is seen, and the same named refusal where it is not."""

from __future__ import annotations

import re

import numpy as np
import pytest
from _python_observation import python_extend

from uvms_wbc import _sim
from uvms_wbc.observation import KinematicObserver
from uvms_wbc.scene import Scene
from uvms_wbc.sim.scenario import load_scenario
from uvms_wbc.sim.simulator import Simulation
from uvms_wbc.vision import DegenerateTargetError, TargetNotVisibleError, normalized_moments
from uvms_wbc.vision.moments import MIN_AREA
from uvms_wbc.vision.reprojection import MIN_RAY_Z


@pytest.fixture(scope="module")
def scene(robot):
    return Scene.default(robot)


def _agree(a, b) -> None:
    for name in ("s", "image_xy", "J_sa", "J_image", "J_tool_n"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12, err_msg=name)
        assert x.flags.c_contiguous, name
    np.testing.assert_allclose(a.T_I_C.homogeneous, b.T_I_C.homogeneous, rtol=0, atol=1e-12)
    assert a.force == b.force


def _outcome(fn):
    try:
        return fn(), None
    except TargetNotVisibleError as exc:       # DegenerateTargetError included
        return None, exc


def test_seen_and_refused_states_alike_from_near_the_start_to_far_away(scene):
    """Random states, from small moves off the start to large ones where the target leaves the image, falls
    behind the camera or the camera passes the target plane: each gives the numpy code's answer or its error."""
    rng = np.random.default_rng(7)
    robot = scene.robot
    observer = KinematicObserver(robot)
    q0 = scene.initial_configuration()
    seen, refused = 0, set()
    for k in range(400):
        spread = (0.02, 0.2, 0.6, 2.0)[k % 4]
        q = robot.integrate(q0, spread * rng.normal(size=robot.nv), 1.0)
        base = observer.observe(q, rng.normal(size=robot.nv))
        got, error = _outcome(lambda base=base: scene.extend(base, force=2.5))
        want, want_error = _outcome(lambda base=base: python_extend(scene, base, force=2.5))
        if want_error is not None:
            assert error is not None and type(error) is type(want_error) and str(error) == str(want_error), k
            assert (error.behind, error.outside) == (want_error.behind, want_error.outside), k
            refused.add(str(want_error).split(":")[0][:40])
            continue
        assert error is None, (k, error)
        _agree(got, want)
        seen += 1
    assert seen >= 100 and len(refused) >= 2, (seen, refused)


def test_a_closed_loop_run_observes_as_the_numpy_code_would(scene):
    """The states of a short Sec. 5.2 run (contact, the circle): the observation at each, both ways."""
    sim = Simulation(load_scenario("moving-contact"), controller="cwbc", duration=1.0)
    run = sim.run()
    for q, v, f in zip(run.arrays["q"][::7], run.arrays["v"][::7], run.arrays["force_measured"][::7], strict=True):
        base = sim.components.observer.observe(q, v)
        _agree(sim.scene.extend(base, float(f)), python_extend(sim.scene, base, float(f)))


def test_a_replaced_target_is_observed_with_its_own_points(scene):
    q = scene.initial_configuration()
    base = KinematicObserver(scene.robot).observe(q, np.zeros(scene.robot.nv))
    kept = scene.target
    try:
        scene.target = scene.setup.make_target(kept.centroid_I + 0.01 * kept.R_I_A[:, 0])
        _agree(scene.extend(base, 0.0), python_extend(scene, base, 0.0))
    finally:
        scene.target = kept
    _agree(scene.extend(base, 0.0), python_extend(scene, base, 0.0))


def test_the_refusals_are_worded_by_the_compiled_observer(scene):
    """The status table and the messages come from _sim: coinciding points (a target shrunk to one point) are a
    DegenerateTargetError naming a, as normalized_moments words it; the far side of the plane names the distance."""
    assert [_sim.camera_status_text(k) for k in range(5)][1:] == [
        "the camera is on the far side of the target plane",
        "a point is behind the camera or outside the field of view",
        "a point does not reproject in front of the virtual camera", "the image points coincide"]
    assert _sim.camera_status_text(_sim.CAMERA_POINTS_COINCIDE) == "the image points coincide"
    assert _sim.camera_status_text(9) == ""
    t, cam = scene.target, scene.camera
    one_point = np.repeat(t.centroid_I[None, :], len(t.points_I), axis=0)
    core = _sim.CameraObserver(scene._R_E_C, scene._l_c_E, scene._Jc, one_point, t.normal_I, t.centroid_I, t.R_I_A,
                               np.array(cam.normalized_bounds), cam.z_min, MIN_RAY_Z, MIN_AREA)
    T_I_E = scene.robot.ee_placement(scene.initial_configuration())
    J = np.zeros((6, scene.robot.nv))
    status, message, behind, outside = core.observe(T_I_E.rotation, T_I_E.translation, J, 1.0, 1.0, False,
                                                    np.zeros(2))
    assert status == _sim.CAMERA_POINTS_COINCIDE and (behind, outside) == ([], [])
    with pytest.raises(DegenerateTargetError, match=re.escape(message)):
        normalized_moments(np.zeros((len(t.points_I), 2)), 1.0, 1.0)
    far = T_I_E.translation + 5.0 * t.normal_I            # 5 m beyond the wall, along its normal
    status, message, _, _ = core.observe(T_I_E.rotation, far, J, 1.0, 1.0, False, np.zeros(2))
    depth = float(t.normal_I @ (t.centroid_I - far - T_I_E.rotation @ scene._l_c_E))     # C's distance, not E's
    assert status == 1 and message == (f"the camera is on the far side of the target plane (distance {depth:.4g} m "
                                       "along the normal)")


def test_observe_reads_any_layout_alike_and_names_bad_arguments(scene):
    """The camera call reads its arrays through their strides: a row-major, a column-major, a read-only view and
    a list give the same bytes; a wrong shape, a non-number or None is a ShapeError naming the argument."""
    from uvms_wbc.exceptions import NonFiniteError, ShapeError

    robot = scene.robot
    observer = KinematicObserver(robot)
    base = observer.observe(scene.initial_configuration(), np.zeros(robot.nv))
    ee = robot.ee_frame_id
    core = scene._camera_core()
    R, p, J = base.rotation(ee), base.position(ee), base.J_m_E
    want = core.observe(np.array(R), np.array(p), np.array(J), 0.3, 0.3, True, np.array([0.01, -0.02]))
    assert want[0] == 0
    for args in ((np.asfortranarray(R), p, np.asfortranarray(J)), (R, p, J), (R.tolist(), p.tolist(), J.tolist()),
                 (R.T.copy().T, p[::1], J[:, ::1])):
        got = core.observe(*args, 0.3, 0.3, True, [0.01, -0.02])
        assert got[0] == 0 and got[1] == want[1] and got[2] == want[2]
    for bad, name in (((R[:2], p, J), "R_I_E"), ((R, p[:2], J), "p_I_E"), ((R, p, J[:5]), "J_m_E"),
                      ((R, p, "J"), "J_m_E"), ((None, p, J), "R_I_E"), ((R, p, J[:, :0]), "J_m_E")):
        with pytest.raises(ShapeError, match=name):
            core.observe(*bad, 0.3, 0.3, False, np.zeros(2))
    with pytest.raises(ShapeError, match="offset"):
        core.observe(R, p, J, 0.3, 0.3, True, np.zeros(3))
    with pytest.raises(NonFiniteError, match="J_m_E"):
        core.observe(R, p, np.full_like(J, np.nan), 0.3, 0.3, False, np.zeros(2))
