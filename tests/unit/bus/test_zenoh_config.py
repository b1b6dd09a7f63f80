"""The Zenoh session config's shared-memory pool: Zenoh's own unless a session asks (the simulator, which publishes
the camera's frames, or ``PUSHLAB_SHM_POOL_MB``), and never more than ``/dev/shm`` can hold."""

from __future__ import annotations

import argparse
import json
import os
from types import SimpleNamespace

import pytest

from bus import zenoh_bus
from bus.config import FRAME_PUBLISHER_POOL_MB, SHARED_MEMORY_POOL_ENV, bus_config_from_args

POOL_KEY = "transport/shared_memory/transport_optimization/pool_size"


def _free(monkeypatch, free_bytes: int) -> None:
    monkeypatch.setattr(os, "statvfs", lambda path: SimpleNamespace(f_bavail=free_bytes // 4096, f_frsize=4096))


def _pool(config) -> int:
    return json.loads(config.get_json(POOL_KEY))


def test_a_session_keeps_zenohs_pool_unless_it_asks_and_gets_at_most_a_quarter_of_the_free_shared_memory(monkeypatch):
    _free(monkeypatch, 24 * 2**30)  # a workstation
    default = _pool(zenoh_bus.zenoh_config("peer", [], []))
    assert default == zenoh_bus.ZENOH_DEFAULT_POOL_BYTES
    asked = zenoh_bus.zenoh_config("peer", [], [], shared_memory_pool_mb=FRAME_PUBLISHER_POOL_MB)
    assert _pool(asked) == FRAME_PUBLISHER_POOL_MB * 2**20
    assert _pool(zenoh_bus.zenoh_config("peer", [], [], shared_memory=False, shared_memory_pool_mb=64)) == default
    _free(monkeypatch, 512 * 2**20)  # little room: a quarter of it
    assert zenoh_bus.shared_memory_pool_bytes(FRAME_PUBLISHER_POOL_MB) == 128 * 2**20
    _free(monkeypatch, 64 * 2**20)  # a container's default /dev/shm: Zenoh's own size
    assert zenoh_bus.shared_memory_pool_bytes(FRAME_PUBLISHER_POOL_MB) == zenoh_bus.ZENOH_DEFAULT_POOL_BYTES
    _free(monkeypatch, 40 * 2**20)  # less: Zenoh's own pool, as if none was asked for
    assert zenoh_bus.shared_memory_pool_bytes(FRAME_PUBLISHER_POOL_MB) is None

    def no_dev_shm(path):
        raise FileNotFoundError(path)

    monkeypatch.setattr(os, "statvfs", no_dev_shm)
    assert zenoh_bus.shared_memory_pool_bytes(FRAME_PUBLISHER_POOL_MB) is None


def test_the_environment_sets_the_pool_and_a_bad_value_is_named():
    assert bus_config_from_args(argparse.Namespace(), {}).shared_memory_pool_mb is None
    assert bus_config_from_args(argparse.Namespace(), {SHARED_MEMORY_POOL_ENV: "64"}).shared_memory_pool_mb == 64
    for bad in ("lots", "0", "-5", "nan", "inf"):
        with pytest.raises(ValueError, match=SHARED_MEMORY_POOL_ENV):
            bus_config_from_args(argparse.Namespace(), {SHARED_MEMORY_POOL_ENV: bad})


def test_the_simulator_asks_for_the_frame_publishers_pool_and_run_worker_gives_it_unless_told(monkeypatch):
    from bus.config import BusConfig
    from workers import base
    from workers.sim.worker import Simulator

    assert Simulator.shared_memory_pool_mb == FRAME_PUBLISHER_POOL_MB
    opened = []

    class Stop(Exception):
        pass

    def open_bus(config, source):
        opened.append(config.shared_memory_pool_mb)
        raise Stop

    monkeypatch.setattr(base, "open_bus", open_bus)
    worker = SimpleNamespace(name="w", shared_memory_pool_mb=99)
    for config in (BusConfig(), BusConfig(shared_memory_pool_mb=32)):
        with pytest.raises(Stop):
            base.run_worker(worker, config)
    with pytest.raises(Stop):
        base.run_worker(SimpleNamespace(name="plain"), BusConfig())
    assert opened == [99, 32, None]
