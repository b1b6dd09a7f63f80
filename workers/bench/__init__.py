"""The benchmark registry behind ``pushlab bench AREA``: each area is a function returning JSON-able dicts.

A package adds its area here (one line); the function lives beside the code it measures.
"""

from __future__ import annotations

from typing import Callable


def _bus(quick: bool) -> list[dict]:
    from workers.bench.bus import run

    return run(quick)


def _recorder(quick: bool) -> list[dict]:
    from replay.bench import bench_recorder
    from workers.bench.recorder_frames import bench_rendered_frames

    return bench_recorder(quick) + bench_rendered_frames(quick)


def _experiment(quick: bool) -> list[dict]:
    from workers.experiments.bench import run

    return run(quick)


def _replay(quick: bool) -> list[dict]:
    from replay.bench import bench_replay

    return bench_replay(quick)


def _sim(quick: bool) -> list[dict]:
    from workers.sim.bench import run

    return run(quick)


def _perception(quick: bool) -> list[dict]:
    from workers.tracker.bench import run

    return run(quick)


def _mpc(quick: bool) -> list[dict]:
    from workers.executor.bench import run

    return run(quick)


BENCHMARKS: dict[str, Callable[..., list[dict]]] = {
    "bus": _bus,
    "experiment": _experiment,
    "mpc": _mpc,
    "perception": _perception,
    "recorder": _recorder,
    "replay": _replay,
    "sim": _sim,
}
