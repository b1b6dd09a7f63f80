"""The experiments' bookkeeping without a simulator: combinations, resumable logs, Tables 6 and 7, Figures 28 and
42 from synthetic attempts."""

from __future__ import annotations

import numpy as np
import pytest

from schemas.control import BehaviourRequest, BehaviourResult
from schemas.experiment import Attempt
from workers.experiments.cell import random_goal
from workers.experiments.compare_controllers import box_plots, final_draws, format_medians, write_medians
from workers.experiments.explore import (combinations, figure_28, format_outcomes, format_table_6, format_table_7,
                                         table_6, table_7)
from workers.experiments.runner import AttemptLog, read_attempts
from workers.sim.scenarios import Workspace


def _row(name, primitive, proxy, controller, error, **fields):
    row = dict(experiment="explore", object=name, arm="l", proxy=proxy, controller=controller, primitive=primitive,
               trial=0, attempt=1, start_x_m=0.6, start_y_m=0.0, goal_x_m=0.8, goal_y_m=0.0, outcome="success",
               tracked_error_m=error, true_error_m=error + 0.01, true_final_x_m=0.8, true_final_y_m=0.0,
               duration_s=5.0, seed=0)
    row.update(fields)
    return row


def test_the_valid_combinations_of_chapter_3():
    combos = combinations()
    assert len(combos) == 22  # spin correction x (box, ellipse) x 3 pushes + centroid x 4 x 3 + pull x 4
    assert ("centroid", "spin_correction", "overhead_push") not in combos  # spin needs an orientation
    assert all(primitive == "gripper_pull" for _, controller, primitive in combos if controller == "direct_goal_pull")


def test_attempt_logs_resume_and_survive_a_truncated_line(tmp_path):
    log = AttemptLog(tmp_path, "mug")
    log.write(_row("mug", "overhead_push", "centroid", "centroid_alignment", 0.01))
    with open(log.path, "a") as handle:
        handle.write('{"object": "mug", "trunc')  # a crash mid-write
    assert len(read_attempts(tmp_path)) == 1
    assert len(AttemptLog(tmp_path, "mug").done) == 1


def test_tables_6_and_7_pick_and_count_and_print_the_thesis_beside(tmp_path):
    rows = [_row("food_box", "overhead_push", "centroid", "centroid_alignment", e) for e in (0.01, 0.03, 0.05)]
    rows += [_row("food_box", "gripper_sweep", "bounding_box", "centroid_alignment", e) for e in (0.015, 0.02)]
    six = table_6(rows)
    assert len(six) == 1 and six[0]["primitive"] == "gripper_sweep" and abs(six[0]["mean_m"] - 0.0175) < 1e-12
    seven = {(r["primitive"], r["proxy"]): r for r in table_7(rows)}
    assert seven[("overhead_push", "centroid")]["within_0.02"] == 1 and seven[("overhead_push", "centroid")]["within_0.04"] == 2
    assert seven[("gripper_sweep", "bounding_box")]["within_0.02"] == 2
    printed = format_table_6(six)
    assert "gripper_sweep, centroid, centroid_alignment" in printed and "0.056" in printed  # the thesis's food box
    assert "0/1/6" in format_table_7(table_7(rows))  # the thesis: food box, overhead push, centroid, centroid
    figure_28(rows, tmp_path / "figure28.png")
    assert (tmp_path / "figure28.png").stat().st_size > 10_000


def test_controller_medians_and_box_plots(tmp_path):
    rows = [dict(_row("bowl", "overhead_push", "feature_points", c, e), experiment="compare_controllers")
            for c, errors in (("mpc", (0.01, 0.02, 0.03)), ("open_loop_naive", (0.05, 0.07)),
                              ("centroid_alignment_wrist", (0.02, 0.04))) for e in errors]
    medians = write_medians(rows, tmp_path / "medians.csv")
    assert {m["controller"]: m["median_m"] for m in medians}["mpc"] == 0.02
    text = format_medians(medians)
    assert "mpc" in text.splitlines()[-1] and text.splitlines()[-1].rstrip().endswith("no")  # the thesis: not on the bowl
    box_plots(rows, tmp_path / "figure42.png")
    assert (tmp_path / "figure42.png").stat().st_size > 10_000


def test_random_goals_are_far_enough_and_inside_the_workspace():
    rng, workspace = np.random.default_rng(0), Workspace()
    for _ in range(50):
        start = np.array([0.6, 0.0])
        goal = random_goal(rng, start, workspace)
        assert np.linalg.norm(goal - start) >= 0.2 and workspace.contains(*goal)


