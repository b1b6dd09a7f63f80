"""Controller monitoring (ch. 3.2.4): when a behaviour stops, and why.

Each tick `Monitor.update` takes the tracked object (or None when it was not detected), the hand position, the goal
and the sim time, and returns None (go on) or the outcome: ``success`` when the object is within ``epsilon_m`` of
the goal, or an abort reason:

* ``no_object``: the object not detected for ``lost_ticks`` ticks in a row;
* ``not_moving``: neither the hand nor the object faster than ``still_mps`` for ``still_ticks`` ticks (stuck);
* ``too_far``: the hand farther than ``max_hand_object_m`` from the object for ``far_ticks`` ticks (pushing air);
* ``not_between``: (push laws) the object not between the hand and the goal, by ``between_epsilon_m``, for
  ``between_ticks`` ticks (the push has slipped past it);
* ``timeout``: ``timeout_s`` of sim time since the start.

Thresholds are the original implementation's (goal 0.02 m; hand-object 0.25 m; counts 5; not-between epsilon
0.05 m), except stillness: the original's 0.001 per frame at its frame rate is here a speed, 2 mm/s, so it does
not depend on the tick rate (30 Hz here), over 15 ticks for hand and object together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SUCCESS = "success"
NO_OBJECT = "no_object"
NOT_MOVING = "not_moving"
TOO_FAR = "too_far"
NOT_BETWEEN = "not_between"
TIMEOUT = "timeout"
ABORT_REASONS = (NO_OBJECT, NOT_MOVING, TOO_FAR, NOT_BETWEEN, TIMEOUT)


@dataclass(frozen=True)
class MonitorConfig:
    """Thresholds (see the module docstring)."""

    epsilon_m: float = 0.02
    lost_ticks: int = 5
    still_mps: float = 0.002
    still_ticks: int = 15
    max_hand_object_m: float = 0.25
    far_ticks: int = 5
    between_epsilon_m: float = 0.05
    between_ticks: int = 5
    timeout_s: float = 60.0
    check_between: bool = True


def object_between(hand: np.ndarray, obj: np.ndarray, goal: np.ndarray, epsilon_m: float) -> bool:
    """Whether ``obj`` lies between ``hand`` and ``goal``: its projection on the hand-goal segment falls inside it
    (by ``epsilon_m``) and the object is nearer the goal than the hand is, by at least -``epsilon_m``."""
    segment = goal - hand
    length = float(np.linalg.norm(segment))
    if length < 1e-9:
        return False
    along = float((obj - hand) @ segment / length)
    return -epsilon_m <= along <= length + epsilon_m and np.linalg.norm(goal - obj) <= length + epsilon_m


class Monitor:
    """The stop rules of one behaviour run (see the module docstring)."""

    def __init__(self, config: MonitorConfig = MonitorConfig()) -> None:
        self.config = config
        self.reset(0.0)

    def reset(self, start_time_s: float) -> None:
        """A new run starting at sim time ``start_time_s``."""
        self.start_time_s = start_time_s
        self._lost = self._far = self._not_between = self._still = 0
        self._last_hand: np.ndarray | None = None
        self._last_object: np.ndarray | None = None
        self._last_time_s = start_time_s

    def update(self, object_xy: np.ndarray | None, hand_xy: np.ndarray, goal_xy: np.ndarray,
               time_s: float) -> str | None:
        """None to go on, else ``success`` or the abort reason."""
        config = self.config
        hand_xy, goal_xy = np.asarray(hand_xy, dtype=float), np.asarray(goal_xy, dtype=float)
        if time_s - self.start_time_s > config.timeout_s:
            return TIMEOUT
        if object_xy is None:
            self._lost += 1
            return NO_OBJECT if self._lost >= config.lost_ticks else None
        self._lost = 0
        object_xy = np.asarray(object_xy, dtype=float)
        if np.linalg.norm(object_xy - goal_xy) < config.epsilon_m:
            return SUCCESS
        if self._last_hand is not None and time_s > self._last_time_s:
            moved = max(np.linalg.norm(hand_xy - self._last_hand), np.linalg.norm(object_xy - self._last_object))
            self._still = self._still + 1 if moved / (time_s - self._last_time_s) < config.still_mps else 0
            if self._still >= config.still_ticks:
                return NOT_MOVING
        self._last_hand, self._last_object, self._last_time_s = hand_xy, object_xy, time_s
        self._far = self._far + 1 if np.linalg.norm(hand_xy - object_xy) > config.max_hand_object_m else 0
        if self._far >= config.far_ticks:
            return TOO_FAR
        if config.check_between:
            between = object_between(hand_xy, object_xy, goal_xy, config.between_epsilon_m)
            self._not_between = 0 if between else self._not_between + 1
            if self._not_between >= config.between_ticks:
                return NOT_BETWEEN
        return None
