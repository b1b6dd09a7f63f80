"""A robot cell for experiments: simulator (rendering), segmenter, tracker and executor on one in-memory bus, made
from the worker registry as `pushlab up` would start them, and the experimenter's hands (place, replace, reset)
through the simulator's services.

The experimenter may read ``truth/`` (the thesis's human operator saw where the object was); the robot's workers
never do. Trials record both the final error as the robot tracked it (what the thesis measured) and in truth.

With ``record``, a recorder on the cell's bus writes every message of the cell to MCAP there (rotated by size;
files of an earlier run are kept, new ones follow them), the workers' configs and the experimenter's attempt
records included (`report`): a learner replays the robot's view, the experiment's judgement and the truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from bus import InMemoryBus, InMemoryNetwork
from schemas.control import BehaviourRequest
from schemas.experiment import Attempt
from schemas.sim import ObjectRequest, ResetRequest, SpawnRequest
from schemas.topics import CONTROL_BEHAVIOUR, EXPERIMENT_ATTEMPT, SIM_RESET, SIM_SET_POSE, SIM_SPAWN, TRUTH_OBJECTS
from workers.base import publish_worker_config
from workers.geometry import tilt_of, yaw_of
from workers.recorder.worker import git_commit
from workers.sim.objects import footprint_centre_xy, load_library
from workers.sim.scenarios import Workspace
from workers.worker_registry import make_worker

CAMERA_EVERY_TICKS = 2  # 15 Hz tracking, as the original system's rate was near 10 Hz

# Where objects start and goals lie. The overhead push needs the hand with its fingers pointing at the table on the
# far side of the object; measured by inverse kinematics (8 headings, table + 3.5 cm, elbow above the table), each
# arm reaches that up to x = 0.75 m only (0.55 m on its far side), so objects stay within x 0.50-0.68 m, |y| <= 0.25 m.
EXPERIMENT_WORKSPACE = Workspace(0.50, 0.68, -0.25, 0.25)

# Each arm's part of it: its own side and 0.15 m past the midline. The same map shows an arm placing the
# fingers-down hand at every heading only up to about 0.2 m across the midline (at y = -0.3 m the left hand reaches
# x 0.60 m and no further), and the part is wide enough that every start has a goal 0.2 m away (the centre is
# 0.22 m from the corners). An object out of the arm's part is put back into it by the experimenter, as the
# thesis's operator put back objects that left the robot's workspace.
ARM_WORKSPACES = {"l": Workspace(0.50, 0.68, -0.15, 0.25), "r": Workspace(0.50, 0.68, -0.25, 0.15)}


@dataclass(frozen=True)
class CameraSetup:
    """The cell's Kinect resolution and the segmenter's pixel parameters that go with it.

    The camera's image is the cell's largest cost (lavapipe renders 640 x 480 in about 35 ms, 320 x 240 in about
    10 ms). At half the resolution and stride 1 the segmenter sees the same rays, on the same angular grid, as at
    full resolution and stride 2, so the point clouds match; the self-mask's growth and the arm-remnant ring, given
    in pixels, are halved with it.
    """

    width: int
    height: int
    stride: int
    mask_dilation_px: int
    robot_ring_px: int


FULL_RESOLUTION = CameraSetup(640, 480, stride=2, mask_dilation_px=3, robot_ring_px=6)
HALF_RESOLUTION = CameraSetup(320, 240, stride=1, mask_dilation_px=2, robot_ring_px=3)


# Outcomes of behaviours whose control phase never started: the hand could not be placed (out of reach, stopped on
# the object on its way down) or the footprint gave no placement. The tables average executed attempts only.
NOT_EXECUTED = ("unreachable", "blocked", "no_placement")


def cell_recorder(out: Path, rotate_mb: float = 512.0):
    """The recorder of an experiment cell, not yet attached: every message of the cell into files under ``out``,
    rotated at ``rotate_mb``; without schema validation (the cell's own workers published every payload)."""
    return make_worker("recorder", out=str(out), rotate_mb=rotate_mb, validate=False)


class AttemptTruth(NamedTuple):
    """A behaviour's result and the experimenter's truth at its end.

    Attributes:
        result: The `BehaviourResult`.
        true_error_m: The true final distance of the object's origin from the goal it pursued.
        true_final: The object's true final (x, y, yaw).
        true_footprint_error_m: The same distance from its true footprint's centre
            (`schemas.experiment.Attempt.true_footprint_error_m`).
    """

    result: object
    true_error_m: float
    true_final: np.ndarray
    true_footprint_error_m: float


class Cell:
    """One cell (see the module docstring)."""

    def __init__(self, proxies: list[str], seed: int = 0, camera_every_ticks: int = CAMERA_EVERY_TICKS,
                 depth_noise: bool = False, camera: CameraSetup = FULL_RESOLUTION, record: Path | None = None,
                 record_rotate_mb: float = 512.0, options: dict[str, dict] | None = None,
                 extra_workers: dict[str, dict] | None = None) -> None:
        """``options``: more config fields per worker name (``sim``, ``segmenter``, ``tracker``, ``executor``);
        ``extra_workers``: more registered workers in the cell, by name, with their config fields (the contact
        ``learner``)."""
        options = options or {}
        self.commit = git_commit(Path(__file__).resolve().parent)  # the code this cell runs, for its attempts
        network = InMemoryNetwork()
        self.recorder = None
        if record is not None:  # first, so that it records everything, the workers' configs included
            self.recorder = cell_recorder(record, record_rotate_mb)
            self.recorder.attach(InMemoryBus("cell", "recorder", network))
        # no frames while the hand approaches or retreats: no behaviour reads them
        self.sim = make_worker("sim", **{**dict(render=True, camera_every_ticks=camera_every_ticks, seed=seed,
                                                depth_noise=depth_noise, lockstep_timeout_s=120.0,
                                                camera_width=camera.width, camera_height=camera.height,
                                                camera_during_moves=False), **options.get("sim", {})})
        fields_by_worker = {"segmenter": dict(stride=camera.stride, mask_dilation_px=camera.mask_dilation_px,
                                              robot_ring_px=camera.robot_ring_px),
                            "tracker": dict(proxies=proxies), "executor": {}, **(extra_workers or {})}
        workers = [self.sim]
        for name, fields in fields_by_worker.items():
            worker = make_worker(name, **fields, **options.get(name, {}))
            worker.attach(InMemoryBus("cell", name, network))
            workers.append(worker)
        self.bus = InMemoryBus("cell", "experimenter", network)
        self.truth: dict = {}
        self._placed: tuple[float, float, float] | None = None  # where the experimenter last put the object
        self.bus.subscribe(TRUTH_OBJECTS, self._on_truth)
        self.sim.attach(InMemoryBus("cell", "sim", network))
        for worker in workers:  # the run's manifest: each worker's resolved config and seed
            publish_worker_config(self.bus, worker)
        self.name: str | None = None
        self.object_id: str | None = None
        self._hull: np.ndarray | None = None

    def _on_truth(self, truth) -> None:
        self.truth["objects"] = {o.object_id: o for o in truth.objects}
        if truth.objects:
            self.truth["pose"] = truth.objects[0].pose

    def place(self, name: str, x: float, y: float, yaw: float) -> None:
        """Clears the table and places ``name``."""
        self.bus.query(SIM_RESET, ResetRequest(), timeout_s=120)
        reply = self.bus.query(SIM_SPAWN, SpawnRequest(name=name, x_m=x, y_m=y, yaw_rad=yaw), timeout_s=120)
        self.name, self.object_id = name, reply.object_ids[0]
        self._hull = load_library()[name].hull_points_m()  # for the true footprint's centre at each attempt's end
        self.truth["pose"] = reply.placed[0].pose  # until the next tick's truth/objects
        self._placed = (x, y, yaw)

    def replace(self, x: float, y: float, yaw: float) -> None:
        """Puts the object back, upright and at rest (the experimenter's hands)."""
        reply = self.bus.query(SIM_SET_POSE, ObjectRequest(object_id=self.object_id, x_m=x, y_m=y, yaw_rad=yaw),
                               timeout_s=120)
        self.truth["pose"] = next(p.pose for p in reply.placed if p.object_id == self.object_id)
        self._placed = (x, y, yaw)

    def object_xy(self) -> np.ndarray:
        p = self.truth["pose"].position
        return np.array([p.x, p.y])

    def object_pose(self) -> np.ndarray:
        """The object's true (x, y, yaw)."""
        return np.append(self.object_xy(), yaw_of(self.truth["pose"].orientation))

    def upright(self) -> bool:
        """Whether the object stands as placed (not tipped over)."""
        return tilt_of(self.truth["pose"].orientation) < 0.3

    def inside(self, workspace: Workspace) -> bool:
        """Whether the object's centre lies inside ``workspace``."""
        return workspace.contains(*self.object_xy())

    def upright_and_in(self, workspace: Workspace) -> bool:
        """Whether the object stands as placed inside ``workspace``."""
        return self.upright() and self.inside(workspace)

    def attempt(self, request: BehaviourRequest) -> AttemptTruth:
        """Runs one behaviour; its result and what is true at its end (`AttemptTruth`). An arm that did not get
        back to its ready pose (stuck on the table's edge or against the robot: every later behaviour of the cell
        failed from there) is put back by the experimenter, with the object left where it ended."""
        result = self.bus.query(CONTROL_BEHAVIOUR, request, timeout_s=1800)
        final = self.object_pose()
        footprint = footprint_centre_xy(self._hull, self.truth["pose"])
        if not result.retreated:
            self.reset_arms()
        goal = (result.goal_x_m if result.goal_x_m is not None else request.goal_x_m,
                result.goal_y_m if result.goal_y_m is not None else request.goal_y_m)
        return AttemptTruth(result, float(np.hypot(*(final[:2] - goal))), final, float(np.hypot(*(footprint - goal))))

    def reset_arms(self) -> None:
        """Both arms back in their ready pose (a reset, which clears the table); the object placed again, upright,
        at its position and yaw. An object that left the experiment's workspace (knocked off the table: the
        simulator places nothing there) is placed where the experimenter last put it (measured: a red bottle
        knocked 2.8 m away ended the exploration of that object with the simulator's refusal)."""
        x, y, yaw = self.object_pose() if self.inside(EXPERIMENT_WORKSPACE) else self._placed
        self.place(self.name, float(x), float(y), float(yaw))

    def report(self, attempt: Attempt) -> None:
        """Puts the experimenter's record of an attempt in the cell's log (``experiment/attempt``)."""
        self.bus.publish(EXPERIMENT_ATTEMPT, attempt)

    def close(self) -> None:
        """Stops the simulator, then finalises the log (what was recorded is on disk when this returns)."""
        self.sim.close()
        if self.recorder is not None:
            self.recorder.close()


def random_goal(rng: np.random.Generator, start: np.ndarray, workspace: Workspace, min_distance_m: float = 0.2
                ) -> np.ndarray:
    """A goal in ``workspace`` at least ``min_distance_m`` from ``start`` (ch. 3.6)."""
    for _ in range(1000):
        goal = np.array([rng.uniform(workspace.x_min, workspace.x_max), rng.uniform(workspace.y_min, workspace.y_max)])
        if np.linalg.norm(goal - start) >= min_distance_m:
            return goal
    raise ValueError(f"no goal {min_distance_m} m from {start} fits the workspace")
