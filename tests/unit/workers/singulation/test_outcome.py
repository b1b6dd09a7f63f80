"""Outcome explanation (ch. 2.2.3) on scripted before and after clouds: two blocks moved together, moved apart,
disturbed inside their cluster, and not moved. The clouds are noise-free grids: a rigid motion fits to within
floating point, a disturbed pair leaves 3-5 mm of RMS error, so the fit limit here is 2 mm (the default, the
original's 1 cm, is for sensor data)."""

import math

import numpy as np

from workers.singulation.outcome import (BAD_FIT, MOVED_TOGETHER, NOT_MOVED, SPLIT, ClusterTrack, OutcomeParams,
                                         explain, singulated)

NOISE_FREE = OutcomeParams(max_rmse_m=0.002)


def _block(x, y, yaw=0.0, size=(0.1, 0.1), step=0.006):
    u, v = np.meshgrid(np.arange(-size[0] / 2, size[0] / 2, step), np.arange(-size[1] / 2, size[1] / 2, step))
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([x + c * u.ravel() - s * v.ravel(), y + s * u.ravel() + c * v.ravel(),
                            np.full(u.size, 0.78)])


def _turned(points, yaw, about, shift):
    c, s = math.cos(yaw), math.sin(yaw)
    xy = points[:, :2] - about
    return np.column_stack([about[0] + shift[0] + c * xy[:, 0] - s * xy[:, 1],
                            about[1] + shift[1] + s * xy[:, 0] + c * xy[:, 1], points[:, 2]])


PAIR = np.vstack([_block(0.70, 0.0), _block(0.80, 0.0, size=(0.1, 0.06))])


def test_two_blocks_moved_together_as_one_rigid_body_count_the_push():
    before = [ClusterTrack(1, PAIR, history=np.zeros(4, dtype=int))]
    after = [_turned(PAIR, 0.1, np.array([0.75, 0.0]), (0.0, 0.04))]
    outcome, tracks = explain(before, after, pushed_id=1, push_heading_rad=math.pi / 2, bins=4, next_id=2, params=NOISE_FREE)
    assert outcome.kind == MOVED_TOGETHER and outcome.counted and outcome.rmse_m < 0.005
    assert tracks[0].track_id == 1 and abs(tracks[0].yaw_rad - 0.1) < 0.02
    assert tracks[0].history.sum() == 1  # the push toward +y, in the cluster's turned frame
    assert not singulated(tracks[0], np.array([1, 0, 1, 0])) and singulated(tracks[0], tracks[0].history)


def test_the_push_counts_in_the_bin_of_its_direction_in_the_frame_the_cluster_had_when_pushed():
    before = [ClusterTrack(1, PAIR, history=np.zeros(4, dtype=int))]
    after = [_turned(PAIR, 0.2, np.array([0.75, 0.0]), (0.03, 0.03))]  # turned 0.2 rad while pushed
    outcome, tracks = explain(before, after, pushed_id=1, push_heading_rad=0.9, bins=4, next_id=2, params=NOISE_FREE)
    assert outcome.counted and list(tracks[0].history) == [0, 0, 0, 1]  # 0.9 rad: bin 3; 0.9 - 0.2: bin 2
    assert abs(tracks[0].yaw_rad - 0.2) < 0.02


def test_a_push_that_tested_no_boundary_moves_the_pair_together_and_counts_in_no_bin():
    before = [ClusterTrack(1, PAIR, history=np.zeros(4, dtype=int))]
    after = [_turned(PAIR, 0.1, np.array([0.75, 0.0]), (0.0, 0.04))]
    outcome, tracks = explain(before, after, pushed_id=1, push_heading_rad=None, bins=4, next_id=2, params=NOISE_FREE)
    assert outcome.kind == MOVED_TOGETHER and not outcome.counted and tracks[0].history.sum() == 0
    assert abs(tracks[0].yaw_rad - 0.1) < 0.02  # its frame still turns with it


def test_two_blocks_pushed_apart_split_the_cluster_and_start_afresh():
    before = [ClusterTrack(1, PAIR, history=np.array([0, 1, 0, 0]))]
    after = [_block(0.70, 0.0), _block(0.80, 0.09, size=(0.1, 0.06))]
    outcome, tracks = explain(before, after, pushed_id=1, push_heading_rad=math.pi / 2, bins=4, next_id=2, params=NOISE_FREE)
    assert outcome.kind == SPLIT and not outcome.counted and len(tracks) == 2
    fresh = [t for t in tracks if t.track_id == 2]
    assert len(fresh) == 1 and fresh[0].history.sum() == 0 and fresh[0].yaw_rad == 0.0
    assert sorted(t.track_id for t in tracks) == [2, 3] and all(t.history.sum() == 0 for t in tracks)  # both pieces


def test_a_push_that_disturbs_the_blocks_inside_one_cluster_is_a_bad_fit_and_not_counted():
    before = [ClusterTrack(1, PAIR, history=np.zeros(4, dtype=int))]
    for slid in (np.vstack([_block(0.70, 0.0), _block(0.80, 0.05, size=(0.1, 0.06))]),  # B slid along the seam
                 np.vstack([_block(0.70, 0.0), _turned(_block(0.80, 0.0, size=(0.1, 0.06)), 0.6, np.array([0.8, 0.0]),
                                                       (0.0, 0.03))])):  # B turned against A
        outcome, tracks = explain(before, [slid], pushed_id=1, push_heading_rad=math.pi / 2, bins=4, next_id=2,
                                  params=NOISE_FREE)
        assert outcome.kind == BAD_FIT and not outcome.counted and tracks[0].history.sum() == 0
        assert outcome.rmse_m > 0.002


def test_a_push_that_did_not_move_the_cluster_is_not_counted():
    before = [ClusterTrack(1, PAIR, history=np.zeros(4, dtype=int))]
    outcome, tracks = explain(before, [PAIR + [0.002, 0.0, 0.0]], pushed_id=1, push_heading_rad=0.0, bins=4,
                              next_id=2, params=NOISE_FREE)
    assert outcome.kind == NOT_MOVED and not outcome.counted
