"""Config precedence: defaults, then file, then environment, then command line; clear errors."""

from __future__ import annotations

import argparse

import pytest

from bus.config import add_bus_arguments, bus_config_from_args
from workers.base import load_config
from workers.recorder.worker import RecorderConfig


def test_precedence(tmp_path):
    file = tmp_path / "recorder.yaml"
    file.write_text("compression: zstd\nrotate_mb: 10\nchunk_kib: 256\n")
    env = {"PUSHLAB_RECORD_ROTATE_MB": "20", "PUSHLAB_RECORD_CHUNK_KIB": "128", "PUSHLAB_RECORD_OUT": ""}
    config = load_config(RecorderConfig, "record", file=file, environ=env, overrides={"chunk_kib": 64, "out": None})
    assert config.compression == "zstd"      # file over default
    assert config.rotate_mb == 20            # env over file
    assert config.chunk_kib == 64            # command line over env
    assert config.out == RecorderConfig().out  # empty env and None overrides leave the default


def test_errors_name_the_field(tmp_path):
    with pytest.raises(ValueError, match="unknown record config field.*colour"):
        load_config(RecorderConfig, "record", environ={}, overrides={"colour": "red"})
    with pytest.raises(ValueError, match="chunk_kib"):
        load_config(RecorderConfig, "record", environ={"PUSHLAB_RECORD_CHUNK_KIB": "big"})


def test_bus_flags_over_environment():
    parser = argparse.ArgumentParser()
    add_bus_arguments(parser)
    env = {"PUSHLAB_CONNECT": "tcp/10.0.0.1:7447,tcp/10.0.0.2:7447", "PUSHLAB_CELL": "cell3"}
    config = bus_config_from_args(parser.parse_args([]), env)
    assert config.connect == ["tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447"] and config.cell == "cell3"
    config = bus_config_from_args(parser.parse_args(["--connect", "tcp/127.0.0.1:9", "--mode", "peer",
                                                     "--cell", "c9"]), env)
    assert (config.connect, config.mode, config.cell) == (["tcp/127.0.0.1:9"], "peer", "c9")
    assert bus_config_from_args(parser.parse_args([]), {}).connect == ["tcp/127.0.0.1:7447"]


def test_worker_status_reports_decode_errors_per_key():
    from bus import InMemoryBus
    from schemas.meta import WorkerStatus
    from schemas.topics import CLOCK, WORKER_STATUS
    from workers.base import _StatusReporter
    from workers.demo.worker import Demo

    bus = InMemoryBus("c", "demo")
    statuses: list[WorkerStatus] = []
    bus.subscribe(WORKER_STATUS, statuses.append)
    bus.subscribe(CLOCK, lambda message: None)
    reporter = _StatusReporter(bus, Demo())
    reporter.maybe_publish()
    bus.publish_raw("pushlab/c/sim/clock", b"{broken")
    reporter.maybe_publish()
    reporter.maybe_publish()  # nothing changed: no new status
    assert [s.state for s in statuses] == ["running", "degraded"]
    assert statuses[-1].decode_errors == {"pushlab/c/sim/clock": 2}  # the bus clock and the test's subscriber
    assert "not a valid pushlab.meta.Clock" in statuses[-1].message
