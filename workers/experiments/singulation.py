"""`pushlab run singulate`: the quantitative comparison of ch. 2.3.2 (Tables 1-5), and one scene on the main stack.

The thesis's five scene sets (`SCENE_SETS`): two and three low-texture objects, two high-texture objects (the
thesis's pair had a bottle: ours is a printed salt shaker beside the striped block), five low-texture and six
mixed objects. For each set, ``scenes`` scenes (the thesis's 5) are drawn by the random scene generator
(`workers.experiments.scenes.generate_scene`: a random pose per object, then pushed together until they touch)
and written as scene files under ``<out>/scenes/<set>/``; every method runs on the same scenes (the thesis drew
five per method: the same scenes pair the comparison). The methods (`METHODS`): Guided(4), Guided(8), rand-ICP,
fixed (3 pushes per cluster), each with the original executive's budget of 50 pushes.

A trial sets its scene, asks the planner (``planning/singulate``) to singulate it, and is judged by the
experimenter from truth (`judge`): every object still on the table, upright, its centre inside its own final
cluster, one object per cluster, and the planner saying so. Its record (`schemas.experiment.SingulationTrial`:
the planner's belief beside the truth) goes to the cell's MCAP log and to ``<out>/trials/<set>.<method>.jsonl``; a
rerun skips the trials there. Each (set, method) runs on its own cell, ``cells`` at a time. The tables
(`format_tables`) print success rate, min / median / mean pushes of the successful trials and the failure causes,
beside the thesis's; ``<out>/plots/<set>.png`` shows the first scene of each set before and after, per method.
"""

from __future__ import annotations

import functools
import json
import math
import os
import time
import zlib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from bus.base import Bus
from schemas.experiment import ObjectOutcome, SingulationTrial
from schemas.planning import ClusterState, SingulateRequest
from schemas.sim import Scene
from schemas.topics import CAMERA_COLOR, EXPERIMENT_SINGULATION_TRIAL, PLANNING_SINGULATE, TRUTH_OBJECTS
from workers.experiments.cell import FULL_RESOLUTION, Cell
from workers.experiments.manifest import check_protocol
from workers.experiments.results import Table, markdown_table, write_results
from workers.recorder.worker import git_commit
from workers.experiments.runner import ObjectsFailed, logs_dir, read_json_lines, run_objects
from workers.experiments.scenes import generate_scene, load_scene, save_scene, set_scene
from workers.geometry import tilt_of
from workers.sim.scene import SceneConfig

EXPERIMENT = "singulate"
FELL_BELOW_M = 0.62  # an object whose base is this low has left the table top
_TABLE = SceneConfig()
TABLE_TOP_XY = (_TABLE.table_front_x_m, _TABLE.table_front_x_m + _TABLE.table_depth_m, -_TABLE.table_width_m / 2,
                _TABLE.table_width_m / 2)  # (x_min, x_max, y_min, y_max) of the simulator's table top
KNOCKED_OVER_RAD = 0.5
INSIDE_TOLERANCE_M = 0.02  # an object's centre this close outside a cluster's outline is in it

# set -> (the thesis's table, the objects)
SCENE_SETS: dict[str, tuple[int, tuple[str, ...]]] = {
    "2-low-texture": (1, ("wooden_block", "wooden_block_low_texture")),
    "3-low-texture": (2, ("wooden_block", "wooden_block_low_texture", "mug")),
    "2-high-texture": (3, ("wooden_block_high_texture", "salt")),
    "5-low-texture": (4, ("wooden_block", "wooden_block_low_texture", "wooden_block_line", "mug", "bowl")),
    "6-mixed": (5, ("wooden_block", "wooden_block_high_texture", "mug", "soap_box", "salt", "bowl")),
}


@dataclass(frozen=True)
class MethodSetup:
    """One compared method: the planner's method name and its parameters."""

    method: str
    bins: int = 4
    fixed_pushes: int = 3


