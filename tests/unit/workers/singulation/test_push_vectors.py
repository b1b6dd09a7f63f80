"""Push vectors of ch. 2.2.2 on the seam of two touching blocks: four pushes along the seam through each block's
centroid, ranked away from the table's edge and from other clusters, then by the evenness of the split."""

import math

import numpy as np
import pytest

from tests.unit.workers.singulation.test_hypotheses import _hypotheses
from tests.support.synthetic_depth import Box
from workers.singulation.hypotheses import Boundary
from workers.singulation.push_vectors import Region, centroid_push, push_vectors, rank

TABLE = Region(0.42, 1.17, -0.65, 0.65)
WORKSPACE = Region(0.45, 0.9, -0.4, 0.4)


@pytest.fixture(scope="module")
def seam():
    clusters, hypotheses = _hypotheses([Box(0.70, 0.0, (0.1, 0.1, 0.06), colour=(190, 150, 90)),
                                        Box(0.80, 0.0, (0.1, 0.1, 0.06), colour=(90, 120, 190))])
    boundary = max(hypotheses[0], key=lambda b: b.ratio)
    return clusters[0].points, boundary


def test_four_pushes_along_the_seam_start_on_each_blocks_outline(seam):
    points, boundary = seam
    pushes = push_vectors(0, points, [boundary], [], TABLE, WORKSPACE)
    assert len(pushes) == 4 and {p.side for p in pushes} == {"A", "B"}
    for push in pushes:
        assert abs(abs(math.sin(push.heading_rad)) - 1) < 0.05  # along the seam (y)
        assert abs(push.start_xy[1]) == pytest.approx(0.05, abs=0.012)  # entering the block's outline from behind
        assert np.sign(push.start_xy[1]) == -np.sign(math.sin(push.heading_rad))
        assert 0.07 <= push.length_m <= 0.30
    assert {round(p.start_xy[0], 1) for p in pushes} == {0.7, 0.8}  # through each block's centroid


def test_the_ranking_avoids_the_table_edge_and_other_clusters_before_evenness(seam):
    points, boundary = seam
    # a cluster 3 cm past block A's +y side: a push of A toward +y (0.12 m from its far side) runs into it
    neighbour = np.column_stack([np.full(20, 0.70), np.linspace(0.08, 0.16, 20)])
    pushes = rank(push_vectors(0, points, [boundary], [neighbour], TABLE, WORKSPACE))
    blocked = [p for p in pushes if p.collides]
    assert blocked and all(abs(p.start_xy[0] - 0.70) < 0.02 and math.sin(p.heading_rad) > 0 for p in blocked)
    assert not pushes[0].collides and pushes[-1].collides
    narrow = Region(0.42, 1.17, -0.07, 0.65)  # the table's edge 2 cm past the blocks on -y: a 12 cm push ends off it
    ranked = rank(push_vectors(0, points, [boundary], [], narrow, WORKSPACE))
    assert not ranked[0].off_table and any(p.off_table for p in ranked)
    assert all(math.sin(p.heading_rad) < 0 for p in ranked if p.off_table)


def _grid(x0, x1, y0, y1, step=0.005):
    xs, ys = np.meshgrid(np.arange(x0, x1 + 1e-9, step), np.arange(y0, y1 + 1e-9, step))
    return np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.77)])


def test_the_hand_comes_down_behind_all_of_the_part_and_not_on_the_rest_of_the_cluster():
    # A turned block: where the line through its centre enters it lies inside its extent along the push.
    angle = math.radians(30)
    block = _grid(-0.05, 0.05, -0.025, 0.025)[:, :2] @ np.array([[math.cos(angle), math.sin(angle)],
                                                                 [-math.sin(angle), math.cos(angle)]])
    block = np.column_stack([block + [0.70, 0.0], np.full(len(block), 0.77)])
    push = centroid_push(0, block, 0.0, [], TABLE, WORKSPACE)
    assert np.min((block[:, :2] - push.start_xy) @ [1.0, 0.0]) >= -1e-9  # nothing of it behind the start
    # Part B behind part A along the boundary's line: the hand pushing A toward +x would land on B.
    points = np.vstack([_grid(0.70, 0.80, -0.05, 0.05), _grid(0.66, 0.695, -0.05, 0.05)])
    boundary = Boundary(edge=0, point=np.array([0.70, 0.0, 0.77]), direction=np.array([1.0, 0.0]), angle_rad=0.0,
                        side_a=points[:, 0] >= 0.70, ratio=0.4, inliers=20)
    pushes = {(p.side, round(math.cos(p.heading_rad))): p
              for p in push_vectors(0, points, [boundary], [], TABLE, WORKSPACE)}
    assert pushes[("A", 1)].starts_in_collision and pushes[("B", -1)].starts_in_collision  # onto the other part
    assert not pushes[("A", -1)].starts_in_collision and not pushes[("B", 1)].starts_in_collision
    assert pushes[("A", 1)].start_xy[0] == pytest.approx(0.70) and pushes[("B", 1)].start_xy[0] == pytest.approx(0.66)


