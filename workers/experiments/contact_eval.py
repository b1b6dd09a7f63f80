"""`pushlab run contact-eval`: learned vs random contacts on objects the learner has not seen (ch. 4.4).

On each object, for each push kind, ``pushes`` pushes (15, as the thesis's test trials) with the contact the
learner ranks best (``learned``: the robot asks the learner of its cell over the bus, and takes the next best where
its hand cannot reach) and as many with a random contact, the same procedure as the collection's
(`collect_contacts`): a fresh random pose per push, drawn alike for the two methods (push k of either starts from
the same pose), straight pushes toward a goal 0.3 m past the centre, rotate pushes toward the heading 180 degrees
away, 5 s each. An object hidden under the hand stops a push after 3 s, as in the collection; with ``hidden_s``
None (``--full-length``) every push runs its 5 s, the thesis's trials of consistent length (under the 3 s stop, the
learned contacts ended 41 of 180 straight pushes unseen (`no_object`), the random ones 27, at `fb11fb4`).

The learner of an object of the collection is the one trained without it (``<models>/hold_out/<object>/``, leave
one object out, as the thesis did); any other object, a library object outside the thesis's six or a user's own,
gets the one trained on all of them (``<models>/<kind>.npz``).

Results (Figures 38 and 39 as box plots, tracked above and true below, and the medians) are judged on the final
position error from the goal (straight) and the final heading error (rotate), as the robot tracked them and in
truth, beside the thesis's findings. Each object's difference of the medians in truth comes with its 95 % bootstrap
interval, which says whether the pushes resolve either method as lower (measured on the pushes of `2bd58b6`, 30
per kind and method: 2 of the 12 differences resolved, both for the learned contact).
"""

from __future__ import annotations

import functools
import zlib
from collections import defaultdict
from pathlib import Path

import numpy as np
import scipy.stats

from workers.executor.monitoring import NO_OBJECT
from workers.experiments.cell import HALF_RESOLUTION, NOT_EXECUTED, Cell
from workers.experiments.collect_contacts import HIDDEN_S, KINDS, PROXY, check_hidden_stop, run_push
from workers.experiments.manifest import check_protocol, files_digest
from workers.experiments.progress import ExperimentProgress
from workers.experiments.results import Table, write_results
from workers.experiments.runner import AttemptLog, ObjectsFailed, logs_dir, recorded_attempts, run_objects
from workers.geometry import wrap_angle
from workers.sim.objects import CHAPTER_OBJECTS

EXPERIMENT = "contact_eval"
METHODS = ("learned", "random")
# per object, kind and method: "15 new straight-line pushing trials as well as 15 new orienting pushes" with the
# learned contact, and "15 trials on each object for both pushing tasks" with random ones (ch. 4.4)
PUSHES = 15
BOOTSTRAP_RESAMPLES = 4000  # for the interval of each object's difference of medians
MODELS = Path("datasets") / "models" / "contact"
OUTSIDE_OBJECTS = ("hair_brush", "tv_remote", "telephone")  # library objects outside the thesis's six
THESIS_FINDINGS = {
    "straight": "The thesis, Fig. 38 (on the PR2): the learned contact's median final position error is below "
                "random's on every object; consistently lower on the small brush and toothpaste, marginally on the "
                "food box and large brush, about equal on the camcorder and soap box.",
    "rotate": "The thesis, Fig. 39: learned beats random on the toothpaste, food box, small brush and soap box; about "
              "equal on the large brush and camcorder; the food box never ends within 2 rad.",
}


def model_files(name: str, models: Path) -> list[str]:
    """The learner's model files for ``name``: trained without it when it is one of theirs, else on all."""
    held_out = Path(models) / "hold_out" / name
    folder = held_out if held_out.is_dir() else Path(models)
    files = [folder / f"{kind}.npz" for kind in KINDS]
    missing = [str(f) for f in files if not f.exists()]
    if missing:
        raise FileNotFoundError(f"no contact model {', '.join(missing)} (pushlab learn contact ... --hold-out-each)")
    return [str(f) for f in files]


def _final_error(row: dict, true: bool) -> float | None:
    """The figure's measure: position error from the goal (straight), heading error in [0, pi] (rotate)."""
    if row["push_kind"] == "rotate":
        error = row["true_heading_error_rad" if true else "tracked_heading_error_rad"]
        # rows recorded before `BehaviourResult.heading_error_rad` was wrapped hold |goal - final| of the continuous
        # tracked heading, which passes pi when the object turned the other way
        return None if error is None else abs(wrap_angle(error))
    return row["true_error_m" if true else "tracked_error_m"]


