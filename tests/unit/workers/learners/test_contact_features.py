"""The shape features of ch. 4.1.2 on synthetic outlines: a square and an L."""

import math

import numpy as np
import pytest

from workers.learners.contact.synthetic import box_outline
from workers.geometry import resample_closed_polyline
from workers.learners.contact.features import (FeatureError, FeatureParams, area_centroid, contact_features,
                                               contact_frame, local_histogram, outline)

PARAMS = FeatureParams()
SQUARE = np.array([[0.0, 0.0], [0.16, 0.0], [0.16, 0.16], [0.0, 0.16]])
L_SHAPE = np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.06], [0.06, 0.06], [0.06, 0.2], [0.0, 0.2]])


def _rotated(points, angle, about=(0.0, 0.0)):
    rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    return (np.asarray(points) - about) @ rotation.T + about


def test_96_numbers_each_histogram_binarised_and_normalised():
    features = contact_features(SQUARE, [[0.05, 0.0], [0.16, 0.03]])
    assert features.shape == (2, 96)
    local, global_ = features[:, :36], features[:, 36:]
    for part in (local, global_):
        assert np.allclose(part.sum(axis=1), 1.0)
        for row in part:  # binarised then normalised: every non-empty cell holds the same value
            values = np.unique(row[row > 0])
            assert len(values) == 1 and values[0] == pytest.approx(1 / np.count_nonzero(row))


def test_the_features_follow_the_object_not_the_robot_frame():
    """Turning and moving the object with its contact leaves the features as they were: the frame is the push's."""
    contact = np.array([0.0537, 0.0])
    moved = _rotated(SQUARE, 0.7) + [0.4, -0.2]
    moved_contact = _rotated([contact], 0.7)[0] + [0.4, -0.2]
    assert np.allclose(contact_features(SQUARE, [contact]), contact_features(moved, [moved_contact]))


def test_the_local_histogram_turns_with_the_push_frame():
    """Against the middle of a side the side lies across the push (local y) at x = 0; rotating the frame a quarter
    turn makes it lie along local x, so the occupied cells move from a row to a column."""
    points = outline(SQUARE)
    contact = np.array([0.08, 0.0])
    frame = contact_frame(contact, area_centroid(SQUARE))
    across = local_histogram(points, contact, frame).reshape(6, 6)
    turned = np.array([frame[1], -frame[0]])  # x axis along the side
    along = local_histogram(points, contact, turned).reshape(6, 6)
    # the side is the line local x = 0: in the frame facing the push it fills the cells of one x row (index 3:
    # x in [0, 1/6 of the square)), in the turned frame one y column
    assert np.count_nonzero(across[3]) == 6 and np.count_nonzero(across) == 6
    assert np.count_nonzero(along[:, 3]) == 6 and np.count_nonzero(along) == 6
    assert not np.allclose(across, along)


def test_a_square_and_an_l_differ_where_their_shapes_do():
    # at the L's inner corner the outline bends within the local square (two arms, a V across rows and columns);
    # on a square's side it is one straight line (one row)
    inner = contact_features(L_SHAPE, [[0.06, 0.06]])[0, :36].reshape(6, 6) > 0
    side = contact_features(SQUARE, [[0.16, 0.08]])[0, :36].reshape(6, 6) > 0
    assert side.any(axis=1).sum() == 1 and side.sum() == 6
    assert inner.any(axis=1).sum() > 1 and inner.any(axis=0).sum() > 1
    # pushed at the same point of their common bottom edge, the two differ in their global shape
    square, l_shape = contact_features(SQUARE, [[0.03, 0.0]]), contact_features(L_SHAPE, [[0.03, 0.0]])
    assert not np.allclose(square[0, 36:], l_shape[0, 36:])


