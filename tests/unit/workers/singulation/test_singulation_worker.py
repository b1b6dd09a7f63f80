"""The singulation planner worker on an in-memory bus against a synthetic table (`tests.support.synthetic_table`):
two pressed blocks singulated by Guided(4) with its state and markers published every step; the bad inputs of
issue 16: an empty table (done at once, no push), objects out of the workspace (reported, not pushed), objects the
arms cannot reach (reported after the tries), an unknown method (``bad_request``), a malformed frame (skipped); the
same seed, the same run."""

import math

import pytest

from bus import InMemoryBus, InMemoryNetwork, QueryFailed
from schemas.planning import SingulateRequest
from schemas.topics import PLANNING_SINGULATE, PLANNING_SINGULATION, PLANNING_SINGULATION_SCENE
from tests.support.synthetic_depth import Box
from tests.support.synthetic_table import SyntheticTable
from workers.worker_registry import make_worker

PAIR = [Box(0.65, 0.0, (0.1, 0.1, 0.06), colour=(190, 150, 90)), Box(0.75, 0.0, (0.1, 0.1, 0.06), colour=(90, 120, 190))]


def _stack(boxes, **table):
    network = InMemoryNetwork()
    world = SyntheticTable(boxes, **table)
    world.attach(InMemoryBus("c", "table", network))
    planner = make_worker("singulation", settle_ticks=1, frame_wait_ticks=6)
    planner.attach(InMemoryBus("c", "singulation", network))
    client = InMemoryBus("c", "client", network)
    states, scenes = [], []
    client.subscribe(PLANNING_SINGULATION, states.append)
    client.subscribe(PLANNING_SINGULATION_SCENE, scenes.append)
    return world, client, states, scenes


def test_two_pressed_blocks_are_singulated_by_guided_pushing_along_their_seam():
    world, client, states, scenes = _stack([Box(b.x, b.y, b.size, colour=b.colour) for b in PAIR])
    result = client.query(PLANNING_SINGULATE, SingulateRequest(method="guided", bins=4, seed=3), timeout_s=120)
    assert result.reason == "singulated" and result.pushes >= 1 and len(result.clusters) == 2
    assert result.outcomes[0] == "split" and all(c.singulated for c in result.clusters)
    first = world.pushes[0]
    assert abs(math.sin(first.heading_rad)) > 0.9  # along the seam: a lateral push,
    assert first.behaviour == "overhead_push" and first.arm in "lr"  # near the robot: the overhead hand
    assert states[0].chosen is not None and states[0].clusters[0].boundaries and not states[0].done
    assert states[-1].done and states[-1].reason == "singulated" and states[-1].chosen is None
    assert len(scenes) == len(states) and any(e.id == "chosen_push" for e in scenes[0].entities)


def test_an_empty_table_is_done_at_once_with_no_push():
    world, client, states, _ = _stack([])
    result = client.query(PLANNING_SINGULATE, SingulateRequest(method="fixed"), timeout_s=60)
    assert result.reason == "singulated" and result.pushes == 0 and result.attempts == 0 and world.pushes == []
    assert states[-1].done and states[-1].clusters == []


def test_objects_out_of_the_workspace_are_reported_and_not_pushed():
    far = [Box(0.95, 0.0, (0.1, 0.1, 0.06), colour=(190, 150, 90)), Box(1.05, 0.0, (0.1, 0.1, 0.06),
                                                                         colour=(90, 120, 190))]
    world, client, _, _ = _stack(far)
    result = client.query(PLANNING_SINGULATE, SingulateRequest(method="guided"), timeout_s=60)
    assert result.reason == "no_push" and result.attempts == 0 and world.pushes == []
    assert result.unreachable == [c.track_id for c in result.clusters] and not result.clusters[0].reachable


def test_objects_no_arm_reaches_are_reported_after_trying_both_arms():
    world, client, _, _ = _stack([Box(b.x, b.y, b.size, colour=b.colour) for b in PAIR], reach_x_m=0.3)
    result = client.query(PLANNING_SINGULATE, SingulateRequest(method="guided"), timeout_s=60)
    assert result.reason == "no_push" and result.pushes == 0 and result.attempts >= 2
    assert {p.arm for p in world.pushes} == {"l", "r"} and result.unreachable == [0]


def test_an_unknown_method_is_a_bad_request():
    _, client, _, _ = _stack([])
    with pytest.raises(QueryFailed, match="unknown singulation method"):
        client.query(PLANNING_SINGULATE, SingulateRequest(method="greedy"), timeout_s=10)


