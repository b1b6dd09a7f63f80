"""`pushlab run compare-controllers`: the chapter 5.2 comparison of three controllers with the naive model.

Centroid alignment (the wrist-turning variant of ch. 5.5.1, as the thesis used), the open-loop plan of the naive
model (planned once, replayed), and MPC with the naive model, on the chapter 5 objects: for each trial a random
start in the workspace and a random goal at least 0.2 m away, the overhead push, the feature-point proxy of
ch. 5.5.2, epsilon 0.02 m. Outputs in ``out``: ``attempts/<object>.jsonl`` (resumable), ``medians.csv``, the box
plots of Figure 42 as ``figure42.png``, and the medians printed beside the thesis's findings.

The arm is the one on the start's side, and the goal lies in that arm's part of the workspace (`ARM_WORKSPACES`).
Every controller of a trial starts from the same placement, so when the hand cannot be placed (`NOT_EXECUTED`,
recorded) the trial draws a new start and goal, up to `MAX_DRAWS` times; the medians count executed trials only.
The cells render at 320 x 240 (`HALF_RESOLUTION`).
"""

from __future__ import annotations

import csv
import functools
import zlib
from collections import defaultdict
from pathlib import Path

import numpy as np

from schemas.control import BehaviourRequest
from schemas.experiment import Attempt
from workers.experiments.cell import (ARM_WORKSPACES, EXPERIMENT_WORKSPACE, HALF_RESOLUTION, NOT_EXECUTED,
                                     Cell, random_goal)
from workers.experiments.manifest import check_protocol
from workers.experiments.progress import ExperimentProgress
from workers.experiments.results import Table, write_results
from workers.experiments.runner import (AttemptLog, ObjectsFailed, count_within, footprint_errors, logs_dir,
                                       recorded_attempts, run_objects)
from workers.sim.objects import CHAPTER_OBJECTS
from workers.tracker.proxies import proxy_class

CONTROLLERS = ("centroid_alignment_wrist", "open_loop_naive", "mpc")
PROXY = "feature_points"
PRIMITIVE = "overhead_push"
# The thesis reports no numbers for Figure 42, only its reading of it (ch. 5.2).
THESIS_FINDINGS = ("MPC has the lowest median final error for every object except the camcorder, the salt and "
                   "the bowl; feedback (MPC) clearly beats the open-loop plan; MPC's errors are the most tightly "
                   "distributed.")
THESIS_MPC_NOT_BEST = {"camcorder", "salt", "bowl"}
EPSILON_M = BehaviourRequest(goal_x_m=0.0, goal_y_m=0.0).epsilon_m  # the requests' success tolerance (the default)
MAX_DRAWS = 20  # start and goal pairs drawn for a trial until the hand can be placed


def _compare_object(name: str, out: Path, seed: int, trials: int, proxy: str) -> None:
    log = AttemptLog(out, name)
    done = {(r["controller"], r["trial"]): r["attempt"] for r in log.done if r["outcome"] not in NOT_EXECUTED}
    cell = Cell([proxy], seed, camera=HALF_RESOLUTION, record=logs_dir(out) / name)
    try:
        for trial in range(trials):
            if all((c, trial) in done for c in CONTROLLERS):
                continue
            rng = np.random.default_rng([seed, zlib.crc32(name.encode()), trial])  # this trial's, also on a rerun
            for draw in range(1, MAX_DRAWS + 1):
                start = EXPERIMENT_WORKSPACE.draw(rng)
                arm = "l" if start[1] > 0 else "r"
                goal = random_goal(rng, np.array(start[:2]), ARM_WORKSPACES[arm])
                drawn = {done[(c, trial)] for c in CONTROLLERS if (c, trial) in done}
                if drawn and draw not in drawn:
                    continue  # a rerun: this trial's start and goal were drawn later
                reachable = True
                for controller in CONTROLLERS:
                    if (controller, trial) in done:
                        continue
                    cell.place(name, *start)
                    request = BehaviourRequest(
                        goal_x_m=float(goal[0]), goal_y_m=float(goal[1]), proxy=proxy, controller=controller,
                        primitive=PRIMITIVE, arm=arm,
                        episode_id=f"compare_controllers/{name}/{controller}/{trial}/{draw}",
                        labels=dict(experiment="compare_controllers", object=name, trial=str(trial), attempt=str(draw),
                                    seed=str(seed)))
                    result, true_error, final, footprint_error = cell.attempt(request)
                    record = Attempt.of("compare_controllers", name, trial, draw, start, request, result, true_error,
                                        final, seed, true_footprint_error_m=footprint_error, commit=cell.commit)
                    cell.report(record)
                    log.write(record.to_json())
                    if result.outcome in NOT_EXECUTED:  # the same placement for every controller: draw again
                        reachable = False
                        break
                if reachable:
                    break
    finally:
        cell.close()


