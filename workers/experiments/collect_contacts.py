"""`pushlab run collect-contacts`: the pushes the contact learner of chapter 4 trains on (ch. 4.2).

For each object, ``straight`` pushes (4.2.1) and ``rotate`` pushes (4.2.2), each from a fresh pose:

* the experimenter puts the object at a random position in the workspace with a random heading (so that the
  robot's random contacts meet every side of it: the thesis pushed from one side only and names the bias this
  left, 4.4.2), and the arm on its side of the robot pushes;
* the robot draws the contact uniformly along the tracked footprint's boundary (``contact="random"``, seeded per
  push; never from ``truth/``), as the executor's contact rule;
* straight: centroid alignment, the fingertips-down hand of Fig. 29 (`fingertips_down_push`), the goal 0.3 m past
  the centre along the contact-to-centre vector; a contact whose goal would lie off the table is passed over for
  the rule's next (`workers.executor.behaviour.BehaviourConfig.goal_inside_table_m`: the thesis pushed from one
  side only, away from the robot; from every side, such pushes drove the object over the table's near edge);
* rotate: rotate to heading (eqs. 19-20, sigma_g 0.1, sigma_s 0.9), the overhead push starting perpendicular to the
  nearest side of the footprint's rectangle (Fig. 35), the goal heading 180 degrees from the start;
* every push stops after 5 s of sim time (or earlier by the monitor's abort rules), and is tracked by the
  ``registered_model`` proxy (it stays on the object under the hand). An object hidden under the hand, carried
  with it by the proxy, stops the push after ``hidden_s`` (`HIDDEN_S`, 3 s, the monitor's, by default; None: the
  push runs its 5 s, the thesis's "consistent trial lengths for all samples"). Each record names its
  ``hidden_stop_s``, and a folder is resumed only under the limit its pushes ran with (`check_hidden_stop`).

The thesis collected 163 straight pushes (19 to 43 per object) and 341 rotate pushes (50 to 87 per object); the
defaults, 30 and 57 per object on the six objects, give 180 and 342. The learner reads the cells' MCAP logs (every
message, the plans and the experimenter's records included); ``attempts/<object>.jsonl`` keep one line per push
and make a rerun resume. A placement out of reach of every contact tried is recorded and the push drawn again
(the thesis moved the object elsewhere), up to `MAX_DRAWS` times.
"""

from __future__ import annotations

import functools
import math
import zlib
from collections import Counter
from pathlib import Path

import numpy as np

from schemas.control import BehaviourRequest
from schemas.experiment import Attempt
from workers.executor.monitoring import MonitorConfig
from workers.experiments.cell import EXPERIMENT_WORKSPACE, HALF_RESOLUTION, NOT_EXECUTED, Cell
from workers.experiments.manifest import ProtocolMismatch, check_protocol
from workers.experiments.progress import ExperimentProgress
from workers.experiments.runner import AttemptLog, ObjectsFailed, logs_dir, recorded_attempts, run_objects
from workers.geometry import wrap_angle
from workers.sim.objects import CHAPTER_OBJECTS

EXPERIMENT = "collect_contacts"
PROXY = "registered_model"
PUSH_S = 5.0  # ch. 4.2.1-4.2.2: every push stopped after five seconds
GOAL_PAST_CENTRE_M = 0.3  # ch. 4.2.1 (start_loc_push_dist in the original)
MAX_DRAWS = 5
# kind -> (controller, primitive, request fields beside the contact rule)
KINDS = {
    "straight": ("centroid_alignment", "fingertips_down_push", dict(goal_past_contact_m=GOAL_PAST_CENTRE_M)),
    "rotate": ("rotate_to_heading", "overhead_push", dict(goal_turn_rad=math.pi)),
}
DEFAULT_COUNTS = {"straight": 30, "rotate": 57}
HIDDEN_S = MonitorConfig().hidden_s  # the default stop for an object hidden under the hand (3 s)
THESIS_COUNTS = {"straight": 163, "rotate": 341}


