"""The worker contract and the one way every worker process runs.

A worker is a small class with a typed config: ``attach(bus)`` declares its subscriptions, services and threads,
``close()`` releases them (idempotent). Workers that finish by themselves (the demo, an experiment) set ``done``;
long-running ones leave it unset until they are stopped.

`run_worker` is the process around it: it opens the bus, attaches the worker, publishes its resolved `WorkerConfig`
once (for the recorder's manifest), announces it alive (health checks), publishes `WorkerStatus` when its
error counters change, and on SIGINT/SIGTERM closes the worker and then the bus, exiting 0.

Config precedence, in one loader (`load_config`): the config class's defaults, then a YAML/JSON file, then
environment variables ``PUSHLAB_<WORKER>_<FIELD>``, then command-line overrides.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import signal
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any, Protocol, TypeVar

import msgspec
import yaml

from bus.base import Bus
from bus.config import BusConfig, open_bus
from schemas.meta import WorkerConfig, WorkerStatus
from schemas.topics import WORKER_CONFIG, WORKER_STATUS

log = logging.getLogger("pushlab.worker")

C = TypeVar("C", bound=msgspec.Struct)


class Worker(Protocol):
    """What `run_worker` needs of a worker.

    Attributes:
        name: The worker's name (``recorder``); also its health-check name.
        config: Its resolved, typed config.
        done: Set by the worker when it has finished its job (finite workers only).
        exit_code: The process exit code once done (0 on success).

    Optionally, ``shared_memory_pool_mb``: the Zenoh shared-memory pool its session asks for when
    ``PUSHLAB_SHM_POOL_MB`` does not say (a publisher of camera frames:
    `bus.config.FRAME_PUBLISHER_POOL_MB`); without it, Zenoh's 16 MiB.
    """

    name: str
    config: msgspec.Struct
    done: threading.Event
    exit_code: int

    def attach(self, bus: Bus) -> None:
        """Declares subscriptions, services and threads on ``bus``."""

    def close(self) -> None:
        """Stops threads and releases what `attach` declared; idempotent."""


def load_config(config_type: type[C], worker: str, *, file: str | Path | None = None,
                environ: dict[str, str] | None = None, overrides: dict[str, Any] | None = None) -> C:
    """Resolves defaults, then ``file`` (YAML or JSON), then ``PUSHLAB_<WORKER>_<FIELD>`` env vars, then
    ``overrides`` (None values are ignored) into a validated ``config_type``.

    Raises:
        ValueError: an unknown field or a value of the wrong type, naming it.
    """
    values: dict[str, Any] = msgspec.structs.asdict(config_type())
    fields = set(values)
    if file is not None:
        loaded = yaml.safe_load(Path(file).read_text()) or {}
        if not isinstance(loaded, dict):
            raise ValueError(f"{file}: a {worker} config file must hold a mapping")
        values.update(loaded)
    env = os.environ if environ is None else environ
    prefix = f"PUSHLAB_{worker.upper()}_"
    for name in fields:
        text = env.get(prefix + name.upper(), "")
        if text.strip():  # compose passes unset variables as empty strings
            values[name] = yaml.safe_load(text)
    values.update({k: v for k, v in (overrides or {}).items() if v is not None})
    unknown = set(values) - fields
    if unknown:
        raise ValueError(f"unknown {worker} config field(s): {', '.join(sorted(unknown))}")
    try:
        return msgspec.convert(values, config_type)
    except msgspec.ValidationError as error:
        raise ValueError(f"invalid {worker} config: {error}") from None


def publish_worker_config(bus: Bus, worker: Worker, bus_config: BusConfig | None = None) -> WorkerConfig:
    """Publishes ``worker``'s resolved config (and bus config) once, as the recorder's manifest expects."""
    config = msgspec.to_builtins(worker.config)  # nested structs (the executor's behaviour settings) as mappings
    if bus_config is not None:
        config["bus"] = bus_config.to_dict()
    message = WorkerConfig(worker=worker.name, config_json=json.dumps(config, sort_keys=True, default=str),
                           seed=config.get("seed"), argv=list(sys.argv), host=socket.gethostname(), pid=os.getpid())
    bus.publish(WORKER_CONFIG, message)
    return message


class _StatusReporter:
    def __init__(self, bus: Bus, worker: Worker) -> None:
        self.bus, self.worker = bus, worker
        self._last: dict[str, int] | None = None

    def maybe_publish(self, state: str = "running") -> None:
        errors = dict(self.bus.stats.decode_errors)
        for key, count in self.bus.stats.callback_errors.items():
            errors[key] = errors.get(key, 0) + count
        if errors != self._last or state != "running":
            self._last = errors
            self.bus.publish(WORKER_STATUS, WorkerStatus(worker=self.worker.name,
                                                         state=state if not errors or state != "running" else "degraded",
                                                         decode_errors=errors, message=self.bus.stats.last_error))


def run_worker(worker: Worker, bus_config: BusConfig, *, status_interval_s: float = 1.0,
               stop: threading.Event | None = None) -> int:
    """Runs ``worker`` on a Zenoh bus until it is done or the process gets SIGINT/SIGTERM; returns the exit code."""
    stop = stop or threading.Event()
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for signum in (signal.SIGINT, signal.SIGTERM):
            previous[signum] = signal.signal(signum, lambda *_: stop.set())
    if bus_config.shared_memory_pool_mb is None:
        worker_pool_mb = getattr(worker, "shared_memory_pool_mb", None)
        bus_config = dataclasses.replace(bus_config, shared_memory_pool_mb=worker_pool_mb)
    bus = open_bus(bus_config, worker.name)
    try:
        log.info("%s: config %s", worker.name, json.dumps(msgspec.to_builtins(worker.config), default=str))
        worker.attach(bus)  # first, so the recorder records its own config too
        publish_worker_config(bus, worker, bus_config)
        bus.declare_alive(worker.name)
        status = _StatusReporter(bus, worker)
        next_status = time.monotonic() + status_interval_s
        while not stop.is_set() and not worker.done.is_set():
            stop.wait(0.05)  # short slices: react to a signal and to `done` within 50 ms
            if time.monotonic() >= next_status:
                status.maybe_publish()
                next_status += status_interval_s
        status.maybe_publish("stopping")
        return worker.exit_code
    finally:
        try:
            worker.close()
        finally:
            bus.close()
            for signum, handler in previous.items():
                signal.signal(signum, handler)


# glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_HEAP_SERVED_UP_TO_BYTES = 32 * 2**20  # glibc's largest allowed mmap threshold on 64-bit
_FREE_KEPT_BYTES = 128 * 2**20


def reuse_freed_memory() -> None:
    """Has glibc's allocator keep the multi-megabyte buffers a frame passes through for reuse.

    By default glibc serves a buffer over its mmap threshold (128 KiB, raised as such buffers are freed) with a
    fresh mapping, and gives freed memory at the heap's top back to the OS beyond a trim threshold: every 2 MB
    frame payload (its bytes, its MCAP chunk, its compressed copy) is then page-faulted in anew, 4 KiB at a
    time. Measured on this project's 2-core VM, `McapLogWriter` writing 1.5 MiB frames with lz4 took 2016 page
    faults a frame and wrote 131 frames/s; with buffers up to 32 MiB served from the heap and up to 128 MiB of
    freed memory kept, 5 faults and 372 frames/s (uncompressed: 235 -> 488), peak memory unchanged (79 MB).
    Either setting alone gained little (144 and 108 frames/s). Every pushlab process calls this at start
    (`workers.cli.console_main`, the experiments' cell processes); elsewhere than glibc it does nothing.
    """
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        mallopt = ctypes.CDLL("libc.so.6").mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return
    mallopt(_M_MMAP_THRESHOLD, _HEAP_SERVED_UP_TO_BYTES)
    mallopt(_M_TRIM_THRESHOLD, _FREE_KEPT_BYTES)


def configure_logging(verbose: bool = False) -> None:
    """One log format for every pushlab process (stderr, level INFO or DEBUG)."""
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO, stream=sys.stderr,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
