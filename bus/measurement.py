"""What every benchmark measures with: median and p99 in milliseconds, a free loopback port, and typed frame
payloads of a given size through the real codec. Benchmarks themselves live beside the code they measure (the
whole-system ones, which start workers, under `workers.bench`)."""

from __future__ import annotations

import os
import socket

import numpy as np

from bus import codec
from schemas.sensors import RawImage

FRAME_BYTES = 1536 * 1024  # 1.5 MiB, a 640x480 rgb8 frame plus a 16-bit depth frame


def free_port() -> int:
    """An unused TCP port on loopback."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def frame_message(size: int, seq: int = 0) -> bytes:
    """The JSON payload of a `RawImage` holding ``size`` bytes of sensor-like (noisy, incompressible) pixels."""
    width = max(1, size // 3 // 512) if size >= 1536 else max(1, size // 3)
    height = max(1, size // (3 * width))
    pixels = np.random.default_rng(seq).integers(0, 256, (height, width, 3), dtype=np.uint8)
    image = RawImage.from_array(pixels, "rgb8")
    image.header.seq, image.header.source = seq, "bench"
    return codec.encode(image)


def peak_rss_mb(pid: int | str = "self") -> float | None:
    """The peak resident memory of a process so far (Linux's VmHWM), MB; None where the kernel does not say (the
    process is gone, or no /proc)."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def cpu_seconds(pid: int | str = "self") -> float | None:
    """The CPU time (user + system, all threads) a process has used so far, seconds; None where the kernel does not
    say (the process is gone, or no /proc)."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()  # after the command name, which may hold spaces
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime: fields 14 and 15


def stats_ms(samples_s: list[float], digits: int = 4) -> dict[str, float]:
    """Median and 99th percentile of durations in seconds, as milliseconds (every benchmark reports these)."""
    values = np.asarray(samples_s) * 1e3
    return {"median": round(float(np.median(values)), digits), "p99": round(float(np.percentile(values, 99)), digits)}