METHODS: dict[str, MethodSetup] = {
    "guided(4)": MethodSetup("guided", 4),
    "guided(8)": MethodSetup("guided", 8),
    "rand_icp": MethodSetup("rand_icp"),
    "fixed": MethodSetup("fixed"),
}
MAX_PUSHES = 50  # the original executive's loop
# Tables 1-5 of the thesis: set -> method -> (successes, trials, min, median, mean pushes of the successful ones)
THESIS_TABLES: dict[str, dict[str, tuple]] = {
    "2-low-texture": {"guided(4)": (5, 5, 0, 1, 1), "guided(8)": (4, 5, 0, 1, 1.7), "rand_icp": (4, 5, 2, 2, 2.5),
                      "fixed": (4, 5, 9, 10, 11)},
    "3-low-texture": {"guided(4)": (5, 5, 1, 4, 3), "guided(8)": (4, 5, 1, 2, 3.5), "rand_icp": (4, 5, 4, 4, 4.75),
                      "fixed": (3, 5, 11, 15, 14.0)},
    "2-high-texture": {"guided(4)": (4, 5, 10, 10, 11.5), "guided(8)": (3, 5, 14, 14, 15.3),
                       "rand_icp": (3, 5, 2, 3, 2.7), "fixed": (1, 5, 6, 6, 6)},
    "5-low-texture": {"guided(4)": (3, 5, 6, 24, 18.3), "rand_icp": (1, 5, 7, 7, 7), "fixed": (0, 5, None, None, None)},
    "6-mixed": {"guided(4)": (1, 5, 12, 12, 12), "rand_icp": (0, 5, None, None, None), "fixed": (1, 5, 30, 30, 30)},
}


RESULTS_SUMMARY = (
    "Ch. 2.3.2 in the simulator: every method on the same scenes (drawn by the random scene generator, a random pose "
    "per object pushed together until they touch; the scene files are in the experiment's folder). A trial succeeds "
    "when, judged from truth, every object is upright on the table in a cluster of its own and the planner says "
    "so; 'planner believed singulated' is what the robot concluded, beside it. Pushes are counted over the "
    "successful trials, as in the thesis. Failure causes: fell_off, knocked_over (an object tipped), halted_early "
    "(the planner stopped with objects sharing a cluster), wrong_count (it stopped with more clusters than "
    "objects), out_of_reach (clusters left that no arm could push), budget (50 pushes).")


def scene_path(out: Path, scene_set: str, index: int) -> Path:
    return Path(out) / "scenes" / scene_set / f"{index}.yaml"


def trials_path(out: Path, scene_set: str, method: str) -> Path:
    return Path(out) / "trials" / f"{scene_set}.{method}.jsonl"


def scene_seed(seed: int, scene_set: str, index: int) -> int:
    return int(np.random.default_rng([seed, zlib.crc32(scene_set.encode()), index]).integers(2**31))


def _inside(footprint: list, xy: np.ndarray) -> float:
    """The signed distance of ``xy`` into the polygon ``footprint`` (positive inside)."""
    if len(footprint) < 3:
        return -math.inf
    contour = np.array([[p.x, p.y] for p in footprint], dtype=np.float32)
    return float(cv2.pointPolygonTest(contour, (float(xy[0]), float(xy[1])), True))


