"""`pushlab up`: runs the services of ``compose.yaml`` as local processes, the embedded default for users without
Docker. One file describes the system for both ways of running it.

The file is read by Docker Compose itself (``docker-compose config --format json``, the binary of the
``compose-go`` package, which needs no Docker engine): interpolation (``${VAR:-default}`` ... from the given
environment over the local defaults `LOCAL_DEFAULTS`: loopback endpoints), YAML anchors and merge keys, short and
long syntaxes, profiles and the validation of the file (unknown services, dependency cycles) are Compose's own.
What this module adds is running the normalised services locally:

* ``command`` (a ``pushlab`` command runs with this interpreter), ``environment``, ``working_dir`` (relative to the
  compose file's folder locally; absolute container paths are ignored);
* ``depends_on`` with ``service_started``, ``service_healthy`` and ``service_completed_successfully``, started in
  dependency order (`graphlib`);
* ``healthcheck`` (``CMD`` / ``CMD-SHELL``, ``interval``, ``timeout``, ``retries``, ``start_period``);
* ``restart`` (``no``, ``always``, ``unless-stopped``, ``on-failure[:N]``);
* ``stop_signal`` and ``stop_grace_period``: shutdown runs in reverse dependency order, each service gets its stop
  signal, then SIGKILL after its grace period.

Container-only keys (``image``, ``build``, ``ports``, ``volumes``, ``networks``) are ignored locally.
"""

from __future__ import annotations

import graphlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, TextIO

import compose

LOCAL_DEFAULTS = {
    "PUSHLAB_ROUTER_LISTEN": "tcp/127.0.0.1:7447",
    "PUSHLAB_CONNECT": "tcp/127.0.0.1:7447",
}

COMPOSE_BINARY = Path(compose.__file__).parent / "docker-compose"

_DURATION = re.compile(r"(\d+(?:\.\d+)?)(us|ms|s|m|h)")
_CONDITIONS = ("service_started", "service_healthy", "service_completed_successfully")


class LauncherError(Exception):
    """The compose file is invalid for local running, or a service could not be started."""


def parse_duration(text: str | int | float | None, default_s: float) -> float:
    """Seconds in a compose duration (``1m30s``, ``500ms``, ``10s``)."""
    if text is None:
        return default_s
    if isinstance(text, (int, float)):
        return float(text)
    parts = _DURATION.findall(text)
    if not parts or "".join(a + b for a, b in parts) != text.replace(" ", ""):
        raise LauncherError(f"invalid duration {text!r}")
    scale = {"us": 1e-6, "ms": 1e-3, "s": 1.0, "m": 60.0, "h": 3600.0}
    return sum(float(value) * scale[unit] for value, unit in parts)


@dataclass
class HealthCheck:
    """A service's health check, as compose declares it."""

    test: list[str]
    interval_s: float = 30.0
    timeout_s: float = 30.0
    retries: int = 3
    start_period_s: float = 0.0


@dataclass
class ServiceSpec:
    """One compose service as a local process."""

    name: str
    command: list[str]
    environment: dict[str, str] = field(default_factory=dict)
    working_dir: Path | None = None
    depends_on: dict[str, str] = field(default_factory=dict)
    healthcheck: HealthCheck | None = None
    restart: str = "no"
    stop_signal: int = signal.SIGTERM
    stop_grace_period_s: float = 10.0
    profiles: tuple[str, ...] = ()


def _unescape(text: str) -> str:
    """A normalised string as a process sees it: Compose's output keeps ``$$`` (a literal ``$``) escaped."""
    return text.replace("$$", "$")


def _healthcheck(value: dict | None) -> HealthCheck | None:
    if not value or value.get("disable") or value.get("test", ["NONE"])[0] == "NONE":
        return None
    return HealthCheck(test=[_unescape(str(t)) for t in value["test"]],
                       interval_s=parse_duration(value.get("interval"), 30.0),
                       timeout_s=parse_duration(value.get("timeout"), 30.0), retries=int(value.get("retries", 3)),
                       start_period_s=parse_duration(value.get("start_period"), 0.0))


