"""The segmentation pipeline on analytic depth images: the table, clusters, robot points, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from tests.support.synthetic_depth import Box, Rect, SyntheticCamera
from workers.segmenter.footprint import concave_boundaries, concave_boundary, min_area_rectangle, polygon_area
from workers.segmenter.segmentation import segment

TABLE = 0.72
PLACES = [(0.6, -0.3), (0.6, 0.0), (0.6, 0.3), (0.85, -0.3), (0.85, 0.0), (0.85, 0.3)]


def _run(camera: SyntheticCamera, mask=None):
    return segment(camera.depth(), camera.intrinsics, camera.pose, mask)


@pytest.mark.parametrize("count", range(7))
def test_the_plane_is_found_and_separated_objects_are_separate_clusters(count):
    boxes = [Box(x, y, (0.1, 0.07, 0.05 + 0.01 * i), yaw=0.4 * i) for i, (x, y) in enumerate(PLACES[:count])]
    result = _run(SyntheticCamera(boxes=boxes))
    assert result.status == "ok"
    assert abs(-result.table.offset_m - TABLE) < 0.002 and result.table.tilt_rad < np.radians(0.5)
    assert len(result.clusters) == count
    for box in boxes:  # each box is one cluster whose rectangle centre is the box's
        nearest = min(result.clusters, key=lambda c: np.hypot(c.rectangle.centre[0] - box.x, c.rectangle.centre[1] - box.y))
        assert np.hypot(nearest.rectangle.centre[0] - box.x, nearest.rectangle.centre[1] - box.y) < 0.005
        assert abs(nearest.height_m - box.size[2]) < 0.006


def test_touching_objects_form_one_cluster_and_a_gap_splits_them():
    touching = _run(SyntheticCamera(boxes=[Box(0.7, 0.0, (0.1, 0.1, 0.06)), Box(0.8, 0.0, (0.1, 0.1, 0.06))]))
    assert len(touching.clusters) == 1
    apart = _run(SyntheticCamera(boxes=[Box(0.7, 0.0, (0.1, 0.1, 0.06)), Box(0.84, 0.0, (0.1, 0.1, 0.06))]))
    assert len(apart.clusters) == 2


def test_an_l_shaped_pair_has_a_concave_footprint_and_a_counter_clockwise_boundary():
    result = _run(SyntheticCamera(boxes=[Box(0.75, 0.0, (0.2, 0.06, 0.05)), Box(0.68, 0.08, (0.06, 0.1, 0.05))]))
    (cluster,) = result.clusters
    rectangle = cluster.rectangle
    assert polygon_area(cluster.boundary) < 0.8 * rectangle.length_m * rectangle.width_m  # the notch is kept
    x, y = cluster.boundary[:, 0], cluster.boundary[:, 1]
    assert np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) > 0  # counter-clockwise


def test_footprint_helpers_on_known_shapes():
    square = np.array([(x, y) for x in np.linspace(0, 0.1, 21) for y in np.linspace(0, 0.05, 11)])
    rect = min_area_rectangle(square)
    assert np.allclose(rect.centre, (0.05, 0.025), atol=1e-4)
    assert abs(rect.length_m - 0.1) < 1e-3 and abs(rect.width_m - 0.05) < 1e-3 and abs(rect.angle_rad) < 1e-3
    assert abs(polygon_area(concave_boundary(square)) - 0.005) < 2e-4
    assert len(concave_boundary(square[:2])) == 2  # too few points: returned as they are


def test_points_in_two_blobs_give_both_outlines_largest_first():
    """Points 3 cm apart (more than the closing bridges) are two blobs: both outlines, the larger first, and the
    footprint's boundary is the larger's."""
    grid = lambda x0, x1, y0, y1: np.array([(x, y) for x in np.arange(x0, x1 + 1e-9, 0.004)  # noqa: E731
                                            for y in np.arange(y0, y1 + 1e-9, 0.004)])
    points = np.vstack([grid(0.0, 0.04, 0.0, 0.04), grid(0.07, 0.17, 0.0, 0.04)])
    outlines = concave_boundaries(points)
    assert len(outlines) == 2
    assert polygon_area(outlines[0]) == pytest.approx(0.10 * 0.04, rel=0.2)
    assert polygon_area(outlines[1]) == pytest.approx(0.04 * 0.04, rel=0.25)
    assert outlines[0].min(axis=0)[0] > 0.05 and outlines[1].max(axis=0)[0] < 0.05
    assert np.array_equal(concave_boundary(points), outlines[0])


def test_arm_points_never_form_a_cluster_even_where_the_mask_misses_their_rim():
    arm = Box(0.7, -0.1, (0.3, 0.08, 0.08), yaw=0.5, base_z=TABLE + 0.12)  # a forearm over the table
    camera = SyntheticCamera(boxes=[arm, Box(0.9, 0.2, (0.1, 0.1, 0.06))])
    exact_mask = np.isfinite(SyntheticCamera(rects=[], boxes=[arm]).depth())
    for mask in (exact_mask, _erode(exact_mask, 2)):
        result = _run(camera, mask)
        assert len(result.clusters) == 1
        assert np.hypot(*(np.array(result.clusters[0].rectangle.centre) - (0.9, 0.2))) < 0.01
    unmasked = _run(camera)
    assert len(unmasked.clusters) == 2  # without the mask the arm is an object: the mask does the work


def test_a_sliver_next_to_the_arm_is_kept_as_an_occluded_object_and_the_same_sliver_alone_is_noise():
    sliver = Box(0.7, 0.0, (0.015, 0.02, 0.025))  # 24 fine voxels: under min_cluster_points (30)
    arm = Box(0.7, -0.045, (0.3, 0.06, 0.06), base_z=TABLE + 0.04)  # a hand just beside it
    mask = np.isfinite(SyntheticCamera(rects=[], boxes=[arm]).depth())
    beside = _run(SyntheticCamera(boxes=[arm, sliver]), mask)
    (cluster,) = beside.clusters
    assert 10 <= len(cluster.points) < 30 and 0 < cluster.robot_adjacent_fraction < 0.8
    assert np.hypot(cluster.centroid[0] - 0.7, cluster.centroid[1]) < 0.01
    assert _run(SyntheticCamera(boxes=[sliver])).clusters == []  # away from the arm: a speckle


def _erode(mask: np.ndarray, pixels: int) -> np.ndarray:
    import cv2

    return cv2.erode(mask.astype(np.uint8), np.ones((2 * pixels + 1,) * 2, np.uint8)).astype(bool)



def test_points_beside_a_robot_in_front_lie_on_an_occlusion_edge_and_beside_a_robot_behind_do_not():
    """Where the hand above hides part of a box, the box's points next to it are flagged: the box may go on under
    the hand. A robot part beyond the box, farther from the camera, borders it in the image too, but the box's edge
    there is its own."""
    box = Box(0.70, 0.0, (0.20, 0.10, 0.05))
    over = Box(0.78, 0.0, (0.10, 0.16, 0.04), base_z=0.72 + 0.09)  # the hand, above the far half
    beyond = Box(0.90, 0.0, (0.12, 0.16, 0.15))  # a robot part past the box, on the table
    for robot, in_front in ((over, True), (beyond, False)):
        mask = np.isfinite(SyntheticCamera(rects=[], boxes=[robot]).depth())
        (cluster,) = _run(SyntheticCamera(boxes=[box, robot]), mask).clusters
        assert cluster.robot_adjacent_fraction > 0
        flagged = cluster.points[cluster.occlusion_edge]
        if in_front:
            assert len(flagged) > 5 and np.all(flagged[:, 0] > cluster.points[:, 0].max() - 0.01)  # at the cut
        else:
            assert len(flagged) == 0
    (alone,) = _run(SyntheticCamera(boxes=[box])).clusters
    assert alone.occlusion_edge is None  # no robot in view: not known

def test_points_below_the_table_and_beyond_its_edges_are_removed():
    floor = Rect(0.0, -1.0, 3.0, -2.0, 2.0)
    fallen = Box(1.3, 0.0, (0.1, 0.1, 0.1), base_z=0.0)  # an object that fell off the far edge, on the floor
    result = _run(SyntheticCamera(rects=[Rect(TABLE, 0.42, 1.17, -0.65, 0.65), floor], boxes=[fallen]))
    assert result.status == "ok" and abs(-result.table.offset_m - TABLE) < 0.002
    assert result.clusters == []


def test_several_planes_in_view_the_table_is_the_raised_horizontal_one_with_most_support():
    floor = Rect(0.0, -1.0, 3.0, -2.0, 2.0)
    small_table = Rect(TABLE, 0.42, 0.62, -0.3, 0.3)  # the floor has more support than this table
    wall = Box(1.3, 0.0, (0.05, 3.0, 2.0), base_z=0.0)
    result = _run(SyntheticCamera(pitch_rad=0.7, rects=[small_table, floor], boxes=[wall, Box(0.5, 0.0, (0.06, 0.06, 0.05))]))
    assert result.table.planes_seen >= 2 and abs(-result.table.offset_m - TABLE) < 0.002
    assert len(result.clusters) == 1


@pytest.mark.parametrize("depth, status", [
    (np.full((480, 640), np.nan, np.float32), "no_depth"),
    (np.zeros((480, 640), np.float32), "no_depth"),
    (np.full((480, 640), np.inf, np.float32), "no_depth"),
])
def test_empty_depth_gives_a_status_and_no_clusters(depth, status):
    camera = SyntheticCamera()
    result = segment(depth, camera.intrinsics, camera.pose)
    assert result.status == status and result.clusters == [] and result.reason


def test_no_table_in_view_gives_a_status():
    looking_up = SyntheticCamera(pitch_rad=-0.3, boxes=[Box(1.5, 0.0, (0.1, 2.0, 2.0), base_z=0.0)])  # a wall
    result = _run(looking_up)
    assert result.status == "no_table" and "horizontal" in result.reason and result.clusters == []


def test_a_depth_image_of_the_wrong_shape_is_refused_with_a_reason():
    camera = SyntheticCamera()
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        segment(np.zeros((480, 640, 3), np.float32), camera.intrinsics, camera.pose)


@pytest.mark.parametrize("stride", [1, 2])
def test_pixels_under_the_grown_mask_are_left_out_as_selecting_the_cloud_afterwards_leaves_them_out(stride):
    """`backproject` with ``exclude`` gives the rows the full back-projection would give where exclude is False, in
    the same order, and exactly the same numbers."""
    from workers.segmenter.cloud import backproject

    camera = SyntheticCamera(boxes=[Box(0.7, 0.0, (0.1, 0.1, 0.06))])
    depth = camera.depth()
    depth[::7, ::5] = np.nan
    exclude = np.zeros(depth.shape, dtype=bool)
    exclude[100:300, 200:420] = True
    points, pixels = backproject(depth, camera.intrinsics, stride)
    kept = ~exclude[pixels[:, 1], pixels[:, 0]]
    left_points, left_pixels = backproject(depth, camera.intrinsics, stride, exclude=exclude)
    assert 0 < len(left_points) < len(points)
    assert np.array_equal(left_points, points[kept]) and np.array_equal(left_pixels, pixels[kept])


def test_depth_all_under_the_robot_says_so_and_a_frame_without_depth_says_that():
    """A frame whose every depth pixel lies under the robot's mask has no point left for a table; a frame with no
    depth at all has no valid pixel: two reasons, whatever the mask."""
    camera = SyntheticCamera()
    everywhere = np.ones((480, 640), dtype=bool)
    hidden = segment(camera.depth(), camera.intrinsics, camera.pose, everywhere)
    assert hidden.status == "no_depth" and hidden.clusters == [] and hidden.reason.startswith("0 valid depth points")
    for mask in (None, everywhere):
        empty = segment(np.full((480, 640), np.nan, np.float32), camera.intrinsics, camera.pose, mask)
        assert empty.status == "no_depth" and empty.reason == "the depth image has no valid pixel"