def judge(objects: list[ObjectOutcome], clusters: list[ClusterState], reason: str) -> tuple[bool, bool, str]:
    """(separated in truth, success, failure cause) of a trial's end; fills each object's ``cluster`` and ``fate``.

    An object whose base is below `FELL_BELOW_M`, or whose centre is no longer over the table top (`TABLE_TOP_XY`:
    pulled over the near edge, a bowl stayed at the table's height held up by the robot), fell off; one tipped more
    than `KNOCKED_OVER_RAD` was knocked over.
    Each object on the table lies in the cluster whose outline holds its centre (within `INSIDE_TOLERANCE_M`; the
    deepest one). Separated: every object on the table in a cluster of its own and no cluster without an object.
    """
    x_min, x_max, y_min, y_max = TABLE_TOP_XY
    for item in objects:
        off = item.z_m < FELL_BELOW_M or not (x_min <= item.x_m <= x_max and y_min <= item.y_m <= y_max)
        item.fate = "fell_off" if off else ("knocked_over" if item.tilt_rad > KNOCKED_OVER_RAD else "on_table")
        if item.fate == "fell_off":
            continue
        depths = [(_inside(c.footprint, np.array([item.x_m, item.y_m])), c.track_id) for c in clusters]
        depth, track = max(depths, default=(-math.inf, None))
        item.cluster = track if depth >= -INSIDE_TOLERANCE_M else None
    on_table = [o for o in objects if o.fate != "fell_off"]
    held = Counter(o.cluster for o in on_table if o.cluster is not None)
    separated = (all(o.cluster is not None for o in on_table) and all(n == 1 for n in held.values())
                 and len(clusters) == len(on_table))
    believed = reason == "singulated"
    fates = Counter(o.fate for o in objects)
    success = separated and believed and fates["on_table"] == len(objects)
    if success:
        cause = ""
    elif fates["fell_off"]:
        cause = "fell_off"
    elif fates["knocked_over"]:
        cause = "knocked_over"
    elif believed:
        cause = "halted_early" if any(n > 1 for n in held.values()) or any(o.cluster is None for o in on_table) \
            else "wrong_count"
    else:
        cause = {"budget": "budget", "no_push": "out_of_reach"}.get(reason, reason)
    return separated, success, cause


