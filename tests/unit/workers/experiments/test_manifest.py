"""A run folder's protocol: written by its first run, and a later run that asks another is refused, naming the
difference, with the folder left as it was."""

from __future__ import annotations

import json

import pytest

from workers.cli import main
from workers.experiments.manifest import ProtocolMismatch, check_protocol, files_digest, manifest_path


def test_the_first_run_writes_the_protocol_and_a_run_that_asks_the_same_goes_on(tmp_path):
    check_protocol(tmp_path, "explore", {"seed": 0, "arms": ("l", "r")})
    record = json.loads(manifest_path(tmp_path).read_text())
    assert record["version"] == 1 and record["experiment"] == "explore"
    assert record["protocol"] == {"seed": 0, "arms": ["l", "r"]} and record["commit"]
    check_protocol(tmp_path, "explore", {"seed": 0, "arms": ["l", "r"]})  # a tuple and a list are one JSON value
    assert json.loads(manifest_path(tmp_path).read_text()) == record  # not rewritten


def test_another_seed_another_experiment_or_another_field_is_refused_and_the_manifest_is_kept(tmp_path):
    check_protocol(tmp_path, "contact-eval", {"seed": 0, "hidden_stop_s": 3.0})
    written = manifest_path(tmp_path).read_bytes()
    with pytest.raises(ProtocolMismatch, match=r"pushlab run contact-eval: .*hidden_stop_s 3.0 there, null here; "
                                               "seed 0 there, 1 here. Nothing was run"):
        check_protocol(tmp_path, "contact-eval", {"seed": 1, "hidden_stop_s": None})
    with pytest.raises(ProtocolMismatch, match="this folder holds a contact-eval run"):
        check_protocol(tmp_path, "explore", {"seed": 0})
    with pytest.raises(ProtocolMismatch, match=r"models_sha256 \(not named\) there, \"ab\" here"):
        check_protocol(tmp_path, "contact-eval", {"seed": 0, "hidden_stop_s": 3.0, "models_sha256": "ab"})
    assert manifest_path(tmp_path).read_bytes() == written


@pytest.mark.parametrize("text", ['{"version": 1, "experiment": "explore", "proto', "[]",
                                  '{"version": 2, "experiment": "explore", "protocol": {}}'])
def test_a_manifest_that_cannot_be_read_is_named_and_left_as_it_is(tmp_path, text):
    manifest_path(tmp_path).write_text(text)
    with pytest.raises(ProtocolMismatch, match="cannot read this folder's protocol"):
        check_protocol(tmp_path, "explore", {"seed": 0})
    assert manifest_path(tmp_path).read_text() == text


def test_the_digest_of_a_model_folder_follows_its_files_contents_and_names(tmp_path):
    models = tmp_path / "models"
    (models / "hold_out").mkdir(parents=True)
    (models / "straight.npz").write_bytes(b"a")
    (models / "hold_out" / "x.npz").write_bytes(b"b")
    first = files_digest(models)
    assert files_digest(models) == first
    (models / "hold_out" / "x.npz").write_bytes(b"c")
    assert files_digest(models) != first
    (models / "hold_out" / "x.npz").write_bytes(b"b")
    assert files_digest(models) == first
    (models / "hold_out" / "x.npz").rename(models / "hold_out" / "y.npz")
    assert files_digest(models) != first
    assert files_digest(tmp_path / "absent") == files_digest(tmp_path / "empty")


def test_a_run_under_another_seed_exits_2_before_any_cell_starts(tmp_path, capsys):
    """The command refuses before it runs anything: no cell, no attempts, no logs (a cell would take seconds to
    start and write its logs folder)."""
    out = tmp_path / "explore"
    check_protocol(out, "explore", {"seed": 0})
    assert main(["run", "explore", "--objects", "food_box", "--out", str(out), "--seed", "1", "--attempts", "1"]) == 2
    assert "seed 0 there, 1 here" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["run.json"]


def test_a_field_named_as_null_differs_from_one_not_named(tmp_path):
    check_protocol(tmp_path, "collect-contacts", {"seed": 0})
    with pytest.raises(ProtocolMismatch, match=r"hidden_stop_s \(not named\) there, null here"):
        check_protocol(tmp_path, "collect-contacts", {"seed": 0, "hidden_stop_s": None})
