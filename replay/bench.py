"""Recorder and replay benchmarks (``pushlab bench recorder`` / ``pushlab bench replay``), in-process.

* recorder: `McapLogWriter` fed typed samples (validated or not, uncompressed or lz4, flushed every second as the
  recorder does): MB/s and msg/s for 1.5 MiB frames and for small messages, each beside MCAP's own writer
  (``mcap.writer.Writer``, one channel, the same chunk size and compression) writing the same payloads in the same
  run, and the ratio (target: ours >= 0.8 of MCAP's); MCAP's writer writes to a plain file, as a user's would, and
  again to the recorder's `StreamedFile`, which separates the library's cost from the file's. All end with the file
  closed and fsync'd. The end-to-end figure with the recorder attached to a live bus is part of ``pushlab bench
  bus``.
* replay: a log of small messages read back and published into a bus as fast as possible (reader, attachment
  rebuild and publish included): msg/s into an `InMemoryBus` with no subscriber (the replay path alone), and into
  a `ZenohBus` peer with no subscriber (adding Zenoh's publish cost).
"""

from __future__ import annotations

import io
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from bus import codec
from bus.base import RawSample
from bus.measurement import FRAME_BYTES, free_port, frame_message
from bus.memory import InMemoryBus
from replay.player import replay
from replay.reader import LogReader
from replay.writer import McapLogWriter, StreamedFile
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
    _fsync(writer.paths[-1])
    return time.perf_counter() - started


def _write_with_mcap(path: Path, samples: list[RawSample], compression: str, streamed: bool = False) -> float:
    """The same payloads through MCAP's own writer: one channel, no schema checks, the recorder's chunk size; to a
    plain file, or with ``streamed`` to the recorder's `StreamedFile` (the library's cost alone, same I/O)."""
    from mcap.writer import CompressionType, Writer

    started = time.perf_counter()
    with (io.BufferedWriter(StreamedFile(path)) if streamed else open(path, "wb")) as stream:
        writer = Writer(stream, chunk_size=1024 * 1024,
                        compression=CompressionType.LZ4 if compression == "lz4" else CompressionType.NONE)
        writer.start(profile="", library="bench")
        channel = writer.register_channel(topic=samples[0].key, message_encoding="json", schema_id=0)
        for sample in samples:
            writer.add_message(channel, log_time=sample.received_ns, data=sample.payload,
                               publish_time=sample.received_ns)
        writer.finish()
    _fsync(path)
    return time.perf_counter() - started


def _paired(folder: Path, samples: list[RawSample], validate: bool, compression: str,
            repeats: int) -> tuple[float, float, float]:
    """Median seconds of ours, of MCAP's writer to a plain file and of MCAP's writer to a `StreamedFile` on
    ``samples``, run in turns (the order rotating, each file deleted before the next run)."""
    runs = {"ours": lambda path: _write(path, samples, validate, compression),
            "mcap": lambda path: _write_with_mcap(path, samples, compression),
            "mcap_streamed": lambda path: _write_with_mcap(path, samples, compression, streamed=True)}
    seconds: dict[str, list[float]] = {who: [] for who in runs}
    order = list(runs)
    for k in range(repeats):
        for who in order[k % 3:] + order[:k % 3]:
            path = folder / f"{who}.mcap"
            seconds[who].append(runs[who](path))
            path.unlink()
    return tuple(float(np.median(seconds[who])) for who in order)


def _fsync(path: Path) -> None:
    with open(path, "rb+") as handle:
        os.fsync(handle.fileno())


def bench_recorder(quick: bool = False) -> list[dict]:
    """Writer throughput for frames and for small messages."""
    results = []
    with tempfile.TemporaryDirectory(prefix="pushlab-bench-") as tmp:
        frames = 60 if quick else 600
        frame = frame_message(FRAME_BYTES)
        samples = _samples(CAMERA_COLOR.key("bench"), frame, RawImage, frames)
        small_count = 20_000 if quick else 200_000
        clock = Clock(header=Header(stamp_ns=1, seq=1, source="bench"), tick=1)
        small = _samples(CLOCK.key("bench"), codec.encode(clock), Clock, small_count)
        for batch, validate, compression in ((samples, True, "none"), (samples, False, "none"), (samples, True, "lz4"),
                                             (small, True, "none")):
            ours, theirs, theirs_streamed = _paired(Path(tmp), batch, validate, compression,
                                                    repeats=1 if quick else 3)
            count, size = len(batch), len(batch[0].payload)
            results.append({"bench": "recorder.write", "payload_bytes": size, "messages": count,
                            "validate": validate, "compression": compression, "msg_per_s": round(count / ours, 1),
                            "MB_per_s": round(count * size / ours / 1e6, 2),
                            "mcap_writer_msg_per_s": round(count / theirs, 1),
                            "ratio_to_mcap_writer": round(theirs / ours, 2),
                            "mcap_writer_streamed_file_msg_per_s": round(count / theirs_streamed, 1),
                            "ratio_to_mcap_writer_streamed_file": round(theirs_streamed / ours, 2),
                            **({"target_ratio": 0.8} if batch is samples else {})})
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
