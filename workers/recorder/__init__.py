"""The recorder worker: every message under ``pushlab/**`` to MCAP."""

from workers.recorder.worker import Recorder, RecorderConfig

__all__ = ["Recorder", "RecorderConfig"]
