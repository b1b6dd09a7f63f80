"""Simulator messages: arm commands and states, ground-truth object poses, and the simulator's services."""

from __future__ import annotations

import msgspec

from schemas.base import Message
from schemas.geometry import Pose


class ArmCommand(Message, kw_only=True):
    """What one arm does this tick, held until the next command (topic ``sim/arm/<side>/cmd``).

    One of three motions: a hand twist (the default), a pose move along a straight line to ``pose``, or a pose move
    to the arm's ready pose (``ready``). A pose move continues over the ticks that repeat its command; the arm's
    state says when it has ``arrived``. A pose out of reach is rejected and the arm holds still.

    Attributes:
        tick: The control tick this command is for; in lockstep the simulator waits for it.
        v_x_mps: Hand velocity along the torso x axis, m/s.
        v_y_mps: Hand velocity along the torso y axis, m/s.
        v_z_mps: Hand velocity along the torso z axis, m/s.
        w_z_radps: Hand rotation rate about the vertical, rad/s (the other two rotations are held).
        pose: Target of a pose move: the gripper tool frame in ``base_footprint``.
        ready: Move to the arm's ready pose (beside the table, outside the camera's image).
        speed_mps: Speed of a pose move along its line.
        angular_speed_radps: Rate at which a pose move turns the hand (in joint space: the fastest joint's rate).
        joint_space: Make the pose move in joint space: the joints go straight to an inverse-kinematics solution of
            the pose (for large reorientations, such as bringing the fingers down over the table, where a straight
            line of the hand would cross a joint limit); the hand's path is then not a line.
        gripper_width_m: Drive the fingers to this gap (0 closes, 0.09 at most); None leaves them as they are.
    """

    schema_name = "pushlab.sim.ArmCommand"

    tick: int
    v_x_mps: float = 0.0
    v_y_mps: float = 0.0
    v_z_mps: float = 0.0
    w_z_radps: float = 0.0
    pose: Pose | None = None
    ready: bool = False
    speed_mps: float = 0.1
    angular_speed_radps: float = 1.0
    joint_space: bool = False
    gripper_width_m: float | None = None


class ArmState(Message, kw_only=True):
    """One arm after a tick (topic ``sim/arm/<side>/state``).

    Attributes:
        tick: The control tick.
        joint_names: The seven arm joints, shoulder to wrist.
        positions_rad: Joint positions.
        velocities_radps: Joint velocities.
        hand: The gripper tool frame in the torso-aligned robot frame (``base_footprint``).
        gripper_width_m: The gap between the finger pads, m.
        motion: What the arm did this tick: ``twist``, ``pose``, ``ready`` or ``hold``.
        arrived: A pose move is done (the hand is on its target).
        status: ``tracking``, ``at_limit``, ``held`` (a joint held back, solved around), ``saturated``, ``rejected``
            or ``idle`` (no command yet).
        reason: Why, for anything but tracking and idle.
    """

    schema_name = "pushlab.sim.ArmState"

    tick: int
    joint_names: list[str]
    positions_rad: list[float]
    velocities_radps: list[float]
    hand: Pose
    gripper_width_m: float = 0.0
    motion: str = "hold"
    arrived: bool = False
    status: str = "idle"
    reason: str = ""


class ObjectPose(msgspec.Struct, kw_only=True):
    """Where one object is: its instance id, library name and world pose."""

    object_id: str
    name: str
    pose: Pose


class ObjectPoses(Message, kw_only=True):
    """Ground truth for evaluation only (topic ``truth/objects``); perception and control never read it."""

    schema_name = "pushlab.sim.ObjectPoses"

    tick: int
    objects: list[ObjectPose] = []


class SpawnRequest(Message, kw_only=True):
    """Place library object ``name`` with its footprint centre at (x, y) on the table, heading ``yaw_rad``."""

    schema_name = "pushlab.sim.SpawnRequest"

    name: str
    x_m: float
    y_m: float
    yaw_rad: float = 0.0


class ObjectRequest(Message, kw_only=True):
    """Names one placed object (remove it); with a pose, put it there at rest (the experimenter's "replace")."""

    schema_name = "pushlab.sim.ObjectRequest"

    object_id: str
    x_m: float | None = None
    y_m: float | None = None
    yaw_rad: float = 0.0


class ResetRequest(Message, kw_only=True):
    """Clear the table and return the arms to their start pose; optionally set a scene from ``seed``.

    Attributes:
        seed: The seed of the scene.
        objects: Library names to place; one object is placed alone (ch. 3.6), several touching (ch. 2.3.2).
        region: (x_min, x_max, y_min, y_max) metres where the scene's poses are drawn; empty: the simulator's
            default workspace (`workers.sim.scenarios.Workspace`).
    """

    schema_name = "pushlab.sim.ResetRequest"

    seed: int = 0
    objects: list[str] = []
    region: list[float] = []


class ScenePlacement(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    """One object of a scene file.

    Attributes:
        name: The library object.
        x_m, y_m: Its footprint centre on the table, robot frame.
        yaw_rad: Its heading.
    """

    name: str
    x_m: float
    y_m: float
    yaw_rad: float = 0.0


class Scene(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    """A scene file (YAML or JSON): the objects of a table top and their poses, as a user writes one or the random
    scene generator of ch. 2.3.2 does (`workers.experiments.scenes`).

    Attributes:
        objects: The objects and their poses.
        name: What the scene is (``2-low-texture/3``).
        seed: The seed the generator drew it from (0 for a scene written by hand).
    """

    objects: list[ScenePlacement]
    name: str = ""
    seed: int = 0


class ListObjectsRequest(Message, kw_only=True):
    """Asks for the library and the placed objects."""

    schema_name = "pushlab.sim.ListObjectsRequest"


class SimReply(Message, kw_only=True):
    """The answer of every simulator service.

    Attributes:
        object_ids: Objects created or affected.
        placed: The objects now on the table.
        library: The names in the object library (list requests).
    """

    schema_name = "pushlab.sim.SimReply"

    object_ids: list[str] = []
    placed: list[ObjectPose] = []
    library: list[str] = []
