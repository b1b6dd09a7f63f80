"""`pushlab eval perception --contact` on one rendered push: every proxy measured on the same frames, per phase,
written as CSV, PNG and results to keep; the registered model is nearer the truth in contact than the centroid."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict

import numpy as np
import pytest

from replay.extract import list_episodes
from replay.reader import LogReader
from schemas.base import Header
from schemas.geometry import Pose, Vector3
from schemas.perception import ObjectState, TrackedObject
from workers.experiments.contact_evaluation import (PHASES, ContactRow, TrueReferences, _row, evaluate_contact,
                                                    format_table, replay_contact, summary)
from workers.geometry import quaternion_from_rpy, quaternion_message
from workers.sim.objects import load_library
from workers.tracker.proxies import proxy_names


def test_one_push_gives_every_proxy_in_every_phase(tmp_path):
    rows = evaluate_contact(["food_box"], tmp_path / "out", primitives=("overhead_push",), results=tmp_path / "kept",
                            record=tmp_path / "logs")
    assert {(r.proxy, r.phase) for r in rows} == {(p, phase) for p in proxy_names() for phase in PHASES}
    by = {(r.proxy, r.phase): r for r in rows}
    assert all(r.frames > 0 and r.detected_fraction > 0.9 for r in rows)
    assert by[("registered_model", "contact")].median_m < by[("centroid", "contact")].median_m
    assert by[("registered_model", "contact")].heading_median_deg is not None  # a food box has a heading
    assert by[("centroid", "contact")].heading_median_deg is None  # a centroid has none
    with open(tmp_path / "out" / "contact_eval.csv") as handle:
        assert len(list(csv.DictReader(handle))) == len(rows)
    assert (tmp_path / "out" / "contact_eval.png").stat().st_size > 10_000
    assert "registered_model   contact" in format_table(rows)
    contact = by[("registered_model", "contact")]  # a food box's origin is its footprint's centre
    assert abs(contact.footprint_median_m - contact.median_m) < 0.002 and 0.0 <= contact.over_1_5cm_share <= 1.0
    assert "## Every proxy per phase" in (tmp_path / "kept" / "README.md").read_text()
    provenance = json.loads((tmp_path / "kept" / "provenance.json").read_text())
    assert list(provenance["attempt_commits"]) == [provenance["commit"]]  # the pushes name the code they ran
    episodes = list_episodes(tmp_path / "logs")  # recorded: the push is a complete episode, with its frames
    assert [(e.episode_id, e.complete) for e in episodes] == [("eval/contact/food_box/overhead_push", True)]
    tracked = sum(1 for _ in LogReader(tmp_path / "logs", keys=["pushlab/*/perception/track"]).iter_messages())
    assert tracked >= sum(r.frames for r in rows if r.proxy == "registered_model")
    # The tracker run again on the recorded frames gives the recorded run's rows; a proxy option changes them.
    replayed = replay_contact(tmp_path / "logs", tmp_path / "replayed")
    assert [_values(r) for r in replayed] == [_values(r) for r in rows if r.proxy == "registered_model"]
    assert (tmp_path / "replayed" / "contact_eval.png").stat().st_size > 10_000
    coarse = replay_contact(tmp_path / "logs", options={"spacing_m": 0.01})
    assert [_values(r) for r in coarse] != [_values(r) for r in replayed]
    with pytest.raises(ValueError, match="unexpected keyword argument 'spacing'"):
        replay_contact(tmp_path / "logs", options={"spacing": 0.01})
    with pytest.raises(ValueError, match="needs the colour image"):
        replay_contact(tmp_path / "logs", proxy="feature_points")


def _values(row: ContactRow) -> list:
    """A row's fields, NaN as None (so that equal rows compare equal)."""
    return [None if isinstance(v, float) and math.isnan(v) else v for v in asdict(row).values()]


def test_true_footprint_centre_follows_the_shape_not_the_origin():
    """The camcorder's lens puts its footprint's centre 2.5 cm along its x axis from the origin; a bottle lying on its
    side has its footprint centre half its height away from the origin; upright, a cylinder's is the origin."""
    library = load_library()
    upright_turned = Pose(Vector3(0.6, 0.1, 0.0), quaternion_message(quaternion_from_rpy([0, 0, math.pi / 2])))
    camcorder = TrueReferences(library["camcorder"], {1: upright_turned})
    assert np.allclose(camcorder.footprint_centre(1), [0.6, 0.125], atol=1e-3)
    assert np.allclose(camcorder.origin(1), [0.6, 0.1]) and math.isclose(camcorder.yaw(1), math.pi / 2)
    lying = Pose(Vector3(0.5, 0.0, 0.035), quaternion_message(quaternion_from_rpy([math.pi / 2, 0, 0])))
    bottle = TrueReferences(library["red_bottle"], {2: lying, 3: upright_turned})  # 0.24 m tall, rolled onto -y
    assert np.allclose(bottle.footprint_centre(2), [0.5, -0.12], atol=1e-3)
    assert np.allclose(bottle.footprint_centre(3), [0.6, 0.1], atol=2e-3)


