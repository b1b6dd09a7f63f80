"""Pushes for learners: one record per behaviour episode of a log, as numpy arrays, and its export to Parquet.

    for push in iter_pushes("datasets/experiments/explore/logs", where={"primitive": "overhead_push"}):
        push.plan.contact, push.tracked["centroid"][:, 1:3], push.true[:, 1:3], push.commands

A push is what happened between an episode's start and end markers in its cell (`replay.extract.list_episodes`):
its labels and outcome, its `BehaviourPlan`, the object as every proxy tracked it (``perception/track``), the
object in truth (``truth/objects``, its first object), and per control tick (``control/step``) the state the law
saw, the hand and the command. Rows are in publish (sim-time) order; angles without a value are NaN.

`write_parquet` writes every control tick of the given pushes as one row (long format, the episode's id and
labels in columns), for pandas or polars.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np
from scipy.spatial.transform import Rotation

from replay.extract import EpisodeArrays, episode_at, list_episodes
from replay.reader import LogReader
from schemas.control import BehaviourPlan, ControlRecord
from schemas.perception import TrackedObject
from schemas.sim import ObjectPoses
from schemas.topics import CONTROL_PLAN, CONTROL_STEP, PERCEPTION_TRACK, TRUTH_OBJECTS, split_key

TRACK_COLUMNS = ("stamp_s", "x_m", "y_m", "theta_rad", "detected")
TRUE_COLUMNS = ("stamp_s", "x_m", "y_m", "yaw_rad")
TICK_COLUMNS = ("tick", "stamp_s", "x_m", "y_m", "theta_rad", "age_s", "hand_x_m", "hand_y_m", "hand_phi_rad",
                "u_x_mps", "u_y_mps", "u_phi_radps")


@dataclass
class Push:
    """One behaviour episode as arrays (columns as the module's ``*_COLUMNS`` name them).

    Attributes:
        episode_id: The episode.
        cell: The cell it ran in.
        labels: Its markers' labels (object, arm, proxy, controller, primitive, trial, attempt, seed, outcome, ...).
        complete: Whether its end marker is in the log.
        plan: What it planned from and planned (None when it never got to a placement).
        tracked: Per proxy, (n, 5) `TRACK_COLUMNS`: every frame's estimate, detected or not (1.0 / 0.0).
        true: (m, 4) `TRUE_COLUMNS`: the object in truth every tick.
        ticks: (k, 12) `TICK_COLUMNS`: every control tick the law ran with a detection.
    """

    episode_id: str
    cell: str
    labels: dict[str, str]
    complete: bool
    plan: BehaviourPlan | None = None
    tracked: dict[str, np.ndarray] = field(default_factory=dict)
    true: np.ndarray = field(default_factory=lambda: np.zeros((0, len(TRUE_COLUMNS))))
    ticks: np.ndarray = field(default_factory=lambda: np.zeros((0, len(TICK_COLUMNS))))

    @property
    def commands(self) -> np.ndarray:
        """(k, 3) hand commands per control tick: u_x, u_y (m/s), u_phi (rad/s)."""
        return self.ticks[:, 9:12]

    @property
    def hand(self) -> np.ndarray:
        """(k, 4) the hand per control tick: stamp_s, x, y, phi."""
        return self.ticks[:, [1, 6, 7, 8]]


def _angle(value: float | None) -> float:
    return np.nan if value is None else float(value)


def iter_pushes(path: str | Path, where: dict[str, str] | None = None) -> Iterator[Push]:
    """The pushes of the log at ``path`` in start order; with ``where``, those whose labels have these values."""
    episodes = [e for e in list_episodes(path) if all(e.labels.get(k) == v for k, v in (where or {}).items())]
    by_cell: dict[str, list[EpisodeArrays]] = defaultdict(list)
    for episode in episodes:
        by_cell[episode.cell].append(episode)
    plans: dict[int, BehaviourPlan] = {}
    rows: dict[int, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    keys = [f"pushlab/*/{topic.path}" for topic in (CONTROL_PLAN, CONTROL_STEP, PERCEPTION_TRACK, TRUTH_OBJECTS)]
    for logged, message in LogReader(path, keys=keys).iter_messages():
        parts = split_key(logged.key)
        episode = None if parts is None else episode_at(by_cell.get(parts[0], []), logged.publish_time_ns)
        if episode is None or message is None:
            continue
        table, stamp_s = rows[id(episode)], message.header.stamp_ns * 1e-9
        if isinstance(message, BehaviourPlan):
            plans[id(episode)] = message
        elif isinstance(message, ControlRecord):
            state = message.object
            table["ticks"].append((message.tick, stamp_s, state.x_m, state.y_m, _angle(state.theta_rad),
                                   message.age_s, message.hand_x_m, message.hand_y_m, message.hand_phi_rad,
                                   message.u_x_mps, message.u_y_mps, message.u_phi_radps))
        elif isinstance(message, TrackedObject):
            state = message.object
            table[f"track:{message.proxy}"].append((stamp_s, state.x_m, state.y_m, _angle(state.theta_rad),
                                                    float(message.detected)))
        elif isinstance(message, ObjectPoses) and message.objects:
            pose = message.objects[0].pose
            q = pose.orientation
            yaw = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_euler("ZYX")[0]  # the heading about z
            table["true"].append((stamp_s, pose.position.x, pose.position.y, float(yaw)))
    for episode in episodes:
        table = rows.get(id(episode), {})
        push = Push(episode.episode_id, episode.cell, dict(episode.labels), episode.complete, plans.get(id(episode)))
        for name, values in table.items():
            array = np.asarray(values, dtype=float)
            if name == "ticks":
                push.ticks = array
            elif name == "true":
                push.true = array
            else:
                push.tracked[name.split(":", 1)[1]] = array
        yield push


def write_parquet(pushes, path: str | Path) -> Path:
    """Every control tick of ``pushes`` as a row of a Parquet file at ``path`` (episode id, cell, each label as a
    string column, then `TICK_COLUMNS`); returns the path.

    Raises:
        ValueError: no push has a control tick.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    pushes = list(pushes)
    label_names = sorted({name for push in pushes for name in push.labels})
    columns: dict[str, list] = defaultdict(list)
    for push in pushes:
        count = len(push.ticks)
        columns["episode_id"] += [push.episode_id] * count
        columns["cell"] += [push.cell] * count
        for name in label_names:
            columns[name] += [push.labels.get(name)] * count
        for index, name in enumerate(TICK_COLUMNS):
            columns[name] += push.ticks[:, index].tolist() if count else []
    if not columns["episode_id"]:
        raise ValueError("none of the pushes has a control tick: nothing to write")
    table = pa.table({name: pa.array(values, type=pa.int64() if name == "tick" else None)
                      for name, values in columns.items()})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, path)
    return path


__all__ = ["Push", "TICK_COLUMNS", "TRACK_COLUMNS", "TRUE_COLUMNS", "iter_pushes", "write_parquet"]
