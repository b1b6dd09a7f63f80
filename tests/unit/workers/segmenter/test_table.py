"""The table's RANSAC: the dominant plane, the same one every time for a seed, found quickly when it dominates."""

from __future__ import annotations

import numpy as np

from workers.segmenter.table import TableConfig, TableMemory, find_table, ransac_plane


def _table_with_a_box(rng: np.random.Generator) -> np.ndarray:
    table = np.c_[rng.uniform(0.4, 1.2, 20000), rng.uniform(-0.5, 0.5, 20000), 0.72 + rng.normal(0, 0.003, 20000)]
    box = np.c_[rng.uniform(0.6, 0.7, 3000), rng.uniform(0.0, 0.1, 3000), rng.uniform(0.72, 0.9, 3000)]
    return np.vstack([table, box]).astype(np.float32)


def test_ransac_finds_the_dominant_plane_and_is_deterministic_for_a_seed():
    points = _table_with_a_box(np.random.default_rng(3))
    plane, inliers = ransac_plane(points, 0.015, 200, np.random.default_rng(7))
    again, inliers_again = ransac_plane(points, 0.015, 200, np.random.default_rng(7))
    assert np.array_equal(plane, again) and np.array_equal(inliers, inliers_again)
    normal = plane[:3] * np.sign(plane[2])
    assert np.degrees(np.arccos(normal[2])) < 0.5 and abs(-plane[3] * np.sign(plane[2]) - 0.72) < 0.002
    assert len(inliers) > 19000 and np.all(points[inliers, 2] < 0.72 + 0.016)


def test_find_table_gives_the_same_fit_for_the_same_cloud_and_seed():
    points = _table_with_a_box(np.random.default_rng(5))
    fits = [find_table(points, TableConfig(), seed=2) for _ in range(3)]
    assert all(f.status == "ok" for f in fits)
    assert len({(tuple(f.normal), f.offset_m, f.inliers) for f in fits}) == 1


def test_a_degenerate_sample_gives_no_plane_rather_than_a_wrong_one():
    line = np.c_[np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)].astype(np.float32)  # collinear: no plane
    plane, inliers = ransac_plane(line, 0.01, 50, np.random.default_rng(0))
    assert len(inliers) == 0


def test_a_known_table_is_kept_while_it_holds_and_searched_for_again_once_it_does_not():
    rng = np.random.default_rng(8)
    found = find_table(_table_with_a_box(rng), TableConfig(), seed=2)
    assert found.ok and not found.kept and found.fitted_inliers == found.inliers
    # the next frame: the same table, a third of it hidden by the arm
    occluded = _table_with_a_box(rng)
    occluded = occluded[(occluded[:, 1] > -0.2) | (occluded[:, 2] > 0.75)]
    kept = find_table(occluded, TableConfig(), seed=2, known=found)
    assert kept.kept and kept.planes_seen == 0 and 0.5 * found.inliers < kept.inliers < found.inliers
    assert np.array_equal(kept.normal, found.normal) and np.array_equal(kept.polygon, found.polygon)
    # the table 5 cm higher (another scene): the known one no longer holds, the new one is found
    raised = _table_with_a_box(rng) + np.float32([0.0, 0.0, 0.05])
    moved = find_table(raised, TableConfig(), seed=2, known=found)
    assert moved.ok and not moved.kept and abs(-moved.offset_m / moved.normal[2] - 0.77) < 0.002


def test_a_stream_keeps_its_table_for_the_kept_frames_and_forgets_it_after_a_reset_or_a_frame_without_one():
    rng = np.random.default_rng(9)
    cloud = _table_with_a_box(rng)
    tables = TableMemory(kept_frames=3)
    searched = []
    for stamp in range(8):
        table = find_table(cloud, TableConfig(), seed=2, known=tables.known(stamp))
        tables.remember(table)
        searched.append(not table.kept)
    assert searched == [True, False, False, False, True, False, False, False]  # searched, kept 3, searched again
    assert tables.known(2) is None  # sim time jumped back: a reset
    tables.remember(find_table(cloud, TableConfig(), seed=2))
    assert tables.known(3) is not None
    tables.remember(find_table(np.zeros((0, 3), np.float32), TableConfig()))  # a frame without depth
    assert tables.known(4) is None
    every_frame = TableMemory(kept_frames=0)
    for stamp in range(2):
        table = find_table(cloud, TableConfig(), seed=2, known=every_frame.known(stamp))
        every_frame.remember(table)
        assert not table.kept


def test_inside_the_outline_is_shapelys_answer_for_every_point_on_edges_and_corners_too():
    import shapely

    from workers.segmenter.table import TableFit

    rng = np.random.default_rng(4)
    angles = np.sort(rng.uniform(0, 2 * np.pi, 12))
    convex = np.column_stack([0.7 + 0.5 * np.cos(angles), 0.4 * np.sin(angles)])  # counter-clockwise
    corners = np.array([[0.2, -0.4], [1.2, -0.4], [1.2, 0.4], [0.2, 0.4]])
    notched = np.array([[0.2, -0.4], [1.2, -0.4], [0.7, 0.0], [1.2, 0.4], [0.2, 0.4]])  # not convex: shapely's
    star = np.array([(0.7 + 0.5 * np.cos(a), 0.4 * np.sin(a)) for a in np.arange(5) * 4 * np.pi / 5])  # twice round
    for polygon in (convex, convex[::-1], corners, corners[::-1], notched, star):
        points = rng.uniform([0.0, -0.6], [1.4, 0.6], (5000, 2)).astype(np.float32)
        on_edges = polygon + rng.uniform(0, 1, (len(polygon), 1)) * (np.roll(polygon, -1, axis=0) - polygon)
        exact = np.vstack([polygon, on_edges, [[0.2, 0.0], [0.7, 0.4], [1.2, 0.1]]])  # float64: on the lines
        for xy in (points, exact, exact.astype(np.float32)):
            expected = shapely.contains_xy(shapely.Polygon(polygon), xy[:, 0], xy[:, 1])
            assert np.array_equal(TableFit("ok", polygon=polygon).contains_xy(xy), expected)
        assert 0 < TableFit("ok", polygon=polygon).contains_xy(points).sum() < len(points)
