"""Push vectors of ch. 2.2.2 on the seam of two touching blocks: four pushes along the seam through each block's
centroid, ranked away from the table's edge and from other clusters, then by the evenness of the split."""

import math

import numpy as np
import pytest

from tests.unit.workers.singulation.test_hypotheses import _hypotheses
from tests.support.synthetic_depth import Box
from workers.singulation.push_vectors import Region, push_vectors, rank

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
    pushes = push_vectors(0, points, [boundary], np.zeros((0, 2)), TABLE, WORKSPACE)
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
    pushes = rank(push_vectors(0, points, [boundary], neighbour, TABLE, WORKSPACE))
    blocked = [p for p in pushes if p.collides]
    assert blocked and all(abs(p.start_xy[0] - 0.70) < 0.02 and math.sin(p.heading_rad) > 0 for p in blocked)
    assert not pushes[0].collides and pushes[-1].collides
    narrow = Region(0.42, 1.17, -0.07, 0.65)  # the table's edge 2 cm past the blocks on -y: a 12 cm push ends off it
    ranked = rank(push_vectors(0, points, [boundary], np.zeros((0, 2)), narrow, WORKSPACE))
    assert not ranked[0].off_table and any(p.off_table for p in ranked)
    assert all(math.sin(p.heading_rad) < 0 for p in ranked if p.off_table)
