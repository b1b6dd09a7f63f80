"""The demo publisher worker: owns a sim clock and publishes a synthetic RGB-D scene for ``duration_s``.

Each tick (``rate_hz``, free-running on the wall clock) it publishes the clock, a colour and a depth image, the
camera calibration, a point cloud, the frame tree and a scene marker; every ``episode_s`` of sim time it closes one
episode and opens the next; once a second it queries its own echo service, so the log holds query traffic. It
is done after ``duration_s`` of sim time. Everything is drawn from ``seed``.
"""

from __future__ import annotations

import logging
import threading
import time

import msgspec
import numpy as np

from bus.base import Bus
from bus.errors import QueryError
from schemas.base import NS_PER_S, Header
from schemas.demo import EchoReply, EchoRequest
from schemas.geometry import FrameTransform, FrameTransforms, Pose, Quaternion, Vector3
from schemas.meta import Clock, EpisodeEvent
from schemas.sensors import CameraCalibration, DepthImage, PointCloud, RawImage
from schemas.topics import (CAMERA_COLOR, CAMERA_DEPTH, CAMERA_INFO, CAMERA_POINTS, CLOCK, DEMO_ECHO, EPISODE,
                            SCENE_MARKERS, TF)
from schemas.visualization import Color, CubePrimitive, SceneEntity, SceneUpdate
from workers.demo.scene import DemoCamera, back_project, box_centre, render

log = logging.getLogger("pushlab.demo")

CAMERA_FRAME = "demo_camera_optical_frame"
WORLD_FRAME = "world"


class DemoConfig(msgspec.Struct, kw_only=True):
    """The demo scene.

    Attributes:
        duration_s: Sim time to run, seconds.
        rate_hz: Ticks per second (sim and wall).
        width: Image columns, pixels.
        height: Image rows, pixels.
        episode_s: Sim seconds per episode.
        depth_noise_m: Standard deviation of depth noise, metres.
        seed: Seed of the noise.
    """

    duration_s: float = 5.0
    rate_hz: float = 15.0
    width: int = 320
    height: int = 240
    episode_s: float = 2.5
    depth_noise_m: float = 0.001
    seed: int = 0


class Demo:
    """The demo publisher (see the module docstring)."""

    name = "demo"

    def __init__(self, config: DemoConfig | None = None) -> None:
        self.config = config or DemoConfig()
        self.done = threading.Event()
        self.exit_code = 0
        self.ticks = 0
        self.echoes = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._bus: Bus | None = None

    def attach_services(self, bus: Bus) -> None:
        """Serves the echo service on ``bus`` (what `attach` does before it starts publishing)."""
        self._bus = bus
        bus.serve(DEMO_ECHO, lambda request: EchoReply(text=request.text, served_by=self.name))

    def attach(self, bus: Bus) -> None:
        """Serves the echo service and starts publishing."""
        self.attach_services(bus)
        self._thread = threading.Thread(target=self._run, name="demo", daemon=True)
        self._thread.start()

    def step(self, tick: int, rng: np.random.Generator) -> None:
        """Publishes everything of one tick (the whole demo is these calls, in order)."""
        bus, config = self._bus, self.config
        camera = DemoCamera(config.width, config.height)
        stamp_ns = int(round(tick * NS_PER_S / config.rate_hz))
        t_s = stamp_ns / NS_PER_S
        episode_ticks = max(1, int(round(config.episode_s * config.rate_hz)))
        episode = tick // episode_ticks
        bus.publish(CLOCK, Clock(header=Header(stamp_ns=stamp_ns), tick=tick))
        if tick % episode_ticks == 0:
            if tick:
                bus.publish(EPISODE, EpisodeEvent(episode_id=f"demo/{episode - 1}", event="end", seed=config.seed))
            bus.publish(EPISODE, EpisodeEvent(episode_id=f"demo/{episode}", event="start", seed=config.seed,
                                              description="a box circling on a table"))
        rgb, depth = render(camera, t_s, rng, noise_m=config.depth_noise_m)
        bus.publish(CAMERA_COLOR, RawImage.from_array(rgb, "rgb8", header=Header(frame_id=CAMERA_FRAME)))
        bus.publish(CAMERA_DEPTH, DepthImage.from_metres(depth, header=Header(frame_id=CAMERA_FRAME)))
        bus.publish(CAMERA_INFO, CameraCalibration.pinhole(camera.width, camera.height, camera.fx, camera.fx,
                                                           camera.cx, camera.cy, header=Header(frame_id=CAMERA_FRAME)))
        bus.publish(CAMERA_POINTS, PointCloud.from_arrays(**back_project(camera, depth),
                                                          header=Header(frame_id=CAMERA_FRAME)))
        # The camera 1 m above the world origin, looking down: optical z along world -z.
        camera_tf = FrameTransform(parent_frame_id=WORLD_FRAME, child_frame_id=CAMERA_FRAME,
                                   translation=Vector3(0.0, 0.0, camera.height_m), rotation=Quaternion(1.0, 0.0, 0.0, 0.0))
        camera_tf.timestamp = camera_tf.timestamp.from_ns(stamp_ns)
        bus.publish(TF, FrameTransforms(transforms=[camera_tf]))
        bx, by = box_centre(t_s)
        marker = SceneUpdate(header=Header(frame_id=WORLD_FRAME), entities=[SceneEntity(
            id="box", cubes=[CubePrimitive(pose=Pose(position=Vector3(bx, -by, 0.04)), size=Vector3(0.08, 0.08, 0.08),
                                           color=Color(0.8, 0.15, 0.15, 0.8))])])
        marker.header.stamp_ns = stamp_ns
        bus.publish(SCENE_MARKERS, marker.stamp_entities())
        if tick % max(1, int(round(config.rate_hz))) == 0:
            try:
                reply = bus.query(DEMO_ECHO, EchoRequest(text=f"tick {tick}"), timeout_s=2.0)
                self.echoes += reply.text == f"tick {tick}"
            except QueryError as error:
                log.warning("echo query failed: %s", error)

    def _run(self) -> None:
        config = self.config
        rng = np.random.default_rng(config.seed)
        total = int(round(config.duration_s * config.rate_hz))
        started = time.monotonic()
        try:
            for tick in range(total + 1):
                if self._stop.is_set():
                    break
                self.step(tick, rng)
                self.ticks = tick + 1
                delay = started + (tick + 1) / config.rate_hz - time.monotonic()
                if delay > 0 and self._stop.wait(delay):
                    break
            else:
                episode_ticks = max(1, int(round(config.episode_s * config.rate_hz)))
                self._bus.publish(EPISODE, EpisodeEvent(episode_id=f"demo/{total // episode_ticks}", event="end",
                                                        seed=config.seed))
        except Exception:
            log.exception("demo failed")
            self.exit_code = 1
        finally:
            log.info("demo published %d ticks, %d echo replies", self.ticks, self.echoes)
            self.done.set()

    def close(self) -> None:
        """Stops publishing; idempotent."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5)
