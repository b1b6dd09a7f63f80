"""`pushlab bench experiment`: what an experiment attempt costs, with the cell as it was and as it is.

The same attempts (one object placed at the same poses, the same behaviours and goals, the same seed) run in a
cell of each setup below, each setup in a fresh process so that its peak memory is its own:

- ``before``: the cell before the experiment work of issue 13, as far as its switches still exist: the Kinect at
  640 x 480 (segmented at stride 2), every proxy tracked in every frame, the table searched for in every frame,
  frames rendered while the hand approaches and retreats, lavapipe's default render threads, no recording. (The
  session's other speed-ups are not switches, so this baseline is faster than the cell was: the issue measured
  about 30 s of wall time per attempt then.)
- ``after``: today's experiment cell (`workers.experiments.cell`: 320 x 240, only the behaviour's proxy tracked, the
  table kept while it holds, no frames during the hand's pose moves, one render thread and freed frame buffers kept
  for reuse as experiment cells), not recorded;
- ``after_recorded``: the same cell and attempts, recording every message to MCAP with the recorder every
  experiment cell has (`cell_recorder`).

Each attempt runs in a fresh cell of its setup, seeded alike (``SEED``), with the object placed at the attempt's
start: the same attempt is then the same episode in every cell of a setup, recorded or not (measured: three fresh
cells in one process gave the same outcome, tracked and true error; a second attempt in one warm cell did
not, since the cell carries the last attempt's end state, the arm's and the object's; the bench alternated the
setups in one warm cell until `52f5520`, and the recorded attempts ended otherwise than the unrecorded ones, so the
two did not do the same work). Creating and closing a cell (0.4 s) is not counted: experiments reuse theirs.
Each process first runs one attempt it does not count: a process's first attempt carries one-off start-up costs
(measured: 18-20 s against 10-11 s for the same attempt next), paid once per cell process in an experiment of
hundreds of attempts. Its time is reported as ``first_attempt_wall_s``.

``after`` and ``after_recorded`` share one process and alternate in it, round by round in both orders (without,
with, with, without, ...; a recorder is attached to the cell for each recorded attempt and closed after it, its
start and its close counted in the attempt). The machine drifts: run in separate processes, whichever of the two
setups ran second was 1-16 % slower, so a comparison of two processes measured the drift as much as the recording.
Interleaved, both setups see the same drift. ``same_work`` in the summary says whether every recorded attempt
ended as the same attempt unrecorded did (outcome, tracked and true error): the recording's share is a
measurement of the recording only when it is true.

Per setup: wall and CPU seconds per attempt (CPU time of every thread of the process: a core-hour is 3600 CPU
seconds), attempts per core-hour, and the process's peak resident memory (a cell is one process in experiments;
the shared process's peak is the recorded cell's). Then the ratios: attempts per core-hour after/before (target
>= 3), and the recording's share of an attempt's wall time (target <= 10 %). The attempts' outcomes and true errors
are printed with each setup: the setups must do the same work.
"""

from __future__ import annotations

import multiprocessing
import shutil
import tempfile
import time
from pathlib import Path

from bus.measurement import peak_rss_mb
from workers.executor.behaviour import BehaviourConfig
from workers.experiments.runner import prepare_cell_process

# (proxy, controller, primitive, arm, start (x, y, yaw), goal (x, y)): attempts whose control phase runs (a
# placement out of reach would cost nothing), with both laws and both arms.
ATTEMPTS = (
    ("bounding_box", "centroid_alignment", "overhead_push", "l", (0.60, 0.05, 0.3), (0.60, -0.13)),
    ("ellipse", "spin_correction", "overhead_push", "r", (0.60, -0.05, 1.2), (0.60, 0.14)),
    ("bounding_box", "centroid_alignment", "fingertip_push", "l", (0.60, 0.05, 0.3), (0.62, -0.13)),
)
OBJECT = "food_box"
SEED = 0

SETUPS = {
    "before": dict(resolution="full", options={"segmenter": {"table_kept_frames": 0},
                                               "executor": {"behaviour": BehaviourConfig(track_every_proxy=True)},
                                               "sim": {"camera_during_moves": True}}, record=False),
    "after": dict(resolution="half", options={}, record=False),
    "after_recorded": dict(resolution="half", options={}, record=True),
}


ROUNDS = 2  # of the unrecorded and the recorded setup, in alternating order (module docstring)


def _row(name: str, camera, wall_s: list[float], cpu_s: list[float], outcomes: list[str], first_wall_s: float,
         log_mb_per_attempt: float = 0.0) -> dict:
    import numpy as np

    return {"bench": "experiment.attempt", "setup": name, "camera": f"{camera.width}x{camera.height}",
            "attempts": len(wall_s), "first_attempt_wall_s": round(first_wall_s, 2),
            "wall_s_per_attempt": round(float(np.mean(wall_s)), 2),
            "cpu_s_per_attempt": round(float(np.mean(cpu_s)), 2),
            "attempts_per_core_hour": round(3600.0 * len(cpu_s) / float(np.sum(cpu_s)), 1),
            "attempts_per_hour_one_cell": round(3600.0 * len(wall_s) / float(np.sum(wall_s)), 1),
            "peak_memory_mb": round(peak_rss_mb(), 1), "log_mb_per_attempt": round(log_mb_per_attempt, 1),
            "outcomes": outcomes}


