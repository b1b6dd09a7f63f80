"""`pushlab run explore`: the chapter 3 exploration (ch. 3.6) of every behaviour on every object.

Protocol, as the thesis ran it: each object is placed at a random pose in the workspace; for each arm and each valid
(proxy, controller, primitive) combination the robot gets a random goal at least 0.2 m away and tries, up to three
attempts while the controller aborts, to bring the object within epsilon = 0.01 m. Then the next combination
starts from where the object is. An object that leaves the workspace is put back by the experimenter; one knocked
over is put back upright once the trial is over.

Where the thesis is silent or its robot differs:
- Each arm works in its own part of the workspace (`ARM_WORKSPACES`): at a combination's start, an object out of
  the arm's part is put back into it, and the goal is drawn in it.
- A placement out of the arm's reach (outcome ``unreachable``) ends the combination's trial: nothing moved, so
  another attempt would fail the same way. Attempts whose control phase never started (`NOT_EXECUTED`: out of
  reach, the hand stopped on the object, no footprint) are not executions: Tables 6 and 7 leave them out and count
  them per primitive and arm beside the tables.
- A resumed run (the same command again, e.g. with more ``--attempts``) goes on with a trial's unfinished
  combination from where its last recorded attempt left the object, toward the same goal, as if the attempts had
  followed one another; the combinations after it had already started from that attempt's end.
- The thesis's 36 behaviours are its 18 valid push combinations (4 proxies x centroid alignment x 3 push
  primitives, and the 2 orienting proxies x spin correction x 3) with each arm; the gripper pull with the direct
  goal controller adds 4 per arm here (`--primitives` leaves it out). Tables 6 and 7 have no pull row.
- The cells render at 320 x 240 (`HALF_RESOLUTION`: the same rays as 640 x 480 at the segmenter's stride 2), which
  halves an attempt's time on a CPU renderer.

Outputs in ``out``: ``logs/<object>/*.mcap`` (every message of the object's cell: its episodes, plans, control
ticks, camera frames, truth and the attempt records), ``attempts/<object>.jsonl`` (every attempt; resumable),
``table6.csv`` and ``table7.csv``,
``figure28.png``, and both tables printed beside the thesis's. Errors are the final position error as the robot
tracked it (the thesis's only measure) and, beside it, in ground truth.
"""

from __future__ import annotations

import csv
import functools
import math
import zlib
from collections import defaultdict
from pathlib import Path

import numpy as np

from schemas.control import BehaviourRequest
from schemas.experiment import Attempt
from workers.executor.controllers import controller_class
from workers.executor.primitives import make_primitive
from workers.experiments.cell import (ARM_WORKSPACES, EXPERIMENT_WORKSPACE, HALF_RESOLUTION, NOT_EXECUTED,
                                     Cell, random_goal)
from workers.experiments.manifest import check_protocol
from workers.experiments.progress import ExperimentProgress
from workers.experiments.results import Table, write_results
from workers.experiments.runner import (AttemptLog, ObjectsFailed, count_within, footprint_errors, logs_dir,
                                       recorded_attempts, run_objects)
from workers.sim.objects import CHAPTER_OBJECTS
from workers.sim.scenarios import Workspace
from workers.tracker.proxies import proxy_class

PROXIES = ("centroid", "sphere", "bounding_box", "ellipse")  # ch. 3.3 (feature points arrive in ch. 5)
CONTROLLERS = ("spin_correction", "centroid_alignment", "direct_goal_pull")  # ch. 3.2
PRIMITIVES = ("overhead_push", "fingertip_push", "gripper_sweep", "gripper_pull")  # ch. 3.4
EPSILON_M = 0.01  # ch. 3.6
ATTEMPTS = 3

