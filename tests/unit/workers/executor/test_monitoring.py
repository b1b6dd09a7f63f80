"""Controller monitoring (ch. 3.2.4): every abort reason fires, and success within epsilon in two frames in a row
(a single outlier frame is not one)."""

from __future__ import annotations

import numpy as np

from workers.executor.monitoring import (NO_OBJECT, NOT_BETWEEN, NOT_MOVING, SUCCESS, TIMEOUT, TOO_FAR, Monitor,
                                         MonitorConfig, object_between)

GOAL = np.array([0.9, 0.0])


def _run(monitor, samples, dt=1 / 30, frames=None, seen=None):
    """Feeds ``samples`` (object, hand) one per tick, with ``frames`` (each tick's frame stamp; None: every tick its
    own frame) and ``seen`` (whether each tick's object was observed; None: all); (outcome, tick) or (None, ticks)."""
    for k, (obj, hand) in enumerate(samples):
        frame = None if frames is None else frames[k]
        outcome = monitor.update(None if obj is None else np.array(obj), np.array(hand), GOAL, k * dt, frame,
                                 seen=True if seen is None else seen[k])
        if outcome:
            return outcome, k
    return None, len(samples)


def _pushing(k):  # object and hand advancing together toward the goal
    return (0.6 + 0.002 * k, 0.0), (0.5 + 0.002 * k, 0.0)


def test_a_normal_push_goes_on_and_success_is_within_epsilon():
    assert _run(Monitor(), [_pushing(k) for k in range(100)]) == (None, 100)
    assert _run(Monitor(MonitorConfig(epsilon_m=0.01)), [((0.885, 0.0), (0.8, 0.0))])[0] is None
    assert _run(Monitor(), [((0.885, 0.0), (0.8, 0.0))] * 3) == (SUCCESS, 1)  # the second frame within epsilon


def test_a_single_outlier_frame_within_epsilon_is_not_a_success():
    approach = [((0.85 + 0.001 * k, 0.0), (0.75 + 0.001 * k, 0.0)) for k in range(20)]  # 2.9 .. 3.1 cm off: no
    outlier = list(approach)
    outlier[8] = ((0.895, 0.0), (0.758, 0.0))  # one noisy frame says 0.5 cm
    assert _run(Monitor(), outlier) == (None, 20)
    assert _run(Monitor(MonitorConfig(success_frames=1)), outlier) == (SUCCESS, 8)  # what one frame sufficed for
    # Ticks repeat the newest camera frame (15 Hz frames, 30 Hz ticks): one frame held two ticks counts once.
    frames = [k // 2 for k in range(20)]
    outlier[9] = outlier[8]
    assert _run(Monitor(), outlier, frames=frames) == (None, 20)
    arrived = approach[:8] + [((0.895, 0.0), (0.795, 0.0))] * 12  # there, and staying
    assert _run(Monitor(), arrived, frames=frames) == (SUCCESS, 10)  # frames 4 and 5: ticks 8-9 and 10


def test_each_abort_reason_fires_after_its_time():
    lost = [_pushing(k) for k in range(3)] + [(None, (0.56, 0.0))] * 30
    assert _run(Monitor(), lost) == (NO_OBJECT, 3 + 15)  # 0.5 s at 30 Hz after the first miss
    still = [((0.6, 0.0), (0.5, 0.0))] * 60
    assert _run(Monitor(), still) == (NOT_MOVING, 31)  # still from the second sample on, for 1 s
    far = [((0.6, 0.0), (0.5 - 0.05 * k, 0.0)) for k in range(30)]  # the hand drives away
    assert _run(Monitor(MonitorConfig(still_s=100)), far)[0] == TOO_FAR
    slipped = [((0.6 + 0.002 * k, 0.0), (0.65 + 0.004 * k, 0.1)) for k in range(40)]  # the hand passed the object
    assert _run(Monitor(), slipped)[0] == NOT_BETWEEN
    assert _run(Monitor(MonitorConfig(timeout_s=1.0)), [_pushing(k) for k in range(60)]) == (TIMEOUT, 31)


def test_object_between():
    hand, goal = np.array([0.5, 0.0]), np.array([0.9, 0.0])
    assert object_between(hand, np.array([0.6, 0.02]), goal, 0.05)
    assert not object_between(hand, np.array([0.4, 0.0]), goal, 0.05)  # behind the hand
    assert not object_between(hand, np.array([0.95 + 0.06, 0.0]), goal, 0.05)  # past the goal


def test_a_state_carried_with_the_hand_is_never_a_success_and_ends_after_hidden_s():
    arrived = [((0.895, 0.0), (0.795, 0.0))] * 10
    assert _run(Monitor(), arrived, seen=[False] * 10) == (None, 10)  # at the goal, but not seen there
    assert _run(Monitor(), arrived, seen=[False] * 4 + [True] * 6) == (SUCCESS, 5)  # seen in two frames
    hidden = [_pushing(k) for k in range(120)]
    assert _run(Monitor(), hidden, seen=[True] * 3 + [False] * 117) == (NO_OBJECT, 3 + 90)  # 3 s after hiding
    glimpses = [True, False, False, False, False] * 24  # seen again every sixth of a second: goes on
    assert _run(Monitor(), hidden, seen=glimpses) == (None, 120)


def test_with_no_hidden_limit_a_hidden_object_runs_to_the_timeout_and_is_still_never_a_success():
    hidden = [_pushing(k) for k in range(180)]
    seen = [True] * 3 + [False] * 177
    full_length = MonitorConfig(hidden_s=None, timeout_s=5.0)
    assert _run(Monitor(full_length), hidden, seen=seen) == (TIMEOUT, 151)  # 5 s, not the 3 s hidden limit
    assert _run(Monitor(MonitorConfig(timeout_s=5.0)), hidden, seen=seen) == (NO_OBJECT, 93)
    arrived = [((0.895, 0.0), (0.795, 0.0))] * 30
    assert _run(Monitor(full_length), arrived, seen=[False] * 30) == (None, 30)
    lost = [_pushing(k) for k in range(3)] + [(None, (0.56, 0.0))] * 30
    assert _run(Monitor(full_length), lost) == (NO_OBJECT, 18)  # an object not detected at all still stops it
