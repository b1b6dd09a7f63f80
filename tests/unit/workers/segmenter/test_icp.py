"""ICP between clusters: a known motion is recovered with full fitness; a different object fits worse."""

from __future__ import annotations

import numpy as np
import pytest

from tests.support.synthetic_depth import Box, SyntheticCamera
from workers.segmenter.icp import register
from workers.segmenter.segmentation import segment


def _cluster(box: Box) -> np.ndarray:
    camera = SyntheticCamera(boxes=[box])
    (cluster,) = segment(camera.depth(), camera.intrinsics, camera.pose).clusters
    return cluster.points


@pytest.mark.parametrize("method", ["point_to_point", "point_to_plane"])
def test_a_pushed_box_is_matched_to_itself_with_its_motion(method):
    before = _cluster(Box(0.75, 0.0, (0.16, 0.1, 0.06), yaw=0.2))
    after = _cluster(Box(0.80, 0.03, (0.16, 0.1, 0.06), yaw=0.3))
    result = register(before, after, method, max_distance_m=0.01)
    assert result.fitness > 0.9 and result.inlier_rmse_m < 0.004
    assert abs(result.yaw_rad - 0.1) < 0.03
    centre = np.array([0.75, 0.0, 0.75, 1.0])
    assert np.linalg.norm((result.transform @ centre)[:2] - (0.80, 0.03)) < 0.01


def test_a_different_object_fits_worse_than_the_same_one():
    box = _cluster(Box(0.75, 0.0, (0.16, 0.1, 0.06)))
    same = register(box, _cluster(Box(0.77, 0.0, (0.16, 0.1, 0.06))), max_distance_m=0.005)
    other = register(box, _cluster(Box(0.77, 0.0, (0.06, 0.06, 0.12))), max_distance_m=0.005)
    assert same.fitness > other.fitness + 0.3


def test_bad_input_is_refused_with_a_reason():
    points = np.random.default_rng(0).normal(size=(50, 3))
    with pytest.raises(ValueError, match="unknown ICP method"):
        register(points, points, "point_to_line")
    with pytest.raises(ValueError, match="non-empty"):
        register(np.zeros((0, 3)), points)
    with pytest.raises(ValueError, match="finite"):
        register(np.full((5, 3), np.nan), points)