# Table 6 of the thesis: object -> (primitive, proxy, controller, mean score m, variance).
THESIS_TABLE_6 = {
    "plate": ("gripper_sweep", "centroid", "centroid_alignment", 0.085, 1.99e-05),
    "towel": ("overhead_push", "centroid", "centroid_alignment", 0.036, 5.40e-05),
    "hair_brush": ("overhead_push", "centroid", "centroid_alignment", 0.136, 0.001),
    "toothpaste": ("overhead_push", "bounding_box", "centroid_alignment", 0.126, 0.015),
    "food_box": ("gripper_sweep", "centroid", "centroid_alignment", 0.056, 0.002),
    "shampoo": ("overhead_push", "bounding_box", "centroid_alignment", 0.159, 0.032),
    "telephone": ("overhead_push", "bounding_box", "spin_correction", 0.032, 5.21e-05),
    "soap_box": ("overhead_push", "bounding_box", "spin_correction", 0.086, 0.003),
    "mug": ("overhead_push", "centroid", "centroid_alignment", 0.034, 2.69e-04),
    "medicine_bottle": ("overhead_push", "bounding_box", "centroid_alignment", 0.032, 9.12e-05),
    "teddy_bear": ("overhead_push", "bounding_box", "centroid_alignment", 0.083, 2.15e-04),
    "red_bottle": ("overhead_push", "bounding_box", "centroid_alignment", 0.084, 0.001),
    "tv_remote": ("overhead_push", "bounding_box", "centroid_alignment", 0.147, 0.007),
    "bowl": ("gripper_sweep", "centroid", "centroid_alignment", 0.020, 3.52e-05),
    "salt": ("overhead_push", "centroid", "centroid_alignment", 0.015, 1.02e-04),
}

# Table 7 of the thesis: object -> [(primitive, proxy, controller, within 0.02 m, within 0.04 m, attempts)].
THESIS_TABLE_7 = {
    "plate": [("overhead_push", "sphere", "centroid_alignment", 0, 2, 5), ("overhead_push", "centroid", "centroid_alignment", 0, 1, 6),
              ("fingertip_push", "centroid", "centroid_alignment", 0, 1, 4), ("fingertip_push", "sphere", "centroid_alignment", 0, 1, 6)],
    "towel": [("overhead_push", "bounding_box", "centroid_alignment", 1, 1, 5), ("overhead_push", "centroid", "centroid_alignment", 0, 4, 5),
              ("gripper_sweep", "ellipse", "spin_correction", 0, 1, 6), ("overhead_push", "sphere", "centroid_alignment", 0, 1, 6)],
    "hair_brush": [("gripper_sweep", "centroid", "centroid_alignment", 2, 3, 6)],
    "toothpaste": [("overhead_push", "bounding_box", "centroid_alignment", 2, 2, 6), ("overhead_push", "ellipse", "spin_correction", 1, 1, 4),
                   ("overhead_push", "centroid", "centroid_alignment", 0, 3, 6)],
    "food_box": [("overhead_push", "ellipse", "spin_correction", 2, 2, 5), ("gripper_sweep", "centroid", "centroid_alignment", 1, 1, 4),
                 ("overhead_push", "sphere", "centroid_alignment", 1, 1, 6), ("overhead_push", "bounding_box", "centroid_alignment", 1, 2, 6),
                 ("overhead_push", "bounding_box", "spin_correction", 0, 3, 6), ("overhead_push", "centroid", "centroid_alignment", 0, 1, 6)],
    "shampoo": [("overhead_push", "bounding_box", "spin_correction", 0, 1, 6)],
    "telephone": [("overhead_push", "centroid", "centroid_alignment", 0, 3, 6), ("overhead_push", "bounding_box", "spin_correction", 0, 3, 4)],
    "soap_box": [("overhead_push", "bounding_box", "spin_correction", 0, 2, 6), ("gripper_sweep", "bounding_box", "centroid_alignment", 0, 1, 6)],
    "mug": [("overhead_push", "bounding_box", "centroid_alignment", 2, 2, 5), ("overhead_push", "sphere", "centroid_alignment", 2, 2, 6),
            ("overhead_push", "centroid", "centroid_alignment", 1, 2, 4), ("gripper_sweep", "bounding_box", "centroid_alignment", 0, 3, 6),
            ("gripper_sweep", "centroid", "centroid_alignment", 0, 1, 4), ("gripper_sweep", "bounding_box", "spin_correction", 0, 1, 6)],
    "medicine_bottle": [("gripper_sweep", "sphere", "centroid_alignment", 3, 3, 6), ("gripper_sweep", "centroid", "centroid_alignment", 1, 2, 5),
                        ("overhead_push", "bounding_box", "centroid_alignment", 1, 5, 6), ("gripper_sweep", "bounding_box", "centroid_alignment", 0, 3, 6)],
    "teddy_bear": [("overhead_push", "centroid", "centroid_alignment", 3, 3, 6), ("gripper_sweep", "ellipse", "spin_correction", 0, 1, 6),
                   ("gripper_sweep", "bounding_box", "centroid_alignment", 0, 1, 5)],
    "red_bottle": [("gripper_sweep", "centroid", "centroid_alignment", 1, 1, 5), ("overhead_push", "centroid", "centroid_alignment", 0, 3, 6),
                   ("gripper_sweep", "bounding_box", "centroid_alignment", 0, 1, 6), ("overhead_push", "bounding_box", "centroid_alignment", 0, 1, 6)],
    "tv_remote": [("overhead_push", "ellipse", "spin_correction", 0, 3, 6)],
    "bowl": [("overhead_push", "ellipse", "spin_correction", 2, 3, 6), ("overhead_push", "bounding_box", "centroid_alignment", 2, 3, 6),
             ("gripper_sweep", "centroid", "centroid_alignment", 1, 3, 3), ("overhead_push", "centroid", "centroid_alignment", 0, 1, 4),
             ("gripper_sweep", "bounding_box", "centroid_alignment", 0, 1, 6)],
    "salt": [("overhead_push", "bounding_box", "spin_correction", 2, 2, 6), ("gripper_sweep", "bounding_box", "centroid_alignment", 2, 3, 4),
             ("overhead_push", "centroid", "centroid_alignment", 1, 2, 2), ("overhead_push", "bounding_box", "centroid_alignment", 1, 1, 4),
             ("gripper_sweep", "centroid", "centroid_alignment", 0, 2, 6), ("gripper_sweep", "bounding_box", "spin_correction", 0, 1, 6)],
}

