"""Helpers for tests with real processes: free ports, a router, CLI runs, waiting on conditions (never fixed sleeps)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

REPO = Path(__file__).resolve().parents[2]


def free_port() -> int:
    """An unused TCP port on loopback."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def poll(condition: Callable[[], object], timeout_s: float, interval_s: float = 0.01) -> object:
    """Polls ``condition`` until it returns something truthy (returned) or ``timeout_s`` passes (its last value)."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(interval_s)


def wait_until(condition: Callable[[], object], timeout_s: float = 20.0, interval_s: float = 0.02,
               what: str = "condition") -> object:
    """Polls ``condition`` until it returns something truthy; fails the test after ``timeout_s``."""
    value = poll(condition, timeout_s, interval_s)
    if not value:
        raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
    return value


class Pacer:
    """Paces a publisher at ``rate_hz`` against the monotonic clock (a rate the test needs, not a synchronisation)."""

    def __init__(self, rate_hz: float) -> None:
        self.period_s, self.next_s = 1.0 / rate_hz, time.monotonic()

    def wait(self) -> None:
        self.next_s += self.period_s
        delay = self.next_s - time.monotonic()
        if delay > 0:
            time.sleep(delay)


def pushlab(*args: str, env: dict[str, str] | None = None, **kwargs) -> subprocess.Popen:
    """Starts ``pushlab ARGS`` (this interpreter) in the repository, output captured."""
    return subprocess.Popen([sys.executable, "-m", "workers.cli", *args], cwd=REPO, env={**os.environ, **(env or {})},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kwargs)


def run_pushlab(*args: str, timeout_s: float = 60.0, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Runs ``pushlab ARGS`` to completion; returns the completed process (stdout and stderr merged)."""
    return subprocess.run([sys.executable, "-m", "workers.cli", *args], cwd=REPO, env={**os.environ, **(env or {})},
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout_s)


def stop(process: subprocess.Popen, sig: int = signal.SIGTERM, timeout_s: float = 30.0) -> tuple[int, str]:
    """Sends ``sig``, waits, and returns (exit code, output). On a hang: dumps its threads' stacks, kills and fails."""
    if process.poll() is None:
        process.send_signal(sig)
    try:
        output, _ = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGUSR1)  # pushlab's console_main prints every thread's stack on SIGUSR1
        try:
            process.communicate(timeout=1.0)  # reads the stacks (kept for the call below); it exits only if it can
        except subprocess.TimeoutExpired:
            pass
        process.kill()
        output, _ = process.communicate()
        raise AssertionError(f"process did not exit within {timeout_s} s after {sig!r}:\n{output}") from None
    return process.returncode, output or ""


class RouterProcess:
    """``pushlab router`` on a free loopback port."""

    def __init__(self) -> None:
        from bus.zenoh_bus import probe_router

        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.process = pushlab("router", "--listen", self.endpoint)
        if not probe_router([self.endpoint], timeout_s=15):
            code, output = stop(self.process)
            raise AssertionError(f"router did not start ({code}):\n{output}")

    def close(self) -> None:
        code, output = stop(self.process)
        assert code == 0, f"router exited with {code}:\n{output}"
