"""Rendered depth through the log: recorded as 16UC1 millimetres in an lz4 MCAP chunk, it reads back as the
rendered metres to half a millimetre, on a channel Foxglove's Image panel opens."""

from __future__ import annotations

import numpy as np
from mcap.reader import make_reader

from bus import InMemoryBus
from replay.reader import LogReader
from replay.writer import McapLogWriter
from schemas.sensors import DepthImage
from schemas.topics import CAMERA_DEPTH
from workers.sim.bench import rendered_frames


def test_rendered_depth_from_the_log_equals_the_rendered_depth_to_a_millimetre(tmp_path):
    frames, _ = rendered_frames(2, 320, 240, depth_noise=True)
    writer = McapLogWriter(tmp_path / "depth.mcap", compression="lz4")
    bus = InMemoryBus("c", "sim")
    bus.subscribe_raw("pushlab/**", writer.write)
    for frame in frames:
        bus.publish(CAMERA_DEPTH, DepthImage.from_metres(frame.depth_m))
    writer.close()
    logged = [message for _, message in LogReader(tmp_path / "depth.mcap").iter_messages()
              if isinstance(message, DepthImage)]
    assert len(logged) == 2
    for frame, message in zip(frames, logged):
        depth = message.metres()
        assert np.array_equal(np.isnan(depth), ~np.isfinite(frame.depth_m))  # no return stays no return
        seen = np.isfinite(frame.depth_m)
        assert seen.mean() > 0.5 and np.max(np.abs(depth[seen] - frame.depth_m[seen])) <= 0.0005 + 1e-6
    with open(tmp_path / "depth.mcap", "rb") as handle:
        schemas = {channel.topic: schema.name for schema, channel, _ in make_reader(handle).iter_messages()}
    assert schemas == {CAMERA_DEPTH.key("c"): "foxglove.RawImage"}
