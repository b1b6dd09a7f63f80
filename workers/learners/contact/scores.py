"""The push scores of ch. 4.1.1, from an object's trajectory during a push.

* push-stability (eq. 14): s_s = 1/K sum_k dist(X[k], l_p), the mean distance of the object's (x, y) from the push
  line l_p through its start X[0] toward the goal X*; lower is better;
* rotate: s_r = |theta[K] - theta[0]|, the net turn from the start to the end; higher is better.

Both regress as their logarithm (ch. 4.2.3); `log_target` floors a score first (a perfectly straight push has a
score of 0).
"""

from __future__ import annotations

import numpy as np

STRAIGHT_FLOOR_M = 1e-4  # 0.1 mm, well under what a camera tracks
ROTATE_FLOOR_RAD = 1e-3


class ScoreError(ValueError):
    """A trajectory no score can be computed from (empty, not finite, no push direction)."""


def push_stability(xy: np.ndarray, goal_xy: np.ndarray, direction: np.ndarray | None = None) -> float:
    """Eq. (14): the mean distance of the points ``xy`` ((K, 2), metres) from the line through ``xy[0]`` toward
    ``goal_xy``; with ``direction``, the line through ``xy[0]`` along that direction instead (the same line as the
    robot saw it, applied to the true trajectory, whose start is offset from the tracked one).

    Raises:
        ScoreError: no points, values not finite, or no direction (the goal at the start).
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) == 0 or not np.all(np.isfinite(xy)):
        raise ScoreError("push-stability needs a finite trajectory of at least one point")
    line = np.asarray(goal_xy, dtype=float) - xy[0] if direction is None else np.asarray(direction, dtype=float)
    length = float(np.linalg.norm(line))
    if not length > 1e-9:
        raise ScoreError("no push line: the goal is at the start")
    line = line / length
    offset = xy - xy[0]
    return float(np.mean(np.abs(offset[:, 0] * line[1] - offset[:, 1] * line[0])))  # |cross|: distance to the line


def rotate_score(theta_rad: np.ndarray) -> float:
    """|theta[K] - theta[0]| over the headings ``theta_rad`` (unwrapped here, so a heading given in (-pi, pi] that
    crosses pi counts its true turn).

    Raises:
        ScoreError: no headings, or headings not finite.
    """
    theta = np.asarray(theta_rad, dtype=float).ravel()
    if len(theta) == 0 or not np.all(np.isfinite(theta)):
        raise ScoreError("the rotate score needs finite headings")
    unwrapped = np.unwrap(theta)
    return float(abs(unwrapped[-1] - unwrapped[0]))


def log_target(score: float, kind: str) -> float:
    """The regression target of ch. 4.2.3: log of the score, floored (`STRAIGHT_FLOOR_M`, `ROTATE_FLOOR_RAD`)."""
    floor = ROTATE_FLOOR_RAD if kind == "rotate" else STRAIGHT_FLOOR_M
    return float(np.log(max(score, floor)))


__all__ = ["ROTATE_FLOOR_RAD", "STRAIGHT_FLOOR_M", "ScoreError", "log_target", "push_stability", "rotate_score"]