PRIMITIVE_COLOURS = {"gripper_sweep": "tab:green", "fingertip_push": "tab:blue", "overhead_push": "tab:red",
                     "gripper_pull": "gold"}


def combinations(proxies=PROXIES, controllers=CONTROLLERS, primitives=PRIMITIVES) -> list[tuple[str, str, str]]:
    """Every valid (proxy, controller, primitive): the law drives the primitive; an orienting law gets an
    orienting proxy."""
    valid = []
    for controller in controllers:
        law = controller_class(controller)
        for primitive in primitives:
            if make_primitive(primitive).kind not in law.primitive_kinds:  # (an unknown name fails here)
                continue
            for proxy in proxies:
                if law.needs_theta and not proxy_class(proxy).provides_theta:
                    continue
                valid.append((proxy, controller, primitive))
    return valid


def _trial_key(row: dict) -> tuple:
    """The trial an attempt belongs to: its object, arm and combination."""
    return row["object"], row["arm"], row["proxy"], row["controller"], row["primitive"]


def _trial_finished(rows: list[dict], attempts: int) -> bool:
    """Whether a combination's trial is over: a success, a placement out of reach, or its attempts all used."""
    return any(r["outcome"] in ("success", "unreachable") for r in rows) or len(rows) >= attempts


def _explore_object(name: str, out: Path, seed: int, arms: tuple[str, ...], combos: list, attempts: int) -> None:
    log = AttemptLog(out, name)
    done = defaultdict(list)
    for row in log.done:
        done[(row["arm"], row["proxy"], row["controller"], row["primitive"])].append(row)
    finished = {key for key, rows in done.items() if _trial_finished(rows, attempts)}
    cell = Cell(sorted({c[0] for c in combos}), seed, camera=HALF_RESOLUTION, record=logs_dir(out) / name)
    try:
        cell.place(name, *EXPERIMENT_WORKSPACE.draw(np.random.default_rng([seed, zlib.crc32(name.encode())])))
        for trial, (arm, (proxy, controller, primitive)) in enumerate(
                (arm, combo) for arm in arms for combo in combos):
            if (arm, proxy, controller, primitive) in finished:
                continue
            rng = np.random.default_rng([seed, zlib.crc32(name.encode()), trial])  # this trial's, also on a rerun
            workspace = ARM_WORKSPACES[arm]
            earlier = done[(arm, proxy, controller, primitive)]
            if earlier:  # resumed: go on from where the last attempt left the object, toward the same goal
                goal = _resume(cell, earlier[-1], workspace,
                               np.random.default_rng([seed, zlib.crc32(name.encode()), trial, 1]))
            else:
                if not cell.upright_and_in(workspace):
                    cell.replace(*workspace.draw(rng))
                goal = random_goal(rng, cell.object_xy(), workspace)
            for attempt in range(len(earlier) + 1, attempts + 1):
                if not cell.inside(EXPERIMENT_WORKSPACE):  # knocked over, it stays so until the trial ends
                    cell.replace(*workspace.draw(rng))
                start = cell.object_xy()
                request = BehaviourRequest(
                    goal_x_m=float(goal[0]), goal_y_m=float(goal[1]), proxy=proxy, controller=controller,
                    primitive=primitive, arm=arm, epsilon_m=EPSILON_M,
                    episode_id=f"explore/{name}/{arm}/{proxy}/{controller}/{primitive}/{trial}/{attempt}",
                    labels=dict(experiment="explore", object=name, trial=str(trial), attempt=str(attempt),
                                seed=str(seed)))
                result, true_error, final, footprint_error = cell.attempt(request)
                record = Attempt.of("explore", name, trial, attempt, start, request, result, true_error, final, seed,
                                    true_footprint_error_m=footprint_error, commit=cell.commit)
                cell.report(record)
                log.write(record.to_json())
                if result.success or result.outcome == "unreachable":  # out of reach: nothing moved, no retry
                    break
            if not cell.upright_and_in(workspace):  # the experimenter returns it to a canonical pose
                cell.replace(*workspace.draw(rng))
    finally:
        cell.close()


