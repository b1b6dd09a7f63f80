"""Arm commands checked against the arm before a tick carries them out: each `ArmCommand` becomes an `ArmMotion`
(what the arm's controller does this tick), or `CommandRejected` says why not (not finite, mixed motions, a gripper
width out of range, a pose out of reach by inverse kinematics within the joint limits)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien

from schemas.sim import ArmCommand
from workers.arm.gripper import GRIPPER_MAX_WIDTH_M
from workers.sim.robot import ik_seeds, table_clearance
from workers.sim.scene import SimScene


@dataclass
class ArmMotion:
    """A validated command: what the arm's controller does this tick.

    Attributes:
        kind: ``twist``, ``pose``, ``ready`` or ``joint`` (a pose move in joint space).
        twist: (v_x, v_y, v_z, w_z) of a twist.
        target: The pose move's target as a 4 x 4 transform in the robot frame.
        joints: A joint-space move's target joint positions.
        speed_mps: Pose moves: along the line.
        angular_speed_radps: Pose moves: turning.
        gripper_width_m: The finger gap to drive to, or None.
    """

    kind: str
    twist: np.ndarray | None = None
    target: np.ndarray | None = None
    joints: np.ndarray | None = None
    speed_mps: float = 0.0
    angular_speed_radps: float = 0.0
    gripper_width_m: float | None = None


class CommandRejected(Exception):
    """A command the arm cannot carry out; the message says why."""


class CommandChecker:
    """Validates commands; solves a pose's reach once per new target of each arm (the last one is kept)."""

    def __init__(self) -> None:
        self._reach_checked: dict[str, tuple[tuple[float, ...], np.ndarray | None]] = {}

    def motion(self, world: SimScene, side: str, command: ArmCommand) -> ArmMotion:
        """Validates ``command`` for ``side`` of ``world``'s robot.

        Raises:
            CommandRejected: it is not finite, mixes motions, has a gripper width out of range, or names a pose out
                of the arm's reach.
        """
        width = command.gripper_width_m
        if width is not None and not (np.isfinite(width) and 0.0 <= width <= GRIPPER_MAX_WIDTH_M):
            raise CommandRejected(f"gripper width {width!r} m is not within [0, {GRIPPER_MAX_WIDTH_M:g}]")
        twist = np.array([command.v_x_mps, command.v_y_mps, command.v_z_mps, command.w_z_radps])
        if command.pose is None and not command.ready:
            if not np.all(np.isfinite(twist)):
                raise CommandRejected(f"a hand twist is 4 finite numbers (v_x, v_y, v_z, w_z), got {twist.tolist()}")
            return ArmMotion("twist", twist=twist, gripper_width_m=width)
        if command.pose is not None and command.ready:
            raise CommandRejected("a command moves to a pose or to the ready pose, not both")
        if np.any(twist != 0.0):
            raise CommandRejected("a pose move carries no twist: send one or the other")
        if not (command.speed_mps > 0 and command.angular_speed_radps > 0):
            raise CommandRejected(f"a pose move needs positive speeds, got {command.speed_mps!r} m/s and "
                                  f"{command.angular_speed_radps!r} rad/s")
        joints = None
        if command.ready:
            target = world.ready_hand_pose(side)
            if command.joint_space:
                joints = self._reach(world, side, target, np.array([*target.p, *target.q]))
        else:
            p, o = command.pose.position, command.pose.orientation
            values = np.array([p.x, p.y, p.z, o.w, o.x, o.y, o.z])
            if not np.all(np.isfinite(values)) or np.linalg.norm(values[3:]) < 1e-6:
                raise CommandRejected(f"a pose is a finite position and a non-zero quaternion, got {values.tolist()}")
            target = sapien.Pose(values[:3], values[3:] / np.linalg.norm(values[3:]))
            joints = self._reach(world, side, target, values)
        kind = "joint" if command.joint_space else ("ready" if command.ready else "pose")
        return ArmMotion(kind, target=target.to_transformation_matrix(), joints=joints, speed_mps=command.speed_mps,
                         angular_speed_radps=command.angular_speed_radps, gripper_width_m=width)

    def _reach(self, world: SimScene, side: str, target, key: np.ndarray) -> np.ndarray:
        """Joint positions that put the hand of ``side`` at ``target`` (solved once per new target).

        Raises:
            CommandRejected: no solution within the joint limits.
        """
        key = tuple(np.round(key, 6))
        checked = self._reach_checked.get(side)
        if checked is None or checked[0] != key:
            robot = world.robot
            current = robot.articulation.get_qpos()[robot.arm_joint_indices(side)].astype(float)
            solution = robot.arm_ik(side, target, [current, *ik_seeds(side)], margin_rad=0.0,
                                    **table_clearance(world.config.table_height_m))
            self._reach_checked[side] = checked = (key, solution)
        if checked[1] is None:
            raise CommandRejected(f"pose ({key[0]:.3f}, {key[1]:.3f}, {key[2]:.3f}) is out of reach of arm {side}")
        return checked[1]
