"""`pushlab eval perception`: every proxy on every library object, static and while pushed, against the ground truth.

For each object: the simulator (rendering, Kinect depth noise on by default), the segmenter and the tracker run on
one in-memory bus. The object is placed at (0.72, -0.2) with a yaw drawn from the seed; the right arm waits in
its ready pose for ``static_frames`` frames (the static phase), then makes a fingertip push along +x at 5 cm/s for
``push_ticks`` ticks (the pushed phase: approach above, lower, push, raise, retreat; only the push's frames count).

Measured per object, proxy and phase, against ``truth/objects``:

* detection rate;
* centroid error: distance between the proxy's (x, y) and the true position (the object's origin, the centre of
  its footprint by the library's convention), mean and std;
* orientation error: the proxy's change of theta since the phase's first frame against the true change of yaw
  (an axis proxy's 180-degree ambiguity is unwrapped by the tracker, so a flip shows as an error), mean |.| and std;
* jitter (static phase): RMS frame-to-frame change of the error in (x, y) and in theta, the tracking noise the
  thesis could not measure (ch. 5.3.1); taking the error's change, not the estimate's, leaves out any real motion
  (a round object rocking after it is placed).

Written to ``out``: ``perception_eval.csv`` (one row per object, proxy and phase) and ``perception_eval.png``
(heat maps of the errors and the jitter), and printed as a table.
"""

from __future__ import annotations

import csv
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from schemas.perception import TrackerResetRequest
from schemas.sim import ResetRequest, SpawnRequest
from schemas.topics import PERCEPTION_TRACK, PERCEPTION_TRACK_RESET, SIM_RESET, SIM_SPAWN, TRUTH_OBJECTS
from workers.arm.driver import ArmDriver
from workers.arm.motion import MotionFailed, hand_position, pose_command
from workers.experiments.cell import Cell
from workers.experiments.progress import iterate
from workers.geometry import yaw_of
from workers.sim.objects import load_library
from workers.tracker.proxies import proxy_names

PLACE = (0.72, -0.2)
FINGERS_PITCH_RAD = 0.35
MOVE_SPEED_MPS = 0.25  # approach and retreat (not measured)


@dataclass
class ProxyResult:
    """One row of the evaluation."""

    object: str
    proxy: str
    phase: str
    frames: int
    detected_fraction: float
    centroid_error_mean_m: float
    centroid_error_std_m: float
    theta_error_mean_rad: float
    theta_error_std_rad: float
    jitter_xy_m: float
    jitter_theta_rad: float


class _Rig(Cell):
    """A cell (every proxy, a frame every tick) that also keeps every track and the truth of every tick."""

    def __init__(self, depth_noise: bool, seed: int) -> None:
        super().__init__(proxy_names(), seed, camera_every_ticks=1, depth_noise=depth_noise)
        self.tracks: list = []
        self.truth_by_stamp: dict[int, tuple[float, float, float]] = {}
        self.bus.subscribe(PERCEPTION_TRACK, self.tracks.append)
        self.bus.subscribe(TRUTH_OBJECTS, self._on_truth_history)
        self.driver = ArmDriver(self.bus, timeout_s=60.0)

    def _on_truth_history(self, truth) -> None:
        if truth.objects:
            pose = truth.objects[0].pose
            self.truth_by_stamp[truth.header.stamp_ns] = (pose.position.x, pose.position.y, yaw_of(pose.orientation))