class FrameGrabber:
    """Keeps the first colour frame after `mark` and the newest one (the scene before and after a trial)."""

    def __init__(self, cell: Cell) -> None:
        self.first = self.last = None
        cell.bus.subscribe(CAMERA_COLOR, self._on_colour)

    def _on_colour(self, image) -> None:
        if self.first is None:
            self.first = image
        self.last = image

    def mark(self) -> None:
        self.first = self.last = None

    def pictures(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        return tuple(None if i is None else i.to_array() for i in (self.first, self.last))


def run_trial(bus: Bus, truth_now: Callable[[], dict], scene_set: str, index: int, scene: Scene, method: str,
              seed: int, max_pushes: int = MAX_PUSHES, before_planning: Callable[[], None] | None = None
              ) -> SingulationTrial:
    """Sets ``scene``, singulates it with ``method`` (a `METHODS` key) and judges the end from truth
    (``truth_now()``: object id -> its latest `schemas.sim.ObjectPose`)."""
    setup = METHODS[method]
    ids = set_scene(bus, scene)
    if before_planning is not None:
        before_planning()
    request = SingulateRequest(method=setup.method, bins=setup.bins, fixed_pushes=setup.fixed_pushes,
                               max_pushes=max_pushes, seed=seed, episode_id=f"{EXPERIMENT}/{scene_set}/{index}/{method}",
                               labels=dict(experiment=EXPERIMENT, scene_set=scene_set, scene=str(index),
                                           method_setup=method))
    result = bus.query(PLANNING_SINGULATE, request, timeout_s=24 * 3600)
    truth = truth_now()
    objects = []
    for object_id, placement in zip(ids, scene.objects):
        if object_id not in truth:  # gone from the simulation: it left the table (recorded on the floor, at 0)
            objects.append(ObjectOutcome(object_id=object_id, name=placement.name, x_m=0.0, y_m=0.0, z_m=0.0,
                                         tilt_rad=0.0))
            continue
        pose = truth[object_id].pose
        objects.append(ObjectOutcome(object_id=object_id, name=placement.name, x_m=pose.position.x,
                                     y_m=pose.position.y, z_m=pose.position.z, tilt_rad=tilt_of(pose.orientation)))
    separated, success, cause = judge(objects, result.clusters, result.reason)
    return SingulationTrial(scene_set=scene_set, scene=index, scene_name=scene.name, method=method, seed=seed,
                            objects=len(objects), reason=result.reason, pushes=result.pushes,
                            attempts=result.attempts, believed_singulated=result.reason == "singulated",
                            believed_objects=len(result.clusters), separated=separated, success=success, cause=cause,
                            outcomes=result.outcomes, executed=result.executed, final=objects,
                            unreachable=result.unreachable, commit=git_commit(Path(__file__).resolve().parent))


def singulate_scene(bus: Bus, scene: Scene, method: str = "guided(4)", seed: int = 0, max_pushes: int = MAX_PUSHES,
                    wait_s: float = 120.0) -> SingulationTrial:
    """One scene singulated by running workers (the main stack: the simulator, segmenter, executor and
    singulation planner, `pushlab up --profile sim`): waits for them, sets ``scene``, runs ``method`` and judges
    the end from truth; prints the planner's belief beside the truth.

    Raises:
        RuntimeError: the simulator or the planner did not come up within ``wait_s``.
    """
    truth: dict = {}
    bus.subscribe(TRUTH_OBJECTS, lambda poses: truth.update(objects={o.object_id: o for o in poses.objects}))
    deadline = time.monotonic() + wait_s
    while not {"sim", "singulation", "executor", "segmenter"} <= set(bus.alive(timeout_s=1.0)):
        if time.monotonic() > deadline:
            raise RuntimeError(f"the simulator, segmenter, executor and singulation planner did not all come up "
                               f"within {wait_s:g} s")
    trial = run_trial(bus, lambda: truth.get("objects", {}), "scene", 0, scene, method, seed, max_pushes)
    print(f"singulate: {scene.name or 'scene'} ({len(scene.objects)} objects) with {method}: the planner ended "
          f"'{trial.reason}' after {trial.pushes} pushes believing {trial.believed_objects} objects; in truth "
          f"{'separated' if trial.separated else 'not separated'}"
          f"{'' if trial.success else ' (' + trial.cause + ')'}", flush=True)
    for item in trial.final:
        print(f"  {item.name}: ({item.x_m:.3f}, {item.y_m:.3f}) {item.fate}, in cluster "
              f"{'-' if item.cluster is None else item.cluster}", flush=True)
    return trial


def _unit(scene_set: str, method: str) -> str:
    return f"{scene_set}.{method}"


def _generate_scenes(unit: str, out: Path, seed: int, scenes: int) -> None:
    """Draws the missing scene files of every set (one cell)."""
    cell = Cell(["centroid"], seed, camera=FULL_RESOLUTION)
    try:
        for scene_set, (_, names) in SCENE_SETS.items():
            for index in range(scenes):
                path = scene_path(out, scene_set, index)
                if not path.exists():
                    scene = generate_scene(cell.bus, list(names), scene_seed(seed, scene_set, index),
                                           name=f"{scene_set}/{index}")
                    save_scene(scene, path.with_suffix(".tmp.yaml"))
                    os.replace(path.with_suffix(".tmp.yaml"), path)
    finally:
        cell.close()


def _run_unit(unit: str, out: Path, seed: int, scenes: int) -> None:
    scene_set, method = unit.split(".", 1)
    path = trials_path(out, scene_set, method)
    path.parent.mkdir(parents=True, exist_ok=True)
    done = {row["scene"] for row in read_json_lines(path)}
    todo = [i for i in range(scenes) if i not in done]
    if not todo:
        return
    cell = Cell(["centroid"], seed, camera=FULL_RESOLUTION, record=logs_dir(out) / unit,
                extra_workers={"singulation": {}})
    grabber = FrameGrabber(cell)
    try:
        for index in todo:
            trial = run_trial(cell.bus, lambda: cell.truth.get("objects", {}), scene_set, index,
                              load_scene(scene_path(out, scene_set, index)), method, scene_seed(seed, scene_set, index),
                              before_planning=grabber.mark)
            cell.bus.publish(EXPERIMENT_SINGULATION_TRIAL, trial)
            with open(path, "a") as handle:
                handle.write(json.dumps(trial.to_json()) + "\n")
                handle.flush()
            print(f"{unit} scene {index}: {'success' if trial.success else trial.cause} after {trial.pushes} pushes "
                  f"(planner: {trial.reason}, {trial.believed_objects} clusters for {trial.objects} objects)",
                  flush=True)
            if index == 0:
                before, after = grabber.pictures()
                pictures = Path(out) / "plots" / "frames"
                pictures.mkdir(parents=True, exist_ok=True)
                for name, image in (("before", before), ("after", after)):
                    if image is not None:
                        cv2.imwrite(str(pictures / f"{unit}.{name}.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    finally:
        cell.close()


def read_trials(out: Path) -> list[dict]:
    """Every trial recorded under ``out``."""
    return [row for path in sorted((Path(out) / "trials").glob("*.jsonl")) for row in read_json_lines(path)]


def read_logged_trials(out: Path) -> list[dict]:
    """Every trial the experimenter recorded in the MCAP logs under ``out`` (``experiment/singulation_trial``), as
    the JSON lines hold them; cut-off files give what they hold up to the cut.

    Raises:
        replay.reader.LogError: there are no logs.
    """
    from replay.reader import LogReader

    reader = LogReader(logs_dir(out), keys=[f"pushlab/*/{EXPERIMENT_SINGULATION_TRIAL.path}"])
    return [message.to_json() for _, message in reader.iter_messages() if isinstance(message, SingulationTrial)]


def singulate_experiment(out: Path, sets: list[str] | None = None, methods: list[str] | None = None, scenes: int = 5,
                         seed: int = 0, cells: int = 1, report_only: bool = False, results: Path | None = None,
                         from_logs: bool = False) -> list[dict]:
    """Runs (or resumes) the experiment; prints the tables, writes the plots (and with ``results`` the lasting
    tables and figures, `workers.experiments.results`); returns the trial records of the first ``scenes`` scenes of
    each set and method (a folder where some method ran more scenes reports every method on the same ones), with
    ``from_logs`` as the MCAP logs recorded them rather than the JSON lines.

    Raises:
        ValueError: an unknown set or method.
        ObjectsFailed: some (set, method) runs failed (the others ran; the same command resumes them).
    """
    sets = sets or list(SCENE_SETS)
    methods = methods or list(METHODS)
    for name in sets:
        if name not in SCENE_SETS:
            raise ValueError(f"unknown scene set {name!r}; known: {', '.join(SCENE_SETS)}")
    for name in methods:
        if name not in METHODS:
            raise ValueError(f"unknown method {name!r}; known: {', '.join(METHODS)}")
    out = Path(out)
    failures = {}
    if not report_only:
        check_protocol(out, "singulate", {"seed": seed})
        if any(not scene_path(out, s, i).exists() for s in sets for i in range(scenes)):
            failures = run_objects(["scenes"], functools.partial(_generate_scenes, out=out, seed=seed, scenes=scenes),
                                   1)
        units = [_unit(s, m) for s in sets for m in methods]
        failures.update(run_objects(units, functools.partial(_run_unit, out=out, seed=seed, scenes=scenes), cells))
    rows = [r for r in (read_logged_trials if from_logs else read_trials)(out)
            if r["scene_set"] in sets and r["method"] in methods and r["scene"] < scenes]
    print(format_tables(rows))
    figures = [p for p in (plot_scene_set(out, s, methods) for s in sets) if p is not None]
    if results is not None and rows:
        # the commits the trials ran at: `write_results` names them from each trial's ``commit``
        write_results(results, EXPERIMENT, tables(rows), figures, rows, subject="scene_set", outcome="cause",
                      counted=("trials", "scene sets"), summary=RESULTS_SUMMARY)
    if failures:
        raise ObjectsFailed(failures)
    return rows


def _summary(rows: list[dict]) -> tuple:
    """(successes, trials, min, median, mean pushes of the successful trials; None without one)."""
    pushes = sorted(r["pushes"] for r in rows if r["success"])
    if not pushes:
        return 0, len(rows), None, None, None
    return len(pushes), len(rows), pushes[0], float(np.median(pushes)), float(np.mean(pushes))


def table_rows(rows: list[dict], scene_set: str) -> list[dict]:
    """One row per method of ``scene_set``: ours (success in truth, what the planner believed, min / median / mean
    pushes of the successful trials, the failure causes) beside the thesis's."""
    table = []
    for method in METHODS:
        mine = [r for r in rows if r["scene_set"] == scene_set and r["method"] == method]
        if not mine:
            continue
        successes, trials, low, median, mean = _summary(mine)
        thesis = THESIS_TABLES[scene_set].get(method)
        causes = Counter(r["cause"] for r in mine if not r["success"])
        table.append({
            "method": method, "success (truth)": f"{successes}/{trials}",
            "planner believed singulated": f"{sum(r['believed_singulated'] for r in mine)}/{trials}",
            "min pushes": low, "median": median, "mean": mean,
            "failure causes": ", ".join(f"{k} {v}" for k, v in sorted(causes.items())) or "-",
            "thesis success": "not run" if thesis is None else f"{thesis[0]}/{thesis[1]}",
            "thesis min": None if thesis is None else thesis[2], "thesis median": None if thesis is None else thesis[3],
            "thesis mean": None if thesis is None else thesis[4]})
    return table


def tables(rows: list[dict]) -> list[Table]:
    """Tables 1-5 (`table_rows`), for the sets that have trials."""
    made = []
    for scene_set, (number, names) in SCENE_SETS.items():
        found = table_rows(rows, scene_set)
        if found:
            made.append(Table(f"table{number}_{scene_set}", f"Table {number}: {scene_set} ({', '.join(names)})", found,
                              ["Pushes are over the successful trials; success is judged from truth (every object "
                               "upright on the table in its own cluster, and the planner saying so); the thesis had "
                               "5 trials per method, each on its own random scene."]))
    return made


def format_tables(rows: list[dict]) -> str:
    """Tables 1-5 as Markdown."""
    return "\n\n".join(f"{t.title}\n{markdown_table(t.rows)}" for t in tables(rows))


def _workspace_view(image: np.ndarray) -> np.ndarray:
    """The part of a Kinect picture that shows the table top the robot reaches (the head camera is fixed: at 640 x
    480, rows 110-440 and columns 20-620), enlarged 1.25 times."""
    rows, columns = image.shape[:2]
    crop = image[rows * 110 // 480:rows * 440 // 480, columns * 20 // 640:columns * 620 // 640]
    return cv2.resize(crop, (int(crop.shape[1] * 1.25), int(crop.shape[0] * 1.25)), interpolation=cv2.INTER_CUBIC)


def plot_scene_set(out: Path, scene_set: str, methods: list[str]) -> Path | None:
    """``<out>/plots/<set>.png``: the set's first scene before and after, one row per method (the camera's view)."""
    frames = Path(out) / "plots" / "frames"
    rows = []
    for method in methods:
        paths = [frames / f"{_unit(scene_set, method)}.{name}.png" for name in ("before", "after")]
        pair = [cv2.imread(str(path)) if path.exists() else None for path in paths]
        if any(p is None for p in pair):
            continue
        pair = [_workspace_view(p) for p in pair]
        row = np.hstack(pair)
        cv2.putText(row, f"{method}: before", (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.9, (255, 255, 255), 2)
        cv2.putText(row, "after", (pair[0].shape[1] + 10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.9, (255, 255, 255), 2)
        rows.append(row)
    if not rows:
        return None
    path = Path(out) / "plots" / f"{scene_set}.png"
    cv2.imwrite(str(path), np.vstack(rows))
    return path


__all__ = ["METHODS", "SCENE_SETS", "THESIS_TABLES", "FrameGrabber", "format_tables", "judge", "plot_scene_set",
           "read_trials", "run_trial", "singulate_experiment", "singulate_scene", "table_rows", "tables"]
