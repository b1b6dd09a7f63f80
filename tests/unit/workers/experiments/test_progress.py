"""An experiment's progress, read from its attempt files: trials finished out of the total, attempts, successes
as tracked and in truth; a bar on a terminal, periodic lines elsewhere."""

from __future__ import annotations

import io

from workers.experiments.progress import ExperimentProgress
from workers.experiments.runner import AttemptLog


def _row(trial: int, outcome: str, tracked: float | None, true: float) -> dict:
    return {"object": "mug", "trial": trial, "outcome": outcome, "tracked_error_m": tracked, "true_error_m": true}


def _progress(out, stream) -> ExperimentProgress:
    return ExperimentProgress(out, total_trials=3, trial_of=lambda r: (r["object"], r["trial"]),
                              trial_finished=lambda rows: rows[-1]["outcome"] == "success" or len(rows) >= 2,
                              epsilon_m=0.01, stream=stream, interval_s=0.01, log_every_s=0.0)


def test_the_counts_follow_the_attempt_files_and_tell_tracked_from_true_successes(tmp_path):
    log = AttemptLog(tmp_path, "mug")
    progress = _progress(tmp_path, io.StringIO())
    assert progress.counts() == {"trials": 0, "attempts": 0, "tracked_successes": 0, "true_successes": 0}
    log.write(_row(0, "success", 0.008, 0.03))  # a success as tracked, 3 cm off in truth
    log.write(_row(1, "timeout", 0.05, 0.005))  # a failure as tracked, in truth within the tolerance
    log.write(_row(2, "unreachable", None, 0.2))  # never executed: no success either way
    assert progress.counts() == {"trials": 1, "attempts": 3, "tracked_successes": 1, "true_successes": 1}
    log.write(_row(1, "timeout", 0.05, 0.04))
    assert progress.counts()["trials"] == 2


def test_rows_of_another_run_in_the_same_folder_are_not_counted(tmp_path):
    """A run resumed on fewer objects, or with more trials, in a folder an earlier run filled: only its own
    trials count (the total was its own; before, a resumed subset read 587 of 480 trials and an ETA below 0)."""
    AttemptLog(tmp_path, "bowl").write({**_row(0, "success", 0.008, 0.004), "object": "bowl"})  # not in this run
    log = AttemptLog(tmp_path, "mug")
    log.write(_row(0, "success", 0.008, 0.004))
    log.write(_row(7, "success", 0.008, 0.004))  # past this run's 3 trials
    progress = ExperimentProgress(tmp_path, total_trials=3,
                                  trial_of=lambda r: (r["object"], r["trial"])
                                  if r["object"] == "mug" and r["trial"] < 3 else None,
                                  trial_finished=lambda rows: True, epsilon_m=0.01)
    assert progress.counts() == {"trials": 1, "attempts": 1, "tracked_successes": 1, "true_successes": 1}


def test_without_a_terminal_it_writes_lines_with_the_figures(tmp_path):
    stream = io.StringIO()
    with _progress(tmp_path, stream):
        AttemptLog(tmp_path, "mug").write(_row(0, "success", 0.008, 0.004))
    last = stream.getvalue().strip().splitlines()[-1]
    assert last.startswith("progress: 1/3 trials") and "ETA" in last
    assert "successes 1 as tracked / 1 in truth (within 1 cm)" in last


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_on_a_terminal_it_draws_a_bar_that_starts_at_the_trials_already_done(tmp_path):
    AttemptLog(tmp_path, "mug").write(_row(0, "success", 0.008, 0.004))  # from an earlier run
    stream = _Terminal()
    with _progress(tmp_path, stream):
        AttemptLog(tmp_path, "mug").write(_row(1, "success", 0.009, 0.03))
    text = stream.getvalue()
    assert "2/3" in text and "successes 2 as tracked / 1 in truth" in text and "progress:" not in text


def test_iterate_gives_every_item_and_a_last_line_without_a_terminal():
    from workers.experiments.progress import iterate

    stream = io.StringIO()
    assert list(iterate(["a", "b", "c"], unit="object", stream=stream, log_every_s=3600)) == ["a", "b", "c"]
    assert stream.getvalue().splitlines() == ["progress: 3/3 objects, ETA 0.0 min"]
