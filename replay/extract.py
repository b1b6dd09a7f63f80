"""The extraction API for learners: per-episode typed arrays from chosen topics of a recorded log.

Learners never parse MCAP themselves. They name topics and the numeric fields they need (dotted paths into the
message: ``x_m``, ``pose.position.x``, ``header.stamp_ns``) and get, for each episode, one numpy array per field,
aligned by message, plus the publish times:

    episodes = extract_episodes("datasets/runs/explore", {"control/step": ["state.x_m", "u.v_x_mps"]})
    for episode in episodes:
        xs = episode.arrays["control/step"]["state.x_m"]   # shape (n_ticks,)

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
        arrays: ``{topic path: {field path: array}}``; every topic also has ``publish_time_ns``.
    """

    episode_id: str
    cell: str
    seed: int
    description: str
    start_ns: int
    end_ns: int | None
    arrays: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)


def _field(message, dotted: str):
    value = message
    for part in dotted.split("."):
        try:
            value = getattr(value, part)
        except AttributeError:
            raise ExtractionError(f"{type(message).__name__} at {message.header.stamp_ns} ns has no field {dotted!r}") from None
    return value


def extract_episodes(path: str | Path, fields: dict[str, list[str]]) -> list[EpisodeArrays]:
    """Per-episode arrays of ``fields`` (``{"<domain>/<name>": [dotted field, ...]}``) from the log at ``path``.

    Messages are assigned to the episode open in their cell at their publish time; messages outside every episode
    are left out. Episodes are returned in the order they started.
    """
    wanted = set(fields) | {EPISODE.path}
    reader = LogReader(path, keys=[f"pushlab/*/{p}" for p in wanted])
    episodes: list[EpisodeArrays] = []
    open_episode: dict[str, EpisodeArrays] = {}
    columns: dict[int, dict[str, dict[str, list]]] = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for logged, message in reader.iter_messages():
        parts = split_key(logged.key)
        if parts is None or message is None:
            continue
        cell, topic_path = parts[0], f"{parts[1]}/{parts[2]}"
        if isinstance(message, EpisodeEvent) and topic_path == EPISODE.path:
            if message.event == "start":
                episode = EpisodeArrays(message.episode_id, cell, message.seed, message.description,
                                        message.header.stamp_ns, None)
                episodes.append(episode)
                open_episode[cell] = episode
            elif message.event == "end" and cell in open_episode:
                open_episode.pop(cell).end_ns = message.header.stamp_ns
            continue
        episode = open_episode.get(cell)
        if episode is None or topic_path not in fields:
            continue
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