def compare_controllers(objects: list[str] | None, out: Path, seed: int = 0, cells: int = 1, trials: int = 10,
                        proxy: str = PROXY, report_only: bool = False, from_logs: bool = False,
                        results: Path | None = None) -> list[dict]:
    """Runs (or resumes; with ``report_only`` only reads) the comparison and writes its medians and box plots;
    returns every executed attempt (with ``from_logs``, as the MCAP logs recorded them rather than the JSON
    lines)."""
    names = objects or list(CHAPTER_OBJECTS[5])
    proxy_class(proxy)  # an unknown name fails here, before any cell starts
    if not report_only:
        check_protocol(Path(out), "compare-controllers", {"seed": seed, "proxy": proxy})
    progress = ExperimentProgress(
        Path(out), len(names) * len(CONTROLLERS) * trials, trial_of=lambda r: (r["object"], r["controller"], r["trial"])
        if r["object"] in names and r["controller"] in CONTROLLERS and r["trial"] < trials else None,
        trial_finished=lambda rows: rows[-1]["outcome"] not in NOT_EXECUTED, epsilon_m=EPSILON_M)
    failures = {} if report_only else run_objects(
        names, functools.partial(_compare_object, out=Path(out), seed=seed, trials=trials, proxy=proxy), cells,
        progress)
    rows = final_draws([r for r in recorded_attempts(out, from_logs, "compare_controllers")
                        if r["object"] in names and r["outcome"] not in NOT_EXECUTED])
    medians = write_medians(rows, Path(out) / "medians.csv")
    print(format_medians(medians))
    box_plots(rows, Path(out) / "figure42.png")
    if results is not None:
        notes = [f"Thesis (ch. 5.2, no numbers given): {THESIS_FINDINGS}",
                 f"Every controller's input: the `{proxy}` proxy (the thesis's: `{PROXY}`).",
                 "`median_m` as tracked, `true_median_m` in truth (at the object's origin), "
                 "`true_footprint_median_m` in truth at the centre of its true footprint (they differ for an "
                 "object that lies tipped over); `true_within_0.02`, `true_footprint_within_0.02`: trials ending "
                 "within 2 cm in truth."]
        table = []
        for row in medians:
            members = [r for r in rows if r["object"] == row["object"] and r["controller"] == row["controller"]]
            table.append({**row, "true_footprint_within_0.02": count_within(footprint_errors(members), 0.02),
                          "true_within_0.02": sum(r["true_error_m"] <= 0.02 for r in members),
                          "thesis_mpc_lowest": row["object"] not in THESIS_MPC_NOT_BEST})
        write_results(results, "compare-controllers",
                      [Table("medians", "Figure 42: median final error per object and controller", table, notes)],
                      [Path(out) / "figure42.png"], rows)
    if failures:
        raise ObjectsFailed(failures)
    return rows


