"""The Cartesian hand-velocity controller: its math on synthetic Jacobians, and tracking on the simulated PR2."""

from __future__ import annotations

import numpy as np
import pytest
import sapien

from workers.sim.cartesian_control import (AT_LIMIT, REJECTED, SATURATED, TRACKING, CartesianControlConfig,
                                           CartesianVelocityController)
from workers.sim.robot import PR2

# A right-arm pose with the hand in front of the robot, elbow and wrist bent (away from limits and singularities).
READY_R = (-0.3, 0.4, 0.0, -1.6, 0.0, -0.9, 0.0)


def _controller(n: int = 7, **config) -> CartesianVelocityController:
    return CartesianVelocityController(lower=np.full(n, -2.0), upper=np.full(n, 2.0), speed_limits=np.full(n, 1.0),
                                       posture=np.zeros(n), joint_names=tuple(f"j{i}" for i in range(n)),
                                       config=CartesianControlConfig(**config))


def test_bad_twists_are_rejected_with_zero_motion():
    controller = _controller()
    jacobian = np.random.default_rng(0).normal(size=(6, 7))
    for twist in ([np.nan, 0, 0, 0], [0.1, 0, 0], [np.inf, 0, 0, 0]):
        step = controller.step(np.array(twist, dtype=float), jacobian, np.zeros(3), np.eye(3), np.zeros(7), 0.01)
        assert step.status == REJECTED and not step.joint_velocities.any() and "4 finite numbers" in step.reason


def test_the_task_is_met_and_the_posture_stays_in_the_null_space():
    jacobian = np.random.default_rng(1).normal(size=(6, 7))
    controller = _controller(damping=1e-4, position_gain=0.0, orientation_gain=0.0, posture_gain=1.0)
    controller.speed_limits = np.full(7, 1e3)
    q = np.full(7, 0.3)  # away from the posture: the null-space term is active
    step = controller.step(np.array([0.05, -0.02, 0.01, 0.2]), jacobian, np.zeros(3), np.eye(3), q, 0.01)
    assert step.status == TRACKING
    assert np.allclose(jacobian @ step.joint_velocities, [0.05, -0.02, 0.01, 0, 0, 0.2], atol=1e-5)


def test_joint_limits_stop_outward_motion_and_speed_limits_scale_the_whole_vector():
    jacobian = np.hstack([np.eye(6), np.zeros((6, 1))])
    controller = _controller(position_gain=0.0, orientation_gain=0.0, posture_gain=0.0)
    q = np.zeros(7)
    q[0] = 2.0  # joint 0 at its upper limit; +v_x would drive it further
    step = controller.step(np.array([0.5, 0.2, 0, 0]), jacobian, np.zeros(3), np.eye(3), q, 0.01)
    assert step.status == AT_LIMIT and "j0" in step.reason
    assert step.joint_velocities[0] == 0.0 and step.joint_velocities[1] > 0
    fast = _controller(position_gain=0.0, orientation_gain=0.0, posture_gain=0.0)
    step = fast.step(np.array([3.0, 1.5, 0, 0]), jacobian, np.zeros(3), np.eye(3), np.zeros(7), 0.01)
    assert step.status == SATURATED
    assert np.isclose(np.abs(step.joint_velocities).max(), 1.0)
    assert np.isclose(step.joint_velocities[0] / step.joint_velocities[1], 2.0, atol=1e-3)  # direction kept


@pytest.mark.parametrize("at_limit", [True, False])
def test_a_joint_at_its_limit_or_held_back_is_taken_out_and_the_others_still_move_the_hand_as_asked(at_limit):
    jacobian = np.random.default_rng(2).normal(size=(6, 7))
    controller = _controller(damping=1e-4, position_gain=0.0, orientation_gain=0.0, posture_gain=0.0)
    controller.speed_limits = np.full(7, 1e3)
    twist = np.array([0.05, -0.02, 0.01, 0.2])
    task = np.array([0.05, -0.02, 0.01, 0.0, 0.0, 0.2])
    free = controller.step(twist, jacobian, np.zeros(3), np.eye(3), np.zeros(7), 0.01).joint_velocities
    joint = int(np.argmax(np.abs(free)))  # the joint the unconstrained solution moves most
    q, held = np.zeros(7), np.zeros(7)
    if at_limit:
        q[joint] = 2.0 if free[joint] > 0 else -2.0
    else:
        held[joint] = np.sign(free[joint])
    step = controller.step(twist, jacobian, np.zeros(3), np.eye(3), q, 0.01, held)
    assert step.status == ("at_limit" if at_limit else "held") and f"j{joint}" in step.reason
    assert step.joint_velocities[joint] == 0.0
    # Six joints are left for the six rows: solved again, they still give the twist (zeroing the joint did not).
    assert np.allclose(jacobian @ step.joint_velocities, task, atol=1e-4)
    if not at_limit:  # held the other way, the joint is free to move as the solution asks
        held[joint] = -held[joint]
        assert controller.step(twist, jacobian, np.zeros(3), np.eye(3), q, 0.01, held).status == TRACKING


