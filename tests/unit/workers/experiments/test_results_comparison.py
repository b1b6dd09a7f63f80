"""`pushlab results compare`: a rerun's results folder against another, tables and attempts."""

from __future__ import annotations

import csv

from workers.cli import main
from workers.experiments.results import Table, write_results
from workers.experiments.results_comparison import compare_results


def _attempt(trial: int, error: float, **fields) -> dict:
    row = dict(experiment="contact_eval", object="soap_box", trial=trial, attempt=1, push_kind="straight",
               contact="learned", arm="l", outcome="timeout", true_error_m=error, tracked_error_m=error - 0.01,
               true_heading_error_rad=None, seed=0, commit="a" * 40)
    row.update(fields)
    return row


def _folder(path, attempts: list[dict], medians: list[dict] | None = None):
    medians = medians or [{"object": "soap_box", "kind": "straight", "learned true": 0.097, "held_out": True}]
    return write_results(path, "contact-eval", [Table("medians", "M", medians)], [], attempts)


def test_a_rerun_with_the_same_records_is_identical_though_it_ran_at_another_commit(tmp_path, capsys):
    kept = _folder(tmp_path / "kept", [_attempt(0, 0.10), _attempt(1, 0.12)])
    rerun = _folder(tmp_path / "rerun", [_attempt(1, 0.12, commit="b" * 40), _attempt(0, 0.10, commit="b" * 40)])
    comparison = compare_results(kept, rerun)
    assert comparison.identical and comparison.compared["attempts"] > 0 and comparison.compared["medians.csv"] == 4
    assert main(["results", "compare", str(kept), str(rerun)]) == 0
    assert "identical" in capsys.readouterr().out


def test_a_value_that_differs_is_named_and_a_tolerance_covers_a_small_one(tmp_path, capsys):
    kept = _folder(tmp_path / "kept", [_attempt(0, 0.10), _attempt(1, 0.12)])
    rerun = _folder(tmp_path / "rerun", [_attempt(0, 0.10), _attempt(1, 0.12 + 1e-6, outcome="no_object")],
                    [{"object": "soap_box", "kind": "straight", "learned true": 0.0970001, "held_out": True}])
    comparison = compare_results(kept, rerun)
    assert not comparison.identical
    differing = {(d.source, d.column) for d in comparison.differences}
    assert differing == {("medians.csv", "learned true"), ("attempts", "true_error_m"),
                         ("attempts", "tracked_error_m"), ("attempts", "outcome")}
    assert any("trial=1" in d.row for d in comparison.differences)
    assert comparison.largest["attempts/true_error_m"] > 0
    within = compare_results(kept, rerun, tolerance=1e-5)
    assert {(d.source, d.column) for d in within.differences} == {("attempts", "outcome")}  # text is never close
    assert main(["results", "compare", str(kept), str(rerun)]) == 1
    assert "DIFFERENT" in capsys.readouterr().out


def test_what_cannot_be_compared_value_by_value_is_a_difference(tmp_path):
    kept = _folder(tmp_path / "kept", [_attempt(0, 0.10), _attempt(1, 0.12)])
    fewer = _folder(tmp_path / "fewer", [_attempt(0, 0.10)])
    (problem,) = compare_results(kept, fewer).problems
    assert problem.startswith("1 attempts only in") and "trial=1" in problem
    with open(fewer / "extra.csv", "w", newline="") as handle:
        csv.writer(handle).writerow(["a"])
    assert any(p.startswith("extra.csv: only in") for p in compare_results(kept, fewer).problems)
    # a table written before a column was added: the new column is named, the shared ones still compared
    newer = _folder(tmp_path / "newer", [_attempt(0, 0.10), _attempt(1, 0.12)],
                    [{"object": "soap_box", "kind": "straight", "learned true": 0.5, "held_out": True, "unseen": 3}])
    comparison = compare_results(kept, newer)
    assert any(p.startswith("medians.csv: columns only in") and p.endswith(": unseen") for p in comparison.problems)
    assert [(d.column, d.a, d.b) for d in comparison.differences] == [("learned true", "0.097", "0.5")]
    (fewer / "attempts.jsonl.gz").unlink()  # a folder written before the records were kept
    problems = compare_results(kept, fewer).problems
    assert any("attempts.jsonl.gz: only in" in p for p in problems)


def test_not_a_number_or_infinity_on_both_sides_is_equal_and_against_a_number_differs(tmp_path):
    kept = _folder(tmp_path / "kept", [_attempt(0, float("nan"))])
    assert compare_results(kept, _folder(tmp_path / "same", [_attempt(0, float("nan"))])).identical
    infinite = _folder(tmp_path / "infinite", [_attempt(0, float("inf"))])
    assert compare_results(infinite, _folder(tmp_path / "infinite too", [_attempt(0, float("inf"))])).identical
    differences = compare_results(kept, _folder(tmp_path / "other", [_attempt(0, 0.1)])).differences
    assert {d.column for d in differences} == {"true_error_m", "tracked_error_m"}


def test_a_missing_folder_a_cut_off_record_file_or_a_negative_tolerance_is_refused(tmp_path, capsys):
    kept = _folder(tmp_path / "kept", [_attempt(0, 0.10)])
    assert main(["results", "compare", str(kept), str(tmp_path / "nowhere")]) == 2
    assert "no results folder" in capsys.readouterr().err
    assert main(["results", "compare", str(kept), str(kept), "--tolerance", "-1"]) == 2
    other = _folder(tmp_path / "other", [_attempt(0, 0.10)])
    data = (other / "attempts.jsonl.gz").read_bytes()
    (other / "attempts.jsonl.gz").write_bytes(data[: len(data) // 2])  # cut off
    assert main(["results", "compare", str(kept), str(other)]) == 2
    assert "cut-off or damaged" in capsys.readouterr().err
