"""Singulation messages (ch. 2): the abstract push the planner asks the executor for, the planner's service and the
state it publishes every step.

* ``planning/push_request`` (the executor serves it): `PushRequest` -> `PushResult`: one abstract push vector of
  ch. 2.2.2 (start, heading, distance) carried out by one of the four push behaviours of ch. 2.2.4, open loop.
* ``planning/singulate`` (the singulation planner serves it): `SingulateRequest` -> `SingulateResult`: singulate
  whatever is on the table now, by one push-choice method, within a push budget.
* ``planning/singulation`` (the planner publishes it every step): `SingulationState`: the clusters with their
  boundary hypotheses and histograms, the push chosen, the last push's outcome.

Errors are typed replies (`schemas.meta.ErrorReply`): ``bad_request`` (an unknown method or behaviour, a value not
finite, bins below 1), ``busy`` (a run is under way).
"""

from __future__ import annotations

import msgspec

from schemas.base import Message
from schemas.perception import Point2


class PushRequest(Message, kw_only=True):
    """One abstract push vector (ch. 2.2.2) for the executor to carry out with a push behaviour (ch. 2.2.4).

    Attributes:
        start_x_m, start_y_m: Where the push meets the object (the hand starts its standoff behind it), robot frame.
        heading_rad: The push direction.
        length_m: How far the hand moves past the start.
        behaviour: ``fingertip_push``, ``gripper_sweep``, ``overhead_push`` or ``overhead_pull``
            (`workers.executor.push_vector.PUSH_BEHAVIOURS`).
        arm: ``l`` or ``r``.
        object_height_m: The pushed cluster's height above the table (sets the hand's height).
        width_m: How wide the pushed part is across the push: an opened hand (the overhead one) opens no wider than
            this less a margin either side, so that it pushes that part and not its neighbour; 0: the primitive's
            own opening.
        clearance_height_m: The hand comes to its start from at least this high above the table (the tallest
            cluster's top and a margin, so that the arm passes over the scene); 0: the behaviour's own clearance.
        speed_mps: The hand's speed along the push.
        episode_id: The episode this push is (empty: the executor numbers it ``push/<n>``).
        labels: The requester's description (``scene``, ``method``, ``step`` ...), copied into the episode markers.
    """

    schema_name = "pushlab.planning.PushRequest"

    start_x_m: float
    start_y_m: float
    heading_rad: float
    length_m: float
    behaviour: str = "fingertip_push"
    arm: str = "r"
    object_height_m: float = 0.05
    width_m: float = 0.0
    clearance_height_m: float = 0.0
    speed_mps: float = 0.05
    episode_id: str = ""
    labels: dict[str, str] = {}


class PushResult(Message, kw_only=True):
    """How a push went.

    Attributes:
        outcome: ``pushed`` (the whole distance), ``stopped`` (the hand stopped on the way: against something it
            could not move), ``unreachable`` (no arm pose for the start or the end: nothing was pushed),
            ``blocked`` (the hand stopped on its way down, on an object).
        reason: Details.
        arm: The arm used.
        pushed_m: How far the hand moved along the push.
        retreated: The hand got back to its ready pose.
        end_stamp_ns: Sim time when the arm was back (frames after it show the scene the push left).
    """

    schema_name = "pushlab.planning.PushResult"

    outcome: str
    reason: str = ""
    arm: str = ""
    pushed_m: float = 0.0
    retreated: bool = True
    end_stamp_ns: int = 0


class SingulateRequest(Message, kw_only=True):
    """Singulate the objects on the table (ch. 2).

    Attributes:
        method: The push choice, by registered name (`workers.singulation.methods`): ``guided`` (ch. 2.2),
            ``rand_icp`` or ``fixed`` (the baselines of ch. 2.3.2).
        bins: Orientation histogram bins (``guided``; 4 and 8 in the thesis).
        max_pushes: The push budget (the original executive's 50).
        fixed_pushes: Pushes per cluster of ``fixed`` (the thesis's 3).
        seed: Seeds RANSAC and the random methods.
        episode_id: The run's episode id (empty: ``singulate/<n>``).
        labels: The requester's description, copied into every push's labels.
    """

    schema_name = "pushlab.planning.SingulateRequest"

    method: str = "guided"
    bins: int = 4
    max_pushes: int = 50
    fixed_pushes: int = 3
    seed: int = 0
    episode_id: str = ""
    labels: dict[str, str] = {}