def test_the_local_band_walks_the_outline_only_near_the_contact():
    """Walking along the outline from a push at the middle of a long thin box's long side, the walk leaves the 5 cm
    band before it turns the box's end: the opposite side, 4 cm ahead and inside the local square, is not seen
    (Fig. 31 selects the points along the boundary near the contact, not every point near it)."""
    long_box = box_outline(centre=(0.0, 0.0), length=0.3, width=0.04, spacing=0.005)
    features = contact_features(long_box, [[0.0, -0.02]], centre=(0.0, 0.0))
    cells = features[0, :36].reshape(6, 6)
    assert np.count_nonzero(cells[3]) == 6 and np.count_nonzero(cells) == 6  # the near side only, at local x = 0


def test_bad_outlines_and_contacts_are_refused():
    with pytest.raises(FeatureError, match="at least 3"):
        contact_features(SQUARE[:2], [[0.0, 0.0]])
    with pytest.raises(FeatureError):
        contact_features(np.array([[0.0, 0.0], [np.nan, 0.0], [0.1, 0.1]]), [[0.0, 0.0]])
    with pytest.raises(FeatureError, match="centre"):
        contact_features(SQUARE, [[0.08, 0.08]])


def test_resampling_is_even_along_the_outline():
    points = resample_closed_polyline(SQUARE, 0.01)
    steps = np.linalg.norm(np.diff(np.vstack([points, points[:1]]), axis=0), axis=1)
    assert len(points) == 64 and np.allclose(steps, 0.01)


def test_the_counted_band_walk_selects_what_stepping_the_outline_selects():
    from workers.learners.contact.features import _band_walk

    def stepped(local, half_width):
        m, n = local.shape[:2]
        selected = np.zeros((m, n), dtype=bool)
        for row in range(m):
            start = int(np.argmin(np.hypot(local[row, :, 0], local[row, :, 1])))
            selected[row, start] = True
            for direction in (1, -1):
                for step in range(1, n):
                    index = (start + direction * step) % n
                    if abs(local[row, index, 1]) > half_width:
                        break
                    selected[row, index] = True
        return selected

    rng = np.random.default_rng(5)
    for _ in range(200):
        local = rng.normal(0.0, 0.03, (int(rng.integers(1, 12)), int(rng.integers(3, 40)), 2))
        half_width = float(rng.uniform(0.002, 0.06))
        assert np.array_equal(_band_walk(local[..., 0], local[..., 1], half_width), stepped(local, half_width))


def test_the_global_histogram_puts_each_outline_point_in_its_log_polar_cell():
    """Against a point-by-point shape context: angle from the contact-to-centre direction, log-spaced radius (the
    local coordinates rounded as the features round them, so a point on the contact's own side has angle 90 or 270
    degrees exactly)."""
    import bisect

    from workers.learners.contact.features import ROUND_DIGITS, global_histogram

    edges = list(np.geomspace(PARAMS.global_min_radius_m, PARAMS.global_max_radius_m, PARAMS.global_radius_bins + 1))
    rng = np.random.default_rng(8)
    for shape in (SQUARE, L_SHAPE, _rotated(L_SHAPE, 0.7) * 2.2):
        points = outline(shape, PARAMS)
        centre = area_centroid(shape)
        for contact in points[rng.choice(len(points), 6, replace=False)]:
            frame = contact_frame(contact, centre)
            counts = np.zeros(PARAMS.global_angle_bins * PARAMS.global_radius_bins)
            for point in points:
                x, y = np.round(frame @ (point - contact), ROUND_DIGITS) + 0.0
                radius = math.hypot(x, y)
                if not 0 < radius < PARAMS.global_max_radius_m:
                    continue
                angle = math.atan2(y, x) % (2 * math.pi)
                ring = min(max(bisect.bisect_right(edges, radius) - 1, 0), PARAMS.global_radius_bins - 1)
                sector = min(int(angle / (2 * math.pi) * PARAMS.global_angle_bins), PARAMS.global_angle_bins - 1)
                counts[sector * PARAMS.global_radius_bins + ring] += 1
            expected = (counts > 0) / np.count_nonzero(counts)
            assert np.allclose(global_histogram(points, contact, frame, PARAMS), expected)
