"""The topic registry: every key of the system and the one message type it carries.

Keys are ``pushlab/<cell>/<domain>/<name>``; ``<name>`` may have several chunks (``camera/color``). A `Topic` is a
stream of one message type; a `Service` is a queryable with one request and one reply type. Both are declared once,
here for the system's own keys, or in the module that owns them (a new worker registers its keys with
`TOPICS.register`). Declaring a second binding for the same key raises at import time.

A service's traffic is recorded on two mirror keys, ``<service key>/_request`` and ``<service key>/_reply``
(`ServiceEvent` messages); names starting with ``_`` are reserved for that.

This module is plain data: the bus (`bus/`) uses it, it never imports the bus.
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass
from typing import Generic, TypeVar

from schemas.base import Message
from schemas.control import BehaviourPlan, BehaviourRequest, BehaviourResult, ControlRecord
from schemas.demo import EchoReply, EchoRequest
from schemas.experiment import Attempt, SingulationTrial
from schemas.geometry import FrameTransforms
from schemas.learning import ContactScoreReply, ContactScoreRequest
from schemas.meta import Clock, EpisodeEvent, RecorderStatus, WorkerConfig, WorkerStatus
from schemas.planning import (PushRequest, PushResult, SingulateRequest, SingulateResult,
                              SingulationState)
from schemas.perception import Clusters, TableModel, TrackedObject, TrackerResetReply, TrackerResetRequest
from schemas.sensors import CameraCalibration, DepthImage, PointCloud, RawImage
from schemas.sim import (ArmCommand, ArmState, ListObjectsRequest, ObjectPoses, ObjectRequest, ResetRequest,
                         SimReply, SpawnRequest)
from schemas.visualization import SceneUpdate

M = TypeVar("M", bound=Message)
R = TypeVar("R", bound=Message)

KEY_PREFIX = "pushlab"
REQUEST_MIRROR = "_request"
REPLY_MIRROR = "_reply"
_CHUNK = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")


class Delivery(enum.Enum):
    """How a topic's publishers behave when a subscriber (or the recorder) is slower than they are.

    RELIABLE: reliable transport, the publisher blocks rather than drops (what the recorder must keep).
    LATEST: the publisher drops stale samples (live previews); the recorder counts the gaps as ``lost``.
    """

    RELIABLE = "reliable"
    LATEST = "latest"


def validate_chunk(chunk: str, what: str) -> str:
    """Returns ``chunk`` if it is a valid key chunk (letters, digits, ``_ . -``, not starting with ``_``)."""
    if not _CHUNK.match(chunk):
        raise ValueError(f"invalid {what} {chunk!r}: use letters, digits, '_', '.', '-' and start with a letter or digit")
    return chunk


def make_key(cell: str, domain: str, name: str) -> str:
    """``pushlab/<cell>/<domain>/<name>`` after validating each part."""
    validate_chunk(cell, "cell name")
    validate_chunk(domain, "domain")
    for chunk in name.split("/"):
        validate_chunk(chunk, "topic name chunk")
    return f"{KEY_PREFIX}/{cell}/{domain}/{name}"


def split_key(key: str) -> tuple[str, str, str] | None:
    """(cell, domain, name) of a pushlab key, or None for a key outside ``pushlab/<cell>/<domain>/<name>``."""
    parts = key.split("/")
    if len(parts) < 4 or parts[0] != KEY_PREFIX:
        return None
    return parts[1], parts[2], "/".join(parts[3:])


class _KeyedByPath:
    """What topics and services share: a ``<domain>/<name>`` path, and a key per cell."""

    domain: str
    name: str

    @property
    def path(self) -> str:
        """``<domain>/<name>``, the key without prefix and cell."""
        return f"{self.domain}/{self.name}"

    def key(self, cell: str) -> str:
        """The full key in ``cell``."""
        return make_key(cell, self.domain, self.name)


@dataclass(frozen=True)
class Topic(_KeyedByPath, Generic[M]):
    """A stream of messages of one type on ``pushlab/<cell>/<domain>/<name>``.

    Attributes:
        domain: First chunk after the cell (``sensors``, ``perception``, ``control``, ``meta``, ...).
        name: The rest of the key (``camera/color``).
        type: The one message type the key carries.
        delivery: Publisher behaviour under back-pressure (`Delivery`).
        doc: One line on what the topic is for.
    """

    domain: str
    name: str
    type: type[M]
    delivery: Delivery = Delivery.RELIABLE
    doc: str = ""


@dataclass(frozen=True)
class Service(_KeyedByPath, Generic[M, R]):
    """A queryable on ``pushlab/<cell>/<domain>/<name>``: one request type in, one reply type (or `ErrorReply`) out.

    Attributes:
        domain: First chunk after the cell.
        name: The rest of the key.
        request: The request message type.
        reply: The reply message type.
        doc: One line on what the service does.
    """

    domain: str
    name: str
    request: type[M]
    reply: type[R]
    doc: str = ""


class TopicRegistry:
    """All declared topics and services, by ``<domain>/<name>`` (the same in every cell)."""

    def __init__(self) -> None:
        self._by_path: dict[str, Topic | Service] = {}

    def register(self, entry: Topic | Service) -> Topic | Service:
        """Declares ``entry``; raises ValueError if its key is taken or invalid. Returns ``entry``."""
        make_key("cell", entry.domain, entry.name)  # validates the parts
        existing = self._by_path.get(entry.path)
        if existing is not None and existing != entry:
            raise ValueError(f"key {entry.path} is already bound to {existing}")
        self._by_path[entry.path] = entry
        return entry

    def resolve(self, key: str) -> Topic | Service | None:
        """The entry a full key belongs to (any cell), or None for undeclared keys."""
        parts = split_key(key)
        return None if parts is None else self._by_path.get(f"{parts[1]}/{parts[2]}")

    def resolve_mirror(self, key: str) -> tuple[Service, str] | None:
        """(service, ``_request`` or ``_reply``) when ``key`` is a service's mirror key, else None."""
        head, _, tail = key.rpartition("/")
        if tail not in (REQUEST_MIRROR, REPLY_MIRROR):
            return None
        entry = self.resolve(head)
        return (entry, tail) if isinstance(entry, Service) else None

    def __iter__(self):
        return iter(sorted(self._by_path.values(), key=lambda e: e.path))


