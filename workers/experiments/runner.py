"""Running an experiment's objects on parallel cells, resumably.

Each object runs on one cell in its own process (``cells`` at a time), which records every message to
``<out>/logs/<object>/`` (MCAP); every attempt is appended, as it finishes, to ``<out>/attempts/<object>.jsonl``
and flushed, so a crash or Ctrl-C loses at most the attempt under way (and the log keeps every complete
chunk). A rerun reads what is there, skips the trials already finished and adds log files. An object whose run fails does
not stop the others: its error comes back as text (whatever the exception, nothing has to be unpickled) and the experiment ends
with `ObjectsFailed` once the rest have run and the tables are written.
"""

from __future__ import annotations

import contextlib
import functools
import json
import multiprocessing
import os
import signal
import sys
import traceback
from pathlib import Path
from typing import Callable

import msgspec
import numpy as np

from workers.base import reuse_freed_memory


def attempts_dir(out: Path) -> Path:
    return Path(out) / "attempts"


def logs_dir(out: Path) -> Path:
    """Where an experiment's cells record their MCAP logs, one folder per object."""
    return Path(out) / "logs"


def read_json_lines(path: Path) -> list[dict]:
    """The records of a JSON-lines file (none when it does not exist; a truncated line, from a crash, is skipped)."""
    if not Path(path).exists():
        return []
    rows = []
    for line in Path(path).read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def read_attempts(out: Path) -> list[dict]:
    """Every recorded attempt under ``out`` (a truncated last line, from a crash, is skipped)."""
    return [row for path in sorted(attempts_dir(out).glob("*.jsonl")) for row in read_json_lines(path)]


def recorded_attempts(out: Path, from_logs: bool = False, experiment: str | None = None) -> list[dict]:
    """The attempts recorded under ``out``, as the MCAP logs hold them (``from_logs``, `read_logged_attempts`) or
    as the JSON lines do (`read_attempts`); only ``experiment``'s when it is named."""
    rows = (read_logged_attempts if from_logs else read_attempts)(Path(out))
    return rows if experiment is None else [r for r in rows if r.get("experiment") == experiment]


def read_logged_attempts(out: Path) -> list[dict]:
    """Every attempt the experimenter recorded in the MCAP logs under ``out`` (``experiment/attempt``), as the JSON
    lines hold them; cut-off files give what they hold up to the cut. A record written before
    `schemas.experiment.Attempt.true_footprint_error_m` was kept gets it from the truth in the same log: the
    object's last true pose before its behaviour's episode ended (the experimenter records an attempt after its
    behaviour, in the same cell; an attempt with no behaviour since the previous one gets none). A ch. 4 push's
    record written before the log kept its kind, contact rule and hidden-object stop
    (`schemas.experiment.Attempt.push_kind`) gets them from the cell's latest behaviour request in the log (the
    ``control/behaviour`` service's request mirror: its labels and ``hidden_s``) when that request asked for this
    push (its labels name the record's experiment, object, trial and attempt).

    Raises:
        replay.reader.LogError: there are no logs.
    """
    from replay.reader import LogReader
    from schemas.control import BehaviourRequest
    from schemas.experiment import Attempt
    from schemas.meta import EpisodeEvent, ServiceEvent
    from schemas.sim import ObjectPoses
    from schemas.topics import CONTROL_BEHAVIOUR, EPISODE, EXPERIMENT_ATTEMPT, REQUEST_MIRROR, TRUTH_OBJECTS, split_key
    from workers.sim.objects import footprint_centre_xy, load_library

    keys = [f"pushlab/*/{topic.path}" for topic in (EXPERIMENT_ATTEMPT, EPISODE, TRUTH_OBJECTS)]
    reader = LogReader(logs_dir(out), keys=keys + [f"pushlab/*/{CONTROL_BEHAVIOUR.path}/{REQUEST_MIRROR}"])
    rows, library, folder = [], None, None
    truth: dict[str, object] = {}  # cell -> the object's latest true pose
    ended: dict[str, object] = {}  # cell -> its pose when the cell's latest behaviour ended, until an attempt takes it
    requested: dict[str, BehaviourRequest] = {}  # cell -> its latest behaviour request
    for logged, message in reader.iter_messages():
        if reader.reports[-1].path.parent != folder:  # another object's folder: another cell's history
            folder, truth, ended, requested = reader.reports[-1].path.parent, {}, {}, {}
        cell = split_key(logged.key)[0]
        if isinstance(message, ObjectPoses) and message.objects:
            truth[cell] = message.objects[0].pose
        elif isinstance(message, EpisodeEvent) and message.event == "end" and cell in truth:
            ended[cell] = truth[cell]
        elif isinstance(message, ServiceEvent) and message.kind == "request":
            try:
                requested[cell] = msgspec.json.decode(message.payload, type=BehaviourRequest)
            except (msgspec.ValidationError, msgspec.DecodeError):
                requested.pop(cell, None)  # unreadable: the push's fields stay unknown rather than another's
        elif isinstance(message, Attempt):
            pose = ended.pop(cell, None)
            request = requested.get(cell)
            if message.push_kind is msgspec.UNSET and request is not None and "push_kind" in request.labels and (
                    _asked_for(request.labels, message)):
                message.push_kind, message.hidden_stop_s = request.labels["push_kind"], request.hidden_s
                message.contact = request.labels.get("contact", request.contact)
            library = library or load_library()
            if message.true_footprint_error_m is None and pose is not None and message.object in library:
                centre = footprint_centre_xy(library[message.object].hull_points_m(), pose)
                message.true_footprint_error_m = float(np.hypot(centre[0] - message.goal_x_m,
                                                                centre[1] - message.goal_y_m))
            rows.append(message.to_json())
    return rows