def _resume(cell: Cell, last: dict, workspace: Workspace, rng: np.random.Generator) -> np.ndarray:
    """Puts the object back where ``last`` (a recorded attempt) left it, upright, and returns that attempt's goal.
    An object that had left the experiment's workspace (off the table, say) is put at a random pose in the arm's
    ``workspace`` instead, as between attempts; a log written before headings were recorded gets a random heading.
    ``rng`` draws both."""
    x, y, yaw = last["true_final_x_m"], last["true_final_y_m"], last.get("true_final_yaw_rad")
    if not EXPERIMENT_WORKSPACE.contains(x, y):
        x, y, yaw = workspace.draw(rng)
    cell.replace(x, y, float(rng.uniform(-np.pi, np.pi)) if yaw is None else yaw)
    return np.array([last["goal_x_m"], last["goal_y_m"]])


def explore(objects: list[str] | None, out: Path, seed: int = 0, cells: int = 1, arms: tuple[str, ...] = ("l", "r"),
            proxies=PROXIES, controllers=CONTROLLERS, primitives=PRIMITIVES, attempts: int = ATTEMPTS,
            report_only: bool = False, from_logs: bool = False, results: Path | None = None) -> list[dict]:
    """Runs (or resumes; with ``report_only`` only reads) the exploration and writes its tables and figure (with
    ``results``, also there to keep: `workers.experiments.results`); returns every attempt (with ``from_logs``, as
    the MCAP logs recorded them rather than the JSON lines)."""
    names = objects or list(CHAPTER_OBJECTS[3])
    combos = combinations(proxies, controllers, primitives)
    if not report_only:
        check_protocol(Path(out), "explore", {"seed": seed})
    progress = ExperimentProgress(
        Path(out), len(names) * len(arms) * len(combos),
        trial_of=lambda r: _trial_key(r) if r["object"] in names and r["arm"] in arms
        and (r["proxy"], r["controller"], r["primitive"]) in combos else None,
        trial_finished=lambda rows: _trial_finished(rows, attempts), epsilon_m=EPSILON_M)
    failures = {} if report_only else run_objects(
        names, functools.partial(_explore_object, out=Path(out), seed=seed, arms=tuple(arms), combos=combos,
                                 attempts=attempts), cells, progress)
    rows = [r for r in recorded_attempts(out, from_logs) if r["object"] in names]
    write_tables(rows, Path(out))
    figure_28(executed(rows), Path(out) / "figure28.png")
    if results is not None:
        trials = defaultdict(list)
        for row in rows:
            trials[_trial_key(row)].append(row)
        finished = sum(_trial_finished(members, attempts) for members in trials.values())
        total = len(names) * len(arms) * len(combos)
        summary = (f"{finished} of the {total} trials (object x arm x combination, up to {attempts} attempts each) "
                   "are finished" + ("." if finished == total else ": the run is not complete (the same command "
                                                                    "resumes it)."))
        write_results(results, "explore", result_tables(rows), [Path(out) / "figure28.png"], rows, summary)
    if failures:
        raise ObjectsFailed(failures)
    return rows