def test_placements_out_of_reach_are_counted_but_not_averaged():
    rows = [_row("mug", "overhead_push", "centroid", "centroid_alignment", 0.05),
            _row("mug", "fingertip_push", "centroid", "centroid_alignment", 0.24, outcome="unreachable",
                 tracked_error_m=None, duration_s=0.0, reason="pose out of reach of arm l")]
    six = table_6(rows)
    assert [r["primitive"] for r in six] == ["overhead_push"]  # the unreachable one had no execution to average
    assert all(r["primitive"] != "fingertip_push" for r in table_7(rows))
    counts = format_outcomes(rows).splitlines()
    assert "unreachable" in counts[1]
    fingertip = next(line.split() for line in counts if line.startswith("fingertip_push"))
    assert fingertip[1] == "l" and fingertip[2:] == ["0", "1"]  # (success, unreachable)


def test_an_attempt_row_carries_the_request_the_result_and_its_reason():
    request = BehaviourRequest(goal_x_m=0.6, goal_y_m=0.2, proxy="ellipse", controller="spin_correction",
                               primitive="gripper_sweep", arm="r")
    result = BehaviourResult(success=False, outcome="unreachable", arm="r", reason="pose out of reach of arm r")
    row = Attempt.of("explore", "mug", 3, 1, (0.55, -0.1), request, result, 0.3, (0.55, -0.1), 7).to_json()
    assert row["proxy"] == "ellipse" and row["primitive"] == "gripper_sweep" and row["arm"] == "r"
    assert row["goal_y_m"] == 0.2 and row["tracked_error_m"] is None and row["reason"].startswith("pose out")
    assert set(row) == set(_row("mug", "", "", "", 0.0)) | {"reason", "true_final_yaw_rad", "goal_theta_rad",
                                                          "tracked_heading_error_rad", "true_heading_error_rad",
                                                          "true_footprint_error_m", "commit"}
    assert row["true_final_yaw_rad"] is None and row["commit"] == ""
    row = Attempt.of("explore", "mug", 3, 1, (0.55, -0.1), request, result, 0.3, (0.55, -0.1, 0.25), 7).to_json()
    assert row["true_final_yaw_rad"] == 0.25


def test_a_report_only_run_rebuilds_the_tables_and_figures_from_the_logs(tmp_path, capsys):
    from workers.experiments.compare_controllers import compare_controllers
    from workers.experiments.explore import explore

    explore_log, compare_log = AttemptLog(tmp_path / "explore", "mug"), AttemptLog(tmp_path / "compare", "mug")
    for error in (0.01, 0.03):
        explore_log.write(_row("mug", "overhead_push", "centroid", "centroid_alignment", error))
        compare_log.write(dict(_row("mug", "overhead_push", "feature_points", "mpc", error),
                               experiment="compare_controllers"))
    compare_log.write(dict(_row("mug", "overhead_push", "feature_points", "open_loop_naive", 0.2, outcome="blocked"),
                           experiment="compare_controllers"))
    rows = explore(["mug"], tmp_path / "explore", report_only=True)
    assert len(rows) == 2 and (tmp_path / "explore" / "table6.csv").exists()
    assert (tmp_path / "explore" / "figure28.png").stat().st_size > 10_000
    executed = compare_controllers(["mug"], tmp_path / "compare", report_only=True, results=tmp_path / "kept")
    assert {r["controller"] for r in executed} == {"mpc"}  # the blocked placement is not an execution
    assert (tmp_path / "compare" / "figure42.png").exists() and "0.020" in capsys.readouterr().out
    kept = (tmp_path / "kept" / "README.md").read_text()
    assert "Figure 42" in kept and "MPC has the lowest median" in kept and "![figure42](figure42.png)" in kept
    assert (tmp_path / "kept" / "medians.csv").read_text().splitlines()[0].endswith("true_within_0.02,thesis_mpc_lowest")
    assert "the `feature_points` proxy" in kept


def test_the_controller_comparison_refuses_an_unknown_proxy_before_any_cell_starts(tmp_path):
    from workers.experiments.compare_controllers import compare_controllers

    with pytest.raises(ValueError, match="unknown proxy 'nope'"):
        compare_controllers(["mug"], tmp_path, proxy="nope")
    assert not (tmp_path / "logs").exists()


def test_a_trial_drawn_again_counts_only_its_last_draw():
    rows = [dict(_row("mug", "overhead_push", "feature_points", c, e, attempt=draw, trial=0),
                 experiment="compare_controllers") for c, e, draw in
            (("centroid_alignment_wrist", 0.05, 1), ("centroid_alignment_wrist", 0.03, 2), ("open_loop_naive", 0.04, 2),
             ("mpc", 0.02, 2))]
    rows.append(dict(_row("mug", "overhead_push", "feature_points", "mpc", 0.09, attempt=1, trial=1),
                     experiment="compare_controllers"))
    kept = final_draws(rows)
    assert sorted((r["trial"], r["controller"], r["attempt"]) for r in kept) == [
        (0, "centroid_alignment_wrist", 2), (0, "mpc", 2), (0, "open_loop_naive", 2), (1, "mpc", 1)]


