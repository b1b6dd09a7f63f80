"""A recorded experiment: one object, two attempts in the rendering simulator, every message of its cell in MCAP.

The log's episodes match the attempts one to one, the tables rebuilt from the log alone equal those from the JSON
lines, and a log cut off in the middle of the second attempt still gives the first whole and the second as cut.
"""

from __future__ import annotations

import shutil

import pytest

from replay.extract import list_episodes
from workers.experiments.explore import explore
from workers.experiments.runner import logs_dir, read_attempts, read_logged_attempts

ATTEMPTS = 2


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    out = tmp_path_factory.mktemp("explore")
    # One combination of one arm: the fingertip push, which seldom reaches 1 cm at once, so two attempts run.
    rows = explore(["soap_box"], out, seed=4, arms=("r",), proxies=("bounding_box",),
                   controllers=("centroid_alignment",), primitives=("fingertip_push",), attempts=ATTEMPTS)
    return out, rows


def test_every_attempt_is_an_episode_of_the_log_and_the_log_rebuilds_the_tables(experiment):
    out, rows = experiment
    assert 1 <= len(rows) <= ATTEMPTS
    assert list((logs_dir(out) / "soap_box").glob("rec_*.mcap"))
    episodes = list_episodes(logs_dir(out))
    assert [(e.labels["trial"], e.labels["attempt"]) for e in episodes] == [
        (str(r["trial"]), str(r["attempt"])) for r in rows]
    assert all(e.complete and e.labels["object"] == "soap_box" for e in episodes)
    assert [e.labels["outcome"] for e in episodes] == [r["outcome"] for r in rows]
    assert read_logged_attempts(out) == read_attempts(out)
    def tables():  # the CSV tables written (table 7 only when some behaviour came within 4 cm)
        return {name: (out / name).read_text() for name in ("table6.csv", "table7.csv") if (out / name).exists()}

    from_json_lines = tables()
    for name in from_json_lines:
        (out / name).unlink()
    rebuilt = explore(["soap_box"], out, report_only=True, from_logs=True)
    assert rebuilt == rows and "table6.csv" in from_json_lines and tables() == from_json_lines


def test_a_log_cut_off_mid_attempt_gives_the_complete_attempts_and_reports_the_cut_one(experiment, tmp_path):
    out, rows = experiment
    (log,) = sorted((logs_dir(out) / "soap_box").glob("rec_*.mcap"))
    episodes = list_episodes(log)
    cut = tmp_path / "cut" / "logs" / "soap_box"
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
