"""The parsed URDF is cached per process: parsed once per content, handed out as copies that a caller may
change without changing what the next load gets."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.exceptions import ModelFileError
from uvms_wbc.model import load_uvms, loader, model_dir


def test_a_urdf_is_parsed_once_per_content(monkeypatch, tmp_path):
    calls = []
    build = pin.buildModelFromXML
    monkeypatch.setattr(pin, "buildModelFromXML", lambda *a: calls.append(1) or build(*a))
    text = (model_dir() / "uvms.urdf").read_text() + "\n<!-- a copy: its own content -->\n"
    urdf = tmp_path / "copy.urdf"
    urdf.write_text(text)
    first = load_uvms(urdf)
    second = load_uvms(urdf)
    assert len(calls) == 1
    assert first.model is not second.model and first.model == second.model
    urdf.write_text(text.replace("a copy", "changed"))  # new content: parsed anew
    load_uvms(urdf)
    assert len(calls) == 2


def test_the_cached_model_is_not_changed_by_its_callers():
    text = (model_dir() / "uvms.urdf").read_text()
    fresh = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())  # parsed here, outside the cache
    robot = load_uvms()
    robot.model.inertias[1] = pin.Inertia(1.0, np.zeros(3), np.eye(3))  # a caller changes its copy
    robot.model.gravity = pin.Motion(np.array([0.0, 0.0, 1.0]), np.zeros(3))
    robot.visual_model.geometryObjects[0].placement = pin.SE3(np.eye(3), np.ones(3))
    model = loader.parsed_model(text)
    assert model.inertias[1].mass == pytest.approx(fresh.inertias[1].mass)
    assert np.allclose(model.gravity.linear, fresh.gravity.linear)
    again = load_uvms()
    assert np.allclose(
        again.visual_model.geometryObjects[0].placement.translation,
        pin.buildGeomFromUrdfString(fresh, text, pin.GeometryType.VISUAL).geometryObjects[0].placement.translation,
    )
    assert again.model.inertias[1].mass != pytest.approx(1.0)


def test_a_bad_urdf_is_not_cached_and_still_named(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'")
    for _ in range(2):
        with pytest.raises(ModelFileError, match="not a valid URDF"):
            load_uvms(bad)
    assert loader._key(bad.read_text()) not in loader._MODELS
