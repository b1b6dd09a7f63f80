"""The ch. 4 experiments in the rendering simulator, small: a collection of four pushes, a learner trained on its
log, and the evaluation of learned against random contacts with that learner in the cell."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workers.cli import main
from workers.experiments.collect_contacts import collect_contacts
from workers.experiments.contact_eval import contact_eval, model_files
from workers.experiments.runner import AttemptLog, logs_dir, read_attempts, read_logged_attempts
from workers.learners.contact.dataset import examples_from_logs, iter_recorded_pushes


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    out = tmp_path_factory.mktemp("collect")
    rows = collect_contacts(["food_box"], out, seed=2, counts={"straight": 2, "rotate": 2})
    return out, rows


def test_collection_pushes_at_random_boundary_points_with_goals_from_the_contact(collected, capsys):
    out, rows = collected
    assert sorted({r["push_kind"] for r in rows}) == ["rotate", "straight"]
    plans = [push for push in iter_recorded_pushes([logs_dir(out)]) if push.plan is not None]
    assert plans and all(p.plan.contact_rule == "random" for p in plans)
    assert {p.labels["commit"] for p in plans} == {rows[0]["commit"]} and rows[0]["commit"]  # the log names it too
    for push in plans:
        plan = push.plan
        contact, centre = np.array([plan.contact.x, plan.contact.y]), plan.object.xy
        boundary = plan.footprint.boundary_array
        assert np.min(np.linalg.norm(boundary - contact, axis=1)) < 0.01  # a point of the tracked outline
        if push.labels["push_kind"] == "straight":
            assert np.linalg.norm(np.array([plan.goal_x_m, plan.goal_y_m]) - centre) == pytest.approx(0.3, abs=1e-6)
            assert plan.primitive == "fingertips_down_push" and plan.goal_theta_rad is None
        else:
            assert plan.goal_theta_rad == pytest.approx(plan.object.theta_rad + math.pi)
            assert plan.controller == "rotate_to_heading"
    executed = [r for r in rows if r["outcome"] not in ("unreachable", "blocked", "no_placement")]
    assert all(r["duration_s"] <= 5.0 + 0.05 for r in executed)  # stopped after 5 s
    again = collect_contacts(["food_box"], out, seed=2, counts={"straight": 2, "rotate": 2})
    assert again == read_attempts(out) and len(again) == len(rows)  # resumed: nothing to do
    # the log's records are the JSON lines', field for field: the report rebuilds from the MCAP files alone
    assert read_logged_attempts(out) == again
    assert collect_contacts(["food_box"], out, counts={"straight": 2, "rotate": 2}, report_only=True,
                            from_logs=True) == again
    # the command names what trains on the pushes (a collection writes no results folder)
    assert main(["run", "collect-contacts", "--objects", "food_box", "--out", str(out), "--seed", "2", "--straight",
                 "2", "--rotate", "2", "--report"]) == 0
    printed = capsys.readouterr().out
    assert f"pushlab learn contact {logs_dir(out)}" in printed and "figures to keep" not in printed
    # each record names the hidden-object stop it ran with; a folder is not resumed under another
    assert {r["hidden_stop_s"] for r in rows} == {3.0}
    assert main(["run", "collect-contacts", "--objects", "food_box", "--out", str(out), "--seed", "2", "--straight",
                 "3", "--rotate", "2", "--full-length"]) == 2
    refused = capsys.readouterr().err
    assert "stop after 3 s hidden" in refused and "would run their full 5 s (--full-length)" in refused
    assert read_attempts(out) == again  # nothing run, nothing lost
    # nor under another seed: the folder's manifest names the protocol its first run wrote
    assert main(["run", "collect-contacts", "--objects", "food_box", "--out", str(out), "--seed", "3", "--straight",
                 "3", "--rotate", "2"]) == 2
    assert "seed 2 there, 3 here" in capsys.readouterr().err
    assert read_attempts(out) == again


def test_a_learner_trained_on_the_log_chooses_the_contacts_of_the_evaluation(collected, tmp_path):
    out, _ = collected
    examples = examples_from_logs([logs_dir(out)])
    assert {e.kind for e in examples} == {"straight", "rotate"}
    models = tmp_path / "models"
    assert main(["learn", "contact", str(logs_dir(out)), "--out", str(models), "--stopped-early", "as_measured"]) == 0
    assert model_files("food_box", models) == [str(models / "straight.npz"), str(models / "rotate.npz")]
    rows = contact_eval(["food_box"], tmp_path / "eval", seed=3, pushes=1, models=models,
                        results=tmp_path / "results")
    assert {(r["push_kind"], r["contact"]) for r in rows} <= {(k, m) for k in ("straight", "rotate")
                                                             for m in ("learned", "random")}
    learned = [p.plan for p in iter_recorded_pushes([logs_dir(tmp_path / "eval")])
               if p.plan is not None and p.labels.get("contact") == "learned"]
    assert learned and all(plan.contact_rule == "learned" and plan.contact_score is not None for plan in learned)
    assert (tmp_path / "results" / "README.md").exists() and (tmp_path / "eval" / "figure38.png").exists()
    # Figures 38-39 rebuild from the MCAP files alone: the log's records are the JSON lines'
    assert contact_eval(["food_box"], tmp_path / "eval", pushes=1, models=models, report_only=True,
                        from_logs=True) == rows
    # a report counts the first ``pushes`` trials of each method, though the folder holds more
    AttemptLog(tmp_path / "eval", "food_box").write({**rows[0], "trial": 1})
    assert contact_eval(["food_box"], tmp_path / "eval", pushes=1, models=models, report_only=True) == rows
    more = contact_eval(["food_box"], tmp_path / "eval", pushes=2, models=models, report_only=True)
    assert len(more) == len(rows) + 1


def test_a_rotate_pushs_heading_error_is_reported_in_0_pi_also_from_rows_recorded_before_it_was_wrapped():
    from workers.experiments.contact_eval import medians

    row = dict(object="toothpaste", push_kind="rotate", contact="learned", tracked_heading_error_rad=math.pi + 0.5,
               true_heading_error_rad=math.pi - 0.4)
    entry = medians([row, {**row, "contact": "random", "tracked_heading_error_rad": 0.3}])[0]
    assert entry["learned tracked"] == pytest.approx(math.pi - 0.5) and entry["learned true"] == pytest.approx(
        math.pi - 0.4)
    assert entry["random tracked"] == pytest.approx(0.3)


def test_the_difference_of_medians_in_truth_comes_with_a_bootstrap_interval_that_says_which_method_it_resolves():
    """Learned pushes 2 cm nearer the goal than random ones, each spread over 1 cm: the interval lies below 0 and
    resolves the learned contact as lower. Both drawn alike: it holds 0 (neither), though one median is below the
    other. The same rows give the same interval; one push of a method gives none."""
    from workers.experiments.contact_eval import medians

    rng = np.random.default_rng(7)
    row = lambda method, error: dict(object="soap_box", push_kind="straight", contact=method,  # noqa: E731
                                     tracked_error_m=error, true_error_m=error)
    apart = [row("learned", e) for e in 0.08 + 0.01 * rng.standard_normal(30)] + \
        [row("random", e) for e in 0.10 + 0.01 * rng.standard_normal(30)]
    entry = medians(apart)[0]
    assert entry["difference 95% high"] < 0 and entry["lower in truth, 95%"] == "learned"
    assert entry["difference 95% low"] < entry["difference in truth"] < entry["difference 95% high"]
    alike = [row(m, e) for m in ("learned", "random") for e in 0.10 + 0.01 * rng.standard_normal(30)]
    entry = medians(alike)[0]
    assert entry["difference 95% low"] < 0 < entry["difference 95% high"] and entry["lower in truth, 95%"] == "neither"
    assert entry["learned below random in truth"] in (True, False)
    assert medians(alike)[0]["difference 95% low"] == entry["difference 95% low"]
    entry = medians([row("learned", 0.1), row("random", 0.2), {**row("random", 0.3), "outcome": "no_object"}])[0]
    assert entry["difference 95% low"] is None and entry["lower in truth, 95%"] is None
    assert entry["learned stopped unseen"] == 0 and entry["random stopped unseen"] == 1


def test_a_straight_pushs_final_error_is_taken_apart_into_its_shortfall_along_the_push_line_and_its_lateral_offset():
    """A push line from (0.5, 0) to the goal 0.3 m along +y: a push ending at (0.53, 0.2) is 0.1 m short and 0.03 m
    to the side; learned pushes 1 cm off the line against random ones 4 cm off resolve the learned contact as lower;
    rotate pushes are left out."""
    from workers.experiments.contact_eval import error_parts

    def row(method, x, y):
        return dict(object="toothpaste", push_kind="straight", contact=method, start_x_m=0.5, start_y_m=0.0,
                    goal_x_m=0.5, goal_y_m=0.3, true_final_x_m=x, true_final_y_m=y)

    rng = np.random.default_rng(3)
    rows = [row("learned", 0.5 + 0.01 + 0.002 * rng.standard_normal(), 0.2) for _ in range(20)] + \
        [row("random", 0.5 - 0.04 + 0.002 * rng.standard_normal(), 0.25) for _ in range(20)] + \
        [dict(row("learned", 0.9, 0.9), push_kind="rotate")]
    (entry,) = error_parts(rows)
    assert entry["learned shortfall"] == pytest.approx(0.1) and entry["random shortfall"] == pytest.approx(0.05)
    assert entry["learned lateral"] == pytest.approx(0.01, abs=0.002)
    assert entry["random lateral"] == pytest.approx(0.04, abs=0.002)
    assert entry["lateral 95% high"] < 0 and entry["lateral lower, 95%"] == "learned"
    (one,) = error_parts([row("learned", 0.53, 0.2), row("random", 0.5, 0.3)])
    assert one["learned shortfall"] == pytest.approx(0.1) and one["learned lateral"] == pytest.approx(0.03)
    assert one["random shortfall"] == pytest.approx(0.0) and one["lateral lower, 95%"] is None


def test_records_from_before_the_hidden_stop_was_named_count_as_the_3_s_stop_they_ran_with():
    from workers.experiments.collect_contacts import check_hidden_stop
    from workers.experiments.manifest import ProtocolMismatch

    legacy, full = {"outcome": "timeout"}, {"outcome": "timeout", "hidden_stop_s": None}
    check_hidden_stop([legacy, {"hidden_stop_s": 3.0}], 3.0, "run")
    check_hidden_stop([full], None, "run")
    with pytest.raises(ProtocolMismatch, match="the pushes in this folder stop after 3 s hidden; this run's would run "
                                               "their full 5 s"):
        check_hidden_stop([legacy], None, "run")
    with pytest.raises(ProtocolMismatch, match=r"stop after 3 s hidden and run their full 5 s \(--full-length\); "
                                               "this run's would stop after 2 s hidden"):
        check_hidden_stop([legacy, full], 2.0, "run")
