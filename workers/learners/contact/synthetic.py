"""Synthetic ch. 4 pushes, published as the executor and the simulator would (episode markers, the plan, control
ticks, truth), for tests and benchmarks of the contact learner without a simulator.

Each push meets a 0.20 x 0.08 m box at a contact on its outline and pushes toward its centre. The box drifts
sideways off the push line, and turns, in proportion to the contact's distance from the middle of its side: the
middles of the sides are the best straight-push contacts and the worst rotate-push ones, so a learner has something
to learn. The tracked state is the true one offset by 2 mm.
"""

from __future__ import annotations

import math

import numpy as np

from bus.base import Bus
from schemas.base import Header
from schemas.control import BehaviourPlan, ControlRecord
from schemas.geometry import Pose, Quaternion, Vector3
from schemas.meta import Clock, EpisodeEvent
from schemas.perception import Footprint, ObjectState, Point2, Rectangle2
from schemas.sim import ObjectPose, ObjectPoses
from schemas.topics import CLOCK, CONTROL_PLAN, CONTROL_STEP, EPISODE, TRUTH_OBJECTS
from workers.geometry import resample_closed_polyline

LENGTH_M, WIDTH_M = 0.20, 0.08
TICK_NS = 33_333_333


def box_outline(centre=(0.6, 0.0), length=LENGTH_M, width=WIDTH_M, yaw=0.0, spacing=0.01) -> np.ndarray:
    """(n, 2) points every ``spacing`` around a ``length`` x ``width`` box at ``centre`` turned by ``yaw``,
    counter-clockwise."""
    corners = np.array([[-length / 2, -width / 2], [length / 2, -width / 2], [length / 2, width / 2],
                        [-length / 2, width / 2]])
    rotation = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    return resample_closed_polyline(corners @ rotation.T + np.asarray(centre), spacing)


def _quaternion(yaw: float) -> Quaternion:
    return Quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def publish_push(bus: Bus, index: int, kind: str = "straight", name: str = "box", seed: int = 0,
                 start_ns: int = 0, ticks: int = 30, outcome: str = "timeout") -> int:
    """Publishes push ``index`` (its contact drawn from ``seed`` and ``index``) from sim time ``start_ns``, ending
    with ``outcome``; returns the sim time after it."""
    rng = np.random.default_rng([seed, index])
    yaw = float(rng.uniform(-math.pi, math.pi))
    centre = np.array([0.6, 0.0])
    outline = box_outline(centre, yaw=yaw)
    contact = outline[rng.integers(len(outline))]
    # how far the contact is from the middle of its side, in the box's frame
    local = (contact - centre) @ np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    off_middle = abs(local[1]) if abs(abs(local[0]) - LENGTH_M / 2) < 1e-6 else abs(local[0])
    direction = (centre - contact) / np.linalg.norm(centre - contact)
    side = np.array([-direction[1], direction[0]])
    goal = centre + 0.3 * direction
    labels = {"experiment": "collect_contacts", "object": name, "push_kind": kind, "trial": str(index),
              "contact": "random"}
    episode_id = f"collect_contacts/{name}/{kind}/random/{index}/1"
    stamp = start_ns

    def header() -> Header:
        return Header(stamp_ns=stamp, frame_id="base_footprint")

    bus.publish(CLOCK, Clock(header=header(), tick=stamp // TICK_NS))
    bus.publish(EPISODE, EpisodeEvent(header=header(), episode_id=episode_id, event="start", labels=labels))
    state = ObjectState(x_m=float(centre[0]), y_m=float(centre[1]), theta_rad=yaw)
    footprint = Footprint(boundary=[Point2(float(x), float(y)) for x, y in outline],
                          rectangle=Rectangle2(centre=Point2(*map(float, centre)), length_m=LENGTH_M, width_m=WIDTH_M,
                                               angle_rad=yaw), height_m=0.05)
    bus.publish(CONTROL_PLAN, BehaviourPlan(
        header=header(), behaviour_id=index, episode_id=episode_id, proxy="registered_model",
        controller="rotate_to_heading" if kind == "rotate" else "centroid_alignment", primitive="overhead_push",
        arm="l", track_stamp_ns=stamp, cluster_id=0, object=state, footprint=footprint,
        contact=Point2(*map(float, contact)), hand_start=Point2(*map(float, contact - 0.03 * direction)),
        heading_rad=math.atan2(direction[1], direction[0]), gripper_width_m=0.0, goal_x_m=float(goal[0]),
        goal_y_m=float(goal[1]), goal_theta_rad=yaw + math.pi if kind == "rotate" else None, contact_rule="random"))
    for k in range(1, ticks + 1):
        stamp += TICK_NS
        progress = k / ticks
        position = centre + 0.15 * progress * direction + 0.5 * off_middle * progress ** 2 * side
        theta = yaw + 8.0 * off_middle * progress
        bus.publish(CLOCK, Clock(header=header(), tick=stamp // TICK_NS))
        bus.publish(TRUTH_OBJECTS, ObjectPoses(header=header(), tick=stamp // TICK_NS, objects=[ObjectPose(
            object_id=f"{name}#1", name=name, pose=Pose(position=Vector3(float(position[0]), float(position[1]), 0.75),
                                                        orientation=_quaternion(theta)))]))
        tracked = ObjectState(x_m=float(position[0]) + 0.002, y_m=float(position[1]), theta_rad=theta)
        bus.publish(CONTROL_STEP, ControlRecord(header=header(), behaviour_id=index, tick=stamp // TICK_NS,
                                                proxy="registered_model", controller="centroid_alignment",
                                                primitive="overhead_push", arm="l", object=tracked,
                                                track_stamp_ns=stamp))
    stamp += TICK_NS
    bus.publish(EPISODE, EpisodeEvent(header=header(), episode_id=episode_id, event="end",
                                      labels={**labels, "outcome": outcome, "success": "false"}))
    return stamp


def publish_pushes(bus: Bus, count: int, kinds=("straight", "rotate"), names=("box",), seed: int = 0) -> None:
    """``count`` pushes of each kind and object name, one after another in sim time."""
    stamp = 0
    for name in names:
        for kind in kinds:
            for index in range(count):
                stamp = publish_push(bus, index, kind, name, seed, stamp)
