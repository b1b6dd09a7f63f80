"""The launcher with real (tiny) processes: restart policies, health-gated start, ordered shutdown, exit codes."""

from __future__ import annotations

import io
import threading

import pytest

from workers.launcher import Launcher, load_compose
from tests.support.processes import wait_until

pytestmark = pytest.mark.integration


def _launch(tmp_path, text: str, **run_kwargs) -> tuple[int, str, Launcher]:
    (tmp_path / "compose.yaml").write_text(text)
    out = io.StringIO()
    launcher = Launcher(load_compose(tmp_path / "compose.yaml", {}), tmp_path, out=out)
    return launcher.run(**run_kwargs), out.getvalue(), launcher


def test_on_failure_restarts_up_to_its_limit_and_exit_code_from(tmp_path):
    code, log, launcher = _launch(tmp_path, """
services:
  flaky:
    image: local  # Compose wants one; local running ignores it
    command: ["sh", "-c", "echo try >> tries.txt; exit 3"]
    restart: on-failure:2
  main:
    image: local  # Compose wants one; local running ignores it
    command: ["sh", "-c", "while [ $(wc -l < tries.txt 2>/dev/null || echo 0) -lt 3 ]; do sleep 0.05; done; exit 7"]
""", exit_code_from="main")
    assert code == 7
    assert (tmp_path / "tries.txt").read_text().count("try") == 3  # the first run and two restarts
    assert "restart 2" in log and "restart 3" not in log


def test_health_gated_start_and_reverse_shutdown(tmp_path):
    stop = threading.Event()
    (tmp_path / "compose.yaml").write_text("""
services:
  base:
    image: local  # Compose wants one; local running ignores it
    command: ["sh", "-c", "sleep 0.3; touch ready; exec sleep 60"]
    healthcheck: {test: ["CMD-SHELL", "test -f ready"], interval: 100ms, retries: 50}
    stop_grace_period: 2s
  app:
    image: local  # Compose wants one; local running ignores it
    command: ["sh", "-c", "test -f ready && exec sleep 60"]
    depends_on: {base: {condition: service_healthy}}
""")
    out = io.StringIO()
    launcher = Launcher(load_compose(tmp_path / "compose.yaml", {}), tmp_path, out=out)
    result: list[int] = []
    runner = threading.Thread(target=lambda: result.append(launcher.run(stop=stop)))
    runner.start()
    try:
        wait_until(lambda: "app  | [up] started" in out.getvalue() and launcher.processes["app"].popen.poll() is None,
                   20, what="app to start after base is healthy")
    finally:
        stop.set()
        runner.join(30)
    log = out.getvalue()
    assert result == [0], log  # both ended by their stop signal: a clean shutdown
    assert log.index("app  | [up] stopped") < log.index("base | [up] stopped")


def test_a_service_that_never_gets_healthy_fails_the_start(tmp_path):
    code, log, _ = _launch(tmp_path, """
services:
  base:
    image: local  # Compose wants one; local running ignores it
    command: ["sleep", "60"]
    healthcheck: {test: ["CMD", "false"], interval: 50ms, retries: 3}
    stop_grace_period: 1s
  app:
    image: local  # Compose wants one; local running ignores it
    command: ["sleep", "60"]
    depends_on: {base: {condition: service_healthy}}
""")
    assert code == 1 and "base is unhealthy after 3 checks" in log and "app  | [up] started" not in log
