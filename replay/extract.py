"""The extraction API for learners: per-episode typed arrays from chosen topics of a recorded log.

Learners never parse MCAP themselves. They name topics and the numeric fields they need (dotted paths into the
message: ``object.x_m``, ``hand.position.x``, ``header.stamp_ns``) and get, for each episode, one numpy array per
field, aligned by message, plus the publish times:

    episodes = extract_episodes("datasets/runs/explore", {"control/step": ["object.x_m", "u_x_mps"]})
    for episode in episodes:
        xs = episode.arrays["control/step"]["object.x_m"]   # shape (n_ticks,)

A field that holds a list of numbers gives a 2-D array (one row per message); a field missing in a message, or not
numeric, raises `ExtractionError` naming the message, so a learner never trains on silently shifted data.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from replay.reader import LogReader
from schemas.meta import EpisodeEvent
from schemas.topics import EPISODE, split_key


class ExtractionError(Exception):
    """A requested field is missing or not numeric in some message."""


@dataclass
class EpisodeArrays:
    """The arrays of one episode.

    Attributes:
        episode_id: The episode's id.
        cell: The cell it ran in.
        seed: Its seed.
        description: Its description.
        start_ns: Sim time of its start marker.
        end_ns: Sim time of its end marker (None when the log ends first).
        labels: Its markers' labels (`schemas.meta.EpisodeEvent.labels`): the start's, updated by the end's
            (a behaviour's ``outcome`` and ``success``).
        arrays: ``{topic path: {field path: array}}``; every topic also has ``publish_time_ns``.
    """

    episode_id: str
    cell: str
    seed: int
    description: str
    start_ns: int
    end_ns: int | None
    labels: dict[str, str] = field(default_factory=dict)
    arrays: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """Whether its end marker is in the log (a log cut off mid-episode has none)."""
        return self.end_ns is not None


def _field(message, dotted: str):
    value = message
    for part in dotted.split("."):
        try:
            value = getattr(value, part)
        except AttributeError:
            raise ExtractionError(f"{type(message).__name__} at {message.header.stamp_ns} ns has no field {dotted!r}") from None
    return value


def list_episodes(path: str | Path) -> list[EpisodeArrays]:
    """The episodes of a log, from their start and end markers, in start order (no arrays)."""
    episodes: list[EpisodeArrays] = []
    open_episode: dict[str, EpisodeArrays] = {}
    for logged, event in LogReader(path, keys=[f"pushlab/*/{EPISODE.path}"]).iter_messages():
        if not isinstance(event, EpisodeEvent):
            continue
        cell = split_key(logged.key)[0]
        if event.event == "start":
            open_episode[cell] = EpisodeArrays(event.episode_id, cell, event.seed, event.description,
                                               event.header.stamp_ns, None, dict(event.labels))
            episodes.append(open_episode[cell])
        elif event.event == "end" and cell in open_episode:
            ended = open_episode.pop(cell)
            ended.end_ns = event.header.stamp_ns
            ended.labels.update(event.labels)
    return episodes


def episode_at(episodes: list[EpisodeArrays], stamp_ns: int) -> EpisodeArrays | None:
    """The latest-started episode whose window holds ``stamp_ns`` (windows are inclusive at both ends)."""
    for episode in reversed(episodes):
        if episode.start_ns <= stamp_ns and (episode.end_ns is None or stamp_ns <= episode.end_ns):
            return episode
    return None


def extract_episodes(path: str | Path, fields: dict[str, list[str]],
                     where: dict[str, str] | None = None) -> list[EpisodeArrays]:
    """Per-episode arrays of ``fields`` (``{"<domain>/<name>": [dotted field, ...]}``) from the log at ``path``;
    with ``where``, only the episodes whose labels have those values (``{"object": "mug", "primitive": ...}``).

    Messages are assigned to the episode open in their cell at their publish time; messages outside every episode
    are left out. Episodes are returned in the order they started.
    """
    episodes = [e for e in list_episodes(path) if all(e.labels.get(k) == v for k, v in (where or {}).items())]
    by_cell: dict[str, list[EpisodeArrays]] = defaultdict(list)
    for episode in episodes:
        by_cell[episode.cell].append(episode)
    columns: dict[int, dict[str, dict[str, list]]] = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for logged, message in LogReader(path, keys=[f"pushlab/*/{p}" for p in fields]).iter_messages():
        parts = split_key(logged.key)
        if parts is None or message is None:
            continue
        episode = episode_at(by_cell.get(parts[0], []), logged.publish_time_ns)
        if episode is None:
            continue
        topic_path = f"{parts[1]}/{parts[2]}"
        table = columns[id(episode)][topic_path]
        table["publish_time_ns"].append(logged.publish_time_ns)
        for dotted in fields[topic_path]:
            table[dotted].append(_field(message, dotted))
    for episode in episodes:
        for topic_path, table in columns.get(id(episode), {}).items():
            arrays = {}
            for name, values in table.items():
                try:
                    arrays[name] = np.asarray(values, dtype=np.int64 if name == "publish_time_ns" else np.float64)
                except (TypeError, ValueError) as error:
                    raise ExtractionError(f"{topic_path}.{name} is not numeric in episode {episode.episode_id}: {error}") from None
            episode.arrays[topic_path] = arrays
    return episodes
