"""Experiment messages: the experimenter's record of each behaviour attempt, in the log beside the robot's own
messages, so the thesis's tables can be rebuilt from the MCAP files alone."""

from __future__ import annotations

import msgspec

from schemas.base import Message


class Attempt(Message, kw_only=True):
    """One behaviour attempt as the experiment judged it (topic ``experiment/attempt``, and one JSON line each in
    ``attempts/<object>.jsonl``): the request, the outcome, the final error as the robot tracked it and in truth.

    Attributes:
        experiment: ``explore``, ``compare_controllers``, ...
        object: The library object.
        arm, proxy, controller, primitive: The behaviour (the arm used).
        trial, attempt: Which trial of the object, which attempt of the trial (from 1).
        start_x_m, start_y_m: The object's true position before the attempt.
        goal_x_m, goal_y_m: The goal.
        outcome: The behaviour's outcome (`schemas.control.BehaviourResult.outcome`).
        tracked_error_m: The final error as the robot tracked it (None when the control phase never ran).
        true_error_m: The final error in truth.
        true_final_x_m, true_final_y_m, true_final_yaw_rad: The object's true final pose (the yaw None in records
            written before it was kept).
        goal_theta_rad: The goal heading (rotate-to-heading behaviours).
        tracked_heading_error_rad: The final heading error as the robot tracked it (a goal heading and a proxy with
            an orientation), else None.
        true_heading_error_rad: The same in truth (the true yaw change added to the tracked start heading), else
            None.
        true_footprint_error_m: The final error in truth at the centre of the object's true footprint (the point a
            footprint-based proxy reports; `workers.sim.objects.footprint_centre_xy`) rather than at its origin: the
            two differ for an object that lies tipped over (a fallen teddy bear's origin is 10 cm from its
            footprint's centre) or whose file puts its origin elsewhere. None in records written before it was kept
            (`workers.experiments.runner.read_logged_attempts` computes it from the truth in the log).
        duration_s: Sim time of the control phase.
        seed: The experiment's seed.
        reason: The behaviour's reason, when it did not succeed.
        commit: The git commit of the code that ran the attempt (``-dirty`` with changes; empty in records written
            before it was kept): a report rebuilt later names the code of its attempts, not only its own.
        push_kind, contact, hidden_stop_s: The ch. 4 experiments' push (``straight``, ``rotate``), its contact rule
            (``random``, ``learned``) and the stop for an object hidden under the hand it ran with (None: none, the
            push ran its 5 s); unset, and absent from the JSON line, in other experiments' records. Records logged
            before they were kept lack them (their JSON lines had them;
            `workers.experiments.runner.read_logged_attempts` takes them from the push's behaviour request in the
            log).
    """

    schema_name = "pushlab.experiment.Attempt"

    experiment: str
    object: str
    arm: str
    proxy: str
    controller: str
    primitive: str
    trial: int
    attempt: int
    start_x_m: float
    start_y_m: float
    goal_x_m: float
    goal_y_m: float
    outcome: str
    tracked_error_m: float | None
    true_error_m: float
    true_final_x_m: float
    true_final_y_m: float
    duration_s: float
    seed: int
    reason: str = ""
    true_final_yaw_rad: float | None = None
    goal_theta_rad: float | None = None
    tracked_heading_error_rad: float | None = None
    true_heading_error_rad: float | None = None
    true_footprint_error_m: float | None = None
    commit: str = ""
    push_kind: str | msgspec.UnsetType = msgspec.UNSET
    contact: str | msgspec.UnsetType = msgspec.UNSET
    hidden_stop_s: float | None | msgspec.UnsetType = msgspec.UNSET

    @classmethod
    def of(cls, experiment: str, name: str, trial: int, attempt: int, start, request, result, true_error_m: float,
           true_final, seed: int, true_heading_error_rad: float | None = None,
           true_footprint_error_m: float | None = None, commit: str = "",
           push_kind: str | msgspec.UnsetType = msgspec.UNSET, contact: str | msgspec.UnsetType = msgspec.UNSET,
           hidden_stop_s: float | None | msgspec.UnsetType = msgspec.UNSET) -> "Attempt":
        """The record of ``request`` (a BehaviourRequest) run on ``name`` from ``start`` with its ``result`` (a
        BehaviourResult); ``true_final`` is the object's true final (x, y) or (x, y, yaw). The goal is the one the
        behaviour pursued (`schemas.control.BehaviourResult.goal_x_m`, derived from the contact where the request
        asked so), else the request's. ``push_kind``, ``contact``, ``hidden_stop_s``: the ch. 4 fields, left out of
        other experiments' records."""
        goal_x = result.goal_x_m if result.goal_x_m is not None else request.goal_x_m
        goal_y = result.goal_y_m if result.goal_y_m is not None else request.goal_y_m
        return cls(experiment=experiment, object=name, arm=result.arm or request.arm, proxy=request.proxy,
                   controller=request.controller, primitive=request.primitive, trial=trial, attempt=attempt,
                   start_x_m=float(start[0]), start_y_m=float(start[1]), goal_x_m=goal_x,
                   goal_y_m=goal_y, outcome=result.outcome, tracked_error_m=result.position_error_m,
                   true_error_m=float(true_error_m), true_final_x_m=float(true_final[0]),
                   true_final_y_m=float(true_final[1]), duration_s=result.duration_s, seed=seed, reason=result.reason,
                   true_final_yaw_rad=float(true_final[2]) if len(true_final) > 2 else None,
                   goal_theta_rad=result.goal_theta_rad, tracked_heading_error_rad=result.heading_error_rad,
                   true_heading_error_rad=true_heading_error_rad,
                   true_footprint_error_m=None if true_footprint_error_m is None else float(true_footprint_error_m),
                   commit=commit, push_kind=push_kind, contact=contact, hidden_stop_s=hidden_stop_s)

    def to_json(self) -> dict:
        """The record as the JSON lines keep it (no header)."""
        row = msgspec.to_builtins(self)
        del row["header"]
        return row


