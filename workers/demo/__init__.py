"""The demo publisher: a synthetic RGB-D table scene, for the main job until the simulator exists."""

from workers.demo.worker import Demo, DemoConfig

__all__ = ["Demo", "DemoConfig"]