def _phase_rows(name: str, phase: str, tracks: list, truth: dict, proxies: list[str]) -> list[ProxyResult]:
    rows = []
    for proxy in proxies:
        mine = [t for t in tracks if t.proxy == proxy and t.header.stamp_ns in truth]
        detected = [t for t in mine if t.detected]
        errors = np.array([math.hypot(t.object.x_m - truth[t.header.stamp_ns][0],
                                      t.object.y_m - truth[t.header.stamp_ns][1]) for t in detected])
        with_theta = [t for t in detected if t.object.theta_rad is not None]
        theta_errors = np.array([])
        jitter_theta = math.nan
        if with_theta:
            first, yaw0 = with_theta[0].object.theta_rad, truth[with_theta[0].header.stamp_ns][2]
            true_change = np.unwrap([truth[t.header.stamp_ns][2] for t in with_theta]) - yaw0
            theta_errors = np.abs(np.array([t.object.theta_rad - first for t in with_theta]) - true_change)
            if phase == "static" and len(with_theta) > 1:
                signed = np.array([t.object.theta_rad - first for t in with_theta]) - true_change
                jitter_theta = float(np.sqrt(np.mean(np.diff(signed) ** 2)))
        jitter_xy = math.nan
        if phase == "static" and len(detected) > 1:
            offsets = np.array([(t.object.x_m - truth[t.header.stamp_ns][0], t.object.y_m - truth[t.header.stamp_ns][1])
                                for t in detected])
            jitter_xy = float(np.sqrt(np.mean(np.sum(np.diff(offsets, axis=0) ** 2, axis=1))))
        nan = math.nan
        rows.append(ProxyResult(
            name, proxy, phase, len(mine), len(detected) / len(mine) if mine else 0.0,
            float(errors.mean()) if len(errors) else nan, float(errors.std()) if len(errors) else nan,
            float(theta_errors.mean()) if len(theta_errors) else nan,
            float(theta_errors.std()) if len(theta_errors) else nan, jitter_xy, jitter_theta))
    return rows


def _push(rig: _Rig, spec, yaw: float, push_ticks: int) -> tuple[int, int]:
    """The fingertip push along +x; returns the sim-time window of the push proper."""
    table = rig.sim.world.config.table_height_m
    low, high = spec.extent_m
    corners = np.array([[x, y] for x in (low[0], high[0]) for y in (low[1], high[1])])
    c, s = math.cos(yaw), math.sin(yaw)
    back = float(np.min(corners @ np.array([c, -s])))  # the footprint's extent toward the robot, along x
    height = float(high[2])
    start = np.array([PLACE[0] + back - 0.04, PLACE[1], table + float(np.clip(0.7 * height, 0.03, 0.06))])
    fingers = (0.0, FINGERS_PITCH_RAD, 0.0)
    driver = rig.driver
    driver.move("r", pose_command(start + [0, 0, 0.1], fingers, speed_mps=MOVE_SPEED_MPS))
    driver.move("r", pose_command(start, fingers, speed_mps=0.05))
    begin = driver.states["r"].header.stamp_ns
    state = driver.twist("r", (0.05, 0.0, 0.0), push_ticks)
    end = state.header.stamp_ns
    driver.move("r", pose_command(hand_position(state) + [0, 0, 0.1], fingers, speed_mps=MOVE_SPEED_MPS))
    driver.move("r", dict(ready=True, speed_mps=MOVE_SPEED_MPS))
    return begin, end


def evaluate(objects: list[str] | None = None, out: Path = Path("datasets/eval/perception"), seed: int = 0,
             depth_noise: bool = True, static_frames: int = 20, push_ticks: int = 60) -> list[ProxyResult]:
    """Runs the evaluation (see the module docstring) and writes its CSV and PNG to ``out``."""
    library = load_library()
    names = objects or sorted(library)
    unknown = [n for n in names if n not in library]
    if unknown:
        raise ValueError(f"unknown object(s) {', '.join(unknown)}; known: {', '.join(sorted(library))}")
    proxies = proxy_names()
    rig = _Rig(depth_noise, seed)
    rng = np.random.default_rng(seed)
    rows: list[ProxyResult] = []
    try:
        for name in iterate(names, unit="object"):
            yaw = float(rng.uniform(-0.6, 0.6))
            rig.bus.query(SIM_RESET, ResetRequest(seed=seed), timeout_s=60)
            rig.bus.query(SIM_SPAWN, SpawnRequest(name=name, x_m=PLACE[0], y_m=PLACE[1], yaw_rad=yaw), timeout_s=60)
            rig.driver.hold(3)  # settle
            rig.bus.query(PERCEPTION_TRACK_RESET, TrackerResetRequest(), timeout_s=60)
            rig.tracks.clear()
            rig.driver.hold(static_frames)
            rows += _phase_rows(name, "static", list(rig.tracks), rig.truth_by_stamp, proxies)
            rig.tracks.clear()
            try:
                begin, end = _push(rig, library[name], yaw, push_ticks)
            except MotionFailed as failure:
                print(f"{name}: push not carried out: {failure}")
                continue
            pushed = [t for t in rig.tracks if begin <= t.header.stamp_ns <= end]
            rows += _phase_rows(name, "pushed", pushed, rig.truth_by_stamp, proxies)
    finally:
        rig.close()
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "perception_eval.csv")
    plot(rows, out / "perception_eval.png")
    return rows


