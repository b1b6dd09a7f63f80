"""Carrying out an abstract push vector (ch. 2.2.4): one of four push behaviours, open loop, over the arm port.

A push vector is a start on the table (where the hand meets the object), a heading and a distance d_p. Each
behaviour (`PUSH_BEHAVIOURS`) names the primitive whose hand it uses (`workers.executor.primitives`: its
orientation for a heading, its height for the object's height, its standoff) and how it moves:

* ``fingertip_push``: the fingertips lead, the top of the hand parallel to the table;
* ``gripper_sweep``: the broad side of the hand pushes, close to the table;
* ``overhead_push``: the wrist bent down, the hand pushes with the fingers' sides;
* ``overhead_pull``: the overhead hand turned to face away from the robot (its natural reach), drawn toward the
  robot; it comes to its start from `PULL_CLEARANCE_M` above the object's top (Z_h), so as not to meet the object
  it pulls on its way over it.

An opened hand (the overhead one's two fingers) opens to at most the request's ``width_m`` less
`SIDE_MARGIN_M` either side, closed when the part is narrower than the closed fingers: pushed along a boundary, a
wider hand comes down on the neighbouring object. Each moves in joint space to above the table's near corner on
the arm's side (`ASIDE_XY`) and from there in a straight line to above its start (the primitive's standoff behind the contact, against the push; at least the
request's ``clearance_height_m`` above the table), so that the arm passes over the rest of the scene (in joint
space straight to above the start, the forearm swept a 10 cm mug over: measured; that way is the fallback when the
corner is out of reach), straight down to the primitive's height, then in a straight line ``standoff + d_p`` along the push at
``speed_mps`` (the hand's centre moves normal to its pushing face), then straight up (to the clearance height),
back to the corner at that height, and to its ready pose. The outcomes (`schemas.planning.PushResult`): ``pushed``, ``stopped`` (the hand stopped on the way), ``unreachable``
(no arm pose for the start, or for the push's end: the arm refuses the straight line before the hand moves along
it, and takes the hand back up), ``blocked`` (the hand stopped on its way down, on an object).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from schemas.planning import PushRequest, PushResult
from workers.arm.motion import MotionFailed, hand_position, pose_command
from workers.executor.behaviour import ArmPort, BehaviourConfig, retreat
from workers.executor.primitives import make_primitive


@dataclass(frozen=True)
class PushBehaviour:
    """How one push behaviour moves the hand.

    Attributes:
        primitive: The registered primitive whose hand it uses.
        facing_rad: The hand's heading relative to the push (pi: facing away, drawn backwards).
        from_above: Approach the start from `PULL_CLEARANCE_M` above the object's top.
    """

    primitive: str
    facing_rad: float = 0.0
    from_above: bool = False


PUSH_BEHAVIOURS: dict[str, PushBehaviour] = {
    "fingertip_push": PushBehaviour("fingertip_push"),
    "gripper_sweep": PushBehaviour("gripper_sweep"),
    "overhead_push": PushBehaviour("overhead_push"),
    "overhead_pull": PushBehaviour("overhead_push", facing_rad=math.pi, from_above=True),
}
SIDE_MARGIN_M = 0.005
ASIDE_XY = {"l": (0.45, 0.40), "r": (0.45, -0.40)}  # over the table's near corner on each arm's side, off the scene
PULL_CLEARANCE_M = 0.05  # Z_h of ch. 2.2.4: the hand's lowest point this far above the object's top


class PushRejected(ValueError):
    """A push request no behaviour can carry out; the message says why."""


def check_push(request: PushRequest) -> PushBehaviour:
    """The behaviour of ``request``.

    Raises:
        PushRejected: an unknown behaviour or arm, a value not finite, a length or speed not positive.
    """
    if request.behaviour not in PUSH_BEHAVIOURS:
        raise PushRejected(f"unknown push behaviour {request.behaviour!r}: use {', '.join(PUSH_BEHAVIOURS)}")
    if request.arm not in ("l", "r"):
        raise PushRejected(f"unknown arm {request.arm!r}: use l or r")
    values = (request.start_x_m, request.start_y_m, request.heading_rad, request.length_m, request.speed_mps,
              request.object_height_m, request.clearance_height_m, request.width_m)
    if not all(math.isfinite(v) for v in values) or request.length_m <= 0 or request.speed_mps <= 0:
        raise PushRejected("start, heading, length, speed and height must be finite, length and speed positive")
    return PUSH_BEHAVIOURS[request.behaviour]


def run_push(request: PushRequest, arm: ArmPort, config: BehaviourConfig = BehaviourConfig()) -> PushResult:
    """Carries out ``request`` (see the module docstring)."""
    behaviour = check_push(request)
    primitive = make_primitive(behaviour.primitive)
    side = request.arm
    direction = np.array([math.cos(request.heading_rad), math.sin(request.heading_rad)])
    rpy = primitive.hand_rpy(request.heading_rad + behaviour.facing_rad)
    height = config.table_height_m + primitive.hand_height_m(request.object_height_m)
    start = np.array([request.start_x_m, request.start_y_m]) - primitive.standoff_m * direction
    end = start + (primitive.standoff_m + request.length_m) * direction
    above = height + config.approach_clearance_m
    if behaviour.from_above:  # the fingertips reach about 4 cm below the overhead hand's tool frame
        above = max(above, config.table_height_m + request.object_height_m + PULL_CLEARANCE_M + 0.04)
    above = max(above, config.table_height_m + request.clearance_height_m)
    gap = primitive.gripper_width_m
    thickness = getattr(primitive, "finger_thickness_m", None)
    if request.width_m > 0 and thickness is not None:
        gap = float(np.clip(request.width_m - 2 * SIDE_MARGIN_M - 2 * thickness, 0.0, gap))
    try:
        try:  # in joint space to above the table's corner on the arm's side, then in a straight line over the scene
            arm.move(side, pose_command((*ASIDE_XY[side], above), rpy, joint_space=True, gripper_width_m=gap))
            arm.move(side, pose_command((*start, above), rpy, speed_mps=config.move_speed_mps))
        except MotionFailed:  # that way out of reach: in joint space from where the hand is
            arm.move(side, pose_command((*start, above), rpy, joint_space=True, gripper_width_m=gap))
    except MotionFailed as failure:  # the hand may be at the corner: back to the ready pose either way
        return _ended(arm, side, config, "unreachable" if failure.kind == "rejected" else "blocked", str(failure), 0.0,
                      above)
    try:
        arm.move(side, pose_command((*start, height), rpy, speed_mps=0.05))
    except MotionFailed as stopped:
        if stopped.kind != "blocked" or stopped.distance_m > config.contact_tolerance_m:
            return _ended(arm, side, config, "blocked", str(stopped), 0.0, above)
    began = hand_position(arm.states[side])[:2]
    outcome, reason = "pushed", ""
    try:
        arm.move(side, pose_command((*end, height), rpy, speed_mps=request.speed_mps))
    except MotionFailed as stopped:
        outcome, reason = ("unreachable" if stopped.kind == "rejected" else "stopped"), str(stopped)
    pushed = float((hand_position(arm.states[side])[:2] - began) @ direction)
    return _ended(arm, side, config, outcome, reason, pushed, above)


def _ended(arm: ArmPort, side: str, config: BehaviourConfig, outcome: str, reason: str, pushed_m: float,
           up_to_z_m: float | None = None) -> PushResult:
    retreated = retreat(arm, side, config, up_to_z_m, ASIDE_XY[side])
    return PushResult(outcome=outcome, reason=reason, arm=side, pushed_m=max(0.0, pushed_m), retreated=retreated,
                      end_stamp_ns=arm.states[side].header.stamp_ns)


__all__ = ["ASIDE_XY", "PULL_CLEARANCE_M", "PUSH_BEHAVIOURS", "SIDE_MARGIN_M", "PushBehaviour", "PushRejected", "check_push", "run_push"]
