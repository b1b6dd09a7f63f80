"""The planner's loop without a bus, on synthetic colour and depth frames: two blocks pressed together are pushed
along their seam and split (then Guided stops), a plain block needs no push from Guided and the pushes each
baseline needs to be sure, an empty table is done at once, and every step's state says what the planner holds."""

import math

import numpy as np
import pytest

from tests.support.synthetic_depth import Box, SyntheticCamera
from workers.segmenter.segmentation import segment
from workers.singulation.methods import make_method, method_names
from workers.singulation.outcome import MOVED_TOGETHER, SPLIT
from workers.singulation.planner import Frame, FrameCluster, PlannerConfig, SingulationPlanner
from workers.singulation.push_vectors import Region

TABLE = Region(0.45, 1.14, -0.62, 0.62)


def frame_of(boxes, stamp_ns=0, table=TABLE):
    """The segmented synthetic frame of ``boxes`` on the ``table``."""
    camera = SyntheticCamera(boxes=boxes)
    depth, colour = camera.render()
    clusters = segment(depth, camera.intrinsics, camera.pose).clusters
    return Frame([FrameCluster(c.points, c.pixels, c.boundary, c.height_m) for c in clusters], colour, depth, table,
                 stamp_ns)


PAIR = [Box(0.65, 0.0, (0.1, 0.1, 0.06), colour=(190, 150, 90)), Box(0.75, 0.0, (0.1, 0.1, 0.06), colour=(90, 120, 190))]
APART = [Box(0.65, -0.06, (0.1, 0.1, 0.06), colour=(190, 150, 90)),
         Box(0.75, 0.06, (0.1, 0.1, 0.06), colour=(90, 120, 190))]
PLAIN = [Box(0.65, 0.0, (0.2, 0.1, 0.06))]


def test_the_methods_are_registered():
    assert method_names() == ["fixed", "guided", "rand_icp"]
    with pytest.raises(ValueError, match="unknown singulation method"):
        make_method("greedy")


def test_guided_pushes_two_pressed_blocks_along_their_seam_and_stops_once_they_split():
    planner = SingulationPlanner(make_method("guided", bins=4), 4, seed=1)
    planner.observe(frame_of(PAIR))
    assert len(planner.view.tracks) == 1 and not planner.finished()
    candidates = planner.candidates(set())
    first = candidates[0]
    assert abs(abs(math.sin(first.heading_rad)) - 1) < 0.1  # along the seam, across the table
    state = planner.state("run", "guided(4)")
    assert state.clusters[0].boundary_histogram[-1] + state.clusters[0].boundary_histogram[0] >= 1
    planner.pushed(first, "gripper_sweep", "r")
    outcome = planner.observe(frame_of(APART, 1))
    assert outcome.kind == SPLIT and len(planner.view.tracks) == 2
    assert planner.finished() and planner.pushes == 1  # two plain blocks: no boundary left untested
    assert {c.track_id for c in planner.state("run", "guided(4)").clusters} == {1, 2}  # both new clusters


def test_an_empty_table_is_singulated_at_once_by_every_method():
    for name in method_names():
        planner = SingulationPlanner(make_method(name), 4)
        planner.observe(frame_of([]))
        assert planner.finished() and planner.candidates(set()) == [] and planner.pushes == 0


def test_a_plain_block_needs_no_push_from_guided_and_the_baselines_push_it_until_sure():
    guided = SingulationPlanner(make_method("guided"), 4)
    guided.observe(frame_of(PLAIN))
    assert guided.finished()
    for name, needed in (("rand_icp", 1), ("fixed", 3)):
        planner = SingulationPlanner(make_method(name, fixed_pushes=3), 4, seed=2)
        planner.observe(frame_of(PLAIN))
        x, y = 0.65, 0.0
        for push in range(needed):
            assert not planner.finished()
            candidate = planner.candidates(set())[0]
            assert candidate.boundary == -1  # through the centroid
            planner.pushed(candidate, "fingertip_push", "l")
            x, y = x + 0.03 * math.cos(candidate.heading_rad), y + 0.03 * math.sin(candidate.heading_rad)
            assert planner.observe(frame_of([Box(x, y, (0.2, 0.1, 0.06))], push + 1)).kind == MOVED_TOGETHER
        assert planner.finished() and planner.pushes == needed


def test_a_cluster_out_of_the_workspace_gets_no_candidate():
    planner = SingulationPlanner(make_method("guided"), 4)
    far = [Box(1.05, 0.0, (0.1, 0.1, 0.06), colour=(190, 150, 90)), Box(1.05, 0.1, (0.1, 0.1, 0.06),
                                                                         colour=(90, 120, 190))]
    planner.observe(frame_of(far))
    assert not planner.finished() and planner.candidates(set()) == []


