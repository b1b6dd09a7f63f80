"""`pushlab eval perception --contact`: every proxy on every object while each push primitive pushes it, against the
ground truth, per phase of the behaviour (before contact, in contact, after).

One experiment cell (`workers.experiments.cell`, 320 x 240, the camera on during the hand's moves so that the
phases around contact are seen) whose executor has perception track every proxy during each behaviour
(`BehaviourConfig.track_every_proxy`): the behaviour itself is driven by ``driving_proxy`` (the registered model by
default), and every proxy is measured on the same frames. For each object and primitive the object is placed at the
same pose, and the left arm pushes it 0.15 m toward -y with centroid alignment (a 1 cm tolerance).

Phases, from the behaviour's own records: ``before`` (frames from the behaviour's start to its first control
tick: the object at rest, the hand on its way), ``contact`` (frames of the control phase: the hand at the object and
pushing), ``after`` (frames from the last control tick to the end: the hand leaving).

Per object, primitive, proxy and phase: frames, the share detected, position error against the true position
(median, p95, max and the share of frames more than 1.5 cm off; the object's origin, by the library's convention the
centre of its footprint: six objects have theirs up to 2.5 cm off it, `workers.sim.objects`, and a tipped object's
footprint moves off it), the same against the true footprint centre (``footprint_*``: the centre of the
minimum-area rectangle around the object's true shape projected on the table at its true pose, the point the
footprint-based proxies report, so that an origin off that centre or an object lying down is not counted as a
tracking error; the experimenter's truth, never the robot's), heading error (the
proxy's change of theta since the behaviour's first frame against the true change of yaw; for proxies with an
orientation, on objects whose footprint has one: several parts, or a box whose sides differ by 20 % or more), and
the largest step between consecutive detections, and the largest step beyond the truth's own (the step of the
estimate less the true footprint centre's over the same frames: a bottle that falls over moves its footprint
centre 10 cm in a frame, and an estimate that follows it is not jumping); and the p95 against the true footprint
centre over every frame with an estimate, a frame not detected counted at the estimate the tracker held then
(``footprint_p95_with_held_m``: what a controller was given; the other errors are of detected frames only, so a
proxy that gives up where it would be wrong would look better in them). Over every object and primitive, per
proxy and phase (`summary`): the median of the pushes' medians, the worst push's p95 and step, and, pooled over
every detected frame, the share more than 1.5 cm off (at most 5 % is the p95 target read over all frames at
once). Written to ``out``: ``contact_eval.csv`` (one row each), ``contact_eval.png`` (box plots of the position
error per proxy and phase) and a table printed per proxy and phase over every object and primitive, with the
targets of the registered model.

`replay_contact` (``pushlab eval perception --contact --from-logs LOGS [--proxy-option NAME=VALUE]``) computes the
same rows for one proxy from a run recorded with ``--record``, the tracker run again on the recorded frames: a
change to a proxy is measured on the same frames in minutes (the 66 pushes of a full run: 6 min), with no rendering.
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from schemas.control import BehaviourRequest
from schemas.topics import CONTROL_STEP, PERCEPTION_TRACK, TRUTH_OBJECTS
from workers.executor.behaviour import BehaviourConfig
from workers.experiments.cell import HALF_RESOLUTION, Cell
from workers.experiments.progress import iterate
from workers.experiments.results import Table, write_results
from workers.geometry import yaw_of
from workers.sim.objects import CHAPTER_OBJECTS, footprint_centre_xy, load_library
from workers.tracker.proxies import proxy_class, proxy_names

# every push primitive: ch. 3's three and ch. 4's (the contact experiments' fingertips-down push); the gripper
# pull (ch. 3.4) drags the object toward the robot, not along this push
PRIMITIVES = ("overhead_push", "fingertip_push", "gripper_sweep", "fingertips_down_push")
PHASES = ("before", "contact", "after")
START = (0.60, 0.08, 0.3)
PUSH_M = 0.15
TARGETS = {"median_m": 0.005, "p95_m": 0.015, "heading_median_deg": 3.0, "max_step_m": 0.02,
           "not_detected_share": 0.02}
P95_TARGET_M = TARGETS["p95_m"]


@dataclass
class ContactRow:
    """One object, primitive, proxy and phase."""

    object: str
    primitive: str
    proxy: str
    phase: str
    frames: int
    detected_fraction: float
    median_m: float
    p95_m: float
    max_m: float
    heading_median_deg: float | None
    max_step_m: float
    over_1_5cm_share: float = math.nan
    footprint_median_m: float = math.nan
    footprint_p95_m: float = math.nan
    footprint_max_m: float = math.nan
    footprint_over_1_5cm_share: float = math.nan
    step_beyond_truth_m: float = math.nan
    footprint_p95_with_held_m: float = math.nan


def chapter_objects() -> list[str]:
    """The objects of chapters 3 and 4, each once."""
    return list(dict.fromkeys(CHAPTER_OBJECTS[3] + CHAPTER_OBJECTS[4]))


def evaluate_contact(objects: list[str] | None, out: Path, seed: int = 0, primitives=PRIMITIVES,
                     driving_proxy: str = "registered_model", results: Path | None = None,
                     record: Path | None = None) -> list[ContactRow]:
    """Runs the evaluation (see the module docstring), writes its CSV and PNG to ``out`` (and, with ``results``,
    the summary, the rows and the figure there to keep: `workers.experiments.results`) and returns its rows. With
    ``record``, every message of the cell is recorded to MCAP there, as experiments record theirs (each push an
    episode), so that a push can be traced and the tracker replayed on its frames."""
    library = load_library()
    names = objects or chapter_objects()
    unknown = [n for n in names if n not in library]
    if unknown:
        raise ValueError(f"unknown object(s) {', '.join(unknown)}; known: {', '.join(sorted(library))}")
    proxies = proxy_names()
    cell = Cell(proxies, seed, camera=HALF_RESOLUTION, record=record,
                options={"executor": {"behaviour": BehaviourConfig(track_every_proxy=True)},
                         "sim": {"camera_during_moves": True}})
    tracks, ticks, truth = [], [], {}
    cell.bus.subscribe(PERCEPTION_TRACK, tracks.append)
    cell.bus.subscribe(CONTROL_STEP, lambda record: ticks.append(record.header.stamp_ns))
    cell.bus.subscribe(TRUTH_OBJECTS, lambda t: truth.__setitem__(t.header.stamp_ns, t.objects[0].pose)
                       if t.objects else None)
    rows: list[ContactRow] = []
    try:
        for name, primitive in iterate([(n, p) for n in names for p in primitives], unit="behaviour"):
            cell.place(name, *START)
            del tracks[:], ticks[:]
            truth.clear()
            request = BehaviourRequest(goal_x_m=START[0], goal_y_m=START[1] - PUSH_M, proxy=driving_proxy,
                                       controller="centroid_alignment", primitive=primitive, arm="l", epsilon_m=0.01,
                                       episode_id=f"eval/contact/{name}/{primitive}",
                                       labels=dict(experiment="eval_contact", object=name, seed=str(seed)))
            result = cell.attempt(request).result
            if not ticks:
                print(f"{name}, {primitive}: no control phase ({result.outcome}: {result.reason})")
                continue
            rows += _push_rows(name, primitive, proxies, tracks, ticks, truth, library[name])
    finally:
        cell.close()
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "contact_eval.csv")
    plot(rows, out / "contact_eval.png")
    if results is not None:
        attempts = [{"object": r.object, "outcome": "measured", "seed": seed, "commit": cell.commit} for r in rows
                    if r.phase == "contact" and r.proxy == driving_proxy]
        write_results(results, "eval perception --contact", [
            Table("summary", "Every proxy per phase, over every object and primitive", summary(rows),
                  ["Targets for registered_model: median <= 0.005 m, p95 <= 0.015 m, heading <= 3 deg, step <= "
                   "0.02 m, not detected < 2 %. The behaviours were driven by " + driving_proxy + ".",
                   "median_m and p95_m: the median of the pushes' medians and the worst push's p95 against the "
                   "object's origin; over_1_5cm_share: the share of all detected frames more than 0.015 m off it "
                   "(the p95 target read over every frame at once holds when it is at most 0.05); footprint_*: "
                   "the same against the centre of the object's true footprint (the minimum-area rectangle around "
                   "its true shape projected on the table at its true pose), which is what the proxies estimate: "
                   "an origin off that centre (the camcorder's 2.5 cm) or an object that tipped and lies down "
                   "counts against the origin but not against the footprint. footprint_p95_with_held_m: the worst "
                   "push's p95 against the footprint centre over every frame with an estimate, a frame not detected "
                   "at the estimate the tracker held then (what the controller was given).",
                   "max_step_m: the worst push's largest step between consecutive detections; step_beyond_truth_m: "
                   "the same less the true footprint centre's own step over those frames (an object that falls "
                   "over moves its footprint centre in one frame)."]),
            Table("contact_eval", "Per object, primitive, proxy and phase", [asdict(r) for r in rows])],
            [out / "contact_eval.png"], attempts)
    return rows


def _push_rows(name: str, primitive: str, proxies, tracks, ticks: list[int], truth: dict, spec) -> list[ContactRow]:
    """One push's rows: per proxy of ``proxies`` and phase, its ``tracks`` against the ``truth`` poses (stamp ->
    `Pose`), the phases split at the first and the last of the control ticks' stamps ``ticks``."""
    heading = _defined_heading(spec)
    references = TrueReferences(spec, truth)
    spans = {"before": (-math.inf, ticks[0]), "contact": (ticks[0], ticks[-1]), "after": (ticks[-1], math.inf)}
    rows = []
    for proxy in proxies:
        mine = [t for t in tracks if t.proxy == proxy and t.header.stamp_ns in truth]
        for phase in PHASES:
            low, high = spans[phase]
            in_phase = [t for t in mine if low <= t.header.stamp_ns < high or (phase == "after"
                                                                               and t.header.stamp_ns == high)]
            if in_phase:
                rows.append(_row(name, primitive, proxy, phase, in_phase, mine, references,
                                 heading and proxy_class(proxy).provides_theta))
    return rows