@pytest.fixture
def arm():
    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    scene.set_timestep(1 / 240)
    pr2 = PR2(scene)
    q = np.zeros(len(pr2.joints))
    q[pr2.arm_joint_indices("r")] = READY_R
    pr2.set_qpos(q)
    return scene, pr2


def _run(scene, pr2, twist, seconds: float):
    controller = pr2.arm_controller("r")
    dt, hand = 1 / 240, pr2.hand_link("r")
    poses = [pr2.link_pose(hand).to_transformation_matrix()]
    statuses = set()
    for _ in range(int(round(seconds / dt))):
        pose = pr2.link_pose(hand).to_transformation_matrix()
        q = pr2.articulation.get_qpos()[pr2.arm_joint_indices("r")]
        step = controller.step(np.asarray(twist, float), pr2.hand_jacobian("r"), pose[:3, 3], pose[:3, :3], q, dt)
        statuses.add(step.status)
        pr2.apply_arm_velocities("r", step.joint_velocities, dt)
        pr2.compensate_gravity()
        scene.step()
        poses.append(pr2.link_pose(hand).to_transformation_matrix())
    return np.array(poses), statuses


@pytest.mark.parametrize("direction", [(1, 0, 0), (0, -1, 0), (0, 0, 1), (-0.6, 0.8, 0)])
def test_a_commanded_hand_velocity_is_tracked_over_10_cm(arm, direction):
    scene, pr2 = arm
    velocity = 0.05 * np.asarray(direction, float) / np.linalg.norm(direction)
    poses, statuses = _run(scene, pr2, [*velocity, 0.0], 2.0)  # 0.05 m/s for 2 s: 10 cm
    assert statuses == {TRACKING}
    positions = poses[:, :3, 3]
    measured = np.diff(positions, axis=0) * 240  # per physics step, the strictest sampling
    speed_error = np.linalg.norm(measured[24:] - velocity, axis=1).mean() / 0.05  # after the first 0.1 s
    assert speed_error <= 0.10, f"mean speed error {speed_error:.1%}"
    assert np.linalg.norm(positions[-1] - positions[0] - 2.0 * velocity) < 0.005
    # The hand's roll and pitch are held: its z axis keeps its direction.
    assert np.degrees(np.arccos(np.clip(poses[0][:3, 2] @ poses[-1][:3, 2], -1, 1))) < 1.0


def test_rotation_about_the_vertical_is_tracked(arm):
    scene, pr2 = arm
    poses, statuses = _run(scene, pr2, [0.0, 0.0, 0.0, 0.3], 1.0)
    assert statuses == {TRACKING}
    start, end = poses[0][:3, :3], poses[-1][:3, :3]
    relative = end @ start.T
    yaw = np.arctan2(relative[1, 0], relative[0, 0])
    assert abs(yaw - 0.3) < 0.03
    assert np.linalg.norm(poses[-1][:3, 3] - poses[0][:3, 3]) < 0.005  # turning in place


def test_straight_line_moves_end_exactly_on_the_target():
    from workers.sim.cartesian_control import straight_line_twist

    position, target, dt = np.zeros(3), np.array([0.1, -0.05, 0.02]), 0.01
    done, ticks = False, 0
    while not done and ticks < 1000:
        twist, done = straight_line_twist(position, target, 0.05, dt)
        assert np.linalg.norm(twist[:3]) <= 0.05 + 1e-12 and twist[3] == 0.0
        position = position + twist[:3] * dt
        ticks += 1
    assert np.allclose(position, target) and ticks == int(np.ceil(np.linalg.norm(target) / (0.05 * dt)))


def test_rotation_vectors_invert_rotations_including_half_turns():
    from workers.sim.cartesian_control import _rotation, _rotation_vector

    rng = np.random.default_rng(0)
    for vector in [*rng.normal(size=(20, 3)), np.array([np.pi, 0.0, 0.0]), np.array([0.0, 0.0, 1e-10])]:
        angle = np.linalg.norm(vector)
        if angle > np.pi:
            vector = vector / angle * (angle % np.pi)
        assert np.allclose(_rotation(_rotation_vector(_rotation(vector))), _rotation(vector), atol=1e-9)