def test_a_resumed_trial_goes_on_from_where_its_last_attempt_left_the_object_toward_its_goal():
    from workers.experiments.explore import _resume

    class PlacingCell:
        def replace(self, x, y, yaw):
            self.placed = (x, y, yaw)

    cell = PlacingCell()
    last = _row("mug", "overhead_push", "centroid", "centroid_alignment", 0.05, outcome="no_object",
                true_final_x_m=0.61, true_final_y_m=0.07, true_final_yaw_rad=0.4, goal_x_m=0.55, goal_y_m=-0.12)
    arm_workspace = Workspace(0.50, 0.68, -0.15, 0.25)
    goal = _resume(cell, last, arm_workspace, np.random.default_rng(0))
    assert cell.placed == (0.61, 0.07, 0.4) and goal.tolist() == [0.55, -0.12]
    del last["true_final_yaw_rad"]  # a log from before headings were recorded: a random heading, same place
    _resume(cell, last, arm_workspace, np.random.default_rng(0))
    assert cell.placed[:2] == (0.61, 0.07) and -np.pi <= cell.placed[2] <= np.pi
    last.update(true_final_x_m=0.375, true_final_y_m=-0.144)  # pulled off the table's edge: a fresh pose
    goal = _resume(cell, last, arm_workspace, np.random.default_rng(0))
    assert arm_workspace.contains(*cell.placed[:2]) and goal.tolist() == [0.55, -0.12]


def test_records_logged_before_the_footprint_error_was_kept_get_it_from_the_truth_in_the_log(tmp_path):
    """The food box (22 x 16 x 6 cm, its origin under its centre) lies tipped onto its long side when its behaviour
    ends: its origin is 5 cm from the goal, its footprint's centre 2 cm. The experimenter then stands it up again;
    the attempt, recorded after that, gets the error of the pose at the behaviour's end. An attempt with no
    behaviour since the last gets none; a record that has one keeps it."""
    from bus import InMemoryBus
    from replay.writer import McapLogWriter
    from schemas.base import Header
    from schemas.geometry import Pose, Quaternion, Vector3
    from schemas.meta import EpisodeEvent
    from schemas.sim import ObjectPose, ObjectPoses
    from schemas.topics import EPISODE, EXPERIMENT_ATTEMPT, TRUTH_OBJECTS
    from workers.experiments.runner import logs_dir, read_logged_attempts

    writer = McapLogWriter(logs_dir(tmp_path) / "food_box" / "rec_0000.mcap")
    bus = InMemoryBus("cell", "experimenter")
    bus.subscribe_raw("pushlab/**", writer.write)
    tipped = Quaternion(x=float(np.sin(np.pi / 4)), w=float(np.cos(np.pi / 4)))  # 90 degrees about x: z to -y

    def truth(stamp_ns: int, orientation: Quaternion) -> None:
        pose = Pose(position=Vector3(0.7, 0.05, 0.88), orientation=orientation)
        bus.publish(TRUTH_OBJECTS, ObjectPoses(header=Header(stamp_ns=stamp_ns), tick=stamp_ns,
                                               objects=[ObjectPose(object_id="o", name="food_box", pose=pose)]))

    def attempt(stamp_ns: int, **fields) -> None:
        row = {key: value for key, value in _row("food_box", "overhead_push", "centroid", "centroid_alignment",
                                                  0.02).items() if key not in ("duration_s", "seed")}
        bus.publish(EXPERIMENT_ATTEMPT, Attempt(header=Header(stamp_ns=stamp_ns), **{
            **row, "goal_x_m": 0.7, "goal_y_m": 0.0, "true_error_m": 0.05, "duration_s": 5.0, "seed": 0, **fields}))

    truth(1, tipped)
    bus.publish(EPISODE, EpisodeEvent(header=Header(stamp_ns=2), episode_id="b0", event="end"))
    truth(3, Quaternion())  # stood up again by the experimenter
    attempt(4)
    attempt(5)  # no behaviour ran since the last attempt
    bus.publish(EPISODE, EpisodeEvent(header=Header(stamp_ns=6), episode_id="b1", event="end"))
    attempt(7, true_footprint_error_m=0.123)
    writer.close()
    rows = read_logged_attempts(tmp_path)
    assert rows[0]["true_footprint_error_m"] == pytest.approx(0.02, abs=1e-3) and rows[0]["true_error_m"] == 0.05
    assert rows[1]["true_footprint_error_m"] is None
    assert rows[2]["true_footprint_error_m"] == 0.123