def replay_contact(logs: Path, out: Path | None = None, proxy: str = "registered_model",
                   options: dict | None = None) -> list[ContactRow]:
    """The evaluation's rows of ``proxy`` on a run recorded with ``record`` (`evaluate_contact`), the tracker run
    again on the recorded frames: each push's clusters, the hands' states and the executor's resets, in the order
    they were published (the tracker worker's order), with the proxy made with ``options`` (its constructor's keyword
    arguments). With none, the rows are the recorded run's (the tracker is deterministic). A change to a proxy is
    measured on the same frames in minutes rather than by another rendered run; the pushes themselves are the
    recorded ones (the controller does not see the replayed estimates). With ``out``, the CSV and the PNG are
    written there as `evaluate_contact` writes its own.

    Raises:
        ValueError: an unknown proxy, one that needs the colour image (not replayed), options the proxy does not
            take, or a log with no push of the evaluation.
    """
    from replay.extract import list_episodes
    from replay.reader import LogReader
    from schemas.base import Header
    from schemas.topics import ARM_STATE, PERCEPTION_CLUSTERS, PERCEPTION_TRACK_RESET, REQUEST_MIRROR
    from workers.tracker.proxies import make_proxy
    from workers.tracker.tracker import SingleObjectTracker, TrackerConfig
    from workers.tracker.worker import TrackerWorkerConfig, clusters_of, hands_at

    if proxy_class(proxy).needs_color:
        raise ValueError(f"proxy {proxy} needs the colour image, which replay_contact does not read")
    defaults = TrackerWorkerConfig()  # the worker's settings, as the recorded run had them
    settings = TrackerConfig(max_jump_m=defaults.max_jump_m, max_speed_mps=defaults.max_speed_mps)

    def fresh_tracker() -> SingleObjectTracker:  # what the worker does on each reset
        return SingleObjectTracker(make_proxy(proxy, **(options or {})), settings)

    try:
        tracker = fresh_tracker()
    except TypeError as error:
        raise ValueError(f"options {options} for proxy {proxy}: {error}") from None
    pushes = [e for e in list_episodes(logs) if e.labels.get("experiment") == "eval_contact"]
    if not pushes:
        raise ValueError(f"no push of pushlab eval perception --contact in {logs}")
    library = load_library()
    arm_keys = [f"pushlab/*/{topic.path}" for topic in ARM_STATE.values()]
    reset_key = f"pushlab/*/{PERCEPTION_TRACK_RESET.path}/{REQUEST_MIRROR}"
    keys = [f"pushlab/*/{t.path}" for t in (PERCEPTION_CLUSTERS, CONTROL_STEP, TRUTH_OBJECTS)]
    keys += arm_keys + [reset_key]
    hands: dict[str, list[tuple[int, float, float]]] = {}  # side -> (stamp ns, x, y), as the tracker worker keeps
    per_push = {e.episode_id: ([], [], {}) for e in pushes}  # tracks, control-tick stamps, truth poses
    for logged, message in LogReader(logs, keys=keys).iter_messages():
        key = logged.key
        if key.endswith(f"/{REQUEST_MIRROR}"):
            tracker = fresh_tracker()
            continue
        if message is None:
            continue
        if "/arm/" in key:
            side = key.split("/arm/")[1].split("/")[0]
            kept = hands.setdefault(side, [])
            kept.append((message.header.stamp_ns, message.hand.position.x, message.hand.position.y))
            del kept[:-defaults.hand_states_kept]
            continue
        push = next((e for e in pushes if e.start_ns <= logged.publish_time_ns <= e.end_ns), None)
        if key.endswith(CONTROL_STEP.path):
            if push is not None:
                per_push[push.episode_id][1].append(message.header.stamp_ns)
        elif key.endswith(TRUTH_OBJECTS.path):
            if push is not None and message.objects:
                per_push[push.episode_id][2][message.header.stamp_ns] = message.objects[0].pose
        else:
            stamp = message.header.stamp_ns
            clusters, failure = clusters_of(message)  # as the tracker worker takes the frame
            track = tracker.update(stamp, clusters, None, failure, hands_at([hands[s] for s in sorted(hands)], stamp))
            track.header = Header(stamp_ns=stamp, frame_id=message.header.frame_id)
            if push is not None:
                per_push[push.episode_id][0].append(track)
    rows: list[ContactRow] = []
    for episode in pushes:
        tracks, ticks, truth = per_push[episode.episode_id]
        if ticks:
            name, primitive = episode.labels["object"], episode.episode_id.rsplit("/", 1)[-1]
            rows += _push_rows(name, primitive, [proxy], tracks, ticks, truth, library[name])
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_csv(rows, out / "contact_eval.csv")
        plot(rows, out / "contact_eval.png")
    return rows