def _error(row: dict) -> float:
    return row["tracked_error_m"] if row["tracked_error_m"] is not None else row["true_error_m"]


def executed(rows: list[dict]) -> list[dict]:
    """The attempts the robot executed (its hand was placed and the control phase ran)."""
    return [row for row in rows if row["outcome"] not in NOT_EXECUTED]


def table_6(rows: list[dict]) -> list[dict]:
    """Per object, the combination with the lowest mean final error (arms pooled, every executed attempt)."""
    groups = defaultdict(list)
    for row in executed(rows):
        groups[(row["object"], row["primitive"], row["proxy"], row["controller"])].append(row)
    best: dict[str, dict] = {}
    for (name, primitive, proxy, controller), members in groups.items():
        errors = np.array([_error(r) for r in members])
        entry = {"object": name, "primitive": primitive, "proxy": proxy, "controller": controller,
                 "mean_m": float(errors.mean()), "variance": float(errors.var()),
                 "true_mean_m": float(np.mean([r["true_error_m"] for r in members])), "attempts": len(members)}
        if name not in best or entry["mean_m"] < best[name]["mean_m"]:
            best[name] = entry
    return [best[name] for name in sorted(best)]


def table_7(rows: list[dict]) -> list[dict]:
    """Per object and combination with any executed attempt within 0.04 m: the attempts within 0.02 and 0.04 m."""
    groups = defaultdict(list)
    for row in executed(rows):
        groups[(row["object"], row["primitive"], row["proxy"], row["controller"])].append(row)
    table = []
    for (name, primitive, proxy, controller), members in sorted(groups.items()):
        errors = [_error(r) for r in members]
        within_4 = sum(e <= 0.04 for e in errors)
        if within_4:
            table.append({"object": name, "primitive": primitive, "proxy": proxy, "controller": controller,
                          "within_0.02": sum(e <= 0.02 for e in errors), "within_0.04": within_4,
                          "true_within_0.02": sum(r["true_error_m"] <= 0.02 for r in members),
                          "attempts": len(members)})
    table.sort(key=lambda r: (r["object"], -r["within_0.02"], -r["within_0.04"]))
    return table


def write_tables(rows: list[dict], out: Path) -> None:
    """table6.csv, table7.csv, and both printed beside the thesis's values."""
    six, seven = table_6(rows), table_7(rows)
    for path, table in ((out / "table6.csv", six), (out / "table7.csv", seven)):
        if table:
            with open(path, "w", newline="") as handle:
                writer = csv.DictWriter(handle, fieldnames=list(table[0]))
                writer.writeheader()
                writer.writerows(table)
    print(format_table_6(six))
    print()
    print(format_table_7(seven))
    print()
    print(format_outcomes(rows))


