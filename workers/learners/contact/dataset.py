"""Training examples of the contact learner, from recorded pushes: one per ch. 4 push episode.

`PushAssembler` turns a stream of messages of one or more cells (a log read in order, or a replay arriving over
the bus) into finished pushes: between an episode's start and end markers in a cell it keeps the behaviour's last
`BehaviourPlan` (the one it executed), its `ControlRecord` ticks (the tracked state the law saw, detected frames
only) and the object's true poses. Assigning messages to the episode open in their cell as they come, not by sim
time, keeps the episodes of a resumed run apart, whose sim clock starts again at zero.

`ContactExample` is what the learner needs of a push: the features of the contact on the starting cluster's
outline (`features.contact_features` on the plan's footprint and contact, about the tracked centroid), and the score
of ch. 4.1.1 from the recorded track and, for comparison, from ``truth/``. The straight push's true score measures
the true trajectory against the push line the robot planned (through the true start, along the tracked start's
line to the goal). A push with fewer than `MIN_FRAMES` tracked frames in its control phase (placed, but the hand
never pushed) gives no example. Each example says whether its push ran its whole time (`RAN_TO_THE_END`: the ch. 4
pushes stop after 5 s) or the monitor stopped it early (mostly because the object was lost under the hand): its
short trajectory's small deviation would read as a good contact, so the learner scores it as a failure
(`workers.learners.contact.learner.scores_of`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from replay.reader import LogReader
from schemas.control import BehaviourPlan, ControlRecord
from schemas.learning import ROTATE, STRAIGHT
from schemas.meta import EpisodeEvent
from schemas.sim import ObjectPoses
from schemas.topics import CONTROL_PLAN, CONTROL_STEP, EPISODE, TRUTH_OBJECTS, split_key
from workers.geometry import yaw_of
from workers.learners.contact.features import FeatureError, FeatureParams, contact_features
from workers.learners.contact.scores import ScoreError, push_stability, rotate_score

PUSH_TOPICS = (EPISODE, CONTROL_PLAN, CONTROL_STEP, TRUTH_OBJECTS)  # what the learner reads of a log
MIN_FRAMES = 3
DEFAULT_WHERE = {"experiment": "collect_contacts"}
RAN_TO_THE_END = ("timeout", "success")  # the outcomes of a push that was not stopped early


@dataclass
class RecordedPush:
    """One behaviour episode as the learner reads it.

    Attributes:
        episode_id: The episode.
        cell: Its cell.
        labels: The start marker's labels updated by the end's.
        plan: The executed plan (None: the behaviour never placed its hand).
        ticks: (k, 5) per control tick: frame stamp (s), x, y, theta (NaN without), tick stamp (s).
        true: (m, 4) per sim tick: stamp (s), x, y, yaw, from the episode's start.
    """

    episode_id: str
    cell: str
    labels: dict[str, str]
    plan: BehaviourPlan | None
    ticks: np.ndarray
    true: np.ndarray


@dataclass
class _Open:
    start: EpisodeEvent
    plan: BehaviourPlan | None = None
    ticks: list = field(default_factory=list)
    true: list = field(default_factory=list)


class PushAssembler:
    """Finished pushes from a stream of messages (see the module docstring)."""

    def __init__(self) -> None:
        self._open: dict[str, _Open] = {}

    def add(self, cell: str, message) -> RecordedPush | None:
        """Takes one message of ``cell``; returns the push an end marker finished, else None."""
        if isinstance(message, EpisodeEvent):
            if message.event == "start":
                self._open[cell] = _Open(message)
                return None
            current = self._open.get(cell)
            if message.event != "end" or current is None or current.start.episode_id != message.episode_id:
                return None
            del self._open[cell]
            ticks = np.array(current.ticks, dtype=float).reshape(-1, 5)
            true = np.array(current.true, dtype=float).reshape(-1, 4)
            return RecordedPush(message.episode_id, cell, {**current.start.labels, **message.labels}, current.plan,
                                ticks, true)
        current = self._open.get(cell)
        if current is None:
            return None
        if isinstance(message, BehaviourPlan):
            current.plan = message
        elif isinstance(message, ControlRecord):
            state = message.object
            current.ticks.append((message.track_stamp_ns * 1e-9, state.x_m, state.y_m,
                                  np.nan if state.theta_rad is None else state.theta_rad,
                                  message.header.stamp_ns * 1e-9))
        elif isinstance(message, ObjectPoses) and message.objects:
            pose = message.objects[0].pose
            current.true.append((message.header.stamp_ns * 1e-9, pose.position.x, pose.position.y,
                                 yaw_of(pose.orientation)))
        return None


def iter_recorded_pushes(paths: Iterable[str | Path]) -> Iterator[RecordedPush]:
    """The pushes of the logs at ``paths`` (files or folders), in the order the logs hold them."""
    keys = [f"pushlab/*/{topic.path}" for topic in PUSH_TOPICS]
    assembler = PushAssembler()
    for path in paths:
        for logged, message in LogReader(path, keys=keys).iter_messages():
            parts = split_key(logged.key)
            if parts is None or message is None:
                continue
            push = assembler.add(parts[0], message)
            if push is not None:
                yield push


@dataclass
class ContactExample:
    """One push as a training example.

    Attributes:
        episode_id: The push's episode.
        object: The library object (its ``object`` label).
        kind: ``straight`` or ``rotate``.
        features: (96,) the contact's features.
        score: The score from the recorded track (metres for straight, radians for rotate).
        true_score: The same from ``truth/``.
        contact: (2,) the contact, robot frame.
        centroid: (2,) the tracked centroid it was planned from.
        boundary: (n, 2) the tracked footprint's outline.
        true_pose: (3,) the object's true (x, y, yaw) when the plan was made (for figures in the object's frame).
        labels: The episode's labels.
        ran_to_the_end: Whether the push ran its whole time (its outcome in `RAN_TO_THE_END`).
    """

    episode_id: str
    object: str
    kind: str
    features: np.ndarray
    score: float
    true_score: float
    contact: np.ndarray
    centroid: np.ndarray
    boundary: np.ndarray
    true_pose: np.ndarray
    labels: dict[str, str]
    ran_to_the_end: bool = True


def push_kind(push: RecordedPush) -> str:
    """A push's kind: its ``push_kind`` label, else ``rotate`` when its plan has a goal heading."""
    label = push.labels.get("push_kind")
    if label in (STRAIGHT, ROTATE):
        return label
    return ROTATE if push.plan is not None and push.plan.goal_theta_rad is not None else STRAIGHT