def _defined_heading(spec) -> bool:
    """Whether an object's footprint has a heading: several parts (a brush: head and handle), or one box whose sides
    on the table differ by 20 % or more (a round or square object has none a proxy could see)."""
    if len(spec.parts) > 1:
        return True
    part = spec.parts[0]
    if part.shape != "box":
        return False
    a, b = sorted(part.size_m[:2])
    return b >= 1.2 * a


class TrueReferences:
    """The true points a proxy's estimate is measured against at each stamp of one behaviour, from the truth poses
    (stamp -> `Pose`): the object's origin, its footprint centre (module docstring) and its yaw."""

    def __init__(self, spec, poses: dict):
        self.poses = poses
        self._hull = spec.hull_points_m()
        self._footprints: dict[int, np.ndarray] = {}

    def origin(self, stamp_ns: int) -> np.ndarray:
        position = self.poses[stamp_ns].position
        return np.array([position.x, position.y])

    def yaw(self, stamp_ns: int) -> float:
        return yaw_of(self.poses[stamp_ns].orientation)

    def footprint_centre(self, stamp_ns: int) -> np.ndarray:
        if stamp_ns not in self._footprints:
            self._footprints[stamp_ns] = footprint_centre_xy(self._hull, self.poses[stamp_ns])
        return self._footprints[stamp_ns]


