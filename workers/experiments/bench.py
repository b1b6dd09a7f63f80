"""`pushlab bench experiment`: what an experiment attempt costs, with the cell as it was and as it is.

The same attempts (one object placed at the same poses, the same behaviours and goals, the same seed) run in a
cell of each setup below, each setup in a fresh process so that its peak memory is its own:

- ``before``: the cell before the experiment work of issue 13, as far as its switches still exist: the Kinect at
  640 x 480 (segmented at stride 2), every proxy tracked in every frame, the table searched for in every frame,
  frames rendered while the hand approaches and retreats, lavapipe's default render threads, no recording. (The
  session's other speed-ups are not switches, so this baseline is faster than the cell was: the issue measured
  about 30 s of wall time per attempt then.)
- ``after``: today's experiment cell (`workers.experiments.cell`: 320 x 240, only the behaviour's proxy tracked, the
  table kept while it holds, no frames during the hand's pose moves, one render thread as experiment cells), not
  recorded;
- ``after_recorded``: the same, recording every message to MCAP as every experiment does.

Per setup: wall and CPU seconds per attempt (CPU time of every thread of the process: a core-hour is 3600 CPU
seconds), attempts per core-hour, and the process's peak resident memory (a cell is one process in experiments).
``after`` and ``after_recorded`` run twice, in both orders (``after``, ``after_recorded``, ``after_recorded``,
``after``), and their rows are the means of the two runs: the machine drifts over a bench (measured: of the two,
whichever ran second was 1-16 % slower), and in one order the drift would count as the recording's cost.
Then the ratios: attempts per core-hour after/before (target >= 3), and the recording's share of an attempt's wall
time (target <= 10 %). The attempts' outcomes and true errors are printed with each setup: the setups must do the
same work.
"""

from __future__ import annotations

import multiprocessing
import shutil
import tempfile
import time
from pathlib import Path

from bus.measurement import peak_rss_mb
from workers.executor.behaviour import BehaviourConfig
from workers.experiments.runner import one_render_thread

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


# the recorded and the unrecorded setup in both orders (module docstring)
ORDER = ("before", "after", "after_recorded", "after_recorded", "after")


def _mean_row(runs: list[dict]) -> dict:
    """One setup's row from its runs (the same attempts each): per-attempt seconds and the log's size averaged, the
    rates from those means, the peak memory the largest, every run's outcomes."""
    import numpy as np

    if len(runs) == 1:
        return runs[0]
    row = dict(runs[0], runs=len(runs), outcomes=[o for run in runs for o in run["outcomes"]])
    for key in ("wall_s_per_attempt", "cpu_s_per_attempt", "log_mb"):
        row[key] = round(float(np.mean([run[key] for run in runs])), 2)
    row["attempts_per_core_hour"] = round(3600.0 / row["cpu_s_per_attempt"], 1)
    row["attempts_per_hour_one_cell"] = round(3600.0 / row["wall_s_per_attempt"], 1)
    row["peak_memory_mb"] = max(run["peak_memory_mb"] for run in runs)
    return row


def _run_setup(name: str, attempts: int) -> dict:
    """One setup's attempts in this (fresh) process; its row."""
    import numpy as np

    from schemas.control import BehaviourRequest
    from workers.experiments.cell import FULL_RESOLUTION, HALF_RESOLUTION, Cell

    setup = SETUPS[name]
    options = setup["options"]
    camera = FULL_RESOLUTION if setup["resolution"] == "full" else HALF_RESOLUTION
    folder = Path(tempfile.mkdtemp(prefix="pushlab-bench-experiment-"))
    cell = Cell(["bounding_box", "centroid", "ellipse", "sphere"], SEED, camera=camera,
                record=folder / "logs" if setup["record"] else None, options=options)
    outcomes, wall_s, cpu_s = [], [], []
    try:
        cell.place(OBJECT, *ATTEMPTS[0][4])
        for index in range(attempts):
            proxy, controller, primitive, arm, start, goal = ATTEMPTS[index % len(ATTEMPTS)]
            cell.replace(*start)
            request = BehaviourRequest(goal_x_m=goal[0], goal_y_m=goal[1], proxy=proxy, controller=controller,
                                       primitive=primitive, arm=arm, epsilon_m=0.01,
                                       episode_id=f"bench/{name}/{index}")
            wall, cpu = time.perf_counter(), time.process_time()
            result, true_error, _, _ = cell.attempt(request)
            wall_s.append(time.perf_counter() - wall)
            cpu_s.append(time.process_time() - cpu)
            tracked = "-" if result.position_error_m is None else f"{result.position_error_m * 100:.1f} cm"
            outcomes.append(f"{primitive}: {result.outcome}, tracked {tracked}, true {true_error * 100:.1f} cm")
    finally:
        cell.close()
        log_mb = sum(f.stat().st_size for f in folder.rglob("*.mcap")) / 1e6
        shutil.rmtree(folder, ignore_errors=True)
    return {"bench": "experiment.attempt", "setup": name, "camera": f"{camera.width}x{camera.height}",
            "attempts": attempts, "wall_s_per_attempt": round(float(np.mean(wall_s)), 2),
            "cpu_s_per_attempt": round(float(np.mean(cpu_s)), 2),
            "attempts_per_core_hour": round(3600.0 * attempts / float(np.sum(cpu_s)), 1),
            "attempts_per_hour_one_cell": round(3600.0 * attempts / float(np.sum(wall_s)), 1),
            "peak_memory_mb": round(peak_rss_mb(), 1), "log_mb": round(log_mb, 1), "outcomes": outcomes}


def run(quick: bool = False) -> list[dict]:
    """Every setup's row, then the ratios (see the module docstring)."""
    attempts = 1 if quick else len(ATTEMPTS)
    context = multiprocessing.get_context("spawn")
    runs: dict[str, list[dict]] = {name: [] for name in SETUPS}
    for name in ORDER:
        # a fresh process per run: its own peak memory and renderer, on one render thread as experiment cells
        # are now (`runner`), on lavapipe's default before
        initializer = None if name == "before" else one_render_thread
        with context.Pool(1, initializer=initializer) as pool:
            runs[name].append(pool.apply(_run_setup, (name, attempts)))
    rows = {name: _mean_row(name_runs) for name, name_runs in runs.items()}
    before, after, recorded = rows["before"], rows["after"], rows["after_recorded"]
    speedup = after["attempts_per_core_hour"] / before["attempts_per_core_hour"]
    recording = recorded["wall_s_per_attempt"] / after["wall_s_per_attempt"] - 1.0
    summary = {"bench": "experiment.summary", "core_hour_ratio_after_over_before": round(speedup, 2),
               "target_core_hour_ratio": 3.0, "meets_core_hour_target": speedup >= 3.0,
               "recording_share_of_wall_time": round(recording, 3), "target_recording_share": 0.10,
               "meets_recording_target": recording <= 0.10,
               "cell_peak_memory_mb": max(r["peak_memory_mb"] for r in (after, recorded)),
               "target_cell_memory_mb": 1500}
    return [before, after, recorded, summary]
