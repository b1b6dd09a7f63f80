"""A recorded experiment: one object, up to two attempts in the rendering simulator, every message of its cell in
MCAP.

The log's episodes match the attempts one to one, the tables rebuilt from the log alone equal those from the JSON
lines, and a log cut off in the middle of the second attempt still gives the first whole and the second as cut.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from replay.extract import list_episodes
from replay.pushes import write_parquet
from workers.experiments.explore import explore
from workers.experiments.results import read_results_attempts
from workers.experiments.runner import logs_dir, read_attempts, read_logged_attempts

ATTEMPTS = 2


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    out = tmp_path_factory.mktemp("explore")
    # One combination of one arm, up to two attempts (a success ends the trial).
    rows = explore(["food_box"], out, seed=4, arms=("l",), proxies=("bounding_box",),
                   controllers=("centroid_alignment",), primitives=("overhead_push",), attempts=ATTEMPTS)
    return out, rows


def test_every_attempt_is_an_episode_of_the_log_and_the_log_rebuilds_the_tables(experiment):
    out, rows = experiment
    assert 1 <= len(rows) <= ATTEMPTS
    assert list((logs_dir(out) / "food_box").glob("rec_*.mcap"))
    episodes = list_episodes(logs_dir(out))
    assert [(e.labels["trial"], e.labels["attempt"]) for e in episodes] == [
        (str(r["trial"]), str(r["attempt"])) for r in rows]
    assert all(e.complete and e.labels["object"] == "food_box" for e in episodes)
    assert [e.labels["outcome"] for e in episodes] == [r["outcome"] for r in rows]
    assert read_logged_attempts(out) == read_attempts(out)
    def tables():  # the CSV tables written (table 7 only when some behaviour came within 4 cm)
        return {name: (out / name).read_text() for name in ("table6.csv", "table7.csv") if (out / name).exists()}

    from_json_lines = tables()
    for name in from_json_lines:
        (out / name).unlink()
    rebuilt = explore(["food_box"], out, report_only=True, from_logs=True)
    assert rebuilt == rows and "table6.csv" in from_json_lines and tables() == from_json_lines


def test_the_log_gives_learners_each_push_as_arrays_and_as_parquet(experiment, tmp_path):
    import pyarrow.parquet as pq

    from replay.pushes import TICK_COLUMNS, iter_pushes

    out, rows = experiment
    pushes = list(iter_pushes(logs_dir(out), where={"object": "food_box"}))
    assert len(pushes) == len(rows) and all(p.complete for p in pushes)
    for push, row in zip(pushes, rows):
        assert push.labels["attempt"] == str(row["attempt"]) and push.plan is not None
        assert push.plan.primitive == "overhead_push" and push.plan.footprint.boundary
        track = push.tracked["bounding_box"]
        assert track.shape[1] == 5 and len(track) > 10 and set(track[:, 4]) <= {0.0, 1.0}
        assert len(push.true) > len(track)  # truth every tick, the camera every other one
        assert abs(push.true[-1, 1] - row["true_final_x_m"]) < 0.01  # the truth in the log is the experiment's
        assert push.ticks.shape[1] == len(TICK_COLUMNS) and len(push.ticks) > 30
        assert np.all(np.diff(push.ticks[:, 0]) > 0) and set(np.round(push.ticks[:, 5] * 30)) <= {0, 1}
        assert push.commands.shape == (len(push.ticks), 3) and push.hand.shape == (len(push.ticks), 4)
    assert list(iter_pushes(logs_dir(out), where={"object": "mug"})) == []
    table = pq.read_table(write_parquet(pushes, tmp_path / "pushes.parquet")).to_pydict()
    assert len(table["tick"]) == sum(len(p.ticks) for p in pushes)
    assert set(table["object"]) == {"food_box"} and table["u_x_mps"][0] == pushes[0].ticks[0, 9]


def test_a_log_cut_off_mid_attempt_gives_the_complete_attempts_and_reports_the_cut_one(experiment, tmp_path):
    out, rows = experiment
    (log,) = sorted((logs_dir(out) / "food_box").glob("rec_*.mcap"))
    episodes = list_episodes(log)
    cut = tmp_path / "cut" / "logs" / "food_box"
    cut.mkdir(parents=True)
    data = log.read_bytes()
    # Where the last episode is half done: the bytes up to the middle of its span of the file.
    size = len(data) * (len(episodes) - 0.5) / len(episodes)
    (cut / log.name).write_bytes(data[: int(size)])
    recovered = list_episodes(cut)
    assert [e.complete for e in recovered[:-1]] == [True] * (len(recovered) - 1)
    assert not recovered[-1].complete
    assert len(read_logged_attempts(tmp_path / "cut")) == len(recovered) - 1
    shutil.rmtree(tmp_path / "cut")


def test_the_report_writes_results_to_keep_with_the_thesis_beside_and_what_made_them(experiment, tmp_path):
    import csv
    import json

    out, rows = experiment
    results = tmp_path / "results" / "explore"
    explore(["food_box"], out, arms=("l",), proxies=("bounding_box",), controllers=("centroid_alignment",),
            primitives=("overhead_push",), attempts=ATTEMPTS, report_only=True, from_logs=True, results=results)
    provenance = json.loads((results / "provenance.json").read_text())
    assert provenance["seeds"] == [4] and provenance["attempts"] == len(rows) and provenance["objects"] == ["food_box"]
    assert len(provenance["commit"].split("-")[0]) == 40  # the code's commit (this test runs in a checkout)
    # each attempt names the code it ran at, in the log as in the JSON lines: here the report's own
    assert provenance["attempt_commits"] == {provenance["commit"]: len(rows)}
    with open(results / "table6.csv") as handle:
        (six,) = list(csv.DictReader(handle))
    assert six["object"] == "food_box" and six["thesis_primitive"] == "gripper_sweep"
    assert float(six["mean_m"]) > 0 and float(six["true_mean_m"]) > 0
    readme = (results / "README.md").read_text()
    assert f"(the attempts ran at `{provenance['commit'][:7]}" in readme
    assert "1 of the 1 trials" in readme and "## Table 6" in readme and "| object | primitive |" in readme and "![figure28](figure28.png)" in readme
    assert (results / "figure28.png").stat().st_size > 10_000 and (results / "within.csv").exists()
    # the records the tables count are kept beside them, to compare a rerun with attempt by attempt
    kept = read_results_attempts(results)
    assert [(r["trial"], r["attempt"], r["true_error_m"]) for r in kept] == [
        (r["trial"], r["attempt"], r["true_error_m"]) for r in rows]
    assert "Every attempt's record: `attempts.jsonl.gz`." in readme
