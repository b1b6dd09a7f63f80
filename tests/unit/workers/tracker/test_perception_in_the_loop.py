"""Simulator, segmenter and tracker on one in-memory bus, rendering on the CPU: a fingertip push of the food box
(and of a round bottle, for the registered model), watched through every proxy and checked against the ground
truth."""

from __future__ import annotations

import numpy as np
import pytest

from bus import InMemoryBus, InMemoryNetwork
from schemas.sim import SpawnRequest
from schemas.topics import PERCEPTION_CLUSTERS, PERCEPTION_TRACK, SIM_SPAWN, TRUTH_OBJECTS
from workers.segmenter.worker import Segmenter
from workers.arm.driver import ArmDriver
from workers.arm.motion import hand_position, pose_command
from workers.sim.worker import Simulator, SimulatorConfig
from workers.tracker.worker import Tracker


def _push_then_hover(name: str, x_m: float, y_m: float, half_length_m: float, height_m: float) -> dict:
    """Spawns the object at (x, y), pushes it 0.07 m along +x with the right fingertips and then holds the open hand
    9 cm over its top; returns every track, cluster list, true position and hand position by sim time, and the phases' times."""
    network = InMemoryNetwork()
    sim = Simulator(SimulatorConfig(render=True, camera_every_ticks=2, lockstep_timeout_s=30.0))
    segmenter, tracker = Segmenter(), Tracker()
    segmenter.attach(InMemoryBus("loop", "segmenter", network))
    tracker.attach(InMemoryBus("loop", "tracker", network))
    bus = InMemoryBus("loop", "experimenter", network)
    record = {"tracks": [], "clusters": [], "truth": {}, "hand": {}}
    bus.subscribe(PERCEPTION_TRACK, record["tracks"].append)
    bus.subscribe(PERCEPTION_CLUSTERS, record["clusters"].append)
    bus.subscribe(TRUTH_OBJECTS, lambda t: record["truth"].__setitem__(t.header.stamp_ns, t.objects[0].pose.position)
                  if t.objects else None)
    sim.attach(InMemoryBus("loop", "sim", network))
    try:
        driver = ArmDriver(bus)
        bus.query(SIM_SPAWN, SpawnRequest(name=name, x_m=x_m, y_m=y_m), timeout_s=10)
        table = sim.world.config.table_height_m
        start = np.array([x_m - half_length_m - 0.04, y_m, table])
        fingers = (0.0, 0.35, 0.0)
        driver.hold(4)
        record["before_push_ns"] = driver.states["r"].header.stamp_ns
        driver.move("r", pose_command(start + [0, 0, 0.12], fingers))
        driver.move("r", pose_command(start + [0, 0, 0.06], fingers, speed_mps=0.05))
        record["push_start_ns"] = driver.states["r"].header.stamp_ns
        for _ in range(72):
            state = driver.step(right=dict(v_x_mps=0.05))["r"]
            record["hand"][state.header.stamp_ns] = hand_position(state)
        record["push_end_ns"] = state.header.stamp_ns
        driver.move("r", pose_command(hand_position(state) + [0, 0, 0.1], fingers))
        pushed = record["truth"][state.header.stamp_ns]
        over = driver.move("r", pose_command((pushed.x - 0.07, pushed.y, table + height_m + 0.09), (0.0, 0.0, 0.0)))  # over it
        record["over_start_ns"] = over.header.stamp_ns
        driver.hold(10)
        record["over_end_ns"] = driver.states["r"].header.stamp_ns
        driver.move("r", dict(ready=True))
        driver.hold(4)
    finally:
        sim.close()
    return record


@pytest.fixture(scope="module")
def pushed():
    return _push_then_hover("food_box", 0.72, -0.2, 0.11, 0.06)


@pytest.fixture(scope="module")
def pushed_bottle():
    return _push_then_hover("large_vitamins", 0.72, -0.2, 0.045, 0.14)


def _tracks(record, proxy):
    return [t for t in record["tracks"] if t.proxy == proxy]


def test_perception_runs_every_frame_and_arm_points_never_form_a_cluster(pushed):
    clusters = pushed["clusters"]
    assert len(clusters) > 100 and all(c.status == "ok" for c in clusters)
    assert all(len(c.clusters) == 1 for c in clusters), [len(c.clusters) for c in clusters]  # the box, never the arm
    arm_in_view = [c for c in clusters if pushed["push_start_ns"] <= c.header.stamp_ns <= pushed["push_end_ns"]]
    assert arm_in_view


