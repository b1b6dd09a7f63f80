"""The recorder worker on an in-memory bus: everything recorded, counters, manifest, a final status."""

from __future__ import annotations

import numpy as np

from bus import InMemoryBus, InMemoryNetwork
from replay.reader import LogReader, summarize
from schemas.meta import RecorderStatus
from schemas.sensors import RawImage
from schemas.topics import CAMERA_COLOR, RECORDER_STATUS
from tests.support.processes import wait_until
from workers.base import publish_worker_config
from workers.demo.worker import Demo
from workers.recorder.worker import Recorder, RecorderConfig


def test_records_every_message_with_counts_and_manifest(tmp_path):
    network = InMemoryNetwork()
    recorder_bus, publisher = InMemoryBus("c", "recorder", network), InMemoryBus("c", "camera", network)
    statuses: list[RecorderStatus] = []
    publisher.subscribe(RECORDER_STATUS, statuses.append)
    recorder = Recorder(RecorderConfig(out=str(tmp_path / "run"), status_interval_s=0.05))
    recorder.attach(recorder_bus)
    publish_worker_config(publisher, Demo())
    for i in range(50):
        publisher.publish(CAMERA_COLOR, RawImage.from_array(np.full((8, 8, 3), i, np.uint8), "rgb8"))
    publisher.publish_raw("pushlab/c/sensors/camera/color", b"not json")
    wait_until(lambda: any(k.written == 51 for s in statuses for k in s.keys), 10, what="a status counting 51")
    recorder.close()
    recorder.close()
    final = statuses[-1]
    color = next(k for k in final.keys if k.key == "pushlab/c/sensors/camera/color")
    assert (color.received, color.written, color.undecodable, color.lost) == (51, 51, 1, 0)
    summary = summarize(tmp_path / "run")
    assert summary.keys["pushlab/c/sensors/camera/color"].count == 51
    assert summary.keys["pushlab/c/sensors/camera/color"].undecodable == 1
    assert "pushlab.worker.c/demo" in summary.metadata
    assert summary.metadata["pushlab.manifest"]["cell"] == "c"
    assert all(f.complete for f in summary.files)
    frames = [m.decode() for m in LogReader(tmp_path / "run", keys=["pushlab/c/sensors/camera/color"]).iter_raw()
              if not m.undecodable]
    assert [f.to_array()[0, 0, 0] for f in frames] == list(range(50))