def final_draws(rows: list[dict]) -> list[dict]:
    """Each trial's attempts at its last draw: when a later controller could not be placed, the trial was drawn
    again and every controller ran anew, so the earlier draw's attempts do not count."""
    last = defaultdict(int)
    for row in rows:
        last[(row["object"], row["trial"])] = max(last[(row["object"], row["trial"])], row["attempt"])
    return [row for row in rows if row["attempt"] == last[(row["object"], row["trial"])]]


def _median_or_none(values: list[float] | None) -> float | None:
    return None if values is None else float(np.median(values))


def _final_error(row: dict) -> float:
    return row["tracked_error_m"] if row["tracked_error_m"] is not None else row["true_error_m"]


def write_medians(rows: list[dict], path: Path) -> list[dict]:
    groups = defaultdict(list)
    for row in rows:
        groups[(row["object"], row["controller"])].append(row)
    table = []
    for (name, controller), members in sorted(groups.items()):
        table.append({"object": name, "controller": controller, "trials": len(members),
                      "median_m": float(np.median([_final_error(r) for r in members])),
                      "true_median_m": float(np.median([r["true_error_m"] for r in members])),
                      "true_footprint_median_m": _median_or_none(footprint_errors(members)),
                      "successes": sum(r["outcome"] == "success" for r in members)})
    if table:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(table[0]))
            writer.writeheader()
            writer.writerows(table)
    return table


def format_medians(table: list[dict]) -> str:
    by_object = defaultdict(dict)
    for row in table:
        by_object[row["object"]][row["controller"]] = row
    lines = ["Median final error [m] (tracked / true) per controller; thesis: " + THESIS_FINDINGS,
             f"{'object':16s}" + "".join(f"{c:>28s}" for c in CONTROLLERS) + "   lowest median   thesis: MPC lowest?"]
    for name, rows in sorted(by_object.items()):
        cells = "".join(f"{rows[c]['median_m']:>12.3f} / {rows[c]['true_median_m']:.3f} (n={rows[c]['trials']})"
                        if c in rows else f"{'-':>28s}" for c in CONTROLLERS)
        lowest = min(rows, key=lambda c: rows[c]["median_m"])
        lines.append(f"{name:16s}{cells}   {lowest:14s}  {'no' if name in THESIS_MPC_NOT_BEST else 'yes'}")
    return "\n".join(lines)


def box_plots(rows: list[dict], path: Path) -> None:
    """Figure 42: per object, box plots of the final error for each controller, as tracked (the thesis's figure)
    and, below, in truth."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objects = sorted({r["object"] for r in rows})
    if not objects:
        return
    figure, axes = plt.subplots(2, 1, figsize=(max(6, 1.6 * len(objects)), 8), sharex=True)
    colours = {"centroid_alignment_wrist": "tab:gray", "open_loop_naive": "tab:orange", "mpc": "tab:blue"}
    width = 0.25
    for ax, (measure, error) in zip(axes, (("as tracked", _final_error), ("in truth", lambda r: r["true_error_m"]))):
        for k, controller in enumerate(CONTROLLERS):
            data = [[error(r) for r in rows if r["object"] == name and r["controller"] == controller] or [np.nan]
                    for name in objects]
            positions = np.arange(len(objects)) + (k - 1) * width
            boxes = ax.boxplot(data, positions=positions, widths=width * 0.9, patch_artist=True, whis=(0, 100))
            for box in boxes["boxes"]:
                box.set_facecolor(colours[controller])
            ax.plot([], [], "s", color=colours[controller], label=controller)
        ax.set_ylabel(f"final position error [m] ({measure})")
        ax.axhline(0.02, color="r", linestyle="--", linewidth=0.8, label="epsilon 0.02 m")
        ax.grid(True, axis="y", alpha=0.3)
    axes[1].set_xticks(np.arange(len(objects)), objects, rotation=30, ha="right")
    axes[0].legend(fontsize=8)
    axes[0].set_title("Figure 42: final error per controller, naive model (min, quartiles, max)", fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
