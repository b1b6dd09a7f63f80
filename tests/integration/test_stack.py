"""The stack as users start it: compose.yaml validated by Docker Compose itself, `pushlab up`, the main job, the CLI."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import compose
import pytest

from replay.reader import summarize
from schemas.topics import CAMERA_COLOR
from tests.support.processes import REPO, RouterProcess, free_port, pushlab, run_pushlab, stop, wait_until

pytestmark = pytest.mark.integration
COMPOSE_BINARY = Path(compose.__file__).parent / "docker-compose"


def _compose_config(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(COMPOSE_BINARY), "-f", str(path), "config", "--quiet"], capture_output=True,
                          text=True, cwd=path.parent, timeout=60, env={**os.environ, "PUSHLAB_CELL": "cell0"})


def test_compose_file_passes_docker_compose_validation(tmp_path):
    assert COMPOSE_BINARY.exists()
    result = _compose_config(REPO / "compose.yaml")
    assert result.returncode == 0, result.stderr
    # The validator really validates: the same file with a misspelt key fails.
    broken = tmp_path / "compose.yaml"
    broken.write_text((REPO / "compose.yaml").read_text().replace("healthcheck:", "healthchek:", 1))
    (tmp_path / "Dockerfile").write_text("FROM scratch\n")
    bad = _compose_config(broken)
    assert bad.returncode != 0 and "healthchek" in bad.stderr


def _local_env(tmp_path: Path) -> dict[str, str]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    return {"PUSHLAB_ROUTER_LISTEN": endpoint, "PUSHLAB_CONNECT": endpoint, "PUSHLAB_CELL": "uptest",
            "PUSHLAB_RECORD_OUT": str(tmp_path / "run"), "PUSHLAB_DEMO_DURATION_S": "1.0"}


def test_up_starts_router_recorder_and_publisher_and_stops_cleanly(tmp_path):
    env = _local_env(tmp_path)
    log = tmp_path / "up.log"
    with open(log, "w") as out:
        up = subprocess.Popen([sys.executable, "-m", "workers.cli", "up"], cwd=REPO, env={**os.environ, **env},
                              stdout=out, stderr=subprocess.STDOUT)
    try:
        wait_until(lambda: "demo     | [up] exited with 0" in log.read_text(), 90, what="the demo publisher to finish")
    finally:
        code, _ = stop(up, timeout_s=60)
    output = log.read_text()
    assert code == 0, output
    for line in ("router   | [up] started", "recorder | [up] started", "demo     | [up] started",
                 "recorder | [up] stopped (exit 0)", "router   | [up] stopped (exit 0)"):
        assert line in output, output
    assert output.index("recorder | [up] stopped") < output.index("router   | [up] stopped")  # reverse order
    summary = summarize(tmp_path / "run")
    assert all(f.complete for f in summary.files)
    assert summary.keys[CAMERA_COLOR.key("uptest")].count == 16  # 1 s at 15 Hz, both ends included


def test_the_synthetic_demo_records_and_prints_a_summary(tmp_path):
    env = _local_env(tmp_path)
    env.pop("PUSHLAB_RECORD_OUT")
    result = run_pushlab("demo", "--synthetic", "--out", str(tmp_path / "demo"), "--duration", "1", env=env,
                         timeout_s=120)
    assert result.returncode == 0, result.stdout
    assert "pushlab/uptest/sensors/camera/depth" in result.stdout
    assert "pushlab.sensors.PointCloud" in result.stdout and "manifest:" in result.stdout
    assert (tmp_path / "demo" / "rec_0000.mcap").exists()


def test_the_main_job_runs_a_recorded_push_to_goal_episode_across_processes_the_same_every_time(tmp_path):
    """Router, recorder, simulator, segmenter, tracker, executor and the episode client as processes over Zenoh:
    the executor's closed loop end to end between processes, recorded as an episode with its plan; run twice, the
    lockstep simulator gives the same control records to the last bit, however the processes were scheduled."""
    from replay.extract import list_episodes
    from replay.reader import LogReader
    from schemas.topics import CONTROL_BEHAVIOUR, CONTROL_PLAN, CONTROL_STEP, PERCEPTION_TRACK

    def records(path):
        return [(r.tick, r.object.x_m, r.object.y_m, r.u_x_mps, r.u_y_mps, r.age_s)
                for _, r in LogReader(path, keys=[CONTROL_STEP.key("uptest")]).iter_messages()]

    runs = []
    for run in ("push", "again"):
        env = _local_env(tmp_path)
        env.pop("PUSHLAB_RECORD_OUT")
        result = run_pushlab("demo", "--out", str(tmp_path / run), env=env, timeout_s=600)
        assert result.returncode == 0, result.stdout
        assert re.search(r"episode: success with the [lr] arm", result.stdout), result.stdout
        assert (tmp_path / run / "trajectory.png").stat().st_size > 10_000
        errors = re.findall(r"([\d.]+) cm in truth \(([\d.]+) cm at the centre of its true footprint\)",
                            result.stdout)
        assert errors and all(abs(float(origin) - float(footprint)) <= 0.15  # the food box's origin is its
                              for origin, footprint in errors)  # footprint's centre
        # one episode per push, the last a success (a push the object at rest did not confirm is asked again)
        episodes = list_episodes(tmp_path / run)
        assert len(episodes) == len(errors) and all(e.complete and e.labels["object"] == "food_box" for e in episodes)
        assert episodes[-1].labels["outcome"] == "success"
        assert all(e.labels["outcome"] != "success" for e in episodes[:-1])
        keys = summarize(tmp_path / run).keys
        assert keys[CONTROL_STEP.key("uptest")].count > 50 and keys[PERCEPTION_TRACK.key("uptest")].count > 50
        assert keys[CONTROL_BEHAVIOUR.key("uptest") + "/_reply"].count == len(episodes)
        assert keys[CONTROL_PLAN.key("uptest")].count == len(episodes)
        runs.append(records(tmp_path / run))
    assert runs[0] == runs[1]


def test_a_worker_that_opened_a_zenoh_session_exits_with_its_own_code_and_output(router, tmp_path):
    """`console_main` ends such a process without the interpreter's finalization: the episode client, with its
    subscriptions' callback threads, finds no simulator and must still exit 1 with its reason printed, every time."""
    config = tmp_path / "episode.yaml"
    config.write_text("wait_s: 0.5\n")
    for _ in range(3):
        result = run_pushlab("episode", "--config", str(config), "--connect", router.endpoint, "--cell", "exittest",
                             timeout_s=60)
        assert result.returncode == 1, result.stdout
        assert "episode failed: the simulator did not answer within 0.5 s" in result.stdout, result.stdout