TOPICS = TopicRegistry()


def topic(domain: str, name: str, type_: type[M], delivery: Delivery = Delivery.RELIABLE, doc: str = "") -> Topic[M]:
    """Declares a topic in `TOPICS` and returns it."""
    return TOPICS.register(Topic(domain, name, type_, delivery, doc))  # type: ignore[return-value]


def service(domain: str, name: str, request: type[M], reply: type[R], doc: str = "") -> Service[M, R]:
    """Declares a service in `TOPICS` and returns it."""
    return TOPICS.register(Service(domain, name, request, reply, doc))  # type: ignore[return-value]


# The system's own keys. Domain modules of later workers add theirs beside these.
CLOCK = topic("sim", "clock", Clock, doc="simulation time, published by the simulator every tick")
EPISODE = topic("meta", "episode", EpisodeEvent, doc="episode start and end markers")
WORKER_CONFIG = topic("meta", "worker_config", WorkerConfig, doc="each worker's resolved config, once at start")
# Periodic status is LATEST: a newer one supersedes a dropped one, and a publisher of status never blocks. The
# recorder must not block on its own status, which comes back to it while its queue applies back-pressure.
WORKER_STATUS = topic("meta", "worker_status", WorkerStatus, Delivery.LATEST,
                      doc="worker health and decode-error counts")
RECORDER_STATUS = topic("meta", "recorder_status", RecorderStatus, Delivery.LATEST,
                        doc="recorder counters, about 1 Hz")

CAMERA_COLOR = topic("sensors", "camera/color", RawImage, doc="Kinect-like colour image, rgb8")
CAMERA_DEPTH = topic("sensors", "camera/depth", DepthImage, doc="registered depth, 32FC1 metres")
CAMERA_INFO = topic("sensors", "camera/info", CameraCalibration, doc="camera intrinsics")
CAMERA_POINTS = topic("sensors", "camera/points", PointCloud, doc="back-projected depth as a point cloud")
CAMERA_PREVIEW = topic("sensors", "camera/preview", RawImage, Delivery.LATEST,
                       doc="downscaled colour preview for live viewing; may drop frames")
TF = topic("sim", "tf", FrameTransforms, doc="the frame tree (world, torso, head, camera, hands)")
SCENE_MARKERS = topic("viz", "scene", SceneUpdate, doc="3D markers for Foxglove")

CAMERA_SELF_MASK = topic("sensors", "camera/self_mask", RawImage, doc="mono8, 255 where a robot link is seen")

ARM_COMMAND = {side: topic("sim", f"arm/{side}/cmd", ArmCommand, doc=f"hand twist for the {name} arm")
               for side, name in (("l", "left"), ("r", "right"))}
ARM_STATE = {side: topic("sim", f"arm/{side}/state", ArmState, doc=f"{name} arm joints, hand pose and status")
             for side, name in (("l", "left"), ("r", "right"))}
