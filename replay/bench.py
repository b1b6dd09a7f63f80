"""Recorder and replay benchmarks (``pushlab bench recorder`` / ``pushlab bench replay``), in-process.

* recorder: `McapLogWriter` fed typed samples (validated, uncompressed, flushed every second as the recorder does):
  MB/s and msg/s for 1.5 MiB frames and for small messages. The end-to-end figure with the recorder attached to a
  live bus is part of ``pushlab bench bus``.
* replay: a log of small messages read back and published into a bus as fast as possible (reader, attachment
  rebuild and publish included): msg/s into an `InMemoryBus` with no subscriber (the replay path alone), and into
  a `ZenohBus` peer with no subscriber (adding Zenoh's publish cost).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from bus import codec
from bus.base import RawSample
from bus.measurement import FRAME_BYTES, free_port, frame_message
from bus.memory import InMemoryBus
from replay.player import replay
from replay.reader import LogReader
from replay.writer import McapLogWriter
from schemas.base import Header
from schemas.meta import Clock
from schemas.sensors import RawImage
from schemas.topics import CAMERA_COLOR, CLOCK


def _samples(key: str, payload: bytes, schema: type, count: int) -> list[RawSample]:
    now = time.time_ns()
    return [RawSample(key, payload, codec.ENCODING_JSON,
                      codec.encode_attachment(codec.Attachment(schema.schema_name, schema.schema_version, i, i + 1, "bench")),
                      now + i) for i in range(count)]


def _write(path: Path, samples: list[RawSample], validate: bool = True, compression: str = "none") -> float:
    writer = McapLogWriter(path, validate=validate, compression=compression)
    last_flush = started = time.perf_counter()
    for sample in samples:
        writer.write(sample)
        if time.perf_counter() - last_flush >= 1.0:
            writer.flush()
            last_flush = time.perf_counter()
    writer.close()
    return time.perf_counter() - started


def bench_recorder(quick: bool = False) -> list[dict]:
    """Writer throughput for frames and for small messages."""
    results = []
    with tempfile.TemporaryDirectory(prefix="pushlab-bench-") as tmp:
        frames = 60 if quick else 600
        frame = frame_message(FRAME_BYTES)
        for validate, compression in ((True, "none"), (False, "none"), (True, "lz4")):
            elapsed = _write(Path(tmp) / f"frames-{validate}-{compression}.mcap",
                             _samples(CAMERA_COLOR.key("bench"), frame, RawImage, frames), validate, compression)
            results.append({"bench": "recorder.write", "payload_bytes": len(frame), "messages": frames,
                            "validate": validate, "compression": compression, "msg_per_s": round(frames / elapsed, 1),
                            "MB_per_s": round(frames * len(frame) / elapsed / 1e6, 1)})
        small_count = 20_000 if quick else 200_000
        clock = Clock(header=Header(stamp_ns=1, seq=1, source="bench"), tick=1)
        small = codec.encode(clock)
        elapsed = _write(Path(tmp) / "small.mcap", _samples(CLOCK.key("bench"), small, Clock, small_count))
        results.append({"bench": "recorder.write", "payload_bytes": len(small), "messages": small_count,
                        "validate": True, "compression": "none", "msg_per_s": round(small_count / elapsed, 1),
                        "MB_per_s": round(small_count * len(small) / elapsed / 1e6, 2)})
    return results


def bench_replay(quick: bool = False) -> list[dict]:
    """Replay of small messages, as fast as possible, into an in-memory bus and into a Zenoh peer."""
    from bus.zenoh_bus import ZenohBus

    count = 20_000 if quick else 200_000
    results = []
    with tempfile.TemporaryDirectory(prefix="pushlab-bench-") as tmp:
        path = Path(tmp) / "small.mcap"
        small = codec.encode(Clock(header=Header(stamp_ns=1, seq=1, source="bench"), tick=1))
        _write(path, _samples(CLOCK.key("bench"), small, Clock, count))
        started = time.perf_counter()
        read = sum(1 for _ in LogReader(path).iter_raw())
        read_s = time.perf_counter() - started
        results.append({"bench": "replay.read", "messages": read, "msg_per_s": round(read / read_s, 1)})
        for name, make_bus in (("memory", lambda: InMemoryBus("bench", "replay")),
                               ("zenoh_peer", lambda: ZenohBus("replaybench", "replay", mode="peer",
                                                               listen=[f"tcp/127.0.0.1:{free_port()}"]))):
            with make_bus() as bus:
                result = replay(LogReader(path), bus, rate=None, synthesize_clock=False)
            results.append({"bench": "replay.publish", "bus": name, "messages": result.messages,
                            "msg_per_s": round(result.messages / result.wall_s, 1)})
    return results