def within_table(rows: list[dict]) -> list[dict]:
    """Per controller and primitive: executed attempts ending within 1 and 2 cm, as tracked and in truth (at the
    object's origin, and at its true footprint's centre: `schemas.experiment.Attempt.true_footprint_error_m`)."""
    groups = defaultdict(list)
    for row in executed(rows):
        groups[(row["controller"], row["primitive"])].append(row)
    table = []
    for (controller, primitive), members in sorted(groups.items()):
        entry = {"controller": controller, "primitive": primitive, "attempts": len(members)}
        footprint = footprint_errors(members)
        for limit in (0.01, 0.02):
            entry[f"tracked_within_{limit:g}"] = sum(_error(r) <= limit for r in members)
            entry[f"true_within_{limit:g}"] = sum(r["true_error_m"] <= limit for r in members)
            entry[f"true_footprint_within_{limit:g}"] = count_within(footprint, limit)
        table.append(entry)
    return table


def result_tables(rows: list[dict]) -> list[Table]:
    """Tables 6 and 7 with the thesis's values beside ours, the attempts within 1 and 2 cm as tracked and in
    truth, and the outcomes (`workers.experiments.results`)."""
    six = []
    for entry in table_6(rows):
        thesis = THESIS_TABLE_6.get(entry["object"], (None,) * 5)
        six.append({**entry, "thesis_primitive": thesis[0], "thesis_proxy": thesis[1],
                    "thesis_controller": thesis[2], "thesis_mean_m": thesis[3], "thesis_variance": thesis[4]})
    seven = []
    for entry in table_7(rows):
        key = (entry["primitive"], entry["proxy"], entry["controller"])
        thesis = next((t for t in THESIS_TABLE_7.get(entry["object"], []) if t[:3] == key), (None,) * 6)
        seven.append({**entry, "thesis_within_0.02": thesis[3], "thesis_within_0.04": thesis[4],
                      "thesis_attempts": thesis[5]})
    counts = defaultdict(lambda: defaultdict(int))
    for row in rows:
        counts[(row["primitive"], row["arm"])][row["outcome"]] += 1
    outcomes = sorted({row["outcome"] for row in rows})
    by_outcome = [{"primitive": primitive, "arm": arm, **{o: counted[o] for o in outcomes}}
                  for (primitive, arm), counted in sorted(counts.items())]
    return [
        Table("table6", "Table 6: lowest mean final error behaviour per object", six,
              ["`mean_m` is as tracked (the thesis's only measure), `true_mean_m` in truth; executed attempts, "
               "arms pooled."]),
        Table("table7", "Table 7: behaviours with attempts within 0.02 / 0.04 m", seven,
              ["`within_*` as tracked, `true_within_0.02` in truth; a dash: the thesis lists no such row."]),
        Table("within", "Executed attempts within 1 and 2 cm, as tracked and in truth", within_table(rows)),
        Table("outcomes", "Attempts by primitive and arm, per outcome", by_outcome,
              [f"Not executed (left out of the tables): {', '.join(NOT_EXECUTED)}."]),
    ]


def format_outcomes(rows: list[dict]) -> str:
    """Attempts per primitive and arm by outcome (placements out of reach included)."""
    counts = defaultdict(lambda: defaultdict(int))
    for row in rows:
        counts[(row["primitive"], row["arm"])][row["outcome"]] += 1
    outcomes = sorted({row["outcome"] for row in rows})
    lines = ["Attempts by primitive and arm, per outcome",
             f"{'primitive':16s} {'arm':3s} " + " ".join(f"{o:>12s}" for o in outcomes)]
    for (primitive, arm), by_outcome in sorted(counts.items()):
        lines.append(f"{primitive:16s} {arm:3s} " + " ".join(f"{by_outcome[o]:12d}" for o in outcomes))
    return "\n".join(lines)


