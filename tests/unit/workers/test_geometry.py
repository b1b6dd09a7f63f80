"""The one geometry module: fixed-axis roll-pitch-yaw, (x, y, z, w) quaternions, SAPIEN's (w, x, y, z) at its
boundary, headings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from schemas.geometry import Quaternion
from workers.geometry import (from_wxyz, heading_of_axis, matrix_from_rpy, pose_from_rpy, pose_matrix,
                              quaternion_from_rpy, quaternion_message, rotation_of, tilt_of, to_wxyz, wrap_angle,
                              wxyz_from_rpy, yaw_of)

RPYS = [(0.0, 0.0, 0.0), (0.3, -0.2, 1.1), (0.0, math.pi / 2, -2.5), (-1.0, 0.4, 3.0)]


def _closed_form_wxyz(rpy):
    """URDF's fixed-axis roll, pitch, yaw as a (w, x, y, z) quaternion, written out."""
    cr, sr = math.cos(rpy[0] / 2), math.sin(rpy[0] / 2)
    cp, sp = math.cos(rpy[1] / 2), math.sin(rpy[1] / 2)
    cy, sy = math.cos(rpy[2] / 2), math.sin(rpy[2] / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy])


@pytest.mark.parametrize("rpy", RPYS)
def test_roll_pitch_yaw_are_fixed_axis_and_both_quaternion_orders_agree(rpy):
    expected = _closed_form_wxyz(rpy)
    wxyz = wxyz_from_rpy(rpy)
    assert np.allclose(wxyz, expected) or np.allclose(wxyz, -expected)
    assert np.allclose(to_wxyz(quaternion_from_rpy(rpy)), wxyz)
    assert np.allclose(from_wxyz(wxyz), quaternion_from_rpy(rpy))
    (cr, sr), (cp, sp), (cy, sy) = ((math.cos(a), math.sin(a)) for a in rpy)
    roll = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    pitch = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    yaw = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    assert np.allclose(matrix_from_rpy(rpy), yaw @ pitch @ roll)  # x first, about the fixed axes


def test_headings_yaw_and_tilt_of_messages():
    quaternion = quaternion_message(quaternion_from_rpy((0.0, 0.0, 2.0)))
    assert yaw_of(quaternion) == pytest.approx(2.0) and tilt_of(quaternion) == pytest.approx(0.0, abs=1e-9)
    assert heading_of_axis(quaternion, (1.0, 0.0, 0.0)) == pytest.approx(2.0)
    fingers_down = quaternion_message(quaternion_from_rpy((0.0, math.pi / 2, 0.5)))
    assert heading_of_axis(fingers_down, (0.0, 0.0, 1.0)) == pytest.approx(0.5)  # the gripper's z points ahead
    assert tilt_of(fingers_down) == pytest.approx(math.pi / 2)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2) and wrap_angle(0.1) == pytest.approx(0.1)


def test_poses_and_matrices():
    pose = pose_from_rpy((0.7, -0.1, 0.8), (0.0, 0.0, math.pi / 2))
    matrix = pose_matrix((0.7, -0.1, 0.8), rotation_of(pose.orientation).as_quat())
    assert np.allclose(matrix[:3, 3], (0.7, -0.1, 0.8)) and np.allclose(matrix[:3, 0], (0.0, 1.0, 0.0))
    for bad in ((0.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0)):
        with pytest.raises(ValueError):
            pose_matrix((0, 0, 0), bad)
        with pytest.raises(ValueError):
            rotation_of(Quaternion(*bad))
