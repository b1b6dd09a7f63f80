"""The Zenoh session config: the shared-memory pool sized for frames, within what ``/dev/shm`` can hold."""

from __future__ import annotations

import json
import os
from types import SimpleNamespace

import pytest

from bus import zenoh_bus
from bus.errors import BusError

POOL_KEY = "transport/shared_memory/transport_optimization/pool_size"


def _free(monkeypatch, free_bytes: int) -> None:
    monkeypatch.setattr(os, "statvfs", lambda path: SimpleNamespace(f_bavail=free_bytes // 4096, f_frsize=4096))


def test_the_pool_holds_many_frames_but_never_more_than_a_quarter_of_the_free_shared_memory(monkeypatch):
    monkeypatch.delenv(zenoh_bus.SHARED_MEMORY_POOL_ENV, raising=False)
    _free(monkeypatch, 24 * 2**30)  # a workstation
    assert zenoh_bus.shared_memory_pool_bytes() == zenoh_bus.SHARED_MEMORY_POOL_MAX_MB * 2**20
    config = zenoh_bus.zenoh_config("peer", [], [])
    assert json.loads(config.get_json(POOL_KEY)) == zenoh_bus.SHARED_MEMORY_POOL_MAX_MB * 2**20
    _free(monkeypatch, 64 * 2**20)  # a container's default /dev/shm: Zenoh's own 16 MiB
    assert zenoh_bus.shared_memory_pool_bytes() == 16 * 2**20


def test_the_pool_follows_the_environment_and_a_bad_value_is_named(monkeypatch):
    assert zenoh_bus.shared_memory_pool_bytes({zenoh_bus.SHARED_MEMORY_POOL_ENV: "64"}) == 64 * 2**20
    monkeypatch.setenv(zenoh_bus.SHARED_MEMORY_POOL_ENV, "32")
    assert json.loads(zenoh_bus.zenoh_config("client", [], []).get_json(POOL_KEY)) == 32 * 2**20
    for bad in ("lots", "0", "-5", "nan", "inf"):
        with pytest.raises(BusError, match=zenoh_bus.SHARED_MEMORY_POOL_ENV):
            zenoh_bus.shared_memory_pool_bytes({zenoh_bus.SHARED_MEMORY_POOL_ENV: bad})


def test_without_dev_shm_or_shared_memory_zenoh_keeps_its_own_pool(monkeypatch):
    monkeypatch.delenv(zenoh_bus.SHARED_MEMORY_POOL_ENV, raising=False)

    def no_dev_shm(path):
        raise FileNotFoundError(path)

    monkeypatch.setattr(os, "statvfs", no_dev_shm)
    assert zenoh_bus.shared_memory_pool_bytes() is None
    default = json.loads(zenoh_bus.zenoh_config("peer", [], []).get_json(POOL_KEY))
    _free(monkeypatch, 24 * 2**30)
    assert json.loads(zenoh_bus.zenoh_config("peer", [], [], shared_memory=False).get_json(POOL_KEY)) == default
