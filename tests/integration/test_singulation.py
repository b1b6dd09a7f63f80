"""Singulation (ch. 2) in the rendered simulator: two blocks pressed together singulated by Guided(4), judged from
truth, in an in-process cell and across processes (`pushlab up` with the simulator's services, then `pushlab
singulate --scene`)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from replay.reader import summarize
from schemas.topics import EXPERIMENT_SINGULATION_TRIAL, PLANNING_PUSH_REQUEST, PLANNING_SINGULATION
from tests.support.processes import REPO, free_port, run_pushlab, stop, wait_until
from workers.experiments.cell import FULL_RESOLUTION, Cell
from workers.experiments.runner import one_render_thread
from workers.experiments.scenes import load_scene
from workers.experiments.singulation import run_trial

pytestmark = pytest.mark.integration
SCENE = REPO / "datasets" / "scenes" / "two-blocks.yaml"


def test_guided_pushing_singulates_two_rendered_blocks_pressed_together(tmp_path):
    one_render_thread()
    cell = Cell(["centroid"], 0, camera=FULL_RESOLUTION, record=tmp_path / "log", extra_workers={"singulation": {}})
    try:
        trial = run_trial(cell.bus, lambda: cell.truth["objects"], "scene", 0, load_scene(SCENE), "guided(4)", 1)
        cell.bus.publish(EXPERIMENT_SINGULATION_TRIAL, trial)
    finally:
        cell.close()
    assert trial.reason == "singulated" and trial.believed_objects == 2
    assert trial.separated and trial.success, trial  # in truth: each block upright in a cluster of its own
    assert trial.pushes >= 1 and trial.outcomes[0] == "split"
    assert sorted({o.cluster for o in trial.final}) == sorted(o.cluster for o in trial.final)  # two clusters
    keys = summarize(tmp_path / "log").keys
    assert keys[PLANNING_SINGULATION.key("cell")].count == trial.attempts + 1  # a state per try and at the end
    assert keys[PLANNING_PUSH_REQUEST.key("cell") + "/_reply"].count == trial.attempts
    assert keys[EXPERIMENT_SINGULATION_TRIAL.key("cell")].count == 1


def test_pushlab_singulate_runs_a_scene_file_on_the_stack_across_processes(tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    env = {"PUSHLAB_ROUTER_LISTEN": endpoint, "PUSHLAB_CONNECT": endpoint, "PUSHLAB_CELL": "singtest",
           "PUSHLAB_RECORD_OUT": str(tmp_path / "run"), "PUSHLAB_SIM_LOCKSTEP": "true",
           "PUSHLAB_SIM_OBJECTS": "[]", "PUSHLAB_SIM_CAMERA_EVERY_TICKS": "2",
           "PUSHLAB_SIM_LOCKSTEP_TIMEOUT_S": "120"}
    log = tmp_path / "up.log"
    with open(log, "w") as out:
        up = subprocess.Popen([sys.executable, "-m", "workers.cli", "up", "router", "recorder", "sim", "segmenter",
                               "executor", "singulation"], cwd=REPO, env={**os.environ, **env}, stdout=out,
                              stderr=subprocess.STDOUT)
    try:
        wait_until(lambda: "singulation | [up] started" in log.read_text(), 120, what="the planner to start")
        result = run_pushlab("singulate", "--scene", str(SCENE), "--connect", endpoint, "--cell", "singtest",
                             "--wait", "180", timeout_s=900)
    finally:
        code, _ = stop(up, timeout_s=60)
    assert result.returncode == 0, result.stdout + log.read_text()[-3000:]
    assert "the planner ended 'singulated'" in result.stdout and "in truth separated" in result.stdout
    assert code == 0, log.read_text()[-3000:]
    keys = summarize(tmp_path / "run").keys
    assert keys[PLANNING_SINGULATION.key("singtest")].count >= 2


def test_a_scene_file_that_is_not_one_exits_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("objects:\n  - {name: wooden_block, x: 0.6}\n")
    result = run_pushlab("singulate", "--scene", str(bad))
    assert result.returncode == 2 and "not a scene file" in result.stdout