def _evaluate_object(name: str, out: Path, seed: int, pushes: int, models: Path, hidden_s: float | None) -> None:
    log = AttemptLog(out, name)
    done = {(r["push_kind"], r["contact"], r["trial"]) for r in log.done if r["outcome"] not in NOT_EXECUTED}
    cell = Cell([PROXY], seed, camera=HALF_RESOLUTION, record=logs_dir(out) / name,
                extra_workers={"learner": dict(models=model_files(name, models))})
    try:
        cell.place(name, 0.6, 0.0, 0.0)
        for kind in KINDS:
            for trial in range(pushes):
                for method in METHODS:
                    if (kind, method, trial) in done:
                        continue
                    # the same pose draws for both methods: push k of each starts alike
                    rng = np.random.default_rng([seed, zlib.crc32(name.encode()), zlib.crc32(kind.encode()), trial])
                    run_push(cell, EXPERIMENT, name, kind, method, trial, seed, rng, log, hidden_s)
    finally:
        cell.close()


def contact_eval(objects: list[str] | None, out: Path, seed: int = 0, cells: int = 1, pushes: int = PUSHES,
                 models: Path = MODELS, report_only: bool = False, results: Path | None = None,
                 hidden_s: float | None = HIDDEN_S, from_logs: bool = False) -> list[dict]:
    """Runs (or resumes) the evaluation, each push stopped after ``hidden_s`` hidden under the hand (None: never),
    and writes Figures 38-39 and the medians; returns every executed push (with ``from_logs`` and
    ``report_only``, as the MCAP logs recorded them rather than the JSON lines)."""
    names = objects or [*CHAPTER_OBJECTS[4], *OUTSIDE_OBJECTS]
    records = recorded_attempts(out, from_logs, EXPERIMENT)
    check_hidden_stop(records, hidden_s, "pushlab run contact-eval")
    if not report_only:
        check_protocol(Path(out), "contact-eval", {"seed": seed, "hidden_stop_s": hidden_s,
                                                   "models_sha256": files_digest(Path(models))})
    progress = ExperimentProgress(Path(out), len(names) * len(KINDS) * len(METHODS) * pushes,
                                  trial_of=lambda r: (r["object"], r["push_kind"], r["contact"], r["trial"])
                                  if r["object"] in names and r["trial"] < pushes else None,
                                  trial_finished=lambda rows: rows[-1]["outcome"] not in NOT_EXECUTED, epsilon_m=0.01)
    failures = {} if report_only else run_objects(
        names, functools.partial(_evaluate_object, out=Path(out), seed=seed, pushes=pushes, models=Path(models),
                                 hidden_s=hidden_s), cells, progress)
    if not report_only:  # with the ones the run added (a report reads the folder once: the logs take minutes)
        records = recorded_attempts(out, from_logs, EXPERIMENT)
    rows = [r for r in records if r["object"] in names
            and r["trial"] < pushes and r["outcome"] not in NOT_EXECUTED]  # a report of the first ``pushes`` only
    table, parts = medians(rows), error_parts(rows)
    print(format_medians(table))
    print(format_error_parts(parts))
    figures = [Path(out) / "figure38.png", Path(out) / "figure39.png"]
    for kind, path in zip(KINDS, figures):
        box_plots(rows, kind, path)
    if results is not None:
        notes = [THESIS_FINDINGS["straight"], THESIS_FINDINGS["rotate"],
                 "Straight: final position error from the goal [m]; rotate: final heading error [rad]; `tracked` as "
                 f"the robot saw it, `true` from truth. {_unseen_note(hidden_s)} Held-out objects use the learner "
                 f"trained without them; {', '.join(OUTSIDE_OBJECTS)} the one trained on all six."]
        parts_notes = ["Straight pushes, in truth: `shortfall`, how far short of the goal the object ended along the "
                       "push line (from its start to the goal); `lateral`, its distance from that line, the "
                       "deviation eq. 14 scores and the learner ranks contacts by. The final position error of Figure "
                       "38 is mostly the shortfall: five seconds are too short to push the object 30 cm."]
        write_results(results, "contact-eval", [Table("medians", "Figures 38-39: median final error, learned vs "
                                                                 "random contact", table, notes),
                                                Table("error_parts", "Straight pushes: the final error's parts, "
                                                      "median, in truth", parts, parts_notes)],
                      figures, rows)
    if failures:
        raise ObjectsFailed(failures)
    return rows


def _unseen_note(hidden_s: float | None) -> str:
    """What the results' `stopped unseen` counts, under the hidden-object stop ``hidden_s`` the pushes ran with."""
    lost = "`stopped unseen`: pushes the monitor stopped because the object was not seen (`no_object`: not detected "
    if hidden_s is None:
        return (f"{lost}for 0.5 s). An object hidden under the hand stopped no push: every push ran its 5 s "
                "(`--full-length`).")
    return f"{lost}for 0.5 s, or hidden under the hand for {hidden_s:g} s)."


