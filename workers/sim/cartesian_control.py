"""Cartesian hand-velocity control of one arm: the Jacobian controller the thesis's behaviours command (ch. 3.4, 5.1).

Input: a hand twist in the torso frame, linear (v_x, v_y, v_z) in m/s and rotation about the vertical axis w_z in
rad/s; the hand's other two rotations are held. Output: joint velocities for the seven arm joints.

Per tick (pure numpy, no simulator):

1. The desired hand pose integrates the command: p* += v dt, R* = Rz(w_z dt) R*. Tracking the integrated pose, not
   only the velocity, removes the drift of the joint drives' lag (measured: 10 cm commanded, 9.3 cm open loop,
   9.97 cm closed loop). p* stays within ``max_tracking_error_m`` of the hand (anti-windup).
2. Task twist: [v + k_p (p* - p), (0, 0, w_z) + k_o e_R], with e_R = 1/2 sum_i r_i x r*_i the rotation error of
   the hand axes r_i.
3. Damped least squares: q' = J^T (J J^T + lambda^2 I)^-1 twist; the posture task (pull toward a comfortable pose)
   acts in the null space: q' += (I - J# J) k_n (q_posture - q).
4. Joint limits: a joint within ``limit_margin_rad`` of a limit that would move further out is stopped (status
   ``at_limit``). Joint speed limits: when any |q'_i| exceeds its limit, the whole vector is scaled down, keeping its
   direction (status ``saturated``).
5. A twist that is not finite, or of the wrong size, is rejected: zero joint velocity and status ``rejected``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

TRACKING = "tracking"
AT_LIMIT = "at_limit"
SATURATED = "saturated"
REJECTED = "rejected"


@dataclass(frozen=True)
class CartesianControlConfig:
    """Gains and limits of the controller.

    Attributes:
        damping: lambda of damped least squares (m, rad); larger is steadier near singularities, less exact.
        position_gain: k_p, 1/s, feedback on the integrated desired position.
        orientation_gain: k_o, 1/s, feedback holding the hand's orientation.
        posture_gain: k_n, 1/s, null-space pull toward the posture.
        limit_margin_rad: Distance from a joint limit within which outward motion stops.
        max_tracking_error_m: How far the desired position may run ahead of the hand (anti-windup: a hand held
            back by a joint limit or an obstacle must not wind up the feedback).
    """

    damping: float = 0.05
    position_gain: float = 10.0
    orientation_gain: float = 2.0
    posture_gain: float = 0.5
    limit_margin_rad: float = 0.02
    max_tracking_error_m: float = 0.02


@dataclass
class ControlStep:
    """One tick's result.

    Attributes:
        joint_velocities: q', rad/s, one per arm joint.
        status: ``tracking``, ``at_limit``, ``saturated`` or ``rejected``.
        reason: Why, for the last three (which joints, which input).
    """

    joint_velocities: np.ndarray
    status: str = TRACKING
    reason: str = ""


def _rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass
class CartesianVelocityController:
    """The controller of one arm (see the module docstring).

    Args:
        lower: Joint lower limits, rad (-inf for continuous joints).
        upper: Joint upper limits, rad (+inf for continuous joints).
        speed_limits: Joint speed limits, rad/s.
        posture: The null-space target pose, rad.
        joint_names: For status messages.
        config: Gains and margins.
    """

    lower: np.ndarray
    upper: np.ndarray
    speed_limits: np.ndarray
    posture: np.ndarray
    joint_names: tuple[str, ...]
    config: CartesianControlConfig = field(default_factory=CartesianControlConfig)
    desired_position: np.ndarray | None = None
    desired_rotation: np.ndarray | None = None

    def reset(self, hand_position: np.ndarray, hand_rotation: np.ndarray) -> None:
        """Makes the current hand pose the desired one (at start, and after any move that was not this controller's)."""
        self.desired_position = np.asarray(hand_position, dtype=float).copy()
        self.desired_rotation = np.asarray(hand_rotation, dtype=float).copy()

    def step(self, twist: np.ndarray, jacobian: np.ndarray, hand_position: np.ndarray, hand_rotation: np.ndarray,
             q: np.ndarray, dt: float) -> ControlStep:
        """Joint velocities for ``twist`` = (v_x, v_y, v_z, w_z) given the hand's 6 x n Jacobian (linear rows first,
        for the hand point, in the torso frame), its pose and the joint positions ``q``."""
        n = len(q)
        twist = np.asarray(twist, dtype=float)
        if twist.shape != (4,) or not np.all(np.isfinite(twist)):
            return ControlStep(np.zeros(n), REJECTED, f"a hand twist is 4 finite numbers (v_x, v_y, v_z, w_z), got {twist!r}")
        if self.desired_position is None:
            self.reset(hand_position, hand_rotation)
        config = self.config
        self.desired_position = self.desired_position + twist[:3] * dt
        lag = self.desired_position - hand_position
        lag_m = float(np.linalg.norm(lag))
        if lag_m > config.max_tracking_error_m:
            self.desired_position = hand_position + lag * (config.max_tracking_error_m / lag_m)
        self.desired_rotation = _rotation_z(twist[3] * dt) @ self.desired_rotation
        rotation_error = 0.5 * sum(np.cross(hand_rotation[:, i], self.desired_rotation[:, i]) for i in range(3))
        task = np.concatenate([twist[:3] + config.position_gain * (self.desired_position - hand_position),
                               np.array([0.0, 0.0, twist[3]]) + config.orientation_gain * rotation_error])
        damped = jacobian @ jacobian.T + config.damping ** 2 * np.eye(6)
        pseudo_inverse = jacobian.T @ np.linalg.solve(damped, np.eye(6))
        qdot = pseudo_inverse @ task
        qdot += (np.eye(n) - pseudo_inverse @ jacobian) @ (config.posture_gain * (self.posture - q))

        status, reason = TRACKING, ""
        blocked = ((q <= self.lower + config.limit_margin_rad) & (qdot < 0)) | (
            (q >= self.upper - config.limit_margin_rad) & (qdot > 0))
        if blocked.any():
            qdot[blocked] = 0.0
            status = AT_LIMIT
            reason = "at a joint limit: " + ", ".join(np.asarray(self.joint_names)[blocked])
        ratio = np.max(np.abs(qdot) / self.speed_limits)
        if ratio > 1.0:
            qdot /= ratio
            if status == TRACKING:
                status, reason = SATURATED, f"joint speeds scaled by 1/{ratio:.2f} to their limits"
        return ControlStep(qdot, status, reason)


def straight_line_twist(desired_position: np.ndarray, target: np.ndarray, speed_mps: float,
                        dt: float) -> tuple[np.ndarray, bool]:
    """The twist (v_x, v_y, v_z, 0) that moves the desired hand position along the straight line to ``target`` at
    ``speed_mps``, and whether this tick arrives (the last tick's speed is cut so it ends exactly on the target)."""
    offset = np.asarray(target, dtype=float) - np.asarray(desired_position, dtype=float)
    distance = float(np.linalg.norm(offset))
    if distance <= speed_mps * dt:
        return np.array([*(offset / dt), 0.0]), True
    return np.array([*(offset / distance * speed_mps), 0.0]), False