def test_a_cluster_at_the_edge_of_reach_offers_its_pushes_from_beyond_it():
    """Two blocks pressed together across x with their centroid inside the workspace (x up to 0.75 m): the seam's
    pushes back toward the robot start past x = 0.75 m, and are offered before those away from it, which would end
    out of reach."""
    planner = SingulationPlanner(make_method("guided"), 4)
    edge = [Box(0.72, -0.05, (0.1, 0.1, 0.06), colour=(190, 150, 90)),
            Box(0.72, 0.05, (0.1, 0.1, 0.06), colour=(90, 120, 190))]
    planner.observe(frame_of(edge))
    candidates = planner.candidates(set())
    assert [(c.starts_outside, c.leaves_workspace) for c in candidates] == [(True, False)] * 2 + [(False, True)] * 2
    assert all(math.cos(c.heading_rad) < -0.9 for c in candidates[:2])


def test_guided_never_offers_a_push_that_would_end_something_off_the_table():
    """The pair's seam runs along y; with the table's edge 2 cm past the blocks on -y, the pushes that way (12 cm)
    would end off it and are not offered; with both edges that close, no boundary push is left: only pushes back
    toward the workspace's centre (at x = 0.60 m), and without those nothing."""
    planner = SingulationPlanner(make_method("guided"), 4, seed=1)
    planner.observe(frame_of(PAIR, table=Region(0.45, 1.14, -0.07, 0.62)))
    candidates = planner.candidates(set())
    assert candidates and all(math.sin(c.heading_rad) > 0.9 and not c.off_table for c in candidates)
    assert any(p.off_table for p in planner.view.pushes[0])
    planner = SingulationPlanner(make_method("guided"), 4, seed=1)
    planner.observe(frame_of(PAIR, table=Region(0.45, 1.14, -0.07, 0.07)))
    back = planner.candidates(set())
    assert back and all(c.boundary == -1 and math.cos(c.heading_rad) < -0.7 and not c.off_table for c in back)
    planner = SingulationPlanner(make_method("guided", recentre_m=None), 4, seed=1)
    planner.observe(frame_of(PAIR, table=Region(0.45, 1.14, -0.07, 0.07)))
    assert not planner.finished() and planner.candidates(set()) == []


def test_guided_first_brings_a_cluster_back_when_every_untested_push_would_leave_the_workspace():
    """A workspace 20 cm across y, its centre 7.5 cm beyond the pair along x: each way along the seam (y) runs out of
    it within the least push, so the first candidates push the pair through its centroid back toward the centre
    (+x), clear of everything; without ``recentre_m`` the boundary's pushes come first, out of reach."""
    config = PlannerConfig(workspace=Region(0.45, 1.10, -0.10, 0.10))
    planner = SingulationPlanner(make_method("guided"), 4, config, seed=1)
    planner.observe(frame_of(PAIR))
    candidates = planner.candidates(set())
    back = [c for c in candidates if c.boundary == -1]
    assert back and candidates[:len(back)] == back and math.cos(back[0].heading_rad) > 0.99
    assert not any(c.avoided() for c in back)
    assert 0.07 <= back[0].length_m <= 0.10 + 1e-9  # toward the centre, at most 10 cm: not the pair's 22 cm extent
    assert candidates[len(back):] and all(c.leaves_workspace for c in candidates[len(back):])
    planner.pushed(back[0], "fingertip_push", "r")  # the pair, pushed back as one body, tested no boundary
    outcome = planner.observe(frame_of([Box(b.x + 0.05, b.y, b.size, colour=b.colour) for b in PAIR], 1))
    assert outcome.kind == MOVED_TOGETHER and not outcome.counted and not planner.finished()
    planner = SingulationPlanner(make_method("guided", recentre_m=None), 4, config, seed=1)
    planner.observe(frame_of(PAIR))
    assert all(c.boundary >= 0 and c.leaves_workspace for c in planner.candidates(set()))


def test_the_state_shows_as_foxglove_markers_replacing_the_last_steps():
    from workers.singulation.markers import UNTESTED, singulation_markers
    from workers.singulation.planner import PendingPush

    planner = SingulationPlanner(make_method("guided", bins=4), 4, seed=1)
    planner.observe(frame_of(PAIR))
    push = planner.candidates(set())[0]
    state = planner.state("run", "guided(4)", chosen=PendingPush(push, "overhead_push", "r"))
    assert state.chosen.avoided == push.avoided()  # what the ranking could not avoid, in the log
    update = singulation_markers(state, 0.72)
    cluster, arrow = update.entities
    assert cluster.id == "cluster/0" and len(cluster.lines) >= 2 and UNTESTED in [l.color for l in cluster.lines]
    assert "pushed [0, 0, 0, 0]" in cluster.texts[0].text
    assert arrow.id == "chosen_push" and arrow.arrows[0].pose.position.x == pytest.approx(push.start_xy[0])
    assert update.deletions[0].type == 1  # everything from the step before goes first


def test_a_push_that_moved_nothing_three_times_is_not_offered_again():
    planner = SingulationPlanner(make_method("guided", bins=4), 4, seed=1)
    frame = frame_of(PAIR)
    planner.observe(frame)
    first = planner.candidates(set())[0]
    for _ in range(3):
        assert planner.candidates(set())[0] is not None
        planner.pushed(planner.candidates(set())[0], "overhead_push", "r")
        assert planner.observe(frame).kind == "not_moved"
    remaining = planner.candidates(set())
    assert all(np.linalg.norm(p.start_xy - first.start_xy) >= 0.03 or abs(p.heading_rad - first.heading_rad) > 0.3
               for p in remaining)
