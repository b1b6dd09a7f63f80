"""One push-to-goal episode (the main job): set the scene, ask the executor for the push, report and plot it.

`run_episode` talks to running workers over a bus: it waits for the simulator's services, resets the table and
places the object, asks ``control/behaviour`` for the push, and collects the tracked object, the ground truth
and the control records meanwhile. A push that ran and ended short of the goal (the monitor stopped it: it
overshot, slipped past, stalled, lost the object or ran out of time), or whose success under the hand the object
at rest did not confirm (``off_goal_at_rest``), is followed by another from where the object is now, up to
``pushes`` behaviours, as an operator would ask the robot again; each is its own episode in the log.
A behaviour that never ran (out of reach, blocked, no placement) would only fail again from the same place. It
prints each push's result (the final error as the proxy saw it, and in truth: at the object's origin and at the
centre of its true footprint, the point a footprint-based proxy reports, which an object file may put elsewhere
than its origin) and writes ``trajectory.png``: the object's path as tracked and as it was, the hand's path,
start and goal.
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import msgspec

from bus.base import Bus
from bus.errors import QueryError
from schemas.control import BehaviourRequest, BehaviourResult
from schemas.sim import ListObjectsRequest, ResetRequest, SpawnRequest
from schemas.topics import CONTROL_BEHAVIOUR, CONTROL_STEP, SIM_LIST, SIM_RESET, SIM_SPAWN, TRUTH_OBJECTS
from workers.executor.monitoring import ABORT_REASONS, OFF_GOAL_AT_REST
from workers.sim.objects import footprint_centre_xy, load_library


class EpisodeConfig(msgspec.Struct, kw_only=True):
    """The episode (defaults: the food box pushed 0.2 m across the table to within 1 cm by the left arm's overhead
    push, tracked by the registered model, which stays on the box under the hand: with the centroid proxy the same
    push stopped 1.0 cm from the goal as tracked and 4.4 cm in truth; with the registered model, 1.0 and 1.0).

    Attributes:
        object: Library object.
        x_m, y_m, yaw_rad: Where it is placed.
        goal_x_m, goal_y_m: Where it should go.
        proxy, controller, primitive, arm: The behaviour.
        epsilon_m: Its goal tolerance (the exploration's, ch. 3.6).
        pushes: Most behaviours, each from where the last left the object, until one succeeds (module docstring).
        out: Folder for ``trajectory.png`` (empty: no plot).
        wait_s: How long to wait for the simulator and the executor to come up (wall seconds).
        behaviour_timeout_s: How long the behaviour may take (wall seconds).
    """

    object: str = "food_box"
    x_m: float = 0.7
    y_m: float = 0.1
    yaw_rad: float = 0.1
    goal_x_m: float = 0.7
    goal_y_m: float = -0.1
    proxy: str = "registered_model"
    controller: str = "centroid_alignment"
    primitive: str = "overhead_push"
    arm: str = "auto"
    epsilon_m: float = 0.01
    pushes: int = 3
    out: str = ""
    wait_s: float = 120.0
    behaviour_timeout_s: float = 900.0


class Episode:
    """A finite worker: runs `run_episode` once and is done (exit code 0 when the behaviour ran)."""

    name = "episode"

    def __init__(self, config: EpisodeConfig | None = None) -> None:
        self.config = config or EpisodeConfig()
        self.done = threading.Event()
        self.exit_code = 0
        self.result: BehaviourResult | None = None
        self._thread: threading.Thread | None = None

    def attach(self, bus: Bus) -> None:
        def run() -> None:
            try:
                self.result = run_episode(bus, self.config)
            except Exception as error:  # noqa: BLE001  (reported, and the exit code says so)
                print(f"episode failed: {error}", flush=True)
                self.exit_code = 1
            finally:
                self.done.set()

        self._thread = threading.Thread(target=run, name="episode", daemon=True)
        self._thread.start()

    def close(self) -> None:
        pass


def _wait_for(bus: Bus, what: str, attempt, wait_s: float):
    deadline = time.monotonic() + wait_s
    while True:
        try:
            return attempt()
        except QueryError as error:
            if time.monotonic() > deadline:
                raise RuntimeError(f"{what} did not answer within {wait_s:g} s: {error}") from None
            time.sleep(0.5)  # polling a service that is still starting, not synchronisation


def run_episode(bus: Bus, config: EpisodeConfig) -> BehaviourResult:
    """Runs the episode (see the module docstring) and returns the executor's result for its last push."""
    if config.pushes < 1:
        raise ValueError(f"pushes must be at least 1, got {config.pushes}")
    tracked, truth, hand, poses = [], [], [], []

    def on_truth_objects(message) -> None:
        if message.objects:
            pose = message.objects[0].pose
            truth.append((pose.position.x, pose.position.y))
            poses[:] = [pose]

    bus.subscribe(TRUTH_OBJECTS, on_truth_objects)
    bus.subscribe(CONTROL_STEP, lambda r: (tracked.append((r.object.x_m, r.object.y_m)),
                                           hand.append((r.hand_x_m, r.hand_y_m))))
    _wait_for(bus, "the simulator", lambda: bus.query(SIM_LIST, ListObjectsRequest(), timeout_s=5), config.wait_s)
    bus.query(SIM_RESET, ResetRequest(), timeout_s=60)
    bus.query(SIM_SPAWN, SpawnRequest(name=config.object, x_m=config.x_m, y_m=config.y_m, yaw_rad=config.yaw_rad),
              timeout_s=60)
    print(f"episode: {config.object} from ({config.x_m:.2f}, {config.y_m:.2f}) to ({config.goal_x_m:.2f}, "
          f"{config.goal_y_m:.2f}) with {config.proxy} x {config.controller} x {config.primitive}", flush=True)
    deadline = time.monotonic() + config.wait_s
    while "executor" not in bus.alive(timeout_s=1.0):
        if time.monotonic() > deadline:
            raise RuntimeError(f"the executor did not come up within {config.wait_s:g} s")
    for push in range(config.pushes):
        request = BehaviourRequest(goal_x_m=config.goal_x_m, goal_y_m=config.goal_y_m, proxy=config.proxy,
                                   controller=config.controller, primitive=config.primitive, arm=config.arm,
                                   epsilon_m=config.epsilon_m,
                                   episode_id=f"episode/{config.object}" + (f"/push-{push + 1}" if push else ""),
                                   labels=dict(object=config.object, push=str(push + 1)))
        result = bus.query(CONTROL_BEHAVIOUR, request, timeout_s=config.behaviour_timeout_s)
        _print_result(config, result, truth, poses, push)
        if result.outcome not in (*ABORT_REASONS, OFF_GOAL_AT_REST):  # a success, or a behaviour that never ran
            break
    if config.out:
        path = Path(config.out) / "trajectory.png"
        title = f"{config.object}: {config.proxy} x {config.controller} x {config.primitive} -> {result.outcome}"
        if push:
            title += f"\non push {push + 1} of {config.pushes}"
        plot_trajectory(path, tracked, truth, hand, (config.x_m, config.y_m), (config.goal_x_m, config.goal_y_m),
                        title, config.epsilon_m)
        print(f"episode: wrote {path}", flush=True)
    return result


def _print_result(config: EpisodeConfig, result: BehaviourResult, truth: list, poses: list, push: int) -> None:
    """One push's result: its final error as tracked, in truth at the origin and at the true footprint's centre."""
    true_error = math.hypot(truth[-1][0] - config.goal_x_m, truth[-1][1] - config.goal_y_m) if truth else math.nan
    footprint_error = math.nan
    if poses:
        centre = footprint_centre_xy(load_library()[config.object].hull_points_m(), poses[0])
        footprint_error = math.hypot(centre[0] - config.goal_x_m, centre[1] - config.goal_y_m)
    proxy_error = "-" if result.position_error_m is None else f"{100 * result.position_error_m:.1f} cm"
    which = f" (push {push + 1} of {config.pushes})" if push else ""
    print(f"episode: {result.outcome} with the {result.arm} arm after {result.duration_s:.1f} s of sim time{which}; "
          f"final error {proxy_error} as tracked, {100 * true_error:.1f} cm in truth ({100 * footprint_error:.1f} cm "
          "at the centre of its true footprint)", flush=True)


def plot_trajectory(path: Path, tracked, truth, hand, start, goal, title: str, epsilon_m: float = 0.01) -> None:
    """The top view of one episode as a PNG (x forward, y left, as the robot sees the table), with the goal's
    tolerance ``epsilon_m``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    figure, ax = plt.subplots(figsize=(6, 6))
    for points, style, label in ((truth, "-", "object (ground truth)"), (tracked, "--", "object (tracked)"),
                                 (hand, ":", "hand")):
        if points:
            xs, ys = zip(*points)
            ax.plot(ys, xs, style, label=label)
    ax.plot(start[1], start[0], "ko", label="start")
    ax.plot(goal[1], goal[0], "r*", markersize=14, label="goal")
    ax.add_patch(plt.Circle((goal[1], goal[0]), epsilon_m, color="r", fill=False, linestyle="--",
                            label=f"goal +- {epsilon_m * 100:g} cm"))
    everything = [start, goal, *truth, *tracked, *hand]
    xs, ys = [p[0] for p in everything], [p[1] for p in everything]
    centre_x, centre_y = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    half = max(max(xs) - min(xs), max(ys) - min(ys), 0.2) / 2 + 0.05
    ax.set_xlim(centre_y + half, centre_y - half)  # y grows to the left, as seen from behind the robot
    ax.set_ylim(centre_x - half, centre_x + half)
    ax.set_xlabel("y [m] (left +)")
    ax.set_ylabel("x [m] (forward)")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
