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
        duration_s: Sim time of the control phase.
        seed: The experiment's seed.
        reason: The behaviour's reason, when it did not succeed.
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

    @classmethod
    def of(cls, experiment: str, name: str, trial: int, attempt: int, start, request, result, true_error_m: float,
           true_final, seed: int, true_heading_error_rad: float | None = None) -> "Attempt":
        """The record of ``request`` (a BehaviourRequest) run on ``name`` from ``start`` with its ``result`` (a
        BehaviourResult); ``true_final`` is the object's true final (x, y) or (x, y, yaw). The goal is the one the
        behaviour pursued (`schemas.control.BehaviourResult.goal_x_m`, derived from the contact where the request
        asked so), else the request's."""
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
                   true_heading_error_rad=true_heading_error_rad)

    def to_json(self) -> dict:
        """The record as the JSON lines keep it (no header)."""
        row = msgspec.to_builtins(self)
        del row["header"]
        return row


__all__ = ["Attempt"]