def _error_statistics(errors: np.ndarray) -> tuple[float, float, float, float]:
    """Median, p95, max and the share over 1.5 cm of a push's per-frame errors (NaN each when there are none)."""
    if not len(errors):
        return math.nan, math.nan, math.nan, math.nan
    return (float(np.median(errors)), float(np.percentile(errors, 95)), float(errors.max()),
            float(np.mean(errors > P95_TARGET_M)))


def _row(name, primitive, proxy, phase, tracks, all_tracks, truth: TrueReferences, heading: bool) -> ContactRow:
    detected = [t for t in tracks if t.detected]
    estimates = np.array([(t.object.x_m, t.object.y_m) for t in detected]).reshape(-1, 2)
    stamps = [t.header.stamp_ns for t in detected]
    errors = np.linalg.norm(estimates - np.array([truth.origin(s) for s in stamps]).reshape(-1, 2), axis=1)
    true_centres = np.array([truth.footprint_centre(s) for s in stamps]).reshape(-1, 2)
    footprint_errors = np.linalg.norm(estimates - true_centres, axis=1)
    heading_deg = None
    first = next((t for t in all_tracks if t.detected and t.object.theta_rad is not None), None)
    if heading and first is not None:
        changes = []
        for t in detected:
            if t.object.theta_rad is None:
                continue
            estimated = t.object.theta_rad - first.object.theta_rad
            true = truth.yaw(t.header.stamp_ns) - truth.yaw(first.header.stamp_ns)
            changes.append(abs(math.degrees(math.remainder(estimated - true, 2 * math.pi))))
        heading_deg = float(np.median(changes)) if changes else None
    steps = np.hypot(*np.diff(estimates, axis=0).T) if len(estimates) > 1 else np.zeros(1)
    beyond_truth = (np.hypot(*(np.diff(estimates, axis=0) - np.diff(true_centres, axis=0)).T) if len(estimates) > 1
                    else np.zeros(1))
    median, p95, largest, over = _error_statistics(errors)
    footprint = _error_statistics(footprint_errors)
    with_held = np.array([math.hypot(t.object.x_m - centre[0], t.object.y_m - centre[1]) for t, centre in
                          ((t, truth.footprint_centre(t.header.stamp_ns)) for t in _given(tracks, all_tracks))])
    return ContactRow(name, primitive, proxy, phase, len(tracks), len(detected) / len(tracks), median, p95, largest,
                      heading_deg, float(steps.max()), over, *footprint, float(beyond_truth.max()),
                      _error_statistics(with_held)[1])