def _run_setups(names: tuple[str, ...], attempts: int, rounds: int) -> list[dict]:
    """The setups ``names`` (one cell configuration; they differ only in recording) in this fresh process: one
    uncounted attempt, then ``rounds`` rounds of each setup's ``attempts`` attempts, the setups' order reversed
    every round; a row per setup."""
    from bus import InMemoryBus
    from schemas.control import BehaviourRequest
    from workers.experiments.cell import FULL_RESOLUTION, HALF_RESOLUTION, Cell, cell_recorder

    setup = SETUPS[names[0]]
    assert all(SETUPS[n]["resolution"] == setup["resolution"] and SETUPS[n]["options"] == setup["options"]
               for n in names), "setups sharing a process differ in recording only"
    camera = FULL_RESOLUTION if setup["resolution"] == "full" else HALF_RESOLUTION
    folder = Path(tempfile.mkdtemp(prefix="pushlab-bench-experiment-"))
    measured = {name: ([], [], []) for name in names}  # wall s, CPU s, outcomes

    def attempt(index: int, label: str, recorded: bool) -> tuple[float, float, str]:
        """Attempt ``index`` in a fresh cell (module docstring); its wall and CPU seconds, and how it ended."""
        proxy, controller, primitive, arm, start, goal = ATTEMPTS[index % len(ATTEMPTS)]
        cell = Cell(["bounding_box", "centroid", "ellipse", "sphere"], SEED, camera=camera, options=setup["options"])
        try:
            cell.place(OBJECT, *start)
            request = BehaviourRequest(goal_x_m=goal[0], goal_y_m=goal[1], proxy=proxy, controller=controller,
                                       primitive=primitive, arm=arm, epsilon_m=0.01, episode_id=f"bench/{label}")
            wall, cpu = time.perf_counter(), time.process_time()
            recorder = bus = None
            if recorded:
                recorder = cell_recorder(folder / label.replace("/", "-"))
                bus = InMemoryBus("cell", "recorder", cell.bus.network)
                recorder.attach(bus)
            try:
                result, true_error, _, _ = cell.attempt(request)
            finally:
                if recorder is not None:
                    recorder.close()
                    bus.close()
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        finally:
            cell.close()
        tracked = "-" if result.position_error_m is None else f"{result.position_error_m * 100:.2f} cm"
        return wall, cpu, f"{primitive}: {result.outcome}, tracked {tracked}, true {true_error * 100:.2f} cm"

    try:
        first_wall_s = attempt(0, f"{names[0]}/warm-up", SETUPS[names[0]]["record"])[0]
        for round_index in range(rounds):
            for name in (names if round_index % 2 == 0 else names[::-1]):
                for index in range(attempts):
                    for store, value in zip(measured[name], attempt(index, f"{name}/{round_index}/{index}",
                                                                    SETUPS[name]["record"])):
                        store.append(value)
    finally:
        log_mb = sum(f.stat().st_size for f in folder.rglob("*.mcap")) / 1e6
        shutil.rmtree(folder, ignore_errors=True)
    recorded = [name for name in names if SETUPS[name]["record"]]
    assert len(recorded) <= 1, "one recorded setup per process: its log is the process's"
    return [_row(name, camera, *measured[name], first_wall_s,
                 log_mb / len(measured[name][0]) if name in recorded else 0.0) for name in names]


def run(quick: bool = False) -> list[dict]:
    """Every setup's row, then the ratios (see the module docstring)."""
    attempts, rounds = (1, 1) if quick else (len(ATTEMPTS), ROUNDS)
    context = multiprocessing.get_context("spawn")
    rows: dict[str, dict] = {}
    for names, initializer in ((("before",), None), (("after", "after_recorded"), prepare_cell_process)):
        # a fresh process per cell: its own peak memory and renderer; set up as experiment cells are now
        # (`runner.prepare_cell_process`: one render thread, freed frame buffers kept), with the defaults before
        with context.Pool(1, initializer=initializer) as pool:
            for row in pool.apply(_run_setups, (names, attempts, 1 if names == ("before",) else rounds)):
                rows[row["setup"]] = row
    before, after, recorded = rows["before"], rows["after"], rows["after_recorded"]
    speedup = after["attempts_per_core_hour"] / before["attempts_per_core_hour"]
    recording = recorded["wall_s_per_attempt"] / after["wall_s_per_attempt"] - 1.0
    same_work = recorded["outcomes"] == after["outcomes"]  # a share of the same attempts' time, or of nothing
    summary = {"bench": "experiment.summary", "core_hour_ratio_after_over_before": round(speedup, 2),
               "target_core_hour_ratio": 3.0, "meets_core_hour_target": speedup >= 3.0,
               "recording_share_of_wall_time": round(recording, 3), "target_recording_share": 0.10,
               "same_work": same_work, "meets_recording_target": same_work and recording <= 0.10,
               "cell_peak_memory_mb": max(r["peak_memory_mb"] for r in (after, recorded)),
               "target_cell_memory_mb": 1500}
    return [before, after, recorded, summary]
