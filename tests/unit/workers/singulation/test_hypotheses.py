"""Boundary hypotheses from synthetic colour and depth images (ch. 2.2.1): a block with a painted line yields the
line, two blocks pressed together yield their seam, a plain block yields none."""

import math

import cv2
import numpy as np
import pytest

from tests.support.synthetic_depth import Box, SyntheticCamera
from workers.segmenter.segmentation import segment
from workers.singulation.edges import edge_components, edge_image
from workers.singulation.hypotheses import (boundary_histogram, boundary_hypotheses, fit_line_ransac,
                                            half_turn_angle, orientation_bin)


def _hypotheses(boxes):
    camera = SyntheticCamera(boxes=boxes)
    depth, colour = camera.render()
    clusters = segment(depth, camera.intrinsics, camera.pose).clusters
    edges = edge_components(edge_image(colour, depth))
    return clusters, [boundary_hypotheses(c.points, c.pixels, depth.shape, edges) for c in clusters]


def test_a_plain_block_yields_no_boundary():
    clusters, hypotheses = _hypotheses([Box(0.75, 0.0, (0.2, 0.1, 0.06))])
    assert len(clusters) == 1 and hypotheses == [[]]  # its outline lies against free space


def test_a_painted_line_across_a_block_is_a_boundary_hypothesis():
    clusters, hypotheses = _hypotheses([Box(0.75, 0.0, (0.2, 0.1, 0.06), stripe=(0.03, 0.008))])
    assert len(clusters) == 1 and len(hypotheses[0]) >= 1
    boundary = max(hypotheses[0], key=lambda b: b.inliers)
    assert abs(abs(boundary.direction[1]) - 1) < 0.05  # across the block (its length is along x)
    assert boundary.point[0] == pytest.approx(0.78, abs=0.01)  # where the line is painted
    sides = clusters[0].points[boundary.side_a][:, 0], clusters[0].points[~boundary.side_a][:, 0]
    assert {bool(np.all(s > 0.77)) or bool(np.all(s < 0.79)) for s in sides} == {True}
    assert 0.3 < boundary.ratio < 1.0  # 8 of 20 cm on one side
    histogram = boundary_histogram([boundary], 4)  # across the block: an angle near +-pi/2, the last bin
    assert histogram.tolist() in ([0, 0, 0, 1], [1, 0, 0, 0])


def test_two_blocks_pressed_together_yield_their_seam():
    boxes = [Box(0.70, 0.0, (0.1, 0.1, 0.06), colour=(190, 150, 90)),
             Box(0.80, 0.0, (0.1, 0.1, 0.06), colour=(90, 120, 190))]
    clusters, hypotheses = _hypotheses(boxes)
    assert len(clusters) == 1  # touching: one cluster
    seam = max(hypotheses[0], key=lambda b: b.ratio)
    assert abs(abs(seam.direction[1]) - 1) < 0.05 and seam.point[0] == pytest.approx(0.75, abs=0.01)
    assert seam.ratio > 0.5  # two blocks alike, the nearer one seen also by its front face


def test_two_blocks_alike_in_brightness_but_not_in_hue_yield_their_seam():
    """The library's plain and low-texture blocks, brown and grey: 19 grey levels apart, 69 in blue. Flush together
    their seam is a colour edge of the image, not of its grey version."""
    brown, grey = (204, 166, 115), (191, 191, 184)
    boxes = [Box(0.70, 0.0, (0.1, 0.1, 0.06), colour=brown), Box(0.80, 0.0, (0.1, 0.1, 0.06), colour=grey)]
    clusters, hypotheses = _hypotheses(boxes)
    assert len(clusters) == 1 and hypotheses[0]
    seam = max(hypotheses[0], key=lambda b: b.ratio)
    assert abs(abs(seam.direction[1]) - 1) < 0.05 and seam.point[0] == pytest.approx(0.75, abs=0.01)
    depth, colour = SyntheticCamera(boxes=boxes).render()
    in_grey = edge_image(cv2.cvtColor(colour, cv2.COLOR_RGB2GRAY), depth)
    assert in_grey.sum() < edge_image(colour, depth).sum()  # the grey image loses the seam's pixels


def test_ransac_finds_the_line_among_outliers_and_angles_fold_into_a_half_turn():
    rng = np.random.default_rng(0)
    line = np.column_stack([np.linspace(0, 0.2, 40), 0.5 * np.linspace(0, 0.2, 40), np.full(40, 0.75)])
    noise = rng.uniform(-0.1, 0.3, (15, 3))
    point, direction, inliers = fit_line_ransac(np.vstack([line, noise]), 0.005, 200, rng)
    assert inliers[:40].all() and abs(abs(direction @ np.array([2, 1, 0]) / math.sqrt(5)) - 1) < 1e-6
    assert half_turn_angle(math.pi) == pytest.approx(0.0) and half_turn_angle(-math.pi / 2) == pytest.approx(math.pi / 2)
    assert [orientation_bin(a, 4) for a in (-1.5, -0.5, 0.2, 1.5)] == [0, 1, 2, 3]


def test_ransac_inliers_are_the_points_within_the_threshold_wherever_the_cloud_lies():
    rng = np.random.default_rng(3)
    along = np.linspace(0, 0.2, 41)
    line = np.column_stack([along, np.zeros(41), np.zeros(41)])
    # beside the line: 4.9 mm (inliers) and 5.1 mm (outliers) off it, either side
    beside = np.array([[0.05, 0.0049, 0], [0.1, -0.0049, 0], [0.07, 0, 0.0051], [0.15, -0.0051, 0]])
    cloud = np.vstack([line, beside])
    for offset in ([0, 0, 0], [0.7, -0.3, 0.75], [1e5, 1e5, 1e5]):  # the robot frame, and far enough to need care
        _, direction, inliers = fit_line_ransac(cloud + offset, 0.005, 200, np.random.default_rng(rng.integers(99)))
        assert inliers.tolist() == [True] * 41 + [True, True, False, False], offset
        assert abs(direction[0]) == pytest.approx(1.0, abs=1e-5)  # refitted to the inliers, the 4.9 mm ones too


def test_edge_components_are_each_blobs_pixels_largest_first_and_small_ones_dropped():
    edges = np.zeros((40, 60), dtype=bool)
    edges[5, 10:40] = True  # 30 pixels
    edges[20:35, 50] = True  # 15 pixels
    edges[30, 5:10] = True  # 5 pixels: noise
    components = edge_components(edges)
    assert [len(c) for c in components] == [30, 15]
    assert components[0].tolist() == [[column, 5] for column in range(10, 40)]  # (column, row), row-major
    assert components[1].tolist() == [[50, row] for row in range(20, 35)]
    assert edge_components(np.zeros((40, 60), dtype=bool)) == []