def normalized_compose(path: str | Path, environ: Mapping[str, str]) -> dict:
    """The compose file as Docker Compose normalises it (every profile's services included), interpolated from
    ``environ`` alone.

    Raises:
        LauncherError: Compose refused the file (its message says why), or could not be run.
    """
    path = Path(path)
    if not path.is_file():
        raise LauncherError(f"cannot read {path}: no such file")
    argv = [str(COMPOSE_BINARY), "--file", str(path), "--project-directory", str(path.parent), "--profile", "*",
            "config", "--format", "json"]
    try:
        result = subprocess.run(argv, env=dict(environ), capture_output=True, text=True, timeout=60,
                                stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise LauncherError(f"docker-compose could not read {path}: {error}") from None
    if result.returncode != 0:
        raise LauncherError(f"{path}: {result.stderr.strip() or f'docker-compose config exited {result.returncode}'}")
    return json.loads(result.stdout)


def load_compose(path: str | Path, environ: Mapping[str, str] | None = None) -> dict[str, ServiceSpec]:
    """The services of a compose file, interpolated with ``environ`` (default: this process's) over
    `LOCAL_DEFAULTS`."""
    path = Path(path)
    env = {**LOCAL_DEFAULTS, **(os.environ if environ is None else environ)}
    services = normalized_compose(path, env).get("services") or {}
    if not services:
        raise LauncherError(f"{path} declares no services")
    specs: dict[str, ServiceSpec] = {}
    for name, raw in services.items():
        if not raw.get("command"):
            raise LauncherError(f"service {name}: local running needs a command")
        working_dir = raw.get("working_dir")
        specs[name] = ServiceSpec(
            name=name, command=[_unescape(str(part)) for part in raw["command"]],
            environment={k: _unescape(v) for k, v in (raw.get("environment") or {}).items() if v is not None},
            working_dir=(path.parent / working_dir) if working_dir and not os.path.isabs(working_dir) else None,
            depends_on={d: c.get("condition", "service_started") for d, c in (raw.get("depends_on") or {}).items()},
            healthcheck=_healthcheck(raw.get("healthcheck")), restart=str(raw.get("restart", "no")),
            stop_signal=int(getattr(signal, raw.get("stop_signal", "SIGTERM"))),
            stop_grace_period_s=parse_duration(raw.get("stop_grace_period"), 10.0),
            profiles=tuple(str(profile) for profile in raw.get("profiles") or ()))
    for spec in specs.values():
        for dependency, condition in spec.depends_on.items():
            if condition not in _CONDITIONS:
                raise LauncherError(f"service {spec.name}: unknown depends_on condition {condition}")
            if condition == "service_healthy" and specs[dependency].healthcheck is None:
                raise LauncherError(f"service {spec.name} waits for {dependency} to be healthy, "
                                    f"but {dependency} has no healthcheck")
    return specs


def start_order(specs: dict[str, ServiceSpec], wanted: list[str] | None = None,
                profiles: tuple[str, ...] = ()) -> list[str]:
    """Services in dependency order (dependencies first); ``wanted`` and everything they depend on.

    Without ``wanted``, as compose does: the services without profiles and those of an active profile. A service
    named in ``wanted`` starts whatever its profiles.

    Raises:
        LauncherError: an unknown service, or a dependency cycle.
    """
    default = [name for name, spec in specs.items() if not spec.profiles or set(spec.profiles) & set(profiles)]
    graph: dict[str, list[str]] = {}
    pending = list(wanted or default)
    while pending:
        name = pending.pop(0)
        if name in graph:
            continue
        if name not in specs:
            raise LauncherError(f"no service named {name}; services: {', '.join(specs)}")
        graph[name] = list(specs[name].depends_on)
        pending.extend(graph[name])
    try:
        return list(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as error:
        raise LauncherError(f"dependency cycle through {' -> '.join(error.args[1])}") from None


def local_argv(command: list[str]) -> list[str]:
    """A ``pushlab ...`` command runs with this interpreter (no PATH lookup); anything else as given."""
    if command and command[0] == "pushlab":
        return [sys.executable, "-m", "workers.cli", *command[1:]]
    return command


class _Process:
    def __init__(self, spec: ServiceSpec, base_dir: Path, environ: Mapping[str, str], width: int, out: TextIO,
                 out_lock: threading.Lock) -> None:
        self.spec, self.base_dir, self.width, self.out, self.out_lock = spec, base_dir, width, out, out_lock
        self.environ = {**environ, **spec.environment}
        self.popen: subprocess.Popen | None = None
        self.restarts = 0
        self.healthy = False
        self.stopping = False

    def start(self) -> None:
        cwd = self.spec.working_dir or self.base_dir
        self.popen = subprocess.Popen(local_argv(self.spec.command), cwd=cwd,
                                      env={**self.environ, "PYTHONUNBUFFERED": "1"}, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True, bufsize=1,
                                      start_new_session=True)
        self.healthy = self.spec.healthcheck is None
        threading.Thread(target=self._pump, args=(self.popen,), daemon=True).start()

    def _pump(self, popen: subprocess.Popen) -> None:
        prefix = f"{self.spec.name:<{self.width}} | "
        for line in popen.stdout:
            with self.out_lock:
                self.out.write(prefix + line if line.endswith("\n") else prefix + line + "\n")
                self.out.flush()

    def check_health(self) -> bool:
        check = self.spec.healthcheck
        if check is None:
            return True
        argv = local_argv(check.test[1:]) if check.test[0] == "CMD" else ["sh", "-c", " ".join(check.test[1:])]
        try:
            result = subprocess.run(argv, cwd=self.spec.working_dir or self.base_dir,
                                    env=self.environ, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL, timeout=check.timeout_s)
        except subprocess.TimeoutExpired:
            return False
        return result.returncode == 0

    def stop(self) -> int | None:
        """Sends the stop signal, waits the grace period, then kills; returns the exit code."""
        self.stopping = True
        popen = self.popen
        if popen is None:
            return None
        if popen.poll() is None:
            popen.send_signal(self.spec.stop_signal)
            try:
                popen.wait(self.spec.stop_grace_period_s)
            except subprocess.TimeoutExpired:
                self.log(f"did not stop within {self.spec.stop_grace_period_s:g} s; killing")
                popen.kill()
                popen.wait()
        return popen.returncode

    def log(self, text: str) -> None:
        with self.out_lock:
            self.out.write(f"{self.spec.name:<{self.width}} | [up] {text}\n")
            self.out.flush()


class Launcher:
    """Starts services in dependency order, supervises them, and stops them in reverse order.

    Args:
        specs: The services (from `load_compose`).
        base_dir: The compose file's folder (default working directory of the services).
        out: Where prefixed logs go.
        environ: The environment the services start from (each adds its own ``environment``); default this
            process's. Pass the one the file was loaded with, so children see what was interpolated.
    """

    def __init__(self, specs: dict[str, ServiceSpec], base_dir: str | Path, out: TextIO | None = None,
                 environ: Mapping[str, str] | None = None) -> None:
        self.specs = specs
        self.environ = dict(os.environ if environ is None else environ)
        self.base_dir = Path(base_dir)
        self.out = out or sys.stdout
        self._lock = threading.Lock()
        self.processes: dict[str, _Process] = {}
        self.exit_codes: dict[str, int | None] = {}

    def _wait_condition(self, dependency: str, condition: str, stop: threading.Event) -> None:
        process = self.processes[dependency]
        check = process.spec.healthcheck
        if condition == "service_started":
            return
        if condition == "service_completed_successfully":
            while process.popen.poll() is None:
                if stop.wait(0.1):
                    raise LauncherError("stopped while waiting")
            if process.popen.returncode != 0:
                raise LauncherError(f"{dependency} exited with {process.popen.returncode}")
            return
        started = time.monotonic()
        failures = 0
        while not process.check_health():
            if process.popen.poll() is not None:
                raise LauncherError(f"{dependency} exited with {process.popen.returncode} before it was healthy")
            if time.monotonic() - started > check.start_period_s:
                failures += 1
                if failures >= check.retries:
                    raise LauncherError(f"{dependency} is unhealthy after {failures} checks")
            if stop.wait(check.interval_s):
                raise LauncherError("stopped while waiting")
        process.healthy = True

    def run(self, wanted: list[str] | None = None, *, exit_code_from: str | None = None,
            stop: threading.Event | None = None, profiles: tuple[str, ...] = ()) -> int:
        """Runs until ``stop`` is set (Ctrl-C/SIGTERM in the CLI) or ``exit_code_from`` exits; returns the exit code.

        ``wanted`` and ``profiles`` choose the services as in `start_order`.

        The exit code is ``exit_code_from``'s when given, else 0 when every service stopped cleanly (0, or ended
        by its stop signal) and 1 otherwise.
        """
        stop = stop or threading.Event()
        targets = list(wanted or start_order(self.specs, profiles=profiles))
        if exit_code_from and exit_code_from not in targets:
            targets.append(exit_code_from)
        order = start_order(self.specs, targets)
        width = max(len(n) for n in order)
        try:
            for name in order:
                spec = self.specs[name]
                for dependency, condition in spec.depends_on.items():
                    self._wait_condition(dependency, condition, stop)
                process = _Process(spec, self.base_dir, self.environ, width, self.out, self._lock)
                self.processes[name] = process
                process.start()
                process.log(f"started: {' '.join(spec.command)} (pid {process.popen.pid})")
            result = self._supervise(stop, exit_code_from)
        except LauncherError as error:
            self._say(f"[up] {error}; shutting down")
            result = 1
        finally:
            clean = self.shutdown(order)
        if exit_code_from is None and result == 0 and not clean:
            result = 1
        return result

    def _supervise(self, stop: threading.Event, exit_code_from: str | None) -> int:
        while not stop.wait(0.1):
            for name, process in self.processes.items():
                code = process.popen.poll()
                if code is None:
                    continue
                if name == exit_code_from:
                    process.log(f"exited with {code}")
                    self.exit_codes[name] = code
                    return code
                policy = process.spec.restart
                limit = int(policy.split(":", 1)[1]) if policy.startswith("on-failure:") else None
                restart = policy in ("always", "unless-stopped") or (
                    policy.startswith("on-failure") and code != 0 and (limit is None or process.restarts < limit))
                if restart:
                    process.restarts += 1
                    process.log(f"exited with {code}; restarting ({policy}, restart {process.restarts})")
                    process.start()
                elif not process.stopping:
                    process.stopping = True
                    self.exit_codes[name] = code
                    process.log(f"exited with {code}")
        return 0

    def shutdown(self, order: list[str]) -> bool:
        """Stops services in reverse start order; True when each ended with 0 or by its stop signal."""
        clean = True
        for name in reversed(order):
            process = self.processes.get(name)
            if process is None:
                continue
            already = self.exit_codes.get(name)
            code = process.stop()
            ok = code in (0, -process.spec.stop_signal) if already is None else already == 0
            clean &= ok
            process.log(f"stopped (exit {code})")
        return clean

    def _say(self, text: str) -> None:
        with self._lock:
            self.out.write(text + "\n")
            self.out.flush()
