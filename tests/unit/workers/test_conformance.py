"""Every worker honours the contract: constructs, attaches to a bus, publishes only declared types, closes twice."""

from __future__ import annotations

import pytest

from bus import InMemoryBus, codec
from schemas.topics import TOPICS, Topic
from tests.support.processes import wait_until
from workers.demo.worker import Demo, DemoConfig
from workers.recorder.worker import Recorder, RecorderConfig

WORKERS = {
    "recorder": lambda tmp: Recorder(RecorderConfig(out=str(tmp / "run"), status_interval_s=0.05)),
    "demo": lambda tmp: Demo(DemoConfig(duration_s=0.2, rate_hz=20)),
}


@pytest.mark.parametrize("name", sorted(WORKERS))
def test_worker_contract(name, tmp_path):
    bus = InMemoryBus("c", name)
    published = []
    bus.subscribe_raw("pushlab/**", published.append)
    worker = WORKERS[name](tmp_path)
    assert worker.name == name and not worker.done.is_set()
    worker.attach(bus)
    wait_until(lambda: published, 10, what=f"{name} to publish")
    if name == "demo":
        wait_until(worker.done.is_set, 10, what="the demo to finish")
        assert worker.exit_code == 0
    worker.close()
    worker.close()
    for sample in published:
        entry = TOPICS.resolve(sample.key) or (TOPICS.resolve_mirror(sample.key) or (None,))[0]
        assert entry is not None, f"{name} published on undeclared key {sample.key}"
        meta = sample.meta
        assert meta is not None and meta.source == name
        if isinstance(entry, Topic):
            assert meta.schema == entry.type.schema_name
            codec.decode(sample.payload, entry.type, sample.key)