@pytest.mark.parametrize("proxy, bound_m", [("bounding_box", 0.01), ("centroid", 0.025), ("ellipse", 0.025),
                                            ("feature_points", 0.03)])
def test_every_box_proxy_keeps_the_pushed_box_without_jumping(pushed, proxy, bound_m):
    """(The sphere proxy is for round objects, as in the thesis; on a box its fit wanders: test_rendered_proxies.)"""
    tracks = [t for t in _tracks(pushed, proxy) if t.header.stamp_ns <= pushed["push_end_ns"]]
    assert tracks and tracks[0].detected
    detected = [t for t in tracks if t.detected]
    assert len(detected) >= 0.9 * len(tracks), [t.reason for t in tracks if not t.detected][:5]
    steps = np.hypot(np.diff([t.object.x_m for t in detected]), np.diff([t.object.y_m for t in detected]))
    assert steps.max() < 0.02, steps.max()  # it holds or follows, never jumps
    errors = []
    for t in detected:
        truth = pushed["truth"].get(t.header.stamp_ns)
        if truth is not None:
            errors.append(np.hypot(t.object.x_m - truth.x, t.object.y_m - truth.y))
    assert np.mean(errors) < bound_m, (proxy, np.mean(errors))
    moved = tracks[-1].object.x_m - tracks[0].object.x_m
    truth_moved = pushed["truth"][tracks[-1].header.stamp_ns].x - pushed["truth"][tracks[0].header.stamp_ns].x
    assert truth_moved > 0.07 and abs(moved - truth_moved) < 0.015, (moved, truth_moved)


@pytest.mark.parametrize("proxy", ["centroid", "bounding_box", "ellipse"])
def test_the_tracker_keeps_its_object_while_the_arm_occludes_part_of_it(pushed, proxy):
    during = [t for t in _tracks(pushed, proxy) if pushed["over_start_ns"] <= t.header.stamp_ns <= pushed["over_end_ns"]]
    assert len(during) >= 5
    assert all(t.detected for t in during), [t.reason for t in during]
    occluded = [round(t.object.occluded_fraction, 3) for t in during]
    assert min(t.object.occluded_fraction for t in during) > 0.1, occluded
    truth = pushed["truth"]
    errors = [np.hypot(t.object.x_m - truth[t.header.stamp_ns].x, t.object.y_m - truth[t.header.stamp_ns].y)
              for t in during]
    assert max(errors) < 0.03, (proxy, np.round(errors, 3), occluded)


def _errors(record, proxy, start_ns, end_ns):
    """Position errors (m) against the truth of a proxy's detected tracks between two sim times, and the share of
    its tracks in that span that were detected."""
    tracks = [t for t in _tracks(record, proxy) if start_ns <= t.header.stamp_ns <= end_ns]
    truth = record["truth"]
    errors = np.array([np.hypot(t.object.x_m - truth[t.header.stamp_ns].x, t.object.y_m - truth[t.header.stamp_ns].y)
                       for t in tracks if t.detected and t.header.stamp_ns in truth])
    return errors, sum(t.detected for t in tracks) / max(len(tracks), 1)


@pytest.mark.parametrize("push", ["pushed", "pushed_bottle"])
def test_the_registered_model_stays_on_the_object_under_the_hand_where_the_centroid_drifts(push, request):
    """On the box and on a round bottle, while the fingertips push it and while the hand hovers over it."""
    pushed = request.getfixturevalue(push)
    for start, end in (("push_start_ns", "push_end_ns"), ("over_start_ns", "over_end_ns")):
        model, detected = _errors(pushed, "registered_model", pushed[start], pushed[end])
        centroid, _ = _errors(pushed, "centroid", pushed[start], pushed[end])
        assert detected > 0.98 and len(model) >= 5
        assert np.median(model) <= 0.005 and model.max() <= 0.015, (start, np.round(model, 4))
        assert np.median(centroid) > 2 * np.median(model), (start, np.median(centroid), np.median(model))
    tracks = [t for t in _tracks(pushed, "registered_model") if t.detected]
    steps = np.hypot(np.diff([t.object.x_m for t in tracks]), np.diff([t.object.y_m for t in tracks]))
    assert steps.max() < 0.02
    over = [t for t in tracks if pushed["over_start_ns"] <= t.header.stamp_ns <= pushed["over_end_ns"]]
    assert min(t.object.occluded_fraction for t in over) > 0.1  # it says how much of the model the hand hides
    assert all(t.object.fit_residual_m is not None and t.object.fit_residual_m < 0.006 for t in over)
