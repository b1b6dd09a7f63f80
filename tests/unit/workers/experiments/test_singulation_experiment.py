"""The singulation experiment's parts without a simulator: scene files (round trip, the errors of a bad one), the
experimenter's judgement from truth (success, halted early, wrong count, knocked over, fell off, out of reach), and
Tables 1-5 with the thesis's numbers beside ours."""

import pytest

from schemas.experiment import ObjectOutcome
from schemas.perception import Point2
from schemas.planning import ClusterState
from schemas.sim import Scene, ScenePlacement
from workers.experiments.scenes import SceneError, load_scene, save_scene
from workers.experiments.singulation import format_tables, judge, table_rows


def _square(x, y, half=0.03):
    return [Point2(x - half, y - half), Point2(x + half, y - half), Point2(x + half, y + half), Point2(x - half, y + half)]


def _cluster(track_id, x, y, half=0.03):
    return ClusterState(track_id=track_id, centroid=Point2(x, y), footprint=_square(x, y, half))


def _object(name, x, y, z=0.72, tilt=0.0):
    return ObjectOutcome(object_id=f"{name}#1", name=name, x_m=x, y_m=y, z_m=z, tilt_rad=tilt)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_a_scene_file_round_trips(tmp_path, suffix):
    scene = Scene(name="pair", seed=3, objects=[ScenePlacement(name="wooden_block", x_m=0.62, y_m=0.0),
                                                ScenePlacement(name="mug", x_m=0.6, y_m=0.1, yaw_rad=0.5)])
    assert load_scene(save_scene(scene, tmp_path / f"scene{suffix}")) == scene


@pytest.mark.parametrize("text, message", [("objects: []\n", "at least one object"),
                                           ("objects:\n  - {name: mug, x: 0.6}\n", "not a scene file"),
                                           ("objects: [oops\n", "not a scene file"),
                                           ("- just a list\n", "not a scene file")])
def test_a_bad_scene_file_is_refused_with_its_reason(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SceneError, match=message):
        load_scene(path)
    with pytest.raises(SceneError, match="not a scene file"):
        load_scene(tmp_path / "missing.yaml")


def test_judging_from_truth():
    two = [_cluster(1, 0.6, 0.0), _cluster(2, 0.6, 0.1)]
    objects = [_object("a", 0.6, 0.0), _object("b", 0.61, 0.1)]
    assert judge(objects, two, "singulated") == (True, True, "")
    assert [o.cluster for o in objects] == [1, 2] and {o.fate for o in objects} == {"on_table"}
    # the planner stopped believing one cluster was one object: both objects in it
    assert judge([_object("a", 0.6, 0.0), _object("b", 0.6, 0.02)], [_cluster(1, 0.6, 0.01, 0.05)], "singulated") \
        == (False, False, "halted_early")
    # an object seen as two clusters
    assert judge([_object("a", 0.6, 0.0)], two, "singulated") == (False, False, "wrong_count")
    # separated, but the budget ran out before the planner was sure: not a success
    assert judge([_object("a", 0.6, 0.0), _object("b", 0.6, 0.1)], two, "budget") == (True, False, "budget")
    tipped = [_object("a", 0.6, 0.0), _object("b", 0.6, 0.1, tilt=1.5)]
    assert judge(tipped, two, "singulated") == (True, False, "knocked_over") and tipped[1].fate == "knocked_over"
    fallen = [_object("a", 0.6, 0.0), _object("b", 0.3, 0.5, z=0.02)]
    assert judge(fallen, two[:1], "singulated") == (True, False, "fell_off") and fallen[1].cluster is None
    over_the_edge = [_object("a", 0.6, 0.0), _object("b", 0.30, 0.1, z=0.707)]  # held up by the robot, not the table
    assert judge(over_the_edge, two[:1], "no_push") == (True, False, "fell_off") and over_the_edge[1].fate == "fell_off"
    assert judge([_object("a", 0.9, 0.0)], [_cluster(1, 0.9, 0.0)], "no_push")[2] == "out_of_reach"


def _row(method, success, pushes, cause="", scene_set="2-low-texture"):
    return dict(scene_set=scene_set, method=method, success=success, pushes=pushes, cause=cause,
                believed_singulated=success or cause == "halted_early")


def test_the_tables_print_ours_beside_the_thesis():
    rows = [_row("guided(4)", True, 1), _row("guided(4)", True, 3), _row("guided(4)", False, 2, "knocked_over"),
            _row("fixed", False, 10, "halted_early")]
    table = table_rows(rows, "2-low-texture")
    guided, fixed = table
    assert guided["success (truth)"] == "2/3" and guided["min pushes"] == 1 and guided["median"] == 2.0
    assert guided["failure causes"] == "knocked_over 1" and guided["thesis success"] == "5/5"
    assert fixed["success (truth)"] == "0/1" and fixed["min pushes"] is None and fixed["thesis median"] == 10
    assert fixed["planner believed singulated"] == "1/1"
    text = format_tables(rows)
    assert text.startswith("Table 1: 2-low-texture") and "| guided(4) | 2/3 |" in text
    assert "Table 4" not in text and "not run" in format_tables([_row("guided(8)", True, 5, "", "5-low-texture")])