def format_table_6(six: list[dict]) -> str:
    lines = ["Table 6: lowest mean final error behaviour per object (ours: tracked / true; thesis beside)",
             f"{'object':16s} {'ours: primitive, proxy, controller':52s} {'mean':>6s} {'true':>6s} {'n':>3s} | "
             f"{'thesis: primitive, proxy, controller':52s} {'mean':>6s}"]
    for entry in six:
        thesis = THESIS_TABLE_6.get(entry["object"])
        ours = f"{entry['primitive']}, {entry['proxy']}, {entry['controller']}"
        theirs = f"{thesis[0]}, {thesis[1]}, {thesis[2]}" if thesis else "-"
        lines.append(f"{entry['object']:16s} {ours:52s} {entry['mean_m']:6.3f} {entry['true_mean_m']:6.3f} "
                     f"{entry['attempts']:3d} | {theirs:52s} {thesis[3] if thesis else math.nan:6.3f}")
    return "\n".join(lines)


def format_table_7(seven: list[dict]) -> str:
    lines = ["Table 7: behaviours with attempts within 0.02 / 0.04 m (ours tracked, true within 0.02, attempts; "
             "thesis beside)",
             f"{'object':16s} {'primitive, proxy, controller':52s} {'2cm':>4s} {'4cm':>4s} {'true':>4s} {'n':>3s} | "
             f"{'thesis 2cm/4cm/n':>16s}"]
    for entry in seven:
        key = (entry["primitive"], entry["proxy"], entry["controller"])
        thesis = next((t for t in THESIS_TABLE_7.get(entry["object"], []) if t[:3] == key), None)
        theirs = f"{thesis[3]}/{thesis[4]}/{thesis[5]}" if thesis else "-"
        lines.append(f"{entry['object']:16s} {', '.join(key):52s} {entry['within_0.02']:4d} {entry['within_0.04']:4d} "
                     f"{entry['true_within_0.02']:4d} {entry['attempts']:3d} | {theirs:>16s}")
    return "\n".join(lines)


def figure_28(rows: list[dict], path: Path, cell_m: float = 0.05) -> None:
    """The best primitive (lowest mean error) per start cell (0.05 m) for each of eight push directions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    groups = defaultdict(list)
    for row in rows:
        angle = math.atan2(row["goal_y_m"] - row["start_y_m"], row["goal_x_m"] - row["start_x_m"])
        direction = int(round(angle / (math.pi / 4))) % 8
        cell = (round(row["start_x_m"] / cell_m) * cell_m, round(row["start_y_m"] / cell_m) * cell_m)
        groups[(direction, cell, row["primitive"])].append(_error(row))
    figure, axes = plt.subplots(2, 4, figsize=(14, 6.5), sharex=True, sharey=True)
    workspace = EXPERIMENT_WORKSPACE
    for direction, ax in enumerate(axes.ravel()):
        best: dict[tuple, tuple[float, str]] = {}
        for (d, cell, primitive), errors in groups.items():
            if d == direction and (cell not in best or np.mean(errors) < best[cell][0]):
                best[cell] = (float(np.mean(errors)), primitive)
        for (x, y), (_, primitive) in best.items():
            ax.add_patch(plt.Rectangle((y - cell_m / 2, x - cell_m / 2), cell_m, cell_m,
                                       color=PRIMITIVE_COLOURS.get(primitive, "grey")))
        ax.set_xlim(workspace.y_max + cell_m, workspace.y_min - cell_m)  # left of the image: +y
        ax.set_ylim(workspace.x_min - cell_m, workspace.x_max + cell_m)
        ax.set_aspect("equal")
        ax.set_xticks([0.2, 0.0, -0.2])
        ax.set_title(f"push toward {direction * 45} deg", fontsize=9)
        ax.grid(True, alpha=0.3)
    figure.supxlabel("start y [m] (left +)", y=0.09)
    figure.supylabel("start x [m] (bottom: nearer the robot)")
    figure.legend(handles=[Patch(color=c, label=p) for p, c in PRIMITIVE_COLOURS.items()], loc="lower center", ncol=4)
    figure.suptitle("Figure 28: best primitive by start cell and push direction (mean final error)")
    figure.tight_layout(rect=(0, 0.1, 1, 0.95))
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    plt.close(figure)
