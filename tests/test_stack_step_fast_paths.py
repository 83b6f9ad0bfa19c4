"""The stack step's fast paths against the general, checked paths they stand for: the same values, the same
refusals (each with its named error), and work done once where it was done twice."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.control.whole_body import WholeBodyController
from uvms_wbc.exceptions import FrameNotFoundError, NonFiniteError, QuaternionNormError, ShapeError
from uvms_wbc.observation import KinematicObserver
from uvms_wbc.scene import Scene
from uvms_wbc.sim.components import load_robot
from uvms_wbc.sim.references import References
from uvms_wbc.sim.run_record import level_statuses
from uvms_wbc.sim.scenario import load_scenario
from uvms_wbc.small_arrays import norm
from uvms_wbc.solvers import BoundsOrderError, HierarchicalSolver, Level
from uvms_wbc.tasks import NormalMomentTask, PostureTask, TangentialMomentsTask
from uvms_wbc.tasks.task import Reference, task_level
from uvms_wbc.vision import feature_jacobian, features, image_jacobian, image_points


@pytest.fixture(scope="module")
def scene(robot):
    return Scene.default(robot)


# ---------------------------------------------------------------- the observation in one pass
@pytest.mark.parametrize("seed", range(4))
def test_the_one_pass_observation_equals_the_separate_vision_calls(scene, seed):
    rng = np.random.default_rng(seed)                 # a state near the start, where the target is seen
    q = scene.robot.integrate(scene.initial_configuration(), rng.normal(size=12), 0.03)
    v = rng.normal(size=12)
    obs = scene.observe(q, v, force=3.0)
    T_I_C = scene.camera_pose(q)
    J_E = scene.robot.ee_jacobian_local(q)
    np.testing.assert_allclose(obs.T_I_C.homogeneous, T_I_C.homogeneous, rtol=0, atol=1e-15)
    np.testing.assert_allclose(obs.s, features(T_I_C, scene.target, scene.camera, scene.a_star, scene.z_star,
                                               scene.offset), rtol=0, atol=1e-15)
    np.testing.assert_allclose(obs.image_xy, image_points(T_I_C, scene.target, scene.camera), rtol=0, atol=1e-15)
    np.testing.assert_allclose(obs.J_sa, feature_jacobian(T_I_C, scene.target, J_E, scene.mount), rtol=0, atol=1e-14)
    np.testing.assert_allclose(obs.J_image, image_jacobian(T_I_C, scene.target, scene.camera, J_E, scene.mount),
                               rtol=0, atol=1e-13)


def test_a_replaced_offset_is_used_by_the_next_observation(scene):
    q = scene.initial_configuration()
    v = np.zeros(12)
    before = scene.observe(q, v, force=0.0).s
    kept = scene.offset
    try:
        scene.offset = np.asarray(kept) + np.array([0.1, -0.2])
        after = scene.observe(q, v, force=0.0).s
    finally:
        scene.offset = kept
    np.testing.assert_allclose(after - before, [0.1, -0.2, 0.0], atol=1e-14)


def test_observation_still_refuses_a_bad_state(robot):
    obs = KinematicObserver(robot)
    q, v = robot.neutral(), np.zeros(robot.nv)
    bad_q = q.copy()
    bad_q[0] = np.nan
    with pytest.raises(NonFiniteError, match="q holds NaN at index 0"):
        obs.observe(bad_q, v)
    bad_q = q.copy()
    bad_q[6] = 0.9
    with pytest.raises(QuaternionNormError, match=r"norm 0\.9,"):
        obs.observe(bad_q, v)
    with pytest.raises(ShapeError, match="v must have shape"):
        obs.observe(q, np.zeros(robot.nv + 1))
    with pytest.raises(NonFiniteError, match="v holds Inf at index 3"):
        obs.observe(q, np.array([0, 0, 0, np.inf] + [0] * (robot.nv - 4), float))


def test_configuration_checks_accept_other_array_types_as_before(robot):
    q = robot.neutral()
    assert robot.check_configuration(q) is q                        # a float64 vector is returned as it is
    for other in (q.tolist(), q.astype(np.float32), q.astype(np.float64)[None, :][0]):
        out = robot.check_configuration(other)
        assert out.dtype == np.float64 and out.shape == (robot.nq,)
        np.testing.assert_allclose(out, q, atol=1e-7)
    huge = np.full(robot.nv, 1e308)                                 # finite, but its sum overflows
    with np.errstate(over="ignore"):
        assert robot.check_velocity(huge) is huge


# ---------------------------------------------------------------- levels
_J = np.arange(12.0).reshape(3, 4) / 7.0
_B = np.array([0.5, -1.0, 2.0])

_CASES = {
    "equality": (_J, _B, _B),
    "inequality": (_J, _B - 1.0, _B + 1.0),
    "equal bounds, two arrays": (_J, _B, _B.copy()),
    "one-sided": (_J, np.full(3, -np.inf), _B),
    "NaN in J": (np.where(_J > 1.0, np.nan, _J), _B, _B),
    "Inf in J": (np.where(_J > 1.0, np.inf, _J), _B - 1.0, _B + 1.0),
    "NaN bound (equality)": (_J, np.array([0.0, np.nan, 1.0]), None),
    "NaN lower": (_J, np.array([0.0, np.nan, 1.0]), _B + 5.0),
    "+inf target": (_J, np.array([0.0, np.inf, 1.0]), None),
    "lower > upper": (_J, _B + 1.0, _B),
    "overflowing sum": (np.full((3, 4), 1e308), _B, _B),
    "wrong bound length": (_J, np.zeros(2), np.zeros(2)),
    "1-D J": (_B, _B, _B),
    "float32": (_J.astype(np.float32), _B.astype(np.float32), _B.astype(np.float32) + 1),
    "lists": (_J.tolist(), _B.tolist(), (_B + 1.0).tolist()),
    "no rows": (np.zeros((0, 4)), np.zeros(0), np.zeros(0)),
}


@pytest.mark.parametrize("case", list(_CASES))
def test_a_task_level_is_what_level_makes_or_the_same_refusal(case):
    with np.errstate(over="ignore"):        # (the "overflowing sum" case)
        _same_level_or_refusal(*_CASES[case])


def _same_level_or_refusal(J, lower, upper):
    upper = lower if upper is None else upper
    try:
        want = Level(J, lower, upper, "L")
    except (ShapeError, NonFiniteError, BoundsOrderError) as exc:
        with pytest.raises(type(exc)):
            task_level(J, lower, upper, "L")
        return
    got = task_level(J, lower, upper, "L")
    for name in ("J", "lower", "upper", "equality_rows"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        assert getattr(got, name).dtype == getattr(want, name).dtype
    assert got.is_equality == want.is_equality and got.name == "L"
    assert not (got.J.flags.writeable or got.lower.flags.writeable or got.upper.flags.writeable)
    if isinstance(J, np.ndarray) and J.size:                      # a copy: the caller's array may change
        kept = got.J.copy()
        J_before = J.copy()
        J += 1.0
        np.testing.assert_array_equal(got.J, kept)
        J[...] = J_before


# ---------------------------------------------------------------- references and errors
def test_a_time_varying_reference_is_evaluated_once_per_time_and_cannot_be_changed():
    calls = []

    def value(t):
        calls.append(t)
        return [t, 2.0 * t]

    ref = Reference(value, 2, "r")
    a = ref(1.5)
    b = ref(1.5)
    assert b is a and calls == [1.5] and a.dtype == np.float64
    np.testing.assert_array_equal(a, [1.5, 3.0])
    with pytest.raises(ValueError):
        a[0] = 0.0
    np.testing.assert_array_equal(ref(2.0), [2.0, 4.0])
    assert calls == [1.5, 2.0]


def test_a_reference_function_keeps_its_named_errors():
    with pytest.raises(NonFiniteError, match=r"r\(0.5\) holds NaN"):
        Reference(lambda t: np.array([np.nan, 0.0]), 2, "r")(0.5)
    with pytest.raises(ShapeError, match=r"r\(1\) must have shape \(2,\)"):
        Reference(lambda t: np.zeros(3), 2, "r")(1.0)


class _Counting(PostureTask):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.computed = 0

    def compute_error(self, obs, t):
        self.computed += 1
        return super().compute_error(obs, t)


def test_a_task_computes_its_error_once_per_observation_and_time(robot):
    task = _Counting(np.zeros(robot.n_joints), n_joints=robot.n_joints)
    observer = KinematicObserver(robot)
    obs = observer.observe(robot.neutral(), np.zeros(robot.nv))
    level = task.level(obs, 0.0)
    np.testing.assert_array_equal(task.error(obs, 0.0), task.compute_error(obs, 0.0))
    assert task.computed == 2                         # the level's and the explicit compute_error above
    np.testing.assert_array_equal(level.lower, task.gain * task.error(obs, 0.0))
    task.error(obs, 0.1)
    task.error(observer.observe(robot.neutral(), np.zeros(robot.nv)), 0.1)
    assert task.computed == 4                         # a new time, a new observation


# ---------------------------------------------------------------- the whole-body step
class _Refusing(PostureTask):
    built = 0

    def level(self, obs, t):
        type(self).built += 1
        raise RuntimeError("this task's level was built")


def test_a_step_builds_only_the_levels_its_stack_reads(robot):
    observer = KinematicObserver(robot)
    obs = observer.observe(robot.neutral(), np.zeros(robot.nv))
    posture = PostureTask(np.full(robot.n_joints, 0.1), n_joints=robot.n_joints, name="posture")
    idle = _Refusing(np.zeros(robot.n_joints), n_joints=robot.n_joints, name="idle")
    for mode in ("hwbc", "cwbc", "owbc"):
        _Refusing.built = 0
        wbc = WholeBodyController([posture, idle], ["posture"], mode, n=robot.nv,
                                  weights={"posture": 1.0, "idle": 1.0})
        out = wbc.step(0.0, obs)
        assert _Refusing.built == 0
        np.testing.assert_allclose(out.zeta[6:], 0.1 * np.ones(robot.n_joints), atol=1e-6)   # (OWBC: damped)
        assert set(out.levels) == {"posture", "idle"} and len(out.levels) == 2 and "idle" in out.levels
        assert out.levels["posture"] is out.levels["posture"]         # built once, then kept
        with pytest.raises(RuntimeError, match="was built"):
            out.levels["idle"]
        with pytest.raises(KeyError):
            out.levels["unknown"]
        assert out.levels.get("unknown") is None


# ---------------------------------------------------------------- the record
def test_level_statuses_are_those_of_the_per_level_reports():
    rng = np.random.default_rng(0)
    levels = [Level.equality(rng.normal(size=(2, 5)), rng.normal(size=2), "a"),
              Level(rng.normal(size=(3, 5)), -np.ones(3), np.ones(3), "b"),
              Level.equality(rng.normal(size=(4, 5)), rng.normal(size=4), "c")]
    d = HierarchicalSolver(5).solve(levels).diagnostics
    assert level_statuses(d) == {r.name: r.status for r in d.levels}
    assert d.statuses == tuple(r.status for r in d.levels)
    assert level_statuses(None) == {}

    class Reports:                                    # diagnostics of another kind: read from their reports
        levels = d.levels

    assert level_statuses(Reports()) == {r.name: r.status for r in d.levels}


def test_norm_is_numpys_to_the_last_bit():
    rng = np.random.default_rng(2)
    for n in (0, 1, 2, 3, 4, 7, 12, 40):
        for scale in (1e-200, 1e-8, 1.0, 1e8, 1e150):
            x = rng.normal(size=n) * scale
            assert norm(x) == float(np.linalg.norm(x))
            assert norm(x[::2]) == float(np.linalg.norm(x[::2]))     # strided: numpy's own path
    m = rng.normal(size=(3, 3))
    assert norm(m) == float(np.linalg.norm(m))


def test_the_tangential_task_reads_its_circle_once_per_step(scene):
    calls = []

    def circle(t):
        calls.append(t)
        return np.array([0.86, 0.74])

    task = TangentialMomentsTask(circle)
    obs = scene.observe(scene.initial_configuration(), np.zeros(12), force=0.0)
    level = task.level(obs, 2.0)
    np.testing.assert_array_equal(task.reference(2.0), [0.86, 0.74])
    assert calls == [2.0] and level.rows == 2


@pytest.mark.filterwarnings("ignore:overflow encountered")      # (the "overflowing sum" case)
@pytest.mark.parametrize("case", [name for name, (_, lower, upper) in _CASES.items() if upper is None
                                  or upper is lower or isinstance(lower, list)])
def test_an_equality_tasks_own_target_gives_what_level_makes_or_the_same_refusal(case):
    """The target :meth:`Task.level` made itself is frozen in place, not copied: the same level, the same
    refusals."""
    from uvms_wbc.tasks.task import _equality_level

    J, lower, _ = _CASES[case]
    target = np.array(lower) if isinstance(lower, np.ndarray) else lower
    try:
        want = Level(J, target, target, "L")
    except (ShapeError, NonFiniteError, BoundsOrderError) as exc:
        with pytest.raises(type(exc)):
            _equality_level(J, target, "L")
        return
    got = _equality_level(J, np.array(target) if isinstance(target, np.ndarray) else target, "L")
    for name in ("J", "lower", "upper"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        assert not getattr(got, name).flags.writeable


def test_an_equality_level_holds_the_reference_law_and_leaves_the_kept_error_alone(robot):
    """``J zeta = lambda e`` with the task's error as Task.error keeps it, that error still writable-free of
    the level (the level's target is its own array), and a non-finite error refused by name."""
    task = PostureTask(np.zeros(robot.n_joints), gain=0.7)
    obs = KinematicObserver(robot).observe(robot.neutral(), np.zeros(robot.nv))
    level = task.level(obs, 0.0)
    e = task.error(obs, 0.0)
    np.testing.assert_array_equal(level.lower, 0.7 * e)
    assert level.lower is level.upper and level.lower is not e and not level.lower.flags.writeable
    np.testing.assert_array_equal(level.J, task.compute_jacobian(obs))
    task._last_error = (obs, 1.0, np.full(robot.n_joints, np.nan))
    with pytest.raises(NonFiniteError):
        task.level(obs, 1.0)


# ---------------------------------------------------------------- the record's and the observation's kept values
def test_joint_angles_are_pinocchios_difference_to_the_last_bit_with_and_without_continuous_joints(robot):
    falcon = load_robot(load_scenario("falcon-bravo7"))       # three continuous joints: (cos, sin) pairs
    assert robot.model.nq == robot.model.nv + 1 and falcon.model.nq > falcon.model.nv + 1
    rng = np.random.default_rng(7)
    for uvms in (robot, falcon):
        for _ in range(200):
            q = uvms.integrate(uvms.configuration(), rng.normal(size=uvms.nv) * 3.0, 1.0)
            ref = pin.neutral(uvms.model)
            ref[:7] = q[:7]
            expected = pin.difference(uvms.model, ref, q)[6:]
            assert np.array_equal(uvms.joint_angles(q), expected)
            assert np.array_equal(uvms.pose_vector(q)[6:], expected)


def test_a_frame_read_by_index_again_is_the_kept_one_and_a_bad_index_is_still_refused(robot):
    obs = KinematicObserver(robot).observe(robot.configuration(), np.zeros(robot.nv))
    fid = robot.ee_frame_id
    first = obs.placement(fid)
    assert obs.placement(fid) is first and obs.placement(robot.ee_frame) is first
    J = obs.jacobian(fid)
    assert obs.jacobian(fid) is J and obs.jacobian(robot.ee_frame) is J
    assert obs.local_jacobian(fid) is obs.local_jacobian(robot.ee_frame) and obs.local_jacobian(fid) is not J
    np.testing.assert_allclose(J, robot.frame_jacobian(robot.configuration(), fid), rtol=0, atol=1e-14)
    for bad in (robot.model.nframes, -1, 10**6):
        with pytest.raises(FrameNotFoundError, match="frame index"):
            obs.placement(bad)
        with pytest.raises(FrameNotFoundError, match="frame index"):
            obs.jacobian(bad)


def test_the_records_references_are_kept_while_the_tasks_return_the_same_arrays(robot):
    scene = Scene.default(robot)
    xy = TangentialMomentsTask(np.array([0.01, -0.02]), name="ps")
    moving = TangentialMomentsTask(lambda t: np.array([0.01 * t, 0.0]), name="ps")
    normal = NormalMomentTask(0.3, name="pn")
    quat = np.array([0.5, 0.5, 0.5, 0.5])
    refs = References({"ps": xy, "pn": normal}, scene)
    s_ref = refs.features(0.0)
    np.testing.assert_array_equal(s_ref, [0.01, -0.02, 0.3])
    assert refs.features(1.0) is s_ref and not s_ref.flags.writeable
    tip = refs.tool(s_ref, quat)
    assert refs.tool(s_ref, quat) is tip and not tip.flags.writeable
    assert not np.array_equal(refs.tool(s_ref, quat * [1, 1, 1, -1]), tip)   # another attitude
    kept = scene.offset
    try:
        scene.offset = np.asarray(kept) + np.array([0.05, 0.0])   # a replaced offset moves the tip
        assert refs.tool(s_ref, quat) is not tip
        np.testing.assert_allclose(np.linalg.norm(refs.tool(s_ref, quat) - tip), 0.05, atol=1e-12)
    finally:
        scene.offset = kept
    refs = References({"ps": moving, "pn": normal}, scene)      # a reference of time: a new s* per time
    np.testing.assert_array_equal(refs.features(2.0), [0.02, 0.0, 0.3])
    np.testing.assert_array_equal(refs.features(3.0), [0.03, 0.0, 0.3])
    assert np.isnan(References({}, scene).features(0.0)).all()
