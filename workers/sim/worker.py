"""The simulator worker: owns the sim clock, steps the PR2 world, and speaks the bus.

Each control tick (``control_rate_hz``, 30 Hz by default) it:

1. gathers the arm commands: in lockstep, it waits for every arm in ``lockstep_arms`` to send the command for
   this tick (up to ``lockstep_timeout_s``); free-running, it uses the latest command, zeroed when older than
   ``command_timeout_s`` (a watchdog: an arm never keeps moving on a lost stream);
2. runs the Cartesian controller and the physics at ``physics_rate_hz`` (240 Hz) under the held commands: a hand
   twist, or a pose move along a straight line (to a given pose or to the arm's ready pose), and the gripper width;
3. publishes the clock, each arm's state, the ground truth and, every ``camera_every_ticks`` ticks in rendering
   mode, colour, depth, calibration, self-mask and the camera pose.

An arm without a valid command for a tick holds still, and its state says why (``rejected``, with the reason): no
command in time, or a command `arm_commands` refuses (a twist or pose that is not finite, a pose out of the arm's
reach by inverse kinematics within the joint limits, a gripper width out of range). Arms start in their ready pose.
Services (reset, spawn, remove, set pose, list) answer on the bus; a bad request (unknown object, a place off the
table) gets an error reply naming the problem, and the simulator keeps running. One lock serialises ticks and
service calls, so every service acts between two ticks.

In lockstep the episode depends only on the seed and the commands, however slow the machine is.
"""

from __future__ import annotations

import logging
import threading
import time

import msgspec
import numpy as np

from bus.base import Bus
from bus.config import FRAME_PUBLISHER_POOL_MB
from bus.errors import ServiceError
from schemas.base import Header
from schemas.geometry import FrameTransform, FrameTransforms, Pose
from schemas.meta import Clock
from schemas.sensors import DEPTH_ENCODINGS, CameraCalibration, DepthImage, RawImage
from schemas.sim import ArmCommand, ArmState, ObjectPose, ObjectPoses, SimReply
from schemas.topics import (ARM_COMMAND, ARM_STATE, CAMERA_COLOR, CAMERA_DEPTH, CAMERA_INFO, CAMERA_SELF_MASK, CLOCK,
                            SIM_LIST, SIM_REMOVE, SIM_RESET, SIM_SET_POSE, SIM_SPAWN, TF, TRUTH_OBJECTS)
from workers.geometry import from_wxyz, pose_message
from workers.sim.arm_commands import ArmMotion, CommandChecker, CommandRejected
from workers.sim.cartesian_control import REJECTED, TRACKING, ControlStep
from workers.sim.objects import ObjectError
from workers.sim.pr2_model import arm_joint_names
from workers.sim.scenarios import Workspace, place_single, place_touching
from workers.sim.scene import SceneConfig, SimScene

log = logging.getLogger("pushlab.sim")

ROOT_FRAME = "base_footprint"
CAMERA_FRAME = "head_mount_kinect_rgb_optical_frame"


POSE_MOVES = ("pose", "ready", "joint")  # `workers.sim.arm_commands.ArmMotion.kind` of a move to a pose

