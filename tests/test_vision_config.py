"""The vision set-up file and its loader: defaults, and clear errors naming key and file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.vision import (
    TargetNotVisibleError,
    VisionConfigError,
    default_config_path,
    features,
    image_points,
    load_vision_config,
)

TEXT = default_config_path().read_text()


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "vision.toml"
    path.write_text(text)
    return path


def test_default_setup_numbers() -> None:
    s = load_vision_config()
    assert math.degrees(s.camera.h_fov) == pytest.approx(100.0)
    np.testing.assert_allclose(s.mount.l_c_E, [0.08, 0.0, 0.0])
    np.testing.assert_allclose(s.mount.R_E_C, np.eye(3))
    assert (s.wall_x_e, s.contact_stiffness, s.contact_damping) == (1.14, 1000.0, 300.0)
    assert s.z_star == 0.3516
    np.testing.assert_allclose(s.tangential_offset, [0.86, 0.74])


def test_default_setup_sees_the_paper_start_and_the_reference_circle() -> None:
    """Start (Sec. 5.1, tool axis 30 deg above +x_I in NED) and the Sec. 5.2 circle are in view."""
    s = load_vision_config()
    center = np.array([1.14, 0.0, 0.0])
    target = s.make_target(center)
    a_star = s.a_star(target)
    R_I_E_start = pin.utils.rpyToMatrix(0.0, math.radians(120.0), 0.0)  # z_E = (0.866, 0, -0.5)
    R_I_E_goal = pin.utils.rpyToMatrix(0.0, math.radians(90.0), 0.0)  # z_E = +x_I
    offset = s.tangential_offset
    cases = [(R_I_E_start, np.array([0.263, 0.530, 0.502]))]
    for phase in np.linspace(0.0, 2 * math.pi, 13):
        cases.append(
            (R_I_E_goal, np.array([0.86 + 0.3 * math.sin(phase), 0.74 + 0.3 * math.cos(phase), 0.3516]))
        )
    for R_I_E, s_paper in cases:
        s_geom = s_paper - np.array([*offset, 0.0])
        T_I_C = pin.SE3(R_I_E @ s.mount.R_E_C, center - target.R_I_A @ s_geom)
        np.testing.assert_allclose(
            features(T_I_C, target, s.camera, a_star, s.z_star, offset), s_paper, atol=1e-9
        )
        image_points(T_I_C, target, s.camera, require_in_fov=True)  # raises if any point leaves the image
    # a bigger circle would not be
    T_far = pin.SE3(R_I_E_goal, center - target.R_I_A @ np.array([0.45, 0.0, 0.3516]))
    with pytest.raises(TargetNotVisibleError):
        features(T_far, target, s.camera, a_star, s.z_star)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(VisionConfigError, match="not found"):
        load_vision_config(tmp_path / "nope.toml")


def test_bad_toml(tmp_path: Path) -> None:
    with pytest.raises(VisionConfigError, match="malformed TOML"):
        load_vision_config(_write(tmp_path, "[camera\n"))


def test_missing_key_is_named(tmp_path: Path) -> None:
    path = _write(tmp_path, TEXT.replace("damping = 300.0                        # [N s/m] b_e", "# gone"))
    with pytest.raises(VisionConfigError, match=r"contact: missing key 'damping'") as info:
        load_vision_config(path)
    assert str(path) in str(info.value)


def test_missing_section_is_named(tmp_path: Path) -> None:
    text = TEXT.replace("[wall]", "[wall_gone]")
    with pytest.raises(VisionConfigError, match=r"missing key 'wall' \(is 'wall_gone' a misspelling"):
        load_vision_config(_write(tmp_path, text))
    with pytest.raises(VisionConfigError, match=r"unknown key\(s\) 'lights'"):
        load_vision_config(_write(tmp_path, TEXT + "\n[lights]\npower = 1.0\n"))
    text = TEXT[: TEXT.index("[contact]")]                     # the last section, gone
    with pytest.raises(VisionConfigError, match=r"missing key 'contact'"):
        load_vision_config(_write(tmp_path, text))


def test_unknown_key_is_named(tmp_path: Path) -> None:
    text = TEXT.replace("[camera]\n", "[camera]\nfocal = 3.0\n")
    with pytest.raises(VisionConfigError, match=r"camera: unknown key\(s\) 'focal'"):
        load_vision_config(_write(tmp_path, text))


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("l_c = [0.08, 0.0, 0.0]", "l_c = [0.08, 0.0]", r"mount\.l_c: expected 3 numbers"),
        ("side = 0.10", 'side = "big"', r"target\.side: expected a number"),
        ("extra_point = false", "extra_point = 0", r"target\.extra_point: expected true or false"),
        ("stiffness = 1000.0", "stiffness = -1.0", r"contact\.stiffness: must be >= 0"),
        ("h_fov_deg = 100.0", "h_fov_deg = 200.0", r"\[camera\]"),
        ("quaternion_E_C = [1.0, 0.0, 0.0, 0.0]", "quaternion_E_C = [2.0, 0.0, 0.0, 0.0]", r"\[mount\]"),
        ("x_axis_hint = [0.0, 0.0, 1.0]", "x_axis_hint = [1.0, 0.0, 0.0]", r"\[target\].*parallel"),
        ("z_star = 0.3516", "z_star = nan", r"features\.z_star: must be finite"),
    ],
)
def test_bad_values_are_named(tmp_path: Path, old: str, new: str, match: str) -> None:
    assert old in TEXT
    with pytest.raises(VisionConfigError, match=match):
        load_vision_config(_write(tmp_path, TEXT.replace(old, new, 1)))


def test_target_must_be_on_the_wall() -> None:
    s = load_vision_config()
    with pytest.raises(VisionConfigError, match="off the wall"):
        s.make_target([1.0, 0.0, 0.0])
