"""The controller's perturbed model against its definition (every entry exactly ``relative`` off, signs per
entry, a body's mass and inertia together), and the bounds' checks on synthetic states."""

from __future__ import annotations

import numpy as np
import pytest

from uvms_wbc.control import perturbed_model
from uvms_wbc.exceptions import ParameterError, ShapeError
from uvms_wbc.model.bounds import Bounds


def _ratios(new: np.ndarray, old: np.ndarray) -> np.ndarray:
    mask = old != 0
    return new[mask] / old[mask]


def _is_off_by(r: np.ndarray, rel: float) -> bool:
    return bool(np.all(np.isclose(r, 1 - rel, rtol=1e-12) | np.isclose(r, 1 + rel, rtol=1e-12)))


def test_the_default_model_error_is_ten_percent_per_entry(robot):
    p = perturbed_model(robot)
    for j in range(1, robot.model.njoints):
        f = p.model.inertias[j].mass / robot.model.inertias[j].mass
        assert _is_off_by(np.array([f]), 0.1)
        # the body's rotational inertia takes the same factor as its mass
        np.testing.assert_allclose(p.model.inertias[j].inertia, f * robot.model.inertias[j].inertia, rtol=1e-12)
        # its displaced volume too (weighed and trimmed together)
        for k in np.flatnonzero(robot.hydro.joint == j):
            assert p.hydro.volume[k] == pytest.approx(f * robot.hydro.volume[k], rel=1e-12)
    for name in ("linear_damping", "quadratic_damping"):
        r = _ratios(getattr(p.hydro, name), getattr(robot.hydro, name))
        assert _is_off_by(r, 0.1)
        assert (r > 1).any() and (r < 1).any()            # each entry draws its own sign
    diag_new = np.einsum("kii->ki", p.hydro.added_mass)
    diag_old = np.einsum("kii->ki", robot.hydro.added_mass)
    assert _is_off_by(_ratios(diag_new, diag_old), 0.1)
    for k in range(robot.hydro.count):                  # and stays symmetric positive semidefinite
        np.testing.assert_allclose(p.hydro.added_mass[k], p.hydro.added_mass[k].T, atol=1e-12)
        assert np.linalg.eigvalsh(p.hydro.added_mass[k]).min() > -1e-9
    assert _is_off_by(_ratios(p.joint_friction, robot.joint_friction), 0.1)


def test_joint_frictions_draw_their_own_signs(robot):
    mixed = []
    for seed in range(8):
        r = _ratios(perturbed_model(robot, 0.2, seed).joint_friction, robot.joint_friction)
        assert _is_off_by(r, 0.2)
        mixed.append((r > 1).any() and (r < 1).any())
    assert any(mixed)


def test_the_perturbed_model_keeps_what_is_not_perturbed(robot):
    base = robot.with_options(damping=False, friction=False)
    p = perturbed_model(base, 0.1, seed=2)
    assert not p.damping_enabled and not p.friction_enabled
    assert p.urdf_text == robot.urdf_text and p.visual_model is robot.visual_model
    assert list(p.hydro.names) == list(robot.hydro.names)
    np.testing.assert_array_equal(p.hydro.center_of_buoyancy, robot.hydro.center_of_buoyancy)
    on = perturbed_model(robot, 0.1, seed=2)
    assert on.damping_enabled and on.friction_enabled


@pytest.mark.parametrize("relative", [-0.1, 1.0, 1.5])
def test_a_model_error_outside_zero_to_one_is_refused(robot, relative):
    with pytest.raises(ParameterError, match="model error"):
        perturbed_model(robot, relative)


# ---------------------------------------------------------------------- bounds
def _bounds(m: int = 3) -> Bounds:
    lo, hi = -np.arange(1.0, m + 1), np.arange(1.0, m + 1)
    return Bounds(lo, hi, 2 * lo, 2 * hi, 3 * lo, 3 * hi)


def test_violations_name_every_bound_crossed_and_nothing_on_the_bounds():
    b = _bounds()
    eta = np.array([-1.0, 2.5, 3.0])          # on, past the upper, on
    zeta = np.array([-2.5, 0.0, 6.0])          # past the lower, inside, on
    tau = np.array([3.0, -6.0, 9.5])           # on, on, past
    assert b.violations(eta, zeta) == ["pose[1]", "velocity[0]"]
    assert b.violations(eta, zeta, tau) == ["pose[1]", "velocity[0]", "effort[2]"]
    assert b.violations(np.zeros(3), np.zeros(3), np.zeros(3)) == []


def test_effort_is_clipped_to_its_own_bounds():
    b = _bounds()
    np.testing.assert_array_equal(b.clip_effort(np.array([-10.0, 1.0, 10.0])), [-3.0, 1.0, 9.0])


@pytest.mark.parametrize("which", ["pose", "velocity", "effort"])
def test_bounds_must_be_ordered_vectors_of_one_size(which):
    good = {f"{k}_{s}": (-np.ones(3) if s == "lower" else np.ones(3)) for k in ("pose", "velocity", "effort")
            for s in ("lower", "upper")}
    Bounds(**{**good, f"{which}_lower": np.ones(3)})          # lower == upper is a bound
    for bad in ({f"{which}_lower": np.full(3, 2.0)}, {f"{which}_upper": np.ones(4)},
                {f"{which}_lower": -np.ones((3, 1)), f"{which}_upper": np.ones((3, 1))}):
        with pytest.raises(ShapeError, match=which):
            Bounds(**{**good, **bad})
