"""Controller monitoring (ch. 3.2.4): when a behaviour stops, and why.

Each tick `Monitor.update` takes the tracked object (or None when it was not detected), the hand position, the goal,
the sim time and the stamp of the camera frame the object's state comes from, and returns None (go on) or the
outcome: ``success`` when the object is within ``epsilon_m`` of the goal in ``success_frames`` camera frames in a
row (at 15 Hz tracking, two frames are 67 ms: one noisy frame is not a success, as it was when one frame sufficed;
a tick that repeats a frame counts once), or an abort reason:

* ``no_object``: the object not detected for ``lost_s`` of sim time, or not seen for ``hidden_s`` while the
  tracker carried it with the hand that hides it (a state, but not an observation: it never counts toward success;
  ``hidden_s`` None: a hidden object never stops the run);
* ``not_moving``: neither the hand nor the object faster than ``still_mps`` for ``still_s`` (stuck);
* ``too_far``: the hand farther than ``max_hand_object_m`` from the object for ``far_s`` (pushing air);
* ``not_between``: (push laws) the object not between the hand and the goal, by ``between_epsilon_m``, for
  ``between_s`` (the push has slipped past it);
* ``timeout``: ``timeout_s`` of sim time since the start.

Thresholds are the original implementation's (goal 0.02 m; hand-object 0.25 m; not-between epsilon 0.05 m), with
its frame counts turned into sim time so they do not depend on the tick or camera rate: 5 frames of its ~10 Hz
tracking are 0.5 s; stillness, 0.001 per frame over 10 to 15 frames, is 2 mm/s for 1 s.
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
HIDDEN = "hidden"  # (a condition the monitor times, ending as NO_OBJECT)
OFF_GOAL_AT_REST = "off_goal_at_rest"  # (the behaviour's, after the monitor: its success not seen at rest)


@dataclass(frozen=True)
class MonitorConfig:
    """Thresholds (see the module docstring)."""

    epsilon_m: float = 0.02
    lost_s: float = 0.5
    hidden_s: float | None = 3.0
    still_mps: float = 0.002
    still_s: float = 1.0
    max_hand_object_m: float = 0.25
    far_s: float = 0.5
    between_epsilon_m: float = 0.05
    between_s: float = 0.5
    timeout_s: float = 60.0
    check_between: bool = True
    success_frames: int = 2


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
        # When each condition began to hold (None: it does not hold now).
        self._since: dict[str, float | None] = {NO_OBJECT: None, NOT_MOVING: None, TOO_FAR: None, NOT_BETWEEN: None,
                                                 HIDDEN: None}
        self._last_hand: np.ndarray | None = None
        self._last_object: np.ndarray | None = None
        self._last_time_s = start_time_s
        self._frames_within = 0  # camera frames in a row with the object within epsilon of the goal
        self._last_frame_ns: int | None = None

    def update(self, object_xy: np.ndarray | None, hand_xy: np.ndarray, goal_xy: np.ndarray,
               time_s: float, frame_ns: int | None = None, seen: bool = True) -> str | None:
        """None to go on, else ``success`` or the abort reason. ``frame_ns``: the stamp of the frame the object's
        state comes from (None: every call is a new frame); ``seen`` False: ``object_xy`` is the state carried
        with the hand that hides the object, not an observation."""
        config = self.config
        hand_xy, goal_xy = np.asarray(hand_xy, dtype=float), np.asarray(goal_xy, dtype=float)
        if time_s - self.start_time_s > config.timeout_s:
            return TIMEOUT
        if self._held(NO_OBJECT, object_xy is None, time_s, config.lost_s):
            return NO_OBJECT
        if config.hidden_s is not None and self._held(HIDDEN, object_xy is not None and not seen, time_s,
                                                      config.hidden_s):
            return NO_OBJECT
        if object_xy is None:
            return None
        object_xy = np.asarray(object_xy, dtype=float)
        if frame_ns is None or frame_ns != self._last_frame_ns:
            within = seen and np.linalg.norm(object_xy - goal_xy) < config.epsilon_m
            self._frames_within = self._frames_within + 1 if within else 0
            self._last_frame_ns = frame_ns
        if self._frames_within >= config.success_frames:
            return SUCCESS
        if self._last_hand is not None and time_s > self._last_time_s:
            moved = max(np.linalg.norm(hand_xy - self._last_hand), np.linalg.norm(object_xy - self._last_object))
            if self._held(NOT_MOVING, moved / (time_s - self._last_time_s) < config.still_mps, time_s,
                          config.still_s):
                return NOT_MOVING
        self._last_hand, self._last_object, self._last_time_s = hand_xy, object_xy, time_s
        if self._held(TOO_FAR, np.linalg.norm(hand_xy - object_xy) > config.max_hand_object_m, time_s, config.far_s):
            return TOO_FAR
        if config.check_between and self._held(
                NOT_BETWEEN, not object_between(hand_xy, object_xy, goal_xy, config.between_epsilon_m), time_s,
                config.between_s):
            return NOT_BETWEEN
        return None

    def _held(self, condition: str, holds: bool, time_s: float, limit_s: float) -> bool:
        """Whether ``condition`` has held for ``limit_s`` of sim time (and records when it began)."""
        if not holds:
            self._since[condition] = None
            return False
        if self._since[condition] is None:
            self._since[condition] = time_s
        return time_s - self._since[condition] >= limit_s - 1e-9  # (tick times are sums of 1/30 s)