class SimulatorConfig(msgspec.Struct, kw_only=True):
    """The simulator worker.

    Attributes:
        render: Render the Kinect (needs a Vulkan device); physics only otherwise.
        control_rate_hz: Control ticks per second of sim time.
        physics_rate_hz: Physics steps per second of sim time (240 or more).
        camera_every_ticks: Publish camera frames every this many ticks (30 Hz at 30 Hz control).
        camera_during_moves: Render while an arm makes a pose move (``pose``, ``ready`` or ``joint``: the approach
            and the retreat of a behaviour, which read no frame). Off (experiments), the camera skips those ticks
            and renders on the first tick after them, whatever its phase, so the next behaviour sees the scene as
            it is now; every other tick is as with it on.
        camera_width: Image columns.
        camera_height: Image rows.
        depth_noise: Kinect axial depth noise.
        depth_encoding: ``16UC1`` millimetres (half the bytes of ``32FC1`` metres, lossless to 0.5 mm; what
            Foxglove shows either way) or ``32FC1``.
        lockstep: Wait for each tick's commands (deterministic); free-running otherwise, paced by the wall clock.
        lockstep_arms: The arms whose commands a lockstep tick waits for.
        lockstep_timeout_s: How long a lockstep tick waits, wall seconds.
        command_timeout_s: Free-running: a command older than this (sim seconds) is dropped to zero.
        seed: Seed of the starting scene and of the camera noise.
        objects: Library objects of the starting scene (one: placed alone; several: touching).
        max_ticks: Stop after this many ticks (None: run until stopped).
    """

    render: bool = False
    control_rate_hz: float = 30.0
    physics_rate_hz: float = 240.0
    camera_every_ticks: int = 1
    camera_during_moves: bool = True
    camera_width: int = 640
    camera_height: int = 480
    depth_noise: bool = False
    depth_encoding: str = "16UC1"
    lockstep: bool = True
    lockstep_arms: list[str] = msgspec.field(default_factory=lambda: ["l", "r"])
    lockstep_timeout_s: float = 1.0
    command_timeout_s: float = 0.2
    seed: int = 0
    objects: list[str] = []
    max_ticks: int | None = None


def _pose(sapien_pose) -> Pose:
    """The `Pose` message of a SAPIEN pose (whose quaternion is (w, x, y, z))."""
    return pose_message(sapien_pose.p, from_wxyz(sapien_pose.q))