def test_pooled_share_over_the_p95_target_weights_every_detected_frame():
    """Two pushes, one of 90 frames all within 1.5 cm and one of 10 all beyond: 10 % of frames over, whatever the
    per-push p95s say."""
    good = ContactRow("a", "overhead_push", "registered_model", "contact", 90, 1.0, 0.003, 0.004, 0.005, None, 0.004,
                      0.0, 0.003, 0.004, 0.005, 0.0)
    bad = ContactRow("b", "overhead_push", "registered_model", "contact", 20, 0.5, 0.05, 0.06, 0.07, None, 0.004,
                     1.0, 0.004, 0.005, 0.006, 0.0)
    entry = summary([good, bad])[0]
    assert math.isclose(entry["over_1_5cm_share"], 0.1) and entry["footprint_over_1_5cm_share"] == 0.0
    assert entry["p95_m"] == 0.06 and entry["footprint_p95_m"] == 0.005
    assert math.isclose(entry["not_detected_share"], 10 / 110)


def test_a_step_the_object_itself_makes_is_not_counted_beyond_the_truth():
    """A bottle falls over between two frames (its footprint centre moves 12 cm): an estimate that follows it steps
    12 cm but nothing beyond the truth; one that jumps 3 cm while the bottle stands still steps 3 cm beyond it."""
    library = load_library()
    upright = Pose(Vector3(0.5, 0.0, 0.0), quaternion_message(quaternion_from_rpy([0, 0, 0])))
    lying = Pose(Vector3(0.5, 0.0, 0.035), quaternion_message(quaternion_from_rpy([math.pi / 2, 0, 0])))
    truth = TrueReferences(library["red_bottle"], {1: upright, 2: lying, 3: lying})

    def track(stamp, x, y):
        return TrackedObject(header=Header(stamp_ns=stamp), proxy="bounding_box", detected=True,
                             object=ObjectState(x_m=x, y_m=y))

    follows = [track(1, 0.5, 0.0), track(2, 0.5, -0.12), track(3, 0.5, -0.12)]
    row = _row("red_bottle", "overhead_push", "bounding_box", "contact", follows, follows, truth, False)
    assert math.isclose(row.max_step_m, 0.12, abs_tol=2e-3) and row.step_beyond_truth_m < 2e-3
    jumps = [track(1, 0.5, 0.0), track(2, 0.5, -0.12), track(3, 0.53, -0.12)]
    row = _row("red_bottle", "overhead_push", "bounding_box", "contact", jumps, jumps, truth, False)
    assert math.isclose(row.step_beyond_truth_m, 0.03, abs_tol=2e-3)


def test_the_p95_with_held_frames_counts_the_estimate_the_tracker_held_while_the_proxy_gave_up():
    """A food box slides 1 cm a frame while the proxy gives up (not detected, the tracker holding its last
    estimate): the detected frames' p95 is exact, the p95 with the held frames is what the controller was given; a
    frame with no estimate to hold (before the first detection, or after a reset: the default state) is not
    counted."""
    library = load_library()
    still = Pose(Vector3(0.5, 0.0, 0.0), quaternion_message(quaternion_from_rpy([0, 0, 0])))
    poses = {stamp: still if stamp < 10 else Pose(Vector3(0.5, -0.01 * (stamp - 9), 0.0), still.orientation)
             for stamp in range(20)}
    truth = TrueReferences(library["food_box"], poses)
    centre = truth.footprint_centre(1)

    def track(stamp, detected):
        return TrackedObject(header=Header(stamp_ns=stamp), proxy="registered_model", detected=detected,
                             object=ObjectState(x_m=0.0, y_m=0.0) if stamp == 0 else
                             ObjectState(x_m=float(centre[0]), y_m=float(centre[1])))

    tracks = [track(0, False)] + [track(s, True) for s in range(1, 10)] + [track(s, False) for s in range(10, 20)]
    reset = TrackedObject(header=Header(stamp_ns=20), proxy="registered_model", detected=False)
    poses[20] = poses[19]
    row = _row("food_box", "overhead_push", "registered_model", "contact", tracks + [reset], tracks + [reset], truth,
               False)
    assert row.footprint_p95_m < 1e-6
    held_errors = np.r_[np.zeros(9), 0.01 * np.arange(1, 11)]  # frames 1-19: the held estimate against the truth
    assert math.isclose(row.footprint_p95_with_held_m, np.percentile(held_errors, 95), abs_tol=1e-6)
    assert summary([row])[0]["footprint_p95_with_held_m"] == row.footprint_p95_with_held_m


def test_the_cli_writes_the_results_to_keep_where_results_says(monkeypatch, tmp_path):
    import workers.experiments.contact_evaluation as contact_evaluation
    from workers.cli import main
    from workers.experiments.results import results_dir

    given = []
    monkeypatch.setattr(contact_evaluation, "evaluate_contact",
                        lambda objects, out, seed=0, results=None, record=None: given.append(results) or [])
    assert main(["eval", "perception", "--contact", "--objects", "food_box", "--out", str(tmp_path / "out"),
                 "--results", str(tmp_path / "kept")]) == 0
    assert main(["eval", "perception", "--contact", "--objects", "food_box", "--out", str(tmp_path / "out")]) == 0
    assert given == [tmp_path / "kept", results_dir("eval-contact")]