def contact_request(kind: str, contact: str, arm: str, seed: int, episode_id: str, labels: dict[str, str],
                    object_xy, hidden_s: float | None = HIDDEN_S) -> BehaviourRequest:
    """The behaviour request of one ch. 4 push of ``kind`` with contact rule ``contact`` (``random``,
    ``learned``), as collection and the contact evaluation send it; ``hidden_s``: the stop for an object hidden
    under the hand (None: none, the push runs its 5 s)."""
    controller, primitive, fields = KINDS[kind]
    return BehaviourRequest(goal_x_m=float(object_xy[0]), goal_y_m=float(object_xy[1]), proxy=PROXY,
                            controller=controller, primitive=primitive, arm=arm, epsilon_m=0.01, timeout_s=PUSH_S,
                            hidden_s=hidden_s, contact=contact, contact_seed=seed, episode_id=episode_id,
                            labels={**labels, "push_kind": kind, "contact": contact}, **fields)


def run_push(cell: Cell, experiment: str, name: str, kind: str, contact: str, trial: int, seed: int,
             rng: np.random.Generator, log: AttemptLog, hidden_s: float | None = HIDDEN_S) -> None:
    """Places ``name`` at a fresh pose drawn by ``rng`` and runs one push on it (drawn again while the hand cannot
    be placed, up to `MAX_DRAWS`), stopped after ``hidden_s`` hidden under the hand (`contact_request`); records
    every attempt. The episode's labels name the cell's commit, so that what learns from the logs alone can say
    which code ran the pushes."""
    for draw in range(1, MAX_DRAWS + 1):
        x, y, yaw = EXPERIMENT_WORKSPACE.draw(rng)
        cell.replace(x, y, yaw)
        start = cell.object_pose()
        arm = "l" if y > 0 else "r"
        push_seed = int(rng.integers(2**31))
        request = contact_request(kind, contact, arm, push_seed,
                                  f"{experiment}/{name}/{kind}/{contact}/{trial}/{draw}",
                                  dict(experiment=experiment, object=name, trial=str(trial), attempt=str(draw),
                                       seed=str(seed), commit=cell.commit), start[:2], hidden_s)
        result, true_error, final, footprint_error = cell.attempt(request)
        true_heading_error = None
        if result.goal_theta_rad is not None and result.start_theta_rad is not None:
            turned = wrap_angle(final[2] - start[2])
            true_heading_error = float(abs(wrap_angle(result.goal_theta_rad - (result.start_theta_rad + turned))))
        record = Attempt.of(experiment, name, trial, draw, start, request, result, true_error, final, seed,
                            true_heading_error, footprint_error, commit=cell.commit, push_kind=kind, contact=contact,
                            hidden_stop_s=hidden_s)
        cell.report(record)  # the log's record is the JSON line's, field for field
        log.write(record.to_json())
        if result.outcome not in NOT_EXECUTED:
            break


def hidden_stop(row: dict) -> float | None:
    """The hidden-object stop the push of record ``row`` ran with (records from before it was named: `HIDDEN_S`,
    the only one there was)."""
    return row.get("hidden_stop_s", HIDDEN_S)


def check_hidden_stop(rows: list[dict], hidden_s: float | None, command: str) -> None:
    """Refuses (`ProtocolMismatch`) to add pushes stopped after ``hidden_s`` to, or to report them with, a folder
    whose records ``rows`` ran under another stop: their errors would not be of one protocol."""
    others = sorted({hidden_stop(r) for r in rows} - {hidden_s}, key=str)
    if others:
        raise ProtocolMismatch(f"{command}: the pushes in this folder {' and '.join(map(_stop_words, others))}; "
                               f"this run's would {_stop_words(hidden_s)}. Use another --out, or the option they "
                               "ran with")


def _stop_words(hidden_s: float | None) -> str:
    return "run their full 5 s (--full-length)" if hidden_s is None else f"stop after {hidden_s:g} s hidden"