def test_reach_ranks_before_collision_an_out_of_reach_push_can_only_fail():
    from workers.singulation.push_vectors import PushVector

    def push(**flags):
        return PushVector(0, 0, "A", np.array([0.6, 0.0]), 0.0, 0.1, 0.5, **flags)

    ranked = rank([push(leaves_workspace=True), push(collides=True), push(starts_outside=True), push(off_table=True),
                   push(starts_in_collision=True), push()])
    assert [next((k for k in ("off_table", "leaves_workspace", "starts_outside", "collides", "starts_in_collision")
                  if getattr(p, k)), "clear") for p in ranked] == [
        "clear", "starts_in_collision", "collides", "starts_outside", "leaves_workspace", "off_table"]
    assert ranked[0].avoided() == [] and push(collides=True, off_table=True).avoided() == ["off_table", "collides"]


def test_a_push_is_cut_short_where_the_objects_far_side_leaves_the_pulls_reach_while_the_least_push_remains():
    block = _grid(0.48, 0.58, -0.025, 0.025)
    reach = Region(0.45, 0.75, -0.4, 0.4)  # far sides must end by 0.70 m, where a pull's hand can still come down
    push = centroid_push(0, block, 0.0, [], TABLE, reach)  # 0.12 m: its far side ends at 0.70
    assert push.length_m == pytest.approx(0.12, abs=0.006) and not push.leaves_workspace
    near_edge = centroid_push(0, block + [0.03, 0.0, 0.0], 0.0, [], TABLE, reach)
    assert near_edge.length_m == pytest.approx(0.70 - 0.61, abs=0.006) and not near_edge.leaves_workspace
    at_edge = centroid_push(0, block + [0.06, 0.0, 0.0], 0.0, [], TABLE, reach)
    assert at_edge.length_m == pytest.approx(0.12, abs=0.006) and at_edge.leaves_workspace  # 6 cm left: too short
    beyond = block + [0.14, 0.0, 0.0]  # its far side at 0.72 m already
    assert not centroid_push(0, beyond, math.pi, [], TABLE, reach).leaves_workspace  # brought back
    aside = centroid_push(0, beyond, math.pi / 2, [], TABLE, reach)  # no further out: not held
    assert not aside.leaves_workspace and aside.length_m == pytest.approx(0.07, abs=0.006)  # 0.05 + 0.02, clamped
    assert centroid_push(0, beyond, 0.3, [], TABLE, reach).leaves_workspace  # further out


def _pushes_by_side_and_way(part, rest, boundary_point, reach):
    points = np.vstack([part, rest])
    side_a = np.hstack([np.ones(len(part), bool), np.zeros(len(rest), bool)])
    boundary = Boundary(edge=0, point=np.array(boundary_point), direction=np.array([1.0, 0.0]), angle_rad=0.0,
                        side_a=side_a, ratio=1.0, inliers=20)
    return {(p.side, round(math.cos(p.heading_rad))): p
            for p in push_vectors(0, points, [boundary], [], TABLE, reach)}