@pytest.mark.parametrize("argv, message", [
    ([], "usage"),
    (["frobnicate"], "invalid choice"),
    (["info"], "the following arguments are required: path"),
    (["bench", "everything"], "invalid choice"),
    (["replay", "x.mcap", "--rate", "fast"], "invalid float value"),
])
def test_usage_errors_exit_2(argv, message):
    result = run_pushlab(*argv)
    assert result.returncode == 2 and message in result.stdout


def test_a_router_stopped_as_soon_as_a_client_finds_it_exits_cleanly():
    # a client can reach the router before it has printed that it listens (in CI, under load, a SIGTERM sent then
    # killed it, exit -15, its output empty): its stop must already be set up
    for _ in range(3):
        RouterProcess().close()  # asserts exit code 0


def test_bad_paths_and_configs_exit_2_with_a_reason(tmp_path):
    missing = run_pushlab("info", str(tmp_path / "nothing.mcap"))
    assert missing.returncode == 2 and "no such log" in missing.stdout
    unvalidated = run_pushlab("eval", "contact-learning", "--logs", str(tmp_path / "logs"), "--results",
                              str(tmp_path / "results"), "--out", str(tmp_path / "out"))
    assert unvalidated.returncode == 2 and "contact-learning: no such log" in unvalidated.stdout
    bad = run_pushlab("record", "--out", str(tmp_path), env={"PUSHLAB_RECORD_CHUNK_KIB": "lots"})
    assert bad.returncode == 2 and "chunk_kib" in bad.stdout
    unhealthy = run_pushlab("health", "--router", "--connect", f"tcp/127.0.0.1:{free_port()}", "--timeout", "0.5")
    assert unhealthy.returncode == 1


def test_echo_topics_and_health_against_a_live_publisher(router, tmp_path):
    common = ["--connect", router.endpoint, "--cell", "clitest"]
    demo = pushlab("demo-publisher", "--duration-s", "30", *common)
    try:
        wait_until(lambda: run_pushlab("health", "demo", *common).returncode == 0, 30, what="demo healthy")
        assert run_pushlab("health", "--router", *common).returncode == 0
        echoed = run_pushlab("echo", "sensors/camera/info", "-n", "2", *common, timeout_s=30)
        assert echoed.returncode == 0
        lines = [l for l in echoed.stdout.splitlines() if l.startswith("pushlab/clitest/sensors/camera/info")]
        assert len(lines) == 2 and '"K": [' in lines[0] and "pushlab.sensors.CameraCalibration" in lines[0]
        topics = run_pushlab("topics", "--seconds", "1.5", *common, timeout_s=30)
        assert topics.returncode == 0 and "pushlab/clitest/sensors/camera/color" in topics.stdout
        assert "pushlab.sensors.RawImage" in topics.stdout
    finally:
        code, output = stop(demo)
    assert code == 0, output


def test_up_with_the_sim_profile_runs_simulator_and_perception_and_records_them(tmp_path):
    from schemas.topics import CLOCK, PERCEPTION_CLUSTERS, PERCEPTION_TRACK, TRUTH_OBJECTS

    env = {**_local_env(tmp_path), "PUSHLAB_SIM_OBJECTS": "[mug]", "PUSHLAB_SIM_CAMERA_WIDTH": "320",
           "PUSHLAB_SIM_CAMERA_HEIGHT": "240"}
    log = tmp_path / "up.log"
    with open(log, "w") as out:
        up = subprocess.Popen([sys.executable, "-m", "workers.cli", "up", "--profile", "sim"], cwd=REPO,
                              env={**os.environ, **env}, stdout=out, stderr=subprocess.STDOUT)

    def count(topic) -> int:
        try:
            keys = summarize(tmp_path / "run").keys
        except Exception:  # noqa: BLE001  (the file is not there yet)
            return 0
        return keys[topic.key("uptest")].count if topic.key("uptest") in keys else 0

    try:
        # every stream, not only the tracks: the synthetic publisher's frames are tracked too, and it may start first
        wait_until(lambda: all(count(t) >= 10 for t in (CLOCK, TRUTH_OBJECTS, PERCEPTION_CLUSTERS, PERCEPTION_TRACK)),
                   180, what="the simulator's clock, truth, clusters and tracks in the log")
    finally:
        code, _ = stop(up, timeout_s=60)
    output = log.read_text()
    assert code == 0, output
    for service in ("sim", "segmenter", "tracker", "singulation", "demo"):
        assert re.search(rf"^{service} +\| \[up\] (stopped \(exit 0\)|exited with 0)$", output, re.M), output
    summary = summarize(tmp_path / "run")
    assert all(summary.keys[t.key("uptest")].count >= 10 for t in (CLOCK, TRUTH_OBJECTS, PERCEPTION_CLUSTERS))