def _collect_object(name: str, out: Path, seed: int, counts: dict[str, int], hidden_s: float | None) -> None:
    log = AttemptLog(out, name)
    done = Counter((r["push_kind"], r["trial"]) for r in log.done if r["outcome"] not in NOT_EXECUTED
                   or r["attempt"] >= MAX_DRAWS)
    cell = Cell([PROXY], seed, camera=HALF_RESOLUTION, record=logs_dir(out) / name)
    try:
        cell.place(name, *EXPERIMENT_WORKSPACE.draw(np.random.default_rng([seed, zlib.crc32(name.encode())])))
        for kind, count in counts.items():
            for trial in range(count):
                if done[(kind, trial)]:
                    continue
                rng = np.random.default_rng([seed, zlib.crc32(name.encode()), zlib.crc32(kind.encode()), trial])
                run_push(cell, EXPERIMENT, name, kind, "random", trial, seed, rng, log, hidden_s)
    finally:
        cell.close()


def _finished(rows: list[dict]) -> bool:
    return rows[-1]["outcome"] not in NOT_EXECUTED or rows[-1]["attempt"] >= MAX_DRAWS


def collect_contacts(objects: list[str] | None, out: Path, seed: int = 0, cells: int = 1,
                     counts: dict[str, int] | None = None, report_only: bool = False,
                     hidden_s: float | None = HIDDEN_S, from_logs: bool = False) -> list[dict]:
    """Runs (or resumes) the collection, each push stopped after ``hidden_s`` hidden under the hand (None: never);
    returns every push record (with ``from_logs`` and ``report_only``, as the MCAP logs recorded them rather than
    the JSON lines). Prints the counts per object and kind beside the thesis's."""
    names = objects or list(CHAPTER_OBJECTS[4])
    counts = dict(counts or DEFAULT_COUNTS)
    records = recorded_attempts(out, from_logs, EXPERIMENT)
    check_hidden_stop(records, hidden_s, "pushlab run collect-contacts")
    if not report_only:
        check_protocol(Path(out), "collect-contacts", {"seed": seed, "hidden_stop_s": hidden_s})
    progress = ExperimentProgress(Path(out), len(names) * sum(counts.values()),
                                  trial_of=lambda r: (r["object"], r["push_kind"], r["trial"])
                                  if r["object"] in names and r["trial"] < counts.get(r["push_kind"], 0) else None,
                                  trial_finished=_finished,
                                  epsilon_m=0.01)
    failures = {} if report_only else run_objects(
        names, functools.partial(_collect_object, out=Path(out), seed=seed, counts=counts, hidden_s=hidden_s), cells,
        progress)
    if not report_only:  # with the ones the run added (a report reads the folder once: the logs take minutes)
        records = recorded_attempts(out, from_logs, EXPERIMENT)
    rows = [r for r in records if r["object"] in names]
    print(format_counts(rows))
    if failures:
        raise ObjectsFailed(failures)
    return rows


def format_counts(rows: list[dict]) -> str:
    """Executed pushes per object and kind, and the outcomes, beside the thesis's totals."""
    executed = [r for r in rows if r["outcome"] not in NOT_EXECUTED]
    per = Counter((r["object"], r["push_kind"]) for r in executed)
    lines = ["Collected pushes (executed; thesis: 163 straight, 19-43 per object; 341 rotate, 50-87 per object)",
             f"{'object':14s} {'straight':>9s} {'rotate':>7s}"]
    for name in sorted({r["object"] for r in rows}):
        lines.append(f"{name:14s} {per[(name, 'straight')]:9d} {per[(name, 'rotate')]:7d}")
    totals = Counter(r["push_kind"] for r in executed)
    lines.append(f"{'total':14s} {totals['straight']:9d} {totals['rotate']:7d}   (thesis {THESIS_COUNTS['straight']}, "
                 f"{THESIS_COUNTS['rotate']})")
    outcomes = Counter(r["outcome"] for r in rows)
    lines.append("outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))
    return "\n".join(lines)
