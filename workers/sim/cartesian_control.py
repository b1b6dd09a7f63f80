"""Cartesian hand-velocity control of one arm: the Jacobian controller the thesis's behaviours command (ch. 3.4, 5.1).

Two inputs, both in the torso frame:

* ``step``: a hand twist, linear (v_x, v_y, v_z) in m/s and rotation about the vertical axis w_z in rad/s; the
  hand's other two rotations are held;
* ``step_toward``: a pose move, the hand along the straight line from where it is meant to be to a target pose at
  a given speed, its orientation turned toward the target's along the shortest rotation (approach, lower, raise,
  retreat to a ready pose).

Output: joint velocities for the seven arm joints. Per tick (pure numpy, no simulator):

1. The desired hand pose integrates the commanded twist (v, w): p* += v dt, R* = exp([w]x dt) R*. Tracking the
   integrated pose, not only the velocity, removes the drift of the joint drives' lag (measured: 10 cm commanded,
   9.3 cm open loop, 9.97 cm closed loop). p* stays within ``max_tracking_error_m`` of the hand (anti-windup).
2. Task twist: [v + k_p (p* - p), w + k_o e_R], with e_R = 1/2 sum_i r_i x r*_i the rotation error of the hand
   axes r_i.
3. Damped least squares: q' = J^T (J J^T + lambda^2 I)^-1 twist; the posture task (pull toward a comfortable pose)
   acts in the null space: q' += (I - J# J) k_n (q_posture - q).
4. Joint limits: a joint within ``limit_margin_rad`` of a limit that would move further out is stopped and step 3
   is solved again on the other joints, until none moves out (status ``at_limit``), the position's rows first
   (fewer joints may not meet all six). In a hand twist (a push), a joint something holds back (the simulator
   says which: its drive target as far ahead as it may lead, the joint still) is taken out the same way, for
   motion that way (status ``held``); a pose move that meets something stops, and its caller is told. Solving as
   if it moved, or zeroing it alone, leaves the rest of the solution unbalanced: pushing a toothpaste carton
   toward the robot with the upper arm on the table, the shoulder held, the hand climbed 19 cm in 5 s, v_z = 0
   commanded, and passed over the carton.
   Joint speed limits: when any |q'_i| exceeds its limit, the whole vector is scaled down, keeping its direction
   (status ``saturated``).
5. A twist that is not finite, or of the wrong size, is rejected: zero joint velocity and status ``rejected``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

TRACKING = "tracking"
AT_LIMIT = "at_limit"
SATURATED = "saturated"
REJECTED = "rejected"
HELD = "held"
_EYE6 = np.eye(6)
_EYE6.flags.writeable = False
# The rows' weights when joints are taken out (step 4): 1 rad of the hand's turn counts as 5 cm of its position.
_ROW_WEIGHTS = np.array([1.0, 1.0, 1.0, 0.05, 0.05, 0.05])
_ROW_WEIGHTS.flags.writeable = False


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


def _rotation(rotation_vector: np.ndarray) -> np.ndarray:
    """exp([r]x): the rotation by |r| about r (Rodrigues)."""
    angle = float(np.linalg.norm(rotation_vector))
    if angle < 1e-12:
        return np.eye(3)
    k = rotation_vector / angle
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * skew + (1 - np.cos(angle)) * skew @ skew


def _rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """log(R): the rotation vector of a rotation matrix (the inverse of `_rotation`)."""
    cos_angle = np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)
    angle = float(np.arccos(cos_angle))
    axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]])
    if angle < 1e-9:
        return 0.5 * axis
    if np.pi - angle < 1e-6:  # half a turn: the axis is the eigenvector of eigenvalue 1
        values, vectors = np.linalg.eigh((rotation + rotation.T) / 2)
        return angle * vectors[:, np.argmax(values)]
    return angle / (2 * np.sin(angle)) * axis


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
             q: np.ndarray, dt: float, held: np.ndarray | None = None) -> ControlStep:
        """Joint velocities for ``twist`` = (v_x, v_y, v_z, w_z) given the hand's 6 x n Jacobian (linear rows first,
        for the hand point, in the torso frame), its pose and the joint positions ``q``; ``held`` says which joints
        something holds back, and which way (+1: it cannot go further up, -1: down, 0: free; step 4)."""
        twist = np.asarray(twist, dtype=float)
        if twist.shape != (4,) or not np.all(np.isfinite(twist)):
            return ControlStep(np.zeros(len(q)), REJECTED,
                               f"a hand twist is 4 finite numbers (v_x, v_y, v_z, w_z), got {twist!r}")
        return self._track(np.array([*twist[:3], 0.0, 0.0, twist[3]]), jacobian, hand_position, hand_rotation, q, dt,
                           held)

    def step_toward(self, target_position: np.ndarray, target_rotation: np.ndarray, speed_mps: float,
                    angular_speed_radps: float, jacobian: np.ndarray, hand_position: np.ndarray,
                    hand_rotation: np.ndarray, q: np.ndarray, dt: float) -> ControlStep:
        """Joint velocities that move the desired hand pose toward the target pose, along the straight line at
        ``speed_mps`` and the shortest rotation at ``angular_speed_radps``; the last tick's step is cut so it ends
        exactly on the target. `arrived` tells when the hand is there."""
        target_position = np.asarray(target_position, dtype=float)
        target_rotation = np.asarray(target_rotation, dtype=float)
        if (target_position.shape != (3,) or target_rotation.shape != (3, 3) or not np.all(np.isfinite(target_position))
                or not np.all(np.isfinite(target_rotation)) or not speed_mps > 0 or not angular_speed_radps > 0):
            return ControlStep(np.zeros(len(q)), REJECTED,
                               "a pose move needs a finite position, a rotation matrix and positive speeds")
        if self.desired_position is None:
            self.reset(hand_position, hand_rotation)
        linear, _ = straight_line_twist(self.desired_position, target_position, speed_mps, dt)
        turn = _rotation_vector(target_rotation @ self.desired_rotation.T)
        angle = float(np.linalg.norm(turn))
        angular = turn / dt if angle <= angular_speed_radps * dt else turn / angle * angular_speed_radps
        return self._track(np.concatenate([linear[:3], angular]), jacobian, hand_position, hand_rotation, q, dt)

    def arrived(self, target_position: np.ndarray, target_rotation: np.ndarray, hand_position: np.ndarray,
                hand_rotation: np.ndarray, tolerance_m: float = 0.005, tolerance_rad: float = 0.05) -> bool:
        """Whether a pose move is done: the desired pose is on the target and the hand within tolerance of it."""
        if self.desired_position is None:
            return False
        return (np.linalg.norm(self.desired_position - target_position) < 1e-9
                and np.linalg.norm(hand_position - target_position) <= tolerance_m
                and np.linalg.norm(_rotation_vector(np.asarray(target_rotation) @ np.asarray(hand_rotation).T))
                <= tolerance_rad)

    def _track(self, twist: np.ndarray, jacobian: np.ndarray, hand_position: np.ndarray, hand_rotation: np.ndarray,
               q: np.ndarray, dt: float, held: np.ndarray | None = None) -> ControlStep:
        """Steps 1-4 of the module docstring for a full twist (v_x, v_y, v_z, w_x, w_y, w_z)."""
        n = len(q)
        if self.desired_position is None:
            self.reset(hand_position, hand_rotation)
        config = self.config
        self.desired_position = self.desired_position + twist[:3] * dt
        lag = self.desired_position - hand_position
        lag_m = float(np.linalg.norm(lag))
        if lag_m > config.max_tracking_error_m:
            self.desired_position = hand_position + lag * (config.max_tracking_error_m / lag_m)
        self.desired_rotation = _rotation(twist[3:] * dt) @ self.desired_rotation
        # 1/2 sum_i r_i x r*_i over the columns of R and R* is the axial vector of the skew part of R* R^T
        turn = self.desired_rotation @ hand_rotation.T
        rotation_error = 0.5 * np.array([turn[2, 1] - turn[1, 2], turn[0, 2] - turn[2, 0], turn[1, 0] - turn[0, 1]])
        task = np.concatenate([twist[:3] + config.position_gain * (self.desired_position - hand_position),
                               twist[3:] + config.orientation_gain * rotation_error])
        posture = config.posture_gain * (self.posture - q)
        free = np.ones(n, dtype=bool)
        qdot = self._solve(jacobian, task, posture, free)
        held = np.zeros(n) if held is None else np.asarray(held)
        at_lower, at_upper = q <= self.lower + config.limit_margin_rad, q >= self.upper - config.limit_margin_rad
        stops_down, stops_up = at_lower | (held < 0), at_upper | (held > 0)
        while True:  # each pass takes out at least one joint, so at most n passes
            blocked = free & ((stops_down & (qdot < 0)) | (stops_up & (qdot > 0)))
            if not blocked.any():
                break
            free &= ~blocked
            qdot = self._solve(jacobian, task, posture, free) if free.any() else np.zeros(n)

        status, reason = TRACKING, ""
        out = ~free
        if out.any():
            names = np.asarray(self.joint_names)
            limited = out & (at_lower | at_upper)
            held_back = out & ~limited
            status = AT_LIMIT if limited.any() else HELD
            reason = "; ".join(part for part in (
                "at a joint limit: " + ", ".join(names[limited]) if limited.any() else "",
                "held back: " + ", ".join(names[held_back]) if held_back.any() else "") if part)
        ratio = np.max(np.abs(qdot) / self.speed_limits)
        if ratio > 1.0:
            qdot /= ratio
            if status == TRACKING:
                status, reason = SATURATED, f"joint speeds scaled by 1/{ratio:.2f} to their limits"
        return ControlStep(qdot, status, reason)

    def _solve(self, jacobian: np.ndarray, task: np.ndarray, posture: np.ndarray, free: np.ndarray) -> np.ndarray:
        """Step 3 on the ``free`` joints only (the others held at zero): the damped least-squares twist and the
        posture in the null space of the free joints' Jacobian."""
        columns = jacobian[:, free]
        if not free.all():  # fewer joints may not meet all six rows: the position's first
            columns, task = columns * _ROW_WEIGHTS[:, None], task * _ROW_WEIGHTS
        damped = columns @ columns.T + self.config.damping ** 2 * _EYE6
        pseudo_inverse = np.linalg.solve(damped, columns).T  # J^T (J J^T + lambda^2 I)^-1, the matrix symmetric
        qdot = np.zeros(len(free))
        qdot[free] = pseudo_inverse @ task + (np.eye(len(columns.T)) - pseudo_inverse @ columns) @ posture[free]
        return qdot


def straight_line_twist(desired_position: np.ndarray, target: np.ndarray, speed_mps: float,
                        dt: float) -> tuple[np.ndarray, bool]:
    """The twist (v_x, v_y, v_z, 0) that moves the desired hand position along the straight line to ``target`` at
    ``speed_mps``, and whether this tick arrives (the last tick's speed is cut so it ends exactly on the target)."""
    offset = np.asarray(target, dtype=float) - np.asarray(desired_position, dtype=float)
    distance = float(np.linalg.norm(offset))
    if distance <= speed_mps * dt:
        return np.array([*(offset / dt), 0.0]), True
    return np.array([*(offset / distance * speed_mps), 0.0]), False
