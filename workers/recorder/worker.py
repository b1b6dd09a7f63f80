"""The recorder: subscribes to every key under ``pushlab/**`` and writes each sample to MCAP, bytes unchanged.

The Zenoh callback only queues the sample; one writer thread drains the queue into `McapLogWriter` every 50 ms,
everything queued at once (a wake-up per sample handed the interpreter to the writer and back once per message,
at the cost of the cell's threads it records), flushes at
least every ``flush_interval_s`` (so SIGKILL loses at most that much), rotates files as configured, adds each
worker's `WorkerConfig` to the run manifest, and publishes `RecorderStatus` with per-key counters. On close it
drains the queue, publishes a final status and finalises the file.

The queue is bounded (``queue_mb``). When the writer falls behind (a disk slower than the stream), the callback
waits for room, which holds up Zenoh's delivery to this session; with RELIABLE/BLOCK publishers that back-pressure
reaches the publishers, so nothing is dropped and memory stays bounded. LATEST topics drop instead, and the gaps
show as ``lost`` in the status.

A write failure (disk full, permissions) is logged and counted; samples keep queueing and writing is retried, so
a transient failure loses nothing already on disk.
"""

from __future__ import annotations

import collections
import datetime
import importlib.metadata
import json
import logging
import subprocess
import threading
import time
from pathlib import Path

import msgspec

from bus.base import Bus, RawSample, Subscription
from bus.codec import decode
from bus.errors import DecodeError
from replay.writer import McapLogWriter, RotationPolicy, host_name, manifest_from
from schemas.meta import RecorderStatus, WorkerConfig
from schemas.topics import RECORDER_STATUS, WORKER_CONFIG, split_key

log = logging.getLogger("pushlab.recorder")
STATUS_JOIN_S = 5.0  # how long closing waits for a status publication in progress

_PACKAGES = ("pushlab", "eclipse-zenoh", "mcap", "msgspec", "numpy", "sapien", "open3d", "scikit-learn", "osqp",
             "opencv-python-headless")


class RecorderConfig(msgspec.Struct, kw_only=True):
    """How the recorder writes.

    Attributes:
        name: The worker's name (header source and health-check name); give each recorder of a network its own.
        out: A ``.mcap`` file or a directory; ``{run}`` is replaced by a UTC timestamp run name.
        key_expr: What to record.
        rotate_mb: Start a new file after this many MiB (None: never).
        rotate_s: Start a new file after this many seconds (None: never).
        compression: ``lz4`` (default), ``zstd`` or ``none``. Rendered camera frames compress 25 to 70 times with
            lz4 (a 640 x 480 colour frame 1.2 MB to 18 kB, a 16UC1 depth frame 0.8 MB to 47 kB; `pushlab bench
            recorder` measures it on rendered frames); only noise-like pixels do not.
        chunk_kib: Uncompressed chunk size, KiB.
        validate: Decode each typed payload to count undecodable ones.
        flush_interval_s: Longest time between flushes to disk, seconds.
        queue_mb: Most payload MiB received but not yet written; beyond it the recorder applies back-pressure.
        status_interval_s: Period of `RecorderStatus`, seconds.
    """

    name: str = "recorder"
    out: str = "datasets/runs/{run}"
    key_expr: str = "pushlab/**"
    rotate_mb: float | None = None
    rotate_s: float | None = None
    compression: str = "lz4"
    chunk_kib: int = 1024
    validate: bool = True
    flush_interval_s: float = 1.0
    status_interval_s: float = 1.0
    queue_mb: float = 512.0


def run_name() -> str:
    """A run name from the current UTC time (``20261213T091500Z``)."""
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")