def write_csv(rows: list[ProxyResult], path: Path) -> None:
    """One row per object, proxy and phase."""
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(ProxyResult.__dataclass_fields__))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.5f}" if isinstance(v, float) else v) for k, v in asdict(row).items()})


def format_table(rows: list[ProxyResult]) -> str:
    """The printed table: centroid error (static / pushed, cm), static jitter (mm) and theta error (deg)."""
    proxies = sorted({r.proxy for r in rows})
    objects = list(dict.fromkeys(r.object for r in rows))
    index = {(r.object, r.proxy, r.phase): r for r in rows}

    def cell(name: str, proxy: str) -> str:
        static, pushed = index.get((name, proxy, "static")), index.get((name, proxy, "pushed"))

        def cm(r):
            return "  -  " if r is None or math.isnan(r.centroid_error_mean_m) else f"{100 * r.centroid_error_mean_m:5.1f}"
        jitter = "  - " if static is None or math.isnan(static.jitter_xy_m) else f"{1000 * static.jitter_xy_m:4.1f}"
        theta = "  - " if pushed is None or math.isnan(pushed.theta_error_mean_rad) else \
            f"{math.degrees(pushed.theta_error_mean_rad):4.1f}"
        return f"{cm(static)}/{cm(pushed)} {jitter} {theta}"

    width = 22
    lines = ["centroid error static/pushed [cm], static jitter [mm], pushed theta error [deg]",
             f"{'object':26s}" + "".join(f"{p:>{width}s}" for p in proxies)]
    for name in objects:
        lines.append(f"{name:26s}" + "".join(f"{cell(name, p):>{width}s}" for p in proxies))
    return "\n".join(lines)


def plot(rows: list[ProxyResult], path: Path) -> None:
    """Heat maps, objects x proxies: pushed centroid error, static jitter, pushed orientation error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    proxies = sorted({r.proxy for r in rows})
    objects = list(dict.fromkeys(r.object for r in rows))
    index = {(r.object, r.proxy, r.phase): r for r in rows}
    panels = [("pushed", "centroid_error_mean_m", 100.0, "centroid error while pushed [cm]"),
              ("static", "centroid_error_mean_m", 100.0, "centroid error static [cm]"),
              ("static", "jitter_xy_m", 1000.0, "static jitter (x, y) [mm]"),
              ("pushed", "theta_error_mean_rad", 180 / math.pi, "orientation error while pushed [deg]")]
    figure, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 0.32 * len(objects) + 2.0))
    for ax, (phase, field, scale, title) in zip(axes, panels):
        grid = np.array([[getattr(index[(o, p, phase)], field) * scale if (o, p, phase) in index else np.nan
                          for p in proxies] for o in objects])
        image = ax.imshow(grid, cmap="viridis", aspect="auto")
        ax.set_xticks(range(len(proxies)), proxies, rotation=40, ha="right", fontsize=8)
        ax.set_yticks(range(len(objects)), objects if ax is axes[0] else [""] * len(objects), fontsize=8)
        for (i, j), value in np.ndenumerate(grid):
            if not np.isnan(value):
                ax.text(j, i, f"{value:.1f}", ha="center", va="center", fontsize=6,
                        color="white" if value < np.nanmax(grid) * 0.6 else "black")
        ax.set_title(title, fontsize=9)
        figure.colorbar(image, ax=ax, shrink=0.6)
    figure.suptitle("Perceptual proxies against the simulator's ground truth (Kinect depth noise on)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
