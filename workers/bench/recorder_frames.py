"""`pushlab bench recorder`, on rendered frames: what a camera frame costs on disk and in write time, per depth
encoding and chunk compression, measured on the simulator's own images (random pixels, `replay.bench`, are the
incompressible worst case; rendered tables are not).

For each camera size and Kinect noise on or off: the colour (``rgb8``), depth (``16UC1`` millimetres or ``32FC1``
metres) and self-mask (``mono8``) messages of 30 rendered frames, through the real codec, written by
`McapLogWriter` with no, lz4 and zstd chunk compression (validated, as the recorder writes). Reported: bytes on
disk per frame, MB per sim second at the experiments' 15 Hz camera, frames written per second, and the largest
depth error of ``16UC1`` against the rendered metres.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from bus import codec
from bus.base import RawSample
from replay.writer import McapLogWriter
from schemas.base import Header
from schemas.sensors import DepthImage, RawImage
from schemas.topics import CAMERA_COLOR, CAMERA_DEPTH, CAMERA_SELF_MASK

CAMERA_HZ = 15.0  # the experiments' and the main job's camera (every other 30 Hz tick)


def _sample(key: str, message, seq: int) -> RawSample:
    attachment = codec.encode_attachment(codec.Attachment(message.schema_name, message.schema_version, seq,
                                                          seq + 1, "bench"))
    return RawSample(key, codec.encode(message), codec.ENCODING_JSON, attachment, time.time_ns())


def _frame_samples(frames, depth_encoding: str) -> list[RawSample]:
    samples = []
    for seq, frame in enumerate(frames):
        header = Header(stamp_ns=seq * 66_666_667, frame_id="head_mount_kinect_rgb_optical_frame")
        samples += [_sample(CAMERA_COLOR.key("bench"), RawImage.from_array(frame.rgb, "rgb8", header=header), seq),
                    _sample(CAMERA_DEPTH.key("bench"), DepthImage.from_metres(frame.depth_m, depth_encoding,
                                                                              header=header), seq),
                    _sample(CAMERA_SELF_MASK.key("bench"),
                            RawImage.from_array(frame.self_mask.astype(np.uint8) * 255, "mono8", header=header), seq)]
    return samples


def bench_rendered_frames(quick: bool = False) -> list[dict]:
    """Disk bytes and write rate of rendered frames per encoding and compression (see the module docstring)."""
    from workers.sim.bench import rendered_frames

    count = 10 if quick else 30
    results = []
    with tempfile.TemporaryDirectory(prefix="pushlab-bench-") as tmp:
        for width, height in ((320, 240), (640, 480)):
            for noise in (False, True):
                frames, _ = rendered_frames(count, width, height, depth_noise=noise)
                worst_mm = max(float(np.nanmax(np.abs(DepthImage.from_metres(f.depth_m).metres() - f.depth_m)))
                               for f in frames) * 1e3
                for depth_encoding in ("16UC1", "32FC1"):
                    samples = _frame_samples(frames, depth_encoding)
                    payload = sum(len(s.payload) for s in samples) / count
                    for compression in ("none", "lz4", "zstd"):
                        path = Path(tmp) / f"{width}-{noise}-{depth_encoding}-{compression}.mcap"
                        writer = McapLogWriter(path, compression=compression)
                        started = time.perf_counter()
                        for sample in samples:
                            writer.write(sample)
                        writer.close()
                        elapsed = time.perf_counter() - started
                        disk = sum(f.stat().st_size for f in Path(tmp).glob(f"{path.stem}*.mcap")) / count
                        results.append({
                            "bench": "recorder.rendered_frames", "width": width, "height": height,
                            "depth_noise": noise, "depth_encoding": depth_encoding, "compression": compression,
                            "frames": count, "payload_kB_per_frame": round(payload / 1e3, 1),
                            "disk_kB_per_frame": round(disk / 1e3, 1),
                            "disk_MB_per_sim_s_at_15Hz": round(disk * CAMERA_HZ / 1e6, 3),
                            "frames_per_s": round(count / elapsed, 1),
                            "depth_16UC1_max_error_mm": round(worst_mm, 3)})
    return results