def medians(rows: list[dict], resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0) -> list[dict]:
    """Per object and kind: pushes, how many of them the monitor stopped for the object unseen (``no_object``: lost,
    or hidden under the hand), and median final error of each method, tracked and true; and, in truth, the
    difference of the medians (learned - random) with its 95 % bootstrap interval (``resamples`` resamplings of
    each method's pushes, seeded by ``seed``; `median_difference_interval`), and which method that interval
    resolves as lower (``"learned"``, ``"random"``, or ``"neither"`` when it holds 0)."""
    groups = defaultdict(list)
    for row in rows:
        groups[(row["object"], row["push_kind"], row["contact"])].append(row)
    table = []
    for name, kind in sorted({(r["object"], r["push_kind"]) for r in rows}):
        entry = {"object": name, "kind": kind, "held_out": name in CHAPTER_OBJECTS[4]}
        true_values = {}
        for method in METHODS:
            members = groups[(name, kind, method)]
            for true in (False, True):
                values = [v for v in (_final_error(r, true) for r in members) if v is not None]
                entry[f"{method} {'true' if true else 'tracked'}"] = float(np.median(values)) if values else None
                if true:
                    true_values[method] = values
            entry[f"{method} pushes"] = len(members)
            entry[f"{method} stopped unseen"] = sum(r.get("outcome") == NO_OBJECT for r in members)
        learned, random_ = entry["learned true"], entry["random true"]
        difference = None if learned is None or random_ is None else learned - random_
        entry["learned below random in truth"] = None if difference is None else difference < 0
        low, high = median_difference_interval(true_values["learned"], true_values["random"], resamples, seed)
        entry["difference in truth"] = difference
        entry["difference 95% low"], entry["difference 95% high"] = low, high
        entry["lower in truth, 95%"] = (None if low is None else "learned" if high < 0
                                        else "random" if low > 0 else "neither")
        table.append(entry)
    return table


def error_parts(rows: list[dict], resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0) -> list[dict]:
    """The straight pushes' final position error in truth taken apart, per object and method: the median
    ``shortfall`` (how far short of the goal the object ended along the push line, from its start to the goal) and
    the median ``lateral`` distance from that line (what eq. 14's push-stability, the learner's target, scores), in
    metres; and for the lateral distance, learned - random with its 95 % bootstrap interval and the method it
    resolves as lower (as `medians`). Measured on the full-length evaluation of `7c6e9c9` (720 pushes): the median
    straight push ended 8-17 cm short of the goal and 0.3-6.5 cm off the line, so the final error is mostly how far
    the object was pushed in the 5 s."""
    groups = defaultdict(list)
    for row in rows:
        if row["push_kind"] == "straight" and row.get("true_final_x_m") is not None:
            groups[(row["object"], row["contact"])].append(_shortfall_and_lateral(row))
    table = []
    for name in sorted({name for name, _ in groups}):
        entry = {"object": name}
        for method in METHODS:
            parts = np.array(groups[(name, method)] or [(np.nan, np.nan)], dtype=float)
            entry[f"{method} shortfall"], entry[f"{method} lateral"] = (float(np.median(parts[:, k])) for k in (0, 1))
        lateral = {m: [p[1] for p in groups[(name, m)]] for m in METHODS}
        low, high = median_difference_interval(lateral["learned"], lateral["random"], resamples, seed)
        entry["lateral difference"] = entry["learned lateral"] - entry["random lateral"]
        entry["lateral 95% low"], entry["lateral 95% high"] = low, high
        entry["lateral lower, 95%"] = (None if low is None else "learned" if high < 0
                                       else "random" if low > 0 else "neither")
        table.append(entry)
    return table


def _shortfall_and_lateral(row: dict) -> tuple[float, float]:
    """(how far short of the goal along the push line, the distance from it) of one straight push's true final
    position, m; the push line runs from the object's start to the goal."""
    start = np.array([row["start_x_m"], row["start_y_m"]], dtype=float)
    line = np.array([row["goal_x_m"], row["goal_y_m"]], dtype=float) - start
    length = float(np.linalg.norm(line))
    moved = np.array([row["true_final_x_m"], row["true_final_y_m"]], dtype=float) - start
    along = float(moved @ line) / length
    return length - along, abs(float(moved[0] * line[1] - moved[1] * line[0])) / length