def _given(tracks, all_tracks) -> list:
    """Of ``tracks``, those that gave an estimate: detected, carried with the hand, or not detected and repeating
    the last estimate given before it in ``all_tracks`` (the tracker holds it); not a frame with no estimate to
    repeat (before the first detection, or after a reset of the tracker: its state is then the default)."""
    wanted = {id(t) for t in tracks}
    given, last = [], None
    for track in all_tracks:
        xy = (track.object.x_m, track.object.y_m)
        if track.detected or track.hidden_by_hand:
            last = xy
        elif xy != last:
            last = None
            continue
        if id(track) in wanted:
            given.append(track)
    return given


def write_csv(rows: list[ContactRow], path: Path) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(ContactRow.__dataclass_fields__))
        writer.writeheader()
        writer.writerows(asdict(r) for r in rows)


def summary(rows: list[ContactRow]) -> list[dict]:
    """Per proxy and phase over every object and primitive: the median of the rows' medians, the largest p95 and
    step, the share of every detected frame more than 1.5 cm off (pooled), each against the origin and against the
    footprint centre; the median heading error, the share of frames not detected."""
    groups = defaultdict(list)
    for row in rows:
        groups[(row.proxy, row.phase)].append(row)
    table = []
    for (proxy, phase), members in sorted(groups.items(), key=lambda kv: (kv[0][0], PHASES.index(kv[0][1]))):
        frames = sum(r.frames for r in members)
        headings = [r.heading_median_deg for r in members if r.heading_median_deg is not None]
        detected = np.array([r.detected_fraction * r.frames for r in members])

        def pooled(shares: list[float]) -> float:
            return float(np.nansum(np.asarray(shares) * detected) / max(detected.sum(), 1.0))

        table.append({"proxy": proxy, "phase": phase, "pushes": len(members),
                      "median_m": float(np.nanmedian([r.median_m for r in members])),
                      "p95_m": float(np.nanmax([r.p95_m for r in members])),
                      "over_1_5cm_share": pooled([r.over_1_5cm_share for r in members]),
                      "footprint_median_m": float(np.nanmedian([r.footprint_median_m for r in members])),
                      "footprint_p95_m": float(np.nanmax([r.footprint_p95_m for r in members])),
                      "footprint_over_1_5cm_share": pooled([r.footprint_over_1_5cm_share for r in members]),
                      "footprint_p95_with_held_m": max((r.footprint_p95_with_held_m for r in members
                                                        if not math.isnan(r.footprint_p95_with_held_m)),
                                                       default=math.nan),
                      "max_step_m": float(max(r.max_step_m for r in members)),
                      "step_beyond_truth_m": max((r.step_beyond_truth_m for r in members
                                                  if not math.isnan(r.step_beyond_truth_m)), default=math.nan),
                      "heading_median_deg": float(np.median(headings)) if headings else None,
                      "not_detected_share": 1.0 - float(detected.sum()) / frames})
    return table