def test_the_report_rebuilds_the_tables_and_the_lasting_results_from_the_trial_files(tmp_path, capsys):
    import json

    from workers.experiments.singulation import singulate_experiment, trials_path

    path = trials_path(tmp_path, "2-low-texture", "guided(4)")
    path.parent.mkdir(parents=True)
    rows = [dict(_row("guided(4)", True, 2), seed=1, scene=0), dict(_row("guided(4)", False, 4, "halted_early"),
                                                                      seed=2, scene=1)]
    path.write_text("".join(json.dumps(r) + "\n" for r in rows) + '{"cut off')
    found = singulate_experiment(tmp_path, sets=["2-low-texture"], methods=["guided(4)"], scenes=2, report_only=True,
                                 results=tmp_path / "results")
    assert len(found) == 2 and "| guided(4) | 1/2 |" in capsys.readouterr().out
    readme = (tmp_path / "results" / "README.md").read_text()
    provenance = json.loads((tmp_path / "results" / "provenance.json").read_text())
    assert "Table 1: 2-low-texture" in readme and provenance["outcomes"] == {"halted_early": 1, "success": 1}
    assert provenance["objects"] == ["2-low-texture"] and provenance["seeds"] == [1, 2]
    first = singulate_experiment(tmp_path, sets=["2-low-texture"], methods=["guided(4)"], scenes=1, report_only=True)
    assert len(first) == 1 and first[0]["scene"] == 0  # the first ``scenes`` scenes: every method on the same ones
    with pytest.raises(ValueError, match="unknown scene set"):
        singulate_experiment(tmp_path, sets=["7-objects"], report_only=True)


def test_the_tables_rebuild_from_the_trials_in_the_mcap_logs_alone(tmp_path):
    """The trials the experimenter published, recorded to MCAP, give the report the same records as their JSON
    lines: every experiment's tables rebuild from the logs alone (``pushlab run singulate --report --from-logs``)."""
    import json

    from bus import InMemoryBus
    from replay.writer import McapLogWriter
    from schemas.base import Header
    from schemas.experiment import SingulationTrial
    from schemas.topics import EXPERIMENT_SINGULATION_TRIAL
    from workers.cli import main
    from workers.experiments.runner import logs_dir
    from workers.experiments.singulation import singulate_experiment, trials_path

    trials = [SingulationTrial(header=Header(stamp_ns=index + 1), scene_set="2-low-texture", scene=index,
                               scene_name=f"s{index}", method="guided(4)", seed=index, objects=2, reason=reason,
                               pushes=pushes, attempts=pushes, believed_singulated=reason == "singulated",
                               believed_objects=2, separated=success, success=success, cause=cause,
                               final=[_object("mug", 0.6, 0.1), _object("wooden_block", 0.6, -0.1)])
              for index, (reason, pushes, success, cause) in enumerate([("singulated", 2, True, ""),
                                                                        ("halted", 4, False, "halted_early")])]
    writer = McapLogWriter(logs_dir(tmp_path) / "2-low-texture.guided(4)" / "rec_0000.mcap")
    bus = InMemoryBus("cell", "experimenter")
    bus.subscribe_raw("pushlab/**", writer.write)
    path = trials_path(tmp_path, "2-low-texture", "guided(4)")
    path.parent.mkdir(parents=True)
    for trial in trials:
        bus.publish(EXPERIMENT_SINGULATION_TRIAL, trial)
        with open(path, "a") as handle:
            handle.write(json.dumps(trial.to_json()) + "\n")
    writer.close()
    from_lines = singulate_experiment(tmp_path, sets=["2-low-texture"], methods=["guided(4)"], scenes=2,
                                      report_only=True)
    assert len(from_lines) == 2
    assert singulate_experiment(tmp_path, sets=["2-low-texture"], methods=["guided(4)"], scenes=2, report_only=True,
                                from_logs=True) == from_lines
    assert main(["run", "singulate", "--sets", "2-low-texture", "--methods", "guided(4)", "--scenes", "2", "--out",
                 str(tmp_path), "--report", "--from-logs", "--results", str(tmp_path / "results")]) == 0
    # a folder without logs: one line that says so, not a traceback
    assert main(["run", "singulate", "--out", str(tmp_path / "none"), "--report", "--from-logs"]) == 2