def test_the_same_seed_gives_the_same_run():
    runs = []
    for _ in range(2):
        world, client, _, _ = _stack([Box(b.x, b.y, b.size, colour=b.colour) for b in PAIR])
        result = client.query(PLANNING_SINGULATE, SingulateRequest(method="rand_icp", seed=7), timeout_s=120)
        runs.append((result.outcomes, [(p.start_x_m, p.start_y_m, p.heading_rad, p.behaviour, p.arm)
                                       for p in world.pushes]))
    assert runs[0] == runs[1] and runs[0][1]


def test_a_malformed_frame_is_skipped_and_the_next_one_used(caplog):
    from schemas.topics import PERCEPTION_CLUSTERS

    class Garbling(SyntheticTable):
        """Publishes its first frame's clusters with points cut short."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.garbled = False

        def _frame(self, stamp):
            original = self.bus.publish

            def publish(topic, message):
                if topic is PERCEPTION_CLUSTERS and not self.garbled and message.clusters:
                    self.garbled = True
                    message.clusters[0].points_xyz = message.clusters[0].points_xyz[:-5]
                original(topic, message)

            self.bus.publish = publish
            try:
                super()._frame(stamp)
            finally:
                self.bus.publish = original

    network = InMemoryNetwork()
    world = Garbling([Box(0.65, 0.0, (0.2, 0.1, 0.06))])
    world.attach(InMemoryBus("c", "table", network))
    make_worker("singulation", settle_ticks=1, frame_wait_ticks=9).attach(InMemoryBus("c", "singulation", network))
    result = InMemoryBus("c", "client", network).query(PLANNING_SINGULATE, SingulateRequest(), timeout_s=60)
    assert world.garbled and "frame at" in caplog.text and "skipped" in caplog.text
    assert result.reason == "singulated" and len(result.clusters) == 1  # from the next, whole frame


def test_the_planner_sees_the_first_frame_rendered_after_it_holds_however_slow_the_segmenter():
    """The frame is chosen by the sim clock, not by when the segmenter's clusters come: clusters that take 0.3 s
    of wall time (while a tick takes microseconds) give the same pushes from the same ticks as prompt ones."""
    import threading

    class TickRecording(SyntheticTable):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.push_ticks = []

        def _push(self, request):
            self.push_ticks.append(self.tick)
            return super()._push(request)

    class SlowSegmenter(TickRecording):
        def _frame(self, stamp):
            threading.Timer(0.3, super()._frame, args=(stamp,)).start()

    runs = []
    for table in (TickRecording, SlowSegmenter):
        network = InMemoryNetwork()
        world = table([Box(b.x, b.y, b.size, colour=b.colour) for b in PAIR])
        world.attach(InMemoryBus("c", "table", network))
        make_worker("singulation", settle_ticks=1, frame_wait_ticks=6).attach(InMemoryBus("c", "singulation", network))
        result = InMemoryBus("c", "client", network).query(PLANNING_SINGULATE,
                                                           SingulateRequest(method="guided", seed=3), timeout_s=120)
        runs.append((result.reason, result.outcomes, world.push_ticks))
    assert runs[0][0] == "singulated" and runs[0][2][0] == 3  # held 1 tick, then the frame of tick 3
    assert runs[1] == runs[0]


def test_without_a_sim_clock_the_planner_says_so_and_ends_without_a_frame_at_once(caplog):
    """A stack whose simulator publishes no clock: the first tick's clock does not come within ``frame_wait_s``,
    so the planner warns and ends ``no_frame`` then, rather than waiting that long for each of its ticks."""
    import time

    from schemas.topics import CLOCK

    class Clockless(SyntheticTable):
        def attach(self, bus):
            original = bus.publish
            bus.publish = lambda topic, message: None if topic is CLOCK else original(topic, message)
            super().attach(bus)

    network = InMemoryNetwork()
    Clockless(PAIR).attach(InMemoryBus("c", "table", network))
    make_worker("singulation", settle_ticks=1, frame_wait_ticks=60, frame_wait_s=0.2).attach(
        InMemoryBus("c", "singulation", network))
    started = time.monotonic()
    result = InMemoryBus("c", "client", network).query(PLANNING_SINGULATE, SingulateRequest(), timeout_s=60)
    assert result.reason == "no_frame" and time.monotonic() - started < 5
    assert "no sim clock" in caplog.text