def _asked_for(labels: dict[str, str], attempt) -> bool:
    """Whether a behaviour request with ``labels`` asked for ``attempt`` (its experiment, object, trial and
    attempt)."""
    return (labels.get("experiment"), labels.get("object"), labels.get("trial"), labels.get("attempt")) == (
        attempt.experiment, attempt.object, str(attempt.trial), str(attempt.attempt))


def footprint_errors(rows: list[dict]) -> list[float] | None:
    """The attempts' true final errors at the footprint's centre (`schemas.experiment.Attempt.true_footprint_error_m`),
    or None when a record lacks it (a JSON line written before it was kept: ``--from-logs`` fills it in)."""
    errors = [row.get("true_footprint_error_m") for row in rows]
    return None if any(error is None for error in errors) else errors


def count_within(errors: list[float] | None, limit_m: float) -> int | None:
    """How many of ``errors`` are within ``limit_m`` (None for None)."""
    return None if errors is None else sum(error <= limit_m for error in errors)


class AttemptLog:
    """Appends attempts of one object to its file."""

    def __init__(self, out: Path, name: str) -> None:
        attempts_dir(out).mkdir(parents=True, exist_ok=True)
        self.path = attempts_dir(out) / f"{name}.jsonl"
        self.done = [json.loads(line) for line in self.path.read_text().splitlines()
                     if line.strip().endswith("}")] if self.path.exists() else []

    def write(self, row: dict) -> None:
        with open(self.path, "a") as handle:
            handle.write(json.dumps(row) + "\n")
            handle.flush()
        self.done.append(row)


class ObjectsFailed(RuntimeError):
    """Some objects' runs failed (the others ran to the end).

    Attributes:
        failures: object name -> the error's traceback, as text.
    """

    def __init__(self, failures: dict[str, str]) -> None:
        lines = [f"{name}: {text.strip().splitlines()[-1]}" for name, text in sorted(failures.items())]
        super().__init__(f"{len(failures)} object(s) failed (their finished attempts are kept; the same command "
                         "resumes them): " + "; ".join(lines))
        self.failures = failures


def _guarded(run_one: Callable[[str], None], name: str) -> tuple[str, str | None]:
    """(name, None) when ``run_one(name)`` returns, (name, its traceback) when it raises."""
    try:
        run_one(name)
    except Exception:  # noqa: BLE001 - any failure of one object is reported, the others go on
        return name, traceback.format_exc()
    return name, None


def one_render_thread() -> None:
    """A cell renders on one thread (unless ``LP_NUM_THREADS`` says otherwise; run more cells for more speed).
    Lavapipe's extra threads compete with the cell's own: on this project's 2-core machine an attempt took 15.3 CPU
    seconds and 15.2 s of wall time on one render thread, 20.2 and 18.0 on lavapipe's default (`pushlab bench
    experiment`). Takes effect in a process whose renderer has not started yet."""
    os.environ.setdefault("LP_NUM_THREADS", "1")


def die_with_parent() -> None:
    """On Linux, the calling process gets SIGTERM when its parent dies: a cell of a stopped experiment stops too,
    rather than writing on into files a rerun has started again (measured: two pool processes outlived their killed
    parent and appended a second record of the same trials). Elsewhere nothing happens."""
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def prepare_cell_process() -> None:
    """What a process that runs a cell sets first: one render thread, and freed frame buffers kept for reuse."""
    one_render_thread()
    reuse_freed_memory()


def _start_cell_process() -> None:
    die_with_parent()
    prepare_cell_process()


def run_objects(objects: list[str], run_one: Callable[[str], None], cells: int,
                progress: contextlib.AbstractContextManager | None = None) -> dict[str, str]:
    """``run_one(object)`` for every object, ``cells`` processes at a time (in this process for one cell), within
    ``progress`` (`workers.experiments.progress.ExperimentProgress`, which reads what they write); returns the
    failures (object -> traceback text), having run every object."""
    guarded = functools.partial(_guarded, run_one)
    with progress or contextlib.nullcontext():
        if cells <= 1:
            prepare_cell_process()
            outcomes = [guarded(name) for name in objects]
        else:
            context = multiprocessing.get_context("spawn")  # a fresh process: its own renderer and physics
            with context.Pool(cells, initializer=_start_cell_process) as pool:
                outcomes = list(pool.imap_unordered(guarded, objects))
    return {name: text for name, text in outcomes if text is not None}
