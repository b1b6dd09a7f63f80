"""A stand-in for the simulator, the segmenter and the executor's pushes on an in-memory bus, for the singulation
planner's worker tests: boxes on a table seen by the synthetic camera (`synthetic_depth`), no renderer, no physics.

It answers lockstep arm commands with the sim clock (naming the newest camera frame, as the simulator does) and
both arms' states, and every ``frame_every`` ticks publishes the camera's colour and depth and the segmenter's
clusters of that frame. It serves ``planning/push_request``: a start farther
than ``reach_x_m`` is ``unreachable``; otherwise the box whose footprint holds the point just past the start along
the push slides the push's length along it (a box it then meets is not moved: the tests keep pushes clear).
"""

from __future__ import annotations

import math

import numpy as np

from schemas.base import Header
from schemas.geometry import Pose
from schemas.meta import Clock
from schemas.perception import Clusters
from schemas.planning import PushRequest, PushResult
from schemas.sensors import DepthImage, RawImage
from schemas.sim import ArmCommand, ArmState
from schemas.topics import (ARM_COMMAND, ARM_STATE, CAMERA_COLOR, CAMERA_DEPTH, CLOCK, PERCEPTION_CLUSTERS,
                            PLANNING_PUSH_REQUEST)
from tests.support.synthetic_depth import Box, SyntheticCamera
from workers.segmenter.messages import cluster_message, table_message
from workers.segmenter.segmentation import segment

TICK_NS = 33_333_333


class SyntheticTable:
    """See the module docstring.

    Attributes:
        boxes: The boxes, moved by pushes.
        pushes: Every push request served.
    """

    def __init__(self, boxes: list[Box], reach_x_m: float = 0.9, frame_every: int = 3) -> None:
        self.boxes, self.reach_x_m, self.frame_every = boxes, reach_x_m, frame_every
        self.pushes: list[PushRequest] = []
        self.tick = 0
        self._commands: dict[str, int] = {}
        self._camera_stamp_ns: int | None = None
        self.bus = None

    def attach(self, bus) -> None:
        self.bus = bus
        for side in "lr":
            bus.subscribe(ARM_COMMAND[side], lambda command, side=side: self._on_command(side, command))
        bus.serve(PLANNING_PUSH_REQUEST, self._push)

    def _on_command(self, side: str, command: ArmCommand) -> None:
        self._commands[side] = command.tick
        if set(self._commands) == {"l", "r"} and len(set(self._commands.values())) == 1:
            self.tick = command.tick
            self._commands.clear()
            stamp = self.tick * TICK_NS
            frame = self.tick % self.frame_every == 0
            if frame:
                self._camera_stamp_ns = stamp
            self.bus.publish(CLOCK, Clock(header=Header(stamp_ns=stamp), tick=self.tick, lockstep=True,
                                          camera_stamp_ns=self._camera_stamp_ns))
            for arm in "lr":
                self.bus.publish(ARM_STATE[arm], ArmState(header=Header(stamp_ns=stamp), tick=self.tick,
                                                          joint_names=[], positions_rad=[], velocities_radps=[],
                                                          hand=Pose()))
            if frame:
                self._frame(stamp)

    def _frame(self, stamp: int) -> None:
        camera = SyntheticCamera(boxes=self.boxes)
        depth, colour = camera.render()
        segmentation = segment(depth, camera.intrinsics, camera.pose)
        header = lambda: Header(stamp_ns=stamp, frame_id="head_mount_kinect_rgb_optical_frame")  # noqa: E731
        self.bus.publish(CAMERA_COLOR, RawImage.from_array(colour, "rgb8", header=header()))
        self.bus.publish(CAMERA_DEPTH, DepthImage.from_array(depth, "32FC1", header=header()))
        self.bus.publish(PERCEPTION_CLUSTERS, Clusters(
            header=Header(stamp_ns=stamp, frame_id="base_footprint"), table=table_message(segmentation.table),
            clusters=[cluster_message(i, c) for i, c in enumerate(segmentation.clusters)],
            image_width=camera.width, image_height=camera.height))

    def _push(self, request: PushRequest) -> PushResult:
        self.pushes.append(request)
        stamp = self.tick * TICK_NS
        if request.start_x_m > self.reach_x_m:
            return PushResult(outcome="unreachable", arm=request.arm, end_stamp_ns=stamp)
        direction = np.array([math.cos(request.heading_rad), math.sin(request.heading_rad)])
        probe = np.array([request.start_x_m, request.start_y_m]) + 0.015 * direction
        for box in self.boxes:
            c, s = math.cos(box.yaw), math.sin(box.yaw)
            local = np.array([[c, s], [-s, c]]) @ (probe - [box.x, box.y])
            if abs(local[0]) <= box.size[0] / 2 and abs(local[1]) <= box.size[1] / 2:
                box.x += request.length_m * direction[0]
                box.y += request.length_m * direction[1]
                break
        return PushResult(outcome="pushed", arm=request.arm, pushed_m=request.length_m, end_stamp_ns=stamp)