def test_a_ch4_push_logged_before_the_log_kept_its_kind_contact_and_stop_gets_them_from_its_behaviour_request(
        tmp_path):
    """A contact-eval push's record from a log written before `Attempt.push_kind` was kept: its kind, contact rule
    and hidden-object stop (here none: a full-length push) come from the cell's latest behaviour request in the log
    (the service's request mirror, as the executor served it) when that request asked for this push. A record that
    names them keeps its own; another experiment's record after it names none."""
    from bus import InMemoryBus
    from replay.writer import McapLogWriter
    from schemas.base import Header
    from schemas.topics import CONTROL_BEHAVIOUR, EXPERIMENT_ATTEMPT
    from workers.experiments.runner import logs_dir, read_logged_attempts

    writer = McapLogWriter(logs_dir(tmp_path) / "food_box" / "rec_0000.mcap")
    bus = InMemoryBus("cell", "experimenter")
    bus.subscribe_raw("pushlab/**", writer.write)
    bus.serve(CONTROL_BEHAVIOUR, lambda request: BehaviourResult(outcome="timeout", success=False))
    row = _row("food_box", "fingertips_down_push", "registered_model", "centroid_alignment", 0.02,
               experiment="contact_eval")
    bus.query(CONTROL_BEHAVIOUR, BehaviourRequest(goal_x_m=0.6, goal_y_m=0.0, contact="learned", hidden_s=None,
                                                  labels={"experiment": "contact_eval", "object": "food_box",
                                                          "trial": "0", "attempt": "1", "push_kind": "straight",
                                                          "contact": "learned"}))
    bus.publish(EXPERIMENT_ATTEMPT, Attempt(header=Header(stamp_ns=2), **row))
    bus.publish(EXPERIMENT_ATTEMPT, Attempt(header=Header(stamp_ns=4), **row, push_kind="rotate", contact="random",
                                            hidden_stop_s=3.0))
    bus.publish(EXPERIMENT_ATTEMPT, Attempt(header=Header(stamp_ns=5), **{**row, "experiment": "explore"}))
    writer.close()
    old, new, other = read_logged_attempts(tmp_path)
    assert (old["push_kind"], old["contact"], old["hidden_stop_s"]) == ("straight", "learned", None)
    assert (new["push_kind"], new["contact"], new["hidden_stop_s"]) == ("rotate", "random", 3.0)
    assert not {"push_kind", "contact", "hidden_stop_s"} & set(other)


def test_the_results_name_the_commits_their_attempts_ran_at_beside_the_one_that_wrote_them(tmp_path):
    import json

    from workers.experiments.results import Table, write_results

    old, new = "a" * 40, "b" * 40 + "-dirty"
    rows = [_row("mug", "overhead_push", "centroid", "centroid_alignment", 0.01, trial=t, commit=commit)
            for t, commit in enumerate([old, old, new])] + [_row("mug", "overhead_push", "centroid",
                                                                  "centroid_alignment", 0.01, trial=3)]
    folder = write_results(tmp_path / "results", "explore", [Table("t", "T", [{"a": 1}])], [], rows)
    provenance = json.loads((folder / "provenance.json").read_text())
    # a record from before the commit was kept counts as unrecorded
    assert provenance["attempt_commits"] == {old: 2, new: 1, "unrecorded": 1}
    assert "(the attempts ran at `aaaaaaa` (2), `bbbbbbb-dirty` (1), `unrecorded` (1))" in (
        folder / "README.md").read_text()


def test_a_results_folder_keeps_the_records_it_counts_and_the_same_records_give_the_same_bytes(tmp_path):
    import gzip

    from workers.experiments.results import ATTEMPTS_FILE, Table, read_results_attempts, write_results

    rows = [_row("mug", "overhead_push", "centroid", "centroid_alignment", 0.01 * t, trial=t) for t in range(3)]
    folder = write_results(tmp_path / "a", "explore", [Table("t", "T", [{"a": 1}])], [], rows)
    assert read_results_attempts(folder) == rows
    again = write_results(tmp_path / "b", "explore", [Table("t", "T", [{"a": 1}])], [], rows)
    assert (folder / ATTEMPTS_FILE).read_bytes() == (again / ATTEMPTS_FILE).read_bytes()
    data = (folder / ATTEMPTS_FILE).read_bytes()
    (folder / ATTEMPTS_FILE).write_bytes(data[: len(data) // 2])
    with pytest.raises(EOFError):
        read_results_attempts(folder)
    (folder / ATTEMPTS_FILE).write_bytes(b"not gzip")
    with pytest.raises(gzip.BadGzipFile):
        read_results_attempts(folder)
    with pytest.raises(FileNotFoundError):
        read_results_attempts(tmp_path)