class BoundaryHypothesis(msgspec.Struct, kw_only=True):
    """One boundary hypothesis of a cluster (ch. 2.2.1).

    Attributes:
        point: A point of its 3D line, on the table plane.
        direction_rad: The line's direction in the table plane.
        angle_rad: The splitting plane's orientation in the cluster's frame, (-pi/2, pi/2].
        ratio: R_AB.
        pushed: Its orientation bin has been pushed (a tested boundary).
    """

    point: Point2
    direction_rad: float
    angle_rad: float
    ratio: float
    pushed: bool = False


class ClusterState(msgspec.Struct, kw_only=True):
    """What the planner holds of one cluster.

    Attributes:
        track_id: Its identity across pushes (kept while ICP matches it).
        centroid: Its centroid on the table.
        footprint: Its outline.
        yaw_rad: Its rotation since first seen (its frame).
        boundaries: Its boundary hypotheses this step.
        boundary_histogram: Boundaries per orientation bin.
        push_history: Counted pushes per orientation bin, in its frame.
        pushes: Pushes it received (every outcome).
        singulated: The method believes it is one object.
        reachable: Some push of it can be carried out.
    """

    track_id: int
    centroid: Point2
    footprint: list[Point2] = []
    yaw_rad: float = 0.0
    boundaries: list[BoundaryHypothesis] = []
    boundary_histogram: list[int] = []
    push_history: list[int] = []
    pushes: int = 0
    singulated: bool = False
    reachable: bool = True


class ChosenPush(msgspec.Struct, kw_only=True):
    """The push a step chose.

    Attributes:
        track_id: The pushed cluster.
        start, heading_rad, length_m: The abstract push vector.
        behaviour, arm: How it is carried out (ch. 2.2.4).
        boundary_angle_rad: The boundary it tests (None for the random methods).
        avoided: What the ranking avoids that this push still does (``off_table``, ``leaves_workspace``,
            ``starts_outside``, ``collides``, ``starts_in_collision``): empty for a clear push; a flag here means
            every better-ranked candidate had one too, or could not be carried out.
    """

    track_id: int
    start: Point2
    heading_rad: float
    length_m: float
    behaviour: str
    arm: str
    boundary_angle_rad: float | None = None
    avoided: list[str] = []


class SingulationState(Message, kw_only=True):
    """The planner's view after a step (topic ``planning/singulation``).

    Attributes:
        episode_id: The run.
        method: Its push-choice method and ``bins``.
        step: Pushes made so far.
        frame_stamp_ns: Sim time of the camera frame this view is of.
        clusters: The clusters.
        outcome: What the last push did (``split``, ``merged``, ``not_moved``, ``bad_fit``, ``moved_together``;
            empty before the first).
        last_push: The last push's executor outcome (``pushed``, ``stopped``, ``unreachable``, ``blocked``).
        chosen: The next push (None: done).
        done: The run ended.
        reason: Why it ended (``singulated``, ``budget``, ``no_push``: every cluster left out of reach).
    """

    schema_name = "pushlab.planning.SingulationState"

    episode_id: str
    method: str
    bins: int = 4
    step: int = 0
    frame_stamp_ns: int = 0
    clusters: list[ClusterState] = []
    outcome: str = ""
    last_push: str = ""
    chosen: ChosenPush | None = None
    done: bool = False
    reason: str = ""


class SingulateResult(Message, kw_only=True):
    """How a singulation run ended.

    Attributes:
        reason: ``singulated`` (the method believes every cluster is one object), ``budget`` (the push budget
            spent), ``no_push`` (clusters left that no arm can push), ``no_frame`` (perception gave no clusters).
        pushes: Pushes carried out (``pushed`` or ``stopped``).
        attempts: Pushes asked of the executor (unreachable and blocked ones included).
        clusters: The clusters the planner ends with.
        unreachable: Track ids of clusters it could not push.
        outcomes: Each push's outcome as the planner explained it, in order.
        executed: Each push's outcome as the executor reported it (``pushed``, ``stopped``, ``blocked``), in order.
    """

    schema_name = "pushlab.planning.SingulateResult"

    reason: str
    pushes: int = 0
    attempts: int = 0
    clusters: list[ClusterState] = []
    unreachable: list[int] = []
    outcomes: list[str] = []
    executed: list[str] = []


__all__ = ["BoundaryHypothesis", "ChosenPush", "ClusterState", "PushRequest", "PushResult", "SingulateRequest",
           "SingulateResult", "SingulationState"]