TRUTH_OBJECTS = topic("truth", "objects", ObjectPoses, doc="ground-truth object poses, for evaluation only")
SIM_RESET = service("sim", "reset", ResetRequest, SimReply, doc="clear the table, optionally set a seeded scene")
SIM_SPAWN = service("sim", "spawn", SpawnRequest, SimReply, doc="place a library object on the table")
SIM_REMOVE = service("sim", "remove", ObjectRequest, SimReply, doc="take an object off the table")
SIM_SET_POSE = service("sim", "set_pose", ObjectRequest, SimReply, doc="put an object back at a pose, at rest")
SIM_LIST = service("sim", "list_objects", ListObjectsRequest, SimReply, doc="the library and the placed objects")

PERCEPTION_TABLE = topic("perception", "table", TableModel, doc="the table plane and outline, every camera frame")
PERCEPTION_CLUSTERS = topic("perception", "clusters", Clusters,
                            doc="object clusters above the table with footprints, every camera frame")
PERCEPTION_CLUSTER_POINTS = topic("perception", "cluster_points", PointCloud,
                                  doc="every cluster's points coloured by cluster, for Foxglove")
PERCEPTION_TRACK = topic("perception", "track", TrackedObject,
                         doc="the tracked object's x, y, theta and velocities through one perceptual proxy")
PERCEPTION_TRACK_RESET = service("perception", "track/reset", TrackerResetRequest, TrackerResetReply,
                                 doc="forget the tracked object; the next frame's largest cluster is taken")

CONTROL_BEHAVIOUR = service("control", "behaviour", BehaviourRequest, BehaviourResult,
                            doc="run one behaviour (proxy x controller x primitive) to a goal; replies with its result")
CONTROL_STEP = topic("control", "step", ControlRecord, doc="every control tick: state, goal, command, prediction")
CONTROL_PLAN = topic("control", "plan", BehaviourPlan,
                     doc="each behaviour's plan: the track and footprint, contact point, hand start, heading, goal")

PLANNING_PUSH_REQUEST = service("planning", "push_request", PushRequest, PushResult,
                                doc="carry out one abstract push vector with a push behaviour of ch. 2.2.4")
PLANNING_SINGULATE = service("planning", "singulate", SingulateRequest, SingulateResult,
                             doc="singulate the objects on the table by pushing them apart (ch. 2)")
PLANNING_SINGULATION = topic("planning", "singulation", SingulationState,
                             doc="the singulation planner's clusters, hypotheses, histograms and chosen push, each step")
PLANNING_SINGULATION_SCENE = topic("planning", "singulation/scene", SceneUpdate,
                                   doc="the singulation planner's state as Foxglove 3D markers, each step")

EXPERIMENT_ATTEMPT = topic("experiment", "attempt", Attempt,
                           doc="the experimenter's record of each attempt: outcome, tracked and true final error")

EXPERIMENT_SINGULATION_TRIAL = topic("experiment", "singulation_trial", SingulationTrial,
                                     doc="the experimenter's record of each singulation trial: belief beside truth")

LEARN_CONTACT_SCORE = service("learn", "contact/score", ContactScoreRequest, ContactScoreReply,
                              doc="the contact learner's predicted score of every boundary point as a push contact")

DEMO_ECHO = service("demo", "echo", EchoRequest, EchoReply, doc="sends the request's text back")

__all__ = [
    "ARM_COMMAND", "ARM_STATE", "CAMERA_COLOR", "CAMERA_DEPTH", "CAMERA_INFO", "CAMERA_POINTS", "CAMERA_PREVIEW",
    "CAMERA_SELF_MASK", "CLOCK", "CONTROL_BEHAVIOUR", "CONTROL_PLAN", "CONTROL_STEP", "DEMO_ECHO", "Delivery", "EPISODE", "EXPERIMENT_ATTEMPT", "EXPERIMENT_SINGULATION_TRIAL", "KEY_PREFIX", "LEARN_CONTACT_SCORE", "PERCEPTION_CLUSTERS",
    "PERCEPTION_CLUSTER_POINTS", "PERCEPTION_TABLE", "PERCEPTION_TRACK", "PERCEPTION_TRACK_RESET", "PLANNING_PUSH_REQUEST",
    "PLANNING_SINGULATE", "PLANNING_SINGULATION", "PLANNING_SINGULATION_SCENE", "RECORDER_STATUS",
    "REPLY_MIRROR", "REQUEST_MIRROR", "SCENE_MARKERS", "SIM_LIST", "SIM_REMOVE", "SIM_RESET", "SIM_SET_POSE",
    "SIM_SPAWN", "Service", "TF", "TOPICS", "TRUTH_OBJECTS", "Topic", "TopicRegistry", "WORKER_CONFIG",
    "WORKER_STATUS", "make_key", "service", "split_key", "topic",
]