def test_the_rest_of_the_cluster_before_the_pushed_part_in_its_lane_is_carried_and_must_stay_in_reach():
    reach = Region(0.45, 0.75, -0.4, 0.4)  # far sides must end by 0.70 m
    part, rest = _grid(0.55, 0.61, -0.03, 0.03), _grid(0.615, 0.675, -0.03, 0.03)
    # A wrong hypothesis: the boundary runs along x, and B lies before A in its lane; A's 8 cm push toward +x
    # would end its own far side at 0.69 m, but carries B's to 0.755 m.
    wrong = _pushes_by_side_and_way(part, rest, [0.6125, 0.0, 0.77], reach)
    assert wrong[("A", 1)].leaves_workspace and not wrong[("A", -1)].leaves_workspace
    # B beside A's lane instead: A pushed toward +x carries nothing else, and stays in reach.
    beside = _pushes_by_side_and_way(part, rest + [-0.065, 0.065, 0.0], [0.58, 0.0325, 0.77], reach)
    assert not beside[("A", 1)].leaves_workspace and beside[("A", 1)].length_m == pytest.approx(0.08, abs=0.006)


def test_a_push_that_carries_the_object_into_a_cluster_before_it_collides_though_the_hand_passes_clear():
    block = _grid(0.50, 0.60, -0.05, 0.05)
    ahead = _grid(0.64, 0.70, 0.036, 0.05)[:, :2]  # 4 cm before the block's front, 3.6 cm beside the hand's line
    push = centroid_push(0, block, 0.0, [ahead], TABLE, WORKSPACE)
    assert push.collides
    assert not centroid_push(0, block, 0.0, [ahead + [0.0, 0.05]], TABLE, WORKSPACE).collides  # beside its sweep
    assert not centroid_push(0, block, math.pi / 2, [ahead + [0.15, 0.0]], TABLE, WORKSPACE).collides  # behind it


def test_another_cluster_before_the_pushed_part_is_carried_and_must_not_be_dragged_off_the_near_edge():
    reach = Region(0.45, 0.75, -0.4, 0.4)
    block = _grid(0.54, 0.60, -0.03, 0.03)
    toward_robot = math.pi  # a pull, 0.08 m: the block's near side ends at 0.46 m, inside
    alone = centroid_push(0, block, toward_robot, [], TABLE, reach)
    assert not alone.leaves_workspace and alone.length_m == pytest.approx(0.08, abs=0.006)
    other = _grid(0.47, 0.53, -0.02, 0.02)[:, :2]  # another cluster 1 cm before it: dragged to 0.39 m
    dragged = centroid_push(0, block, toward_robot, [other], TABLE, reach)
    assert dragged.collides and dragged.leaves_workspace
    # both 5 cm further out: the other's near side at 0.52 m, 7 cm from the edge of reach: cut short to 7 cm
    room = centroid_push(0, block + [0.05, 0.0, 0.0], toward_robot, [other + [0.05, 0.0]], TABLE, reach)
    assert room.collides and not room.leaves_workspace and room.length_m == pytest.approx(0.07, abs=0.006)
    far = other - [0.20, 0.0]  # beyond the push's reach: not carried
    assert not centroid_push(0, block, toward_robot, [far], TABLE, reach).leaves_workspace


def test_another_cluster_with_a_point_in_the_lane_is_carried_whole_and_must_stay_on_the_table_and_in_reach():
    block = _grid(0.55, 0.61, -0.03, 0.03)
    disc = _grid(0.44, 0.56, 0.04, 0.16)[:, :2]
    disc = disc[np.linalg.norm(disc - [0.50, 0.10], axis=1) <= 0.06]  # x >= 0.55 (the lane) only for y 0.07-0.13
    reach, table = Region(0.45, 0.90, -0.4, 0.27), Region(0.42, 1.17, -0.65, 0.22)
    along_y = math.pi / 2  # 8 cm: the disc's part in the lane would end by y = 0.213, the disc itself at 0.24
    in_lane = disc[disc[:, 0] >= 0.55]
    assert not centroid_push(0, block, along_y, [in_lane], table, reach).off_table  # its part alone stays on
    push = centroid_push(0, block, along_y, [disc], table, reach)
    assert push.off_table and push.length_m == pytest.approx(0.08, abs=0.006)
    assert not centroid_push(0, block, along_y, [disc], Region(0.42, 1.17, -0.65, 0.65), reach).off_table
    assert centroid_push(0, block, along_y, [disc], TABLE, Region(0.40, 0.90, -0.4, 0.22)).leaves_workspace
    assert not centroid_push(0, block, along_y, [disc + [-0.05, 0.0]], table, reach).off_table  # beside the lane
