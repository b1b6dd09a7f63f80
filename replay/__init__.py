"""MCAP recording, reading (with recovery), replay into a bus, and dataset extraction for learners."""

from replay.extract import EpisodeArrays, ExtractionError, extract_episodes, list_episodes
from replay.player import ReplayResult, replay
from replay.pushes import Push, iter_pushes, write_parquet
from replay.reader import LogError, LoggedMessage, LogReader, LogSummary, summarize
from replay.writer import McapLogWriter, RotationPolicy

__all__ = ["EpisodeArrays", "ExtractionError", "LogError", "LogReader", "LogSummary", "LoggedMessage",
           "McapLogWriter", "Push", "ReplayResult", "RotationPolicy", "extract_episodes", "iter_pushes", "list_episodes",
           "replay", "summarize", "write_parquet"]
