"""The leave-one-object-out validation (ch. 4.3) on synthetic pushes of three objects."""

import numpy as np
import pytest

from bus import InMemoryBus, InMemoryNetwork
from workers.learners.contact.synthetic import publish_pushes
from workers.learners.contact.validation import score_map, table_8, thesis_rows, tracking_cost
from workers.worker_registry import make_worker


@pytest.fixture(scope="module")
def examples():
    network = InMemoryNetwork()
    learner = make_worker("learner", learn=True)
    learner.attach(InMemoryBus("c", "learner", network))
    publish_pushes(InMemoryBus("c", "pushes", network), 14, names=("box_a", "box_b", "box_c"))
    return [learner.examples[key] for key in sorted(learner.examples)]


def test_table_8_holds_each_object_out_and_the_learned_pick_beats_random(examples):
    rows = {row["metric"]: row for row in table_8(examples)}
    assert set(rows["Kernel SVR (L1, log)"]) >= {"mean", "box_a", "box_b", "box_c", "thesis mean"}
    assert rows["Kernel SVR (L1, log)"]["thesis mean"] == 0.720
    assert rows["pushes"]["box_a"] == 14
    # the synthetic boxes reward the middles of their sides: trained on two boxes, the third's best predicted push
    # is better than a random one, and no better than the best there was
    first, random_, best = (rows[r]["mean"] for r in ("1st predicted location", "Random location",
                                                       "Best possible location"))
    assert best <= first < random_
    assert rows["Kernel SVR (L1, log)"]["mean"] < rows["Training mean (L1, log)"]["mean"]
    rotate = {row["metric"]: row for row in table_8(examples, "rotate")}
    assert rotate["1st predicted location"]["mean"] > rotate["Random location"]["mean"]  # higher is better
    assert rotate["Kernel SVR (L1, log)"]["thesis mean"] is None
    assert len(thesis_rows()) == 10


def test_tracking_cost_and_the_score_maps(examples, tmp_path):
    costs = {row["kind"]: row for row in tracking_cost(examples)}
    assert costs["rotate"]["mean |tracked - true| score"] == pytest.approx(0.0, abs=1e-9)  # the synthetic track
    assert costs["straight"]["pushes"] == 42                                            # is offset, not turned
    for predicted in (False, True):
        path = tmp_path / f"map{predicted}.png"
        score_map(examples, path, "straight", "scores", predicted=predicted)
        assert path.stat().st_size > 10_000
    truth = {row["metric"]: row for row in table_8(examples, score="true")}
    assert np.isfinite(truth["1st predicted location"]["mean"])


def test_the_parameter_search_marks_the_thesiss_values_and_sorts_by_error(examples):
    from workers.learners.contact.validation import parameter_search

    rows = parameter_search(examples, "straight", grid={"C": (1.0, 2.0), "epsilon": (0.3,)})
    assert len(rows) == 2 and [r["thesis's"] for r in rows].count(True) == 1
    assert rows[0]["mean L1 (log)"] <= rows[1]["mean L1 (log)"]


def test_logs_of_one_push_kind_give_that_kinds_tables_and_figures_only(examples, tmp_path, monkeypatch):
    from workers.experiments import contact_learning

    rotate_only = [e for e in examples if e.kind == "rotate"]
    monkeypatch.setattr(contact_learning, "examples_from_logs", lambda paths, where: rotate_only)
    tables = contact_learning.evaluate_contact_learning(["logs"], tmp_path / "results", tmp_path / "out")
    names = {table.name for table in tables}
    assert {"rotate", "rotate_truth", "search_rotate", "pushes", "tracking"} <= names
    assert not names & {"table8", "table8_truth", "search_straight"}
    assert sorted(p.name for p in (tmp_path / "out").glob("*.png")) == ["figure40.png", "figure41.png"]
    assert "no straight pushes" in (tmp_path / "results" / "README.md").read_text()
    monkeypatch.setattr(contact_learning, "examples_from_logs", lambda paths, where: examples)
    both = {table.name for table in contact_learning.evaluate_contact_learning(["logs"], tmp_path / "r2",
                                                                               tmp_path / "o2")}
    assert {"table8", "table8_truth", "search_straight"} <= both and names <= both
    assert sorted(p.name for p in (tmp_path / "o2").glob("*.png")) == ["figure36.png", "figure37.png", "figure40.png",
                                                                       "figure41.png"]


def test_the_results_name_the_commit_each_push_ran_at_from_its_episodes_labels(examples, tmp_path, monkeypatch):
    import dataclasses
    import json

    from workers.experiments import contact_learning

    labelled = [dataclasses.replace(e, labels={**e.labels, "commit": "a1b2c3d"}) if k % 2 else e
                for k, e in enumerate(examples)]
    monkeypatch.setattr(contact_learning, "examples_from_logs", lambda paths, where: labelled)
    contact_learning.evaluate_contact_learning(["logs"], tmp_path / "results", tmp_path / "out")
    provenance = json.loads((tmp_path / "results" / "provenance.json").read_text())
    assert provenance["attempt_commits"] == {"a1b2c3d": len(examples) // 2,
                                             "unrecorded": len(examples) - len(examples) // 2}


def test_the_objects_left_out_can_be_chosen_and_the_others_are_still_trained_on(examples, tmp_path, monkeypatch):
    from workers.experiments import contact_learning

    every = {row["metric"]: row for row in table_8(examples)}
    chosen = {row["metric"]: row for row in table_8(examples, objects=["box_a"])}
    assert set(chosen["pushes"]) - {"metric", "mean", "mean in truth", "thesis mean"} == {"box_a"}
    # box_a's fold trains on box_b and box_c either way: its column is the same
    for metric in ("Kernel SVR (L1, log)", "1st predicted location", "Random location"):
        assert chosen[metric]["box_a"] == every[metric]["box_a"] == chosen[metric]["mean"]
    with pytest.raises(ValueError, match="no straight pushes of box_z"):
        table_8(examples, objects=["box_a", "box_z"])
    monkeypatch.setattr(contact_learning, "examples_from_logs", lambda paths, where: examples)
    tables = contact_learning.evaluate_contact_learning(["logs"], tmp_path / "results", tmp_path / "out",
                                                        objects=["box_b"])
    table8 = next(table for table in tables if table.name == "table8")
    assert "box_b" in table8.rows[0] and "box_a" not in table8.rows[0]
    assert "trained on in every fold as well: box_a, box_c" in (tmp_path / "results" / "README.md").read_text()