def git_commit(cwd: str | Path = ".") -> str:
    """The git commit of ``cwd``'s checkout (with ``-dirty`` when modified), or ``unknown``."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                               capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    if commit.returncode != 0:
        return "unknown"
    return commit.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def package_versions() -> dict[str, str]:
    """Installed versions of pushlab and its core dependencies."""
    versions = {}
    for name in _PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


class Recorder:
    """The recorder worker (see the module docstring).

    Args:
        config: Where and how to write.
    """

    def __init__(self, config: RecorderConfig | None = None) -> None:
        self.config = config or RecorderConfig()
        self.name = self.config.name
        self.done = threading.Event()
        self.exit_code = 0
        self.out = Path(self.config.out.replace("{run}", run_name()))
        self.writer: McapLogWriter | None = None
        self.write_errors = 0
        self._queue: collections.deque[RawSample] = collections.deque()
        self._queued_bytes = 0
        self._queue_limit = int(self.config.queue_mb * 2**20)
        self._room = threading.Condition()
        self._stopping_status = threading.Event()
        self._unbounded = False  # set at close: stop applying back-pressure so the subscription can be undeclared
        self._stopping = False  # set once undeclared: the writer drains the queue and ends
        self._bus: Bus | None = None
        self._subscription: Subscription | None = None
        self._thread: threading.Thread | None = None
        self._status_thread: threading.Thread | None = None
        self._writer_lock = threading.Lock()  # the writer's counters are read by the status thread
        self._closed = False

    def attach(self, bus: Bus) -> None:
        """Opens the first file, subscribes to ``key_expr`` and starts the writer and status threads."""
        self._bus = bus
        rotation = RotationPolicy(int(self.config.rotate_mb * 2**20) if self.config.rotate_mb else None,
                                  self.config.rotate_s)
        manifest = manifest_from({
            "git_commit": git_commit(), "host": host_name(), "started_utc": run_name(), "cell": bus.cell,
            "recorder_config": msgspec.structs.asdict(self.config), "packages": package_versions(),
        })
        self.writer = McapLogWriter(self.out, rotation=rotation, compression=self.config.compression,
                                    chunk_size=self.config.chunk_kib * 1024, validate=self.config.validate,
                                    manifest=manifest)
        log.info("recording %s to %s", self.config.key_expr, self.writer.path)
        self._subscription = bus.subscribe_raw(self.config.key_expr, self._enqueue)
        self._thread = threading.Thread(target=self._write_loop, name="recorder-writer", daemon=True)
        self._thread.start()
        self._status_thread = threading.Thread(target=self._status_loop, name="recorder-status", daemon=True)
        self._status_thread.start()

    def _enqueue(self, sample: RawSample) -> None:
        """Zenoh's callback: queue the sample, waiting for room while the queue is full (back-pressure)."""
        size = len(sample.payload)
        with self._room:
            while self._queued_bytes and self._queued_bytes + size > self._queue_limit and not self._unbounded:
                self._room.wait(0.1)
            self._queue.append(sample)
            self._queued_bytes += size
            if self._queued_bytes >= self._queue_limit // 2:  # else the writer takes the batch within 50 ms
                self._room.notify_all()

    # --- the writer thread --------------------------------------------------------------------------------------------
    # It never calls into the bus. A publication from this session also goes to its own `pushlab/**` subscription
    # (through the router's queue towards it), so a writer that published while its full queue holds Zenoh back
    # could wait on itself: seen as a deadlock under a 3 GB burst. Status is published by `_status_loop` instead.
    def _write_loop(self) -> None:
        last_flush = time.monotonic()
        while True:
            with self._room:  # everything queued at once: one wake-up per batch, not per sample
                if not self._stopping and self._queued_bytes < self._queue_limit // 2:
                    self._room.wait(0.05)  # gathering (woken early at close, or by a queue half full)
                if not self._queue and self._stopping:
                    break
                batch = list(self._queue)
                self._queue.clear()
            for sample in batch:
                self._write(sample)
            if batch:
                with self._room:
                    self._queued_bytes -= sum(len(sample.payload) for sample in batch)
                    self._room.notify_all()
            now = time.monotonic()
            if now - last_flush >= self.config.flush_interval_s:
                self._flush()
                last_flush = now

    def _status_loop(self) -> None:
        while not self._stopping_status.wait(self.config.status_interval_s):
            self._publish_status()

    def _write(self, sample: RawSample) -> None:
        try:
            with self._writer_lock:
                self.writer.write(sample)
        except Exception:  # disk full, a broken file: count it, keep the thread (and later samples) alive
            self.write_errors += 1
            log.exception("writing %s to %s failed (%d failures so far)", sample.key, self.writer.path,
                          self.write_errors)
            return
        parts = split_key(sample.key)
        if parts is not None and f"{parts[1]}/{parts[2]}" == WORKER_CONFIG.path:
            try:
                config = decode(sample.payload, WorkerConfig, sample.key)
            except DecodeError:
                return
            with self._writer_lock:
                self.writer.add_worker_config(f"{parts[0]}/{config.worker}", {
                    "config": config.config_json, "seed": json.dumps(config.seed), "argv": json.dumps(config.argv),
                    "host": config.host, "pid": str(config.pid)})

    def _flush(self) -> None:
        try:
            with self._writer_lock:
                self.writer.flush()
        except Exception:
            self.write_errors += 1
            log.exception("flushing %s failed", self.writer.path)

    def status(self) -> RecorderStatus:
        """The current counters."""
        with self._writer_lock:
            keys = [msgspec.structs.replace(c) for c in self.writer.counts()]
            return RecorderStatus(path=str(self.writer.path), files=len(self.writer.paths),
                                  bytes_written=self.writer.bytes_written, keys=keys, queue_depth=len(self._queue))

    def _publish_status(self) -> None:
        try:
            self._bus.publish(RECORDER_STATUS, self.status())
        except Exception:  # a closing bus must not end the status thread
            log.debug("recorder status not published", exc_info=True)

    def close(self) -> None:
        """Stops recording, writes everything queued, publishes a final status and finalises the file."""
        if self._closed or self.writer is None:
            self._closed = True
            return
        self._closed = True
        log.info("stopping: %d messages queued", len(self._queue))
        with self._room:
            self._unbounded = True
            self._room.notify_all()
        self._stopping_status.set()
        self._status_thread.join(STATUS_JOIN_S)
        status_blocked = self._status_thread.is_alive()
        if status_blocked:  # its publication waits on the bus: what is queued is still written and the file ended
            log.warning("the status thread is still publishing after %g s: closing without a final status",
                        STATUS_JOIN_S)
        if self._subscription is not None:
            self._subscription.close()
        with self._room:
            self._stopping = True
            self._room.notify_all()
        self._thread.join()
        if not status_blocked:
            self._publish_status()
        self.writer.close()
        total = sum(c.written for c in self.writer.counts())
        log.info("recorded %d messages on %d keys to %s", total, len(self.writer.keys),
                 ", ".join(map(str, self.writer.paths)))