def format_table(rows: list[ContactRow]) -> str:
    lines = ["Position error against the truth while each primitive pushes each object (per proxy and phase; "
             "median of the pushes' medians, worst p95 and step, share of all frames over 1.5 cm; against the "
             "object's origin, then against its true footprint centre; targets for registered_model: median <= "
             "0.5 cm, p95 <= 1.5 cm (pooled: at most 5 % of frames over 1.5 cm), heading <= 3 deg, step <= 2 cm "
             "(-truth: beyond the true footprint centre's own step), not detected < 2 %; +held: fp p95 with the "
             "frames not detected at the estimate held)",
             f"{'proxy':18s} {'phase':8s} {'pushes':>6s} {'median cm':>10s} {'p95 cm':>8s} {'>1.5cm':>7s} "
             f"{'fp median':>10s} {'fp p95':>8s} {'+held':>7s} {'fp>1.5':>7s} {'step cm':>8s} {'-truth':>7s} "
             f"{'heading deg':>11s} {'missed':>7s}"]
    for entry in summary(rows):
        heading = "-" if entry["heading_median_deg"] is None else f"{entry['heading_median_deg']:.1f}"
        lines.append(f"{entry['proxy']:18s} {entry['phase']:8s} {entry['pushes']:6d} {entry['median_m'] * 100:10.2f} "
                     f"{entry['p95_m'] * 100:8.2f} {entry['over_1_5cm_share'] * 100:6.1f}% "
                     f"{entry['footprint_median_m'] * 100:10.2f} {entry['footprint_p95_m'] * 100:8.2f} "
                     f"{entry['footprint_p95_with_held_m'] * 100:7.2f} "
                     f"{entry['footprint_over_1_5cm_share'] * 100:6.1f}% {entry['max_step_m'] * 100:8.2f} "
                     f"{entry['step_beyond_truth_m'] * 100:7.2f} "
                     f"{heading:>11s} {entry['not_detected_share'] * 100:6.1f}%")
    return "\n".join(lines)


def plot(rows: list[ContactRow], path: Path) -> None:
    """Box plots of the pushes' median position error, per proxy, one box per phase."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    proxies = sorted({r.proxy for r in rows})
    if not proxies:
        return
    figure, ax = plt.subplots(figsize=(max(7, 1.5 * len(proxies)), 4.5))
    colours = {"before": "tab:gray", "contact": "tab:red", "after": "tab:blue"}
    width = 0.25
    for k, phase in enumerate(PHASES):
        data = [[r.median_m * 100 for r in rows if r.proxy == p and r.phase == phase and not math.isnan(r.median_m)]
                or [np.nan] for p in proxies]
        boxes = ax.boxplot(data, positions=np.arange(len(proxies)) + (k - 1) * width, widths=width * 0.9,
                           patch_artist=True, whis=(0, 100))
        for box in boxes["boxes"]:
            box.set_facecolor(colours[phase])
        ax.plot([], [], "s", color=colours[phase], label=phase)
    ax.axhline(0.5, color="k", linestyle=":", linewidth=1, label="registered_model target (median)")
    ax.set_xticks(np.arange(len(proxies)), proxies, rotation=20, ha="right")
    ax.set_ylabel("position error, median per push [cm]")
    ax.set_yscale("log")
    ax.set_title("Every proxy while the primitives push the objects of ch. 3 and 4, per phase")
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    plt.close(figure)