def median_difference_interval(learned: list[float], random_: list[float], resamples: int = BOOTSTRAP_RESAMPLES,
                               seed: int = 0) -> tuple[float | None, float | None]:
    """The 95 % percentile-bootstrap interval of median(learned) - median(random), each method's pushes resampled
    on their own (`scipy.stats.bootstrap`, unpaired); (None, None) with fewer than 2 pushes of either. Whether a
    median is below the other is a claim about the pushes' spread too: 30 pushes a method leave most of the
    objects' medians within each other's noise."""
    if len(learned) < 2 or len(random_) < 2:
        return None, None
    result = scipy.stats.bootstrap((np.asarray(learned, dtype=float), np.asarray(random_, dtype=float)),
                                   lambda a, b, axis=-1: np.median(a, axis=axis) - np.median(b, axis=axis),
                                   n_resamples=resamples, confidence_level=0.95, method="percentile",
                                   vectorized=True, rng=np.random.default_rng(seed))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def format_medians(table: list[dict]) -> str:
    lines = ["Median final error, learned vs random contact (straight: m from the goal; rotate: rad from the goal "
             "heading), tracked / true",
             f"{'object':14s} {'kind':9s} {'learned':>17s} {'random':>17s}  n       unseen   learned < random in "
             "truth | learned - random in truth [95% bootstrap]  lower at 95%"]
    for e in table:
        cells = [f"{e[f'{m} tracked'] or float('nan'):7.3f} / {e[f'{m} true'] or float('nan'):6.3f}" for m in METHODS]
        interval = ("" if e["difference 95% low"] is None else f"{e['difference in truth']:+7.3f} "
                    f"[{e['difference 95% low']:+7.3f}, {e['difference 95% high']:+7.3f}]")
        lines.append(f"{e['object']:14s} {e['kind']:9s} {cells[0]:>17s} {cells[1]:>17s} {e['learned pushes']:3d}/"
                     f"{e['random pushes']:<3d}  {e['learned stopped unseen']:3d}/{e['random stopped unseen']:<3d}  "
                     f"{e['learned below random in truth']!s:5s} | {interval:>34s}  {e['lower in truth, 95%'] or ''}")
    lines += [THESIS_FINDINGS["straight"], THESIS_FINDINGS["rotate"]]
    return "\n".join(lines)


def format_error_parts(table: list[dict]) -> str:
    lines = ["Straight pushes in truth, median [m]: shortfall along the push line / lateral distance from it "
             "(what the learner ranks contacts by)",
             f"{'object':14s} {'learned':>15s} {'random':>15s}  lateral: learned - random [95% bootstrap]  lower"]
    for e in table:
        cells = [f"{e[f'{m} shortfall']:6.3f} / {e[f'{m} lateral']:5.3f}" for m in METHODS]
        interval = ("" if e["lateral 95% low"] is None else f"{e['lateral difference']:+7.3f} "
                    f"[{e['lateral 95% low']:+7.3f}, {e['lateral 95% high']:+7.3f}]")
        lines.append(f"{e['object']:14s} {cells[0]:>15s} {cells[1]:>15s}  {interval:>34s}  "
                     f"{e['lateral lower, 95%'] or ''}")
    return "\n".join(lines)


def box_plots(rows: list[dict], kind: str, path: Path) -> None:
    """Figure 38 (straight) or 39 (rotate): per object, learned (shaded) and random (open) boxes of the final error,
    as tracked above and in truth below (min, quartiles, max)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chosen = [r for r in rows if r["push_kind"] == kind]
    objects = sorted({r["object"] for r in chosen})
    if not objects:
        return
    figure, axes = plt.subplots(2, 1, figsize=(max(6, 1.5 * len(objects)), 7.5), sharex=True)
    unit = "final position error [m]" if kind == "straight" else "final heading error [rad]"
    for ax, true in zip(axes, (False, True)):
        for k, method in enumerate(METHODS):
            data = [[v for v in (_final_error(r, true) for r in chosen if r["object"] == name and r["contact"] == method)
                     if v is not None] or [np.nan] for name in objects]
            boxes = ax.boxplot(data, positions=np.arange(len(objects)) + (k - 0.5) * 0.35, widths=0.3,
                               patch_artist=True, whis=(0, 100))
            for box in boxes["boxes"]:
                box.set_facecolor("tab:blue" if method == "learned" else "white")
            ax.plot([], [], "s", color="tab:blue" if method == "learned" else "white", markeredgecolor="k",
                    label=method)
        ax.set_ylabel(f"{unit}\n({'in truth' if true else 'as tracked'})")
        ax.grid(True, axis="y", alpha=0.3)
    axes[1].set_xticks(np.arange(len(objects)), objects, rotation=30, ha="right")
    axes[0].legend(fontsize=8)
    number = 38 if kind == "straight" else 39
    axes[0].set_title(f"Figure {number}: {kind} pushes, learned vs random initial contact", fontsize=9)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
