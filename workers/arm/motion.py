"""What an arm port promises, whoever implements it: its failure (`MotionFailed`) and the fields of its commands
(`pose_command`: `schemas.sim.ArmCommand`'s pose move). Pure: no bus, no simulator."""

from __future__ import annotations

import numpy as np

from schemas.sim import ArmState
from workers.geometry import pose_from_rpy


class MotionFailed(Exception):
    """The arm rejected a command, stopped short of its target, or did not arrive in time; the message says why.

    Attributes:
        kind: ``rejected`` (the simulator refused it: out of reach, bad values), ``blocked`` (the hand stopped
            moving before it arrived: something is in its way), or ``timeout``.
        distance_m: A blocked pose move's distance from its target, metres (None otherwise).
    """

    def __init__(self, message: str, kind: str = "timeout", distance_m: float | None = None) -> None:
        super().__init__(message)
        self.kind, self.distance_m = kind, distance_m

    def __reduce__(self):  # pickled whole, so a cell's process passes it on intact
        return type(self), (self.args[0], self.kind, self.distance_m)


def pose_command(position, rpy, **fields) -> dict:
    """ArmCommand fields of a pose move to ``position`` (m) with fixed-axis ``rpy`` (rad), robot frame."""
    return dict(pose=pose_from_rpy(position, rpy), **fields)


def hand_position(state: ArmState) -> np.ndarray:
    """The hand's position (m) in an arm state."""
    return np.array([state.hand.position.x, state.hand.position.y, state.hand.position.z])