class ObjectOutcome(msgspec.Struct, kw_only=True):
    """Where one object of a singulation scene ended, in truth, and the cluster it ended in.

    Attributes:
        object_id: The simulator's instance id.
        name: The library object.
        x_m, y_m, z_m: Its true final position.
        tilt_rad: How far it is tipped from upright.
        cluster: The track id of the planner's final cluster its centre lies in (None: in none).
        fate: ``on_table``, ``knocked_over`` or ``fell_off``.
    """

    object_id: str
    name: str
    x_m: float
    y_m: float
    z_m: float
    tilt_rad: float
    cluster: int | None = None
    fate: str = "on_table"


class SingulationTrial(Message, kw_only=True):
    """One singulation trial as the experimenter judged it (topic ``experiment/singulation_trial``, and one JSON
    line each in ``trials/<set>.<method>.jsonl``): what the planner believed beside what happened.

    Attributes:
        scene_set: The scene set (``2-low-texture`` ...).
        scene: The scene's index in its set; ``scene_name`` its name.
        method: ``guided(4)``, ``guided(8)``, ``rand_icp``, ``fixed``.
        seed: The trial's seed.
        objects: How many objects the scene holds.
        reason: How the planner's run ended (`schemas.planning.SingulateResult.reason`).
        pushes: Pushes carried out; ``attempts`` pushes asked of the executor.
        believed_singulated: The planner said every cluster is one object (its reason is ``singulated``).
        believed_objects: How many clusters (objects) the planner ended with.
        separated: In truth, every object on the table lies in its own cluster, one object per cluster.
        success: ``separated``, the planner says so, and no object was knocked over or off.
        cause: Why not (``fell_off``, ``knocked_over``, ``halted_early``: the planner stopped with objects sharing
            a cluster, ``wrong_count``: it stopped with more clusters than objects, ``budget``, ``out_of_reach``,
            ``no_frame``); empty on success.
        outcomes: Each push's outcome as the planner explained it.
        executed: Each push's outcome as the executor reported it (``pushed``, ``stopped``, ``blocked``).
        final: Each object's fate.
        unreachable: Track ids of the clusters no arm could push.
        commit: The git commit of the code that ran the trial (empty when unknown).
    """

    schema_name = "pushlab.experiment.SingulationTrial"

    scene_set: str
    scene: int
    scene_name: str
    method: str
    seed: int
    objects: int
    reason: str
    pushes: int
    attempts: int
    believed_singulated: bool
    believed_objects: int
    separated: bool
    success: bool
    cause: str = ""
    outcomes: list[str] = []
    executed: list[str] = []
    final: list[ObjectOutcome] = []
    unreachable: list[int] = []
    commit: str = ""

    def to_json(self) -> dict:
        """The record as the JSON lines keep it (no header)."""
        row = msgspec.to_builtins(self)
        del row["header"]
        return row


__all__ = ["Attempt", "ObjectOutcome", "SingulationTrial"]
