"""Bus benchmarks (``pushlab bench bus``): latency and throughput between real processes over the router.

Every figure crosses process boundaries on loopback, as workers do: this process publishes, helper processes
(started with ``python -m workers.bench.bus <role>``) subscribe, and a `pushlab router` relays. Payloads are typed
messages through the real codec (`RawImage` of 64 B and of 1.5 MiB), so encode and decode costs are included.

* latency: ping-pong through an echo process; one-way latency is half the round trip (both ends on one clock).
* throughput: publish N messages as fast as RELIABLE/BLOCK allows to a counting subscriber, with the recorder
  attached, from a session with the simulator's shared-memory pool (`bus.config.FRAME_PUBLISHER_POOL_MB`, or
  ``PUSHLAB_SHM_POOL_MB``); loss is what the subscriber and the recorder did not receive. Beside the recorder's
  rate: the rate at which plain writes put the same payloads into a new file on the same file system right after
  it. Every throughput run reports the CPU time each process spent per message (publisher, router, subscriber,
  recorder) and how many cores they kept busy together.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from bus import codec
from bus.config import FRAME_PUBLISHER_POOL_MB, bus_config_from_args
from bus.measurement import FRAME_BYTES, cpu_seconds, frame_message, free_port, stats_ms
from bus.zenoh_bus import ZenohBus, probe_router
from replay.reader import LogReader
from schemas.sensors import RawImage
from schemas.topics import RECORDER_STATUS
from workers.base import reuse_freed_memory

CELL = "bench"
PING = f"pushlab/{CELL}/bench/ping"
PONG = f"pushlab/{CELL}/bench/pong"
FLOOD = f"pushlab/{CELL}/bench/flood"
DONE = f"pushlab/{CELL}/bench/done"


class BenchStack:
    """A router (and helper processes) on a free loopback port, stopped on exit."""

    def __init__(self) -> None:
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.processes: list[subprocess.Popen] = []
        self.start([sys.executable, "-m", "workers.cli", "router", "--listen", self.endpoint])
        if not probe_router([self.endpoint], timeout_s=10):
            raise RuntimeError("the benchmark router did not come up")

    def start(self, argv: list[str], **kwargs) -> subprocess.Popen:
        process = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **kwargs)
        self.processes.append(process)
        return process

    def helper(self, role: str, *extra: str) -> subprocess.Popen:
        return self.start([sys.executable, "-m", "workers.bench.bus", role, "--connect", self.endpoint, *extra])

    def bus(self, source: str, shared_memory_pool_mb: float | None = None) -> ZenohBus:
        return ZenohBus(CELL, source, connect=[self.endpoint], shared_memory_pool_mb=shared_memory_pool_mb)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        for process in reversed(self.processes):
            if process.poll() is None:
                process.terminate()
        for process in reversed(self.processes):
            try:
                process.wait(30)
            except subprocess.TimeoutExpired:
                process.kill()


def _wait_for(condition, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


def bench_latency(stack: BenchStack, size: int, rounds: int) -> dict:
    """Round trips of a ``size``-byte typed message through an echo process."""
    stack.helper("echo")
    bus = stack.bus("bench-latency")
    arrived = threading.Event()
    bus.subscribe_raw(PONG, lambda sample: arrived.set())
    payload = frame_message(size)
    # Wait until the echo answers: matching alone can precede a working route (see the note in tests).
    if not _wait_for(lambda: (bus.publish_raw(PING, payload), arrived.wait(0.2))[1], 30):
        raise RuntimeError("echo process did not answer")
    rtts = []
    for _ in range(rounds):
        arrived.clear()
        started = time.perf_counter()
        bus.publish_raw(PING, payload)
        if not arrived.wait(5):
            raise RuntimeError("echo reply lost")
        rtts.append(time.perf_counter() - started)
    bus.close()
    one_way = [r / 2 for r in rtts]
    return {"bench": "bus.latency", "pixel_bytes": size, "payload_bytes": len(payload), "rounds": rounds,
            "one_way_ms": stats_ms(one_way), "round_trip_ms": stats_ms(rtts)}


def bench_throughput(stack: BenchStack, size: int, count: int, with_recorder: bool) -> dict:
    """``count`` typed messages published as fast as BLOCK allows; received by a subscriber process (and the
    recorder when asked). The recording (3 GB for 1500 frames) is deleted afterwards."""
    with tempfile.TemporaryDirectory(prefix="pushlab-bench-") as out_dir:
        return _throughput(stack, size, count, with_recorder, Path(out_dir))


def _throughput(stack: BenchStack, size: int, count: int, with_recorder: bool, out_dir: Path) -> dict:
    result_file = out_dir / "received.json"
    stack.helper("count", "--expect", str(count), "--result", str(result_file))
    recorder = None
    if with_recorder:
        recorder = stack.start([sys.executable, "-m", "workers.cli", "record", "--out", str(out_dir / "log.mcap"),
                                "--connect", stack.endpoint, "--cell", CELL])
    # The publisher's session has the simulator's pool (it stands for the camera); the others keep their defaults.
    pool_mb = bus_config_from_args(argparse.Namespace()).shared_memory_pool_mb or FRAME_PUBLISHER_POOL_MB
    bus = stack.bus("bench-throughput", shared_memory_pool_mb=pool_mb)
    ready = threading.Event()
    bus.subscribe_raw(DONE, lambda sample: ready.set())
    # The counter answers on DONE once it sees a warm-up sample; the recorder is given the same handshake by
    # waiting for its liveliness and a recorded warm-up sample (its status counts it).
    warm = frame_message(64, seq=0)
    if not _wait_for(lambda: (bus.publish_raw(FLOOD + "_warmup", warm), ready.wait(0.2))[1], 30):
        raise RuntimeError("counting subscriber did not come up")
    if recorder is not None and not _wait_for(lambda: "recorder" in bus.alive(0.5), 30):
        raise RuntimeError("recorder did not come up")
    if recorder is not None:
        time.sleep(0.5)  # let the recorder's subscription route settle before timing starts
    payloads = [frame_message(size, seq=i + 1) for i in range(min(count, 8))]
    ready.clear()
    others = {"router": stack.processes[0].pid, **({"recorder": recorder.pid} if recorder is not None else {})}
    cpu_before = {role: cpu_seconds(pid) for role, pid in {"publisher": os.getpid(), **others}.items()}
    started = time.perf_counter()
    attachments = [codec.encode_attachment(codec.Attachment(RawImage.schema_name, RawImage.schema_version, i, i + 1,
                                                            "bench")) for i in range(count)]
    for i in range(count):
        bus.publish_raw(FLOOD, payloads[i % len(payloads)], attachment=attachments[i])
    publish_s = time.perf_counter() - started
    finished = ready.wait(120)
    elapsed = time.perf_counter() - started
    cpu_after = {"publisher": cpu_seconds()}
    if recorder is None:
        cpu_after["router"], window_s = cpu_seconds(others["router"]), elapsed
    bus.close()
    counted = json.loads(result_file.read_text()) if result_file.exists() else {"received": 0, "cpu_s": None}
    received = counted["received"]
    result = {"bench": "bus.throughput", "pixel_bytes": size, "payload_bytes": len(payloads[0]), "sent": count, "received": received,
              "lost": count - received, "completed": finished, "with_recorder": with_recorder,
              "msg_per_s": round(received / elapsed, 1), "MB_per_s": round(received * len(payloads[0]) / elapsed / 1e6, 1),
              "publish_only_msg_per_s": round(count / publish_s, 1), "publisher_shared_memory_pool_mb": pool_mb}
    if recorder is not None:
        # Stop the recorder only once it counted everything: what it has not received yet is still in flight.
        watch = stack.bus("bench-watch")
        recorded_counts: dict[str, int] = {}
        watch.subscribe(RECORDER_STATUS, lambda s: recorded_counts.update({k.key: k.received for k in s.keys}))
        caught_up = _wait_for(lambda: recorded_counts.get(FLOOD, 0) >= count, 120)
        cpu_after["recorder"], cpu_after["router"] = cpu_seconds(recorder.pid), cpu_seconds(others["router"])
        window_s = time.perf_counter() - started
        result["recorder_msg_per_s"] = round(count / window_s, 1)
        result["recorder_caught_up"] = caught_up
        watch.close()
        recorder.terminate()
        recorder.wait(60)

        recorded = sum(1 for m in LogReader(out_dir / "log.mcap", keys=[FLOOD]).iter_raw())
        result["recorded"] = recorded
        result["recorder_lost"] = count - recorded
        result["plain_file_write_msg_per_s"] = _plain_file_write_rate(out_dir / "plain.bin", payloads[0], count)
    used = {role: cpu_after[role] - cpu_before[role] for role in cpu_after
            if cpu_after[role] is not None and cpu_before.get(role) is not None}
    if counted["cpu_s"] is not None:
        used["subscriber"] = counted["cpu_s"]
    # What each process spent per message, and how many of the machine's cores they kept busy together: where
    # the publisher, the router and the subscriber already fill every core, nothing added (a recorder) comes free.
    result["cpu_ms_per_msg"] = {role: round(1e3 * cpu_s / count, 3) for role, cpu_s in sorted(used.items())}
    result["cores_busy"] = round(sum(used.values()) / window_s, 2)
    result["cores"] = os.cpu_count()
    return result


def _plain_file_write_rate(path: Path, payload: bytes, count: int) -> float:
    """Messages per second that plain ``write`` calls put into a new file beside the recording (no MCAP, no bus),
    right after it: what the file system takes while the recording's pages are still being written back (seen on
    this VM: 88-151 msg/s after a 3 GB recording, 600-1243 msg/s with no recording before it)."""
    started = time.perf_counter()
    with open(path, "wb") as stream:
        for _ in range(count):
            stream.write(payload)
    rate = count / (time.perf_counter() - started)
    path.unlink()
    return round(rate, 1)


def run(quick: bool = False) -> list[dict]:
    """All bus benchmarks; each result is one JSON-able dict."""
    results = []
    with BenchStack() as stack:
        results.append(bench_latency(stack, 64, 200 if quick else 2000))
    with BenchStack() as stack:
        results.append(bench_latency(stack, FRAME_BYTES, 50 if quick else 300))
    with BenchStack() as stack:
        results.append(bench_throughput(stack, 64, 5_000 if quick else 50_000, with_recorder=False))
    with BenchStack() as stack:
        results.append(bench_throughput(stack, FRAME_BYTES, 100 if quick else 1500, with_recorder=False))
    with BenchStack() as stack:
        results.append(bench_throughput(stack, FRAME_BYTES, 100 if quick else 1500, with_recorder=True))
    return results


# --- helper processes ---------------------------------------------------------------------------------------------------
def _echo(connect: list[str]) -> None:
    bus = ZenohBus(CELL, "bench-echo", connect=connect)
    bus.subscribe_raw(PING, lambda sample: bus.publish_raw(PONG, sample.payload))
    threading.Event().wait()


def _count(connect: list[str], expect: int, result: Path) -> None:
    bus = ZenohBus(CELL, "bench-count", connect=connect)
    received = [0]
    cpu_at_warmup: list[float | None] = []
    done = threading.Event()

    def on_warmup(sample) -> None:
        if not cpu_at_warmup:
            cpu_at_warmup.append(cpu_seconds())
        bus.publish_raw(DONE, b"{}")

    def on_flood(sample) -> None:
        codec.decode(sample.payload, RawImage, sample.key)  # a real subscriber decodes what it receives
        received[0] += 1
        if received[0] >= expect:
            done.set()

    bus.subscribe_raw(FLOOD + "_warmup", on_warmup)
    bus.subscribe_raw(FLOOD, on_flood)
    done.wait(300)
    now, before = cpu_seconds(), cpu_at_warmup[0] if cpu_at_warmup else None
    cpu_s = now - before if now is not None and before is not None else None
    result.write_text(json.dumps({"received": received[0], "cpu_s": cpu_s}))
    bus.publish_raw(DONE, b"{}")
    time.sleep(0.2)
    bus.close()


def main(argv: list[str] | None = None) -> int:
    """Entry point of the helper processes (``python -m workers.bench.bus echo|count``)."""
    parser = argparse.ArgumentParser(prog="python -m workers.bench.bus")
    parser.add_argument("role", choices=["echo", "count"])
    parser.add_argument("--connect", action="append", required=True)
    parser.add_argument("--expect", type=int, default=0)
    parser.add_argument("--result", type=Path)
    args = parser.parse_args(argv)
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    reuse_freed_memory()  # set up as a worker process is (`workers.cli.console_main`)
    if args.role == "echo":
        _echo(args.connect)
    else:
        _count(args.connect, args.expect, args.result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
