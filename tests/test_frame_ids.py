"""Frames are named or indexed, and an index is checked against the model before Pinocchio reads it: a bad one
is a FrameNotFoundError naming it, never memory past the model's frames."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.exceptions import FrameNotFoundError


def test_a_frame_is_found_by_name_or_by_a_valid_index_of_any_integer_type(robot):
    fid = robot.frame_id(robot.ee_frame)
    assert fid == robot.ee_frame_id and robot.frame_id(np.int64(fid)) == fid and robot.frame_id(fid) == fid
    q = robot.neutral()
    by_name = robot.frame_placement(q, robot.ee_frame)
    by_index = robot.frame_placement(q, np.int32(fid))
    np.testing.assert_allclose(by_index.homogeneous, by_name.homogeneous, atol=0)
    np.testing.assert_allclose(robot.frame_jacobian(q, np.int64(fid)), robot.frame_jacobian(q, robot.ee_frame),
                               atol=0)


def test_every_frame_name_gives_the_index_pinocchio_gives(robot):
    # names repeat across frame types (a link and the fixed joint that carries it): the first frame of a name
    names = [f.name for f in robot.model.frames]
    assert all(robot.frame_id(name) == robot.model.getFrameId(name) for name in names)
    assert robot.frame_id(names[-1]) == len(names) - 1 or names.count(names[-1]) > 1


@pytest.mark.parametrize("bad", [999, -1, 10**12, True, 1.0, None, "no_such_frame"])
def test_a_bad_frame_is_named_before_pinocchio_reads_it(robot, bad):
    q = robot.neutral()
    pin.computeJointJacobians(robot.model, robot.data, q)
    for call in (lambda: robot.frame_state(bad), lambda: robot.frame_placement(q, bad),
                 lambda: robot.frame_jacobian(q, bad), lambda: robot.frame_id(bad)):
        with pytest.raises(FrameNotFoundError, match="frame"):
            call()
