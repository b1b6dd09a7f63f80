"""The benchmark registry behind ``pushlab bench AREA``: each area names the functions (``module:function``, each
taking ``quick`` and returning JSON-able dicts) whose rows it prints, in order.

A package adds its area here (one line); the functions live beside the code they measure and are imported only
when their area runs (a benchmark may start a renderer or a router).
"""

from __future__ import annotations

import importlib
from typing import Callable

BENCHMARKS: dict[str, tuple[str, ...]] = {
    "bus": ("workers.bench.bus:run",),
    "experiment": ("workers.experiments.bench:run",),
    "learner": ("workers.bench.learner:run",),
    "mpc": ("workers.executor.bench:run",),
    "perception": ("workers.tracker.bench:run",),
    "recorder": ("replay.bench:bench_recorder", "workers.bench.recorder_frames:bench_rendered_frames"),
    "replay": ("replay.bench:bench_replay",),
    "sim": ("workers.sim.bench:run",),
    "singulation": ("workers.experiments.singulation_bench:run",),
}


def benchmark(area: str) -> Callable[[bool], list[dict]]:
    """The area's benchmark: runs its functions in order and returns their rows (KeyError for an unknown area)."""
    targets = BENCHMARKS[area]

    def run(quick: bool = False) -> list[dict]:
        rows = []
        for target in targets:
            module, function = target.split(":")
            rows += getattr(importlib.import_module(module), function)(quick)
        return rows

    return run