def example_of(push: RecordedPush, params: FeatureParams = FeatureParams()) -> ContactExample | None:
    """The training example of ``push`` (None: no plan, too few tracked frames, or a score or feature that cannot
    be computed)."""
    plan = push.plan
    if plan is None or len(push.ticks) == 0:
        return None
    _, first = np.unique(push.ticks[:, 0], return_index=True)  # a 15 Hz frame repeats under 30 Hz control
    frames = push.ticks[np.sort(first)]
    if len(frames) < MIN_FRAMES or len(push.true) == 0:
        return None
    start_s, end_s = push.ticks[0, 4], push.ticks[-1, 4]
    true = push.true[(push.true[:, 0] >= start_s - 1e-6) & (push.true[:, 0] <= end_s + 1e-6)]
    if len(true) < 2:
        return None
    kind = push_kind(push)
    goal = np.array([plan.goal_x_m, plan.goal_y_m])
    try:
        if kind == STRAIGHT:
            score = push_stability(frames[:, 1:3], goal)
            true_score = push_stability(true[:, 1:3], goal, direction=goal - frames[0, 1:3])
        else:
            score, true_score = rotate_score(frames[:, 3]), rotate_score(true[:, 3])
        boundary = plan.footprint.boundary_array
        centroid = plan.object.xy
        contact = np.array([plan.contact.x, plan.contact.y])
        features = contact_features(boundary, contact[None], centroid, params)[0]
    except (ScoreError, FeatureError):
        return None
    at_plan = push.true[np.argmin(np.abs(push.true[:, 0] - plan.track_stamp_ns * 1e-9))]
    return ContactExample(push.episode_id, push.labels.get("object", ""), kind, features, score, true_score, contact,
                          centroid, boundary, at_plan[1:4].copy(), dict(push.labels),
                          push.labels.get("outcome") in RAN_TO_THE_END)


def matches(labels: dict[str, str], where: dict[str, str] | None) -> bool:
    """Whether a push's labels have the values of ``where``."""
    return all(labels.get(k) == v for k, v in (where or {}).items())


def examples_from_logs(paths: Iterable[str | Path], where: dict[str, str] | None = DEFAULT_WHERE,
                       params: FeatureParams = FeatureParams()) -> list[ContactExample]:
    """The examples of every push in the logs at ``paths`` whose labels match ``where``, one per episode id (the
    last), in episode-id order (the order training uses, whichever way the pushes arrived)."""
    examples = {}
    for push in iter_recorded_pushes(paths):
        if matches(push.labels, where):
            example = example_of(push, params)
            if example is not None:
                examples[example.episode_id] = example
    return [examples[key] for key in sorted(examples)]


__all__ = ["ContactExample", "DEFAULT_WHERE", "PushAssembler", "RAN_TO_THE_END", "RecordedPush", "PUSH_TOPICS", "example_of",
           "examples_from_logs", "iter_recorded_pushes", "matches", "push_kind"]