class Simulator:
    """The simulator worker (see the module docstring)."""

    name = "sim"
    shared_memory_pool_mb = FRAME_PUBLISHER_POOL_MB  # it publishes the camera's frames

    def __init__(self, config: SimulatorConfig | None = None) -> None:
        self.config = config or SimulatorConfig()
        if self.config.physics_rate_hz < 240.0:
            raise ValueError(f"physics needs 240 Hz or more, got {self.config.physics_rate_hz}")
        for side in self.config.lockstep_arms:
            arm_joint_names(side)  # an unknown arm fails here, with its name
        if self.config.depth_encoding not in DEPTH_ENCODINGS:
            raise ValueError(f"depth_encoding is one of {', '.join(DEPTH_ENCODINGS)}, "
                             f"not {self.config.depth_encoding!r}")
        self.substeps = max(1, int(round(self.config.physics_rate_hz / self.config.control_rate_hz)))
        self.done = threading.Event()
        self.exit_code = 0
        self.tick = 0
        self._lock = threading.RLock()
        self._commands: dict[str, ArmCommand] = {}
        self._command_time_ns: dict[str, int] = {}
        self._arrived = threading.Condition()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._bus: Bus | None = None
        self.world: SimScene | None = None
        self.camera = None
        self._commands_checker = CommandChecker()

    # --- set-up ---------------------------------------------------------------------------------------------------
    def attach(self, bus: Bus) -> None:
        """Builds the world, subscribes to the arm commands, serves the services and starts ticking."""
        self._bus = bus
        self._build_world(self.config.seed, list(self.config.objects))
        for side in ("l", "r"):
            bus.subscribe(ARM_COMMAND[side], lambda command, side=side: self._on_command(side, command))
        bus.serve(SIM_RESET, self._serve_reset)
        bus.serve(SIM_SPAWN, self._serve_spawn)
        bus.serve(SIM_REMOVE, self._serve_remove)
        bus.serve(SIM_SET_POSE, self._serve_set_pose)
        bus.serve(SIM_LIST, lambda request: self._reply())
        self._thread = threading.Thread(target=self._run, name="sim", daemon=True)
        self._thread.start()

    def _build_world(self, seed: int, objects: list[str]) -> None:
        config = self.config
        self.world = SimScene(SceneConfig(render=config.render, timestep_s=1.0 / config.physics_rate_hz))
        self.world.arms_to_ready()
        self.controllers = {side: self.world.robot.arm_controller(side) for side in ("l", "r")}
        self.status = {side: ("idle", "") for side in ("l", "r")}
        self.motion = {side: "hold" for side in ("l", "r")}
        self._camera_paused = False  # frames skipped during a pose move (camera_during_moves off)
        self.arrived = {side: False for side in ("l", "r")}
        self._camera_stamp_ns: int | None = None  # the newest frame's sim time, as the clock tells it
        if config.render:
            from workers.sim.camera import CameraConfig, KinectCamera

            self.camera = KinectCamera(self.world, CameraConfig(width=config.camera_width, height=config.camera_height,
                                                                depth_noise=config.depth_noise, seed=seed))
        if len(objects) == 1:
            place_single(self.world, objects[0], seed)
        elif objects:
            place_touching(self.world, objects, seed)

    # --- commands ---------------------------------------------------------------------------------------------------
    def _on_command(self, side: str, command: ArmCommand) -> None:
        with self._arrived:
            self._commands[side] = command
            self._command_time_ns[side] = self.world.time_ns if self.world else 0
            self._arrived.notify_all()

    def _gather(self, tick: int) -> dict[str, ArmMotion | None]:
        """What each arm does this tick, or None (hold still) with the reason recorded in its status."""
        config = self.config
        if config.lockstep:
            deadline = time.monotonic() + config.lockstep_timeout_s
            with self._arrived:
                while not self._stop.is_set():
                    waiting = [s for s in config.lockstep_arms
                               if s not in self._commands or self._commands[s].tick < tick]
                    remaining = deadline - time.monotonic()
                    if not waiting or remaining <= 0:
                        break
                    self._arrived.wait(min(remaining, 0.05))
        motions: dict[str, ArmMotion | None] = {}
        with self._arrived:
            for side in ("l", "r"):
                command = self._commands.get(side)
                if command is None:
                    motions[side] = None
                    if config.lockstep and side in config.lockstep_arms:
                        self.status[side] = (REJECTED, f"no command for tick {tick} within {config.lockstep_timeout_s:g} s")
                    continue
                stale = (command.tick < tick) if config.lockstep else (
                    self.world.time_ns - self._command_time_ns[side] > config.command_timeout_s * 1e9)
                if stale:
                    motions[side] = None
                    self.status[side] = (REJECTED, f"no command for tick {tick}" if config.lockstep
                                         else f"last command older than {config.command_timeout_s:g} s")
                    continue
                try:
                    motions[side] = self._commands_checker.motion(self.world, side, command)
                except CommandRejected as rejection:
                    motions[side] = None
                    self.status[side] = (REJECTED, str(rejection))
        return motions

    # --- the tick -------------------------------------------------------------------------------------------------------
    def step_tick(self) -> None:
        """One control tick: gather, control and step, publish (the loop calls it; tests may call it directly)."""
        motions = self._gather(self.tick + 1)
        with self._lock:
            world, robot = self.world, self.world.robot
            dt = world.config.timestep_s
            for side, motion in motions.items():
                self.motion[side] = "hold" if motion is None else motion.kind
                if motion is not None and motion.gripper_width_m is not None:
                    robot.command_gripper(side, motion.gripper_width_m)
            for _ in range(self.substeps):
                for side, motion in motions.items():
                    if motion is None:
                        continue
                    pose = robot.link_pose(robot.hand_link(side)).to_transformation_matrix()
                    qpos = robot.articulation.get_qpos()
                    q = qpos[robot.arm_joint_indices(side)]
                    if motion.kind == "joint":
                        step = self._joint_step(side, motion, q)
                        self.status[side] = (step.status, step.reason)
                        robot.apply_arm_velocities(side, step.joint_velocities, dt)
                        continue
                    controller, jacobian = self.controllers[side], robot.hand_jacobian(side, qpos)
                    if motion.kind == "twist":  # a push: joints held back are solved around (a pose move stops)
                        step = controller.step(motion.twist, jacobian, pose[:3, 3], pose[:3, :3], q, dt,
                                               robot.held_back(side, qpos))
                    else:
                        step = controller.step_toward(motion.target[:3, 3], motion.target[:3, :3], motion.speed_mps,
                                                      motion.angular_speed_radps, jacobian, pose[:3, 3], pose[:3, :3],
                                                      q, dt)
                    self.status[side] = (step.status, step.reason)
                    robot.apply_arm_velocities(side, step.joint_velocities, dt)
                world.step()
            for side, motion in motions.items():
                if motion is None:  # holding still: the desired pose follows the hand, so a later command starts clean
                    self.controllers[side].desired_position = None
                    self.arrived[side] = False
                elif motion.kind == "twist":
                    self.arrived[side] = False
                elif motion.kind == "joint":
                    self.controllers[side].desired_position = None  # later Cartesian motion starts from here
                    q = robot.articulation.get_qpos()[robot.arm_joint_indices(side)]
                    self.arrived[side] = bool(np.max(np.abs(self._joint_error(side, motion, q))) < 0.01)
                else:
                    pose = robot.link_pose(robot.hand_link(side)).to_transformation_matrix()
                    self.arrived[side] = self.controllers[side].arrived(motion.target[:3, 3], motion.target[:3, :3],
                                                                        pose[:3, 3], pose[:3, :3])
            self.tick += 1
            self._publish()

    def _joint_error(self, side: str, motion: ArmMotion, q: np.ndarray) -> np.ndarray:
        error = motion.joints - q
        continuous = ~np.isfinite(self.controllers[side].lower)
        error[continuous] = (error[continuous] + np.pi) % (2 * np.pi) - np.pi  # the short way round
        return error

    def _joint_step(self, side: str, motion: ArmMotion, q: np.ndarray) -> ControlStep:
        """A joint-space move: every joint toward its target, the fastest at ``angular_speed_radps``."""
        error = self._joint_error(side, motion, q)
        qdot = 5.0 * error
        fastest = float(np.max(np.abs(qdot)))
        if fastest > motion.angular_speed_radps:
            qdot *= motion.angular_speed_radps / fastest
        return ControlStep(qdot, TRACKING, "")

    def _publish(self) -> None:
        bus, world, robot, tick = self._bus, self.world, self.world.robot, self.tick
        frame = self.camera is not None and tick % self.config.camera_every_ticks == 0
        if self.camera is not None and not self.config.camera_during_moves:
            moving = any(kind in POSE_MOVES for kind in self.motion.values())
            frame = not moving and (frame or self._camera_paused)
            self._camera_paused = moving
        if frame:
            self._camera_stamp_ns = world.time_ns
        bus.publish(CLOCK, Clock(header=Header(stamp_ns=world.time_ns), tick=tick, lockstep=self.config.lockstep,
                                 camera_stamp_ns=self._camera_stamp_ns))
        qpos, qvel = robot.articulation.get_qpos(), robot.articulation.get_qvel()
        for side in ("l", "r"):
            indices = robot.arm_joint_indices(side)
            status, reason = self.status[side]
            bus.publish(ARM_STATE[side], ArmState(
                header=Header(frame_id=ROOT_FRAME), tick=tick, joint_names=list(arm_joint_names(side)),
                positions_rad=[float(v) for v in qpos[indices]], velocities_radps=[float(v) for v in qvel[indices]],
                hand=_pose(robot.link_pose(robot.hand_link(side))), gripper_width_m=robot.gripper_width(side),
                motion=self.motion[side], arrived=self.arrived[side], status=status, reason=reason))
        bus.publish(TRUTH_OBJECTS, ObjectPoses(header=Header(frame_id=ROOT_FRAME), tick=tick, objects=self._placed()))
        if frame:
            self._publish_camera()

    def _publish_camera(self) -> None:
        bus, frame, config = self._bus, self.camera.capture(), self.camera.config
        header = lambda: Header(frame_id=CAMERA_FRAME)  # noqa: E731  (a fresh header per message)
        bus.publish(CAMERA_COLOR, RawImage.from_array(frame.rgb, "rgb8", header=header()))
        bus.publish(CAMERA_DEPTH, DepthImage.from_metres(frame.depth_m, self.config.depth_encoding,
                                                         header=header()))
        bus.publish(CAMERA_SELF_MASK, RawImage.from_array(frame.self_mask.astype(np.uint8) * 255, "mono8",
                                                          header=header()))
        bus.publish(CAMERA_INFO, CameraCalibration.pinhole(config.width, config.height, config.fx, config.fy,
                                                           config.cx, config.cy, header=header()))
        optical = _pose(self.world.robot.link_pose(CAMERA_FRAME))
        transform = FrameTransform(parent_frame_id=ROOT_FRAME, child_frame_id=CAMERA_FRAME,
                                   translation=optical.position, rotation=optical.orientation)
        bus.publish(TF, FrameTransforms(transforms=[transform]))

    def _run(self) -> None:
        period = 1.0 / self.config.control_rate_hz
        started = time.monotonic()
        try:
            while not self._stop.is_set():
                if self.config.max_ticks is not None and self.tick >= self.config.max_ticks:
                    break
                self.step_tick()
                if not self.config.lockstep:
                    delay = started + self.tick * period - time.monotonic()
                    if delay > 0:
                        self._stop.wait(delay)
        except Exception:
            log.exception("the simulator failed at tick %d", self.tick)
            self.exit_code = 1
        finally:
            self.done.set()

    # --- services ---------------------------------------------------------------------------------------------------------
    def _placed(self) -> list[ObjectPose]:
        return [ObjectPose(object_id=i, name=o.spec.name, pose=_pose(self.world.object_pose(i)))
                for i, o in self.world.objects.items()]

    def _reply(self, object_ids: list[str] | None = None) -> SimReply:
        with self._lock:
            return SimReply(object_ids=object_ids or [], placed=self._placed(), library=sorted(self.world.library))

    def _guarded(self, action):
        try:
            with self._lock:
                return action()
        except ObjectError as error:
            raise ServiceError("bad_request", str(error)) from None

    def _serve_reset(self, request) -> SimReply:
        def reset():
            for object_id in list(self.world.objects):
                self.world.remove(object_id)
            self.world.arms_to_ready()
            for controller in self.controllers.values():
                controller.desired_position = None
            if request.region and len(request.region) != 4:
                raise ObjectError(f"a region is (x_min, x_max, y_min, y_max), got {list(request.region)}")
            workspace = Workspace(*request.region) if request.region else Workspace()
            if len(request.objects) == 1:
                return [place_single(self.world, request.objects[0], request.seed, workspace)]
            return place_touching(self.world, list(request.objects), request.seed, workspace) \
                if request.objects else []

        return self._reply(self._guarded(reset))

    def _serve_spawn(self, request) -> SimReply:
        return self._reply([self._guarded(lambda: self.world.spawn(request.name, request.x_m, request.y_m,
                                                                   request.yaw_rad))])

    def _serve_remove(self, request) -> SimReply:
        self._guarded(lambda: self.world.remove(request.object_id))
        return self._reply([request.object_id])

    def _serve_set_pose(self, request) -> SimReply:
        if request.x_m is None or request.y_m is None:
            raise ServiceError("bad_request", "set_pose needs x_m and y_m")
        self._guarded(lambda: self.world.set_pose(request.object_id, request.x_m, request.y_m, request.yaw_rad))
        return self._reply([request.object_id])

    def close(self) -> None:
        """Stops ticking; idempotent."""
        self._stop.set()
        with self._arrived:
            self._arrived.notify_all()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=10)
