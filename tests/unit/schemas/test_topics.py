"""The topic registry: one type per key, valid keys, services and their mirror keys."""

from __future__ import annotations

import pytest

from schemas.demo import EchoReply, EchoRequest
from schemas.meta import Clock
from schemas.topics import (CAMERA_COLOR, CLOCK, DEMO_ECHO, TOPICS, Service, Topic, TopicRegistry, make_key,
                            split_key)


def test_keys_follow_the_layout():
    assert CAMERA_COLOR.key("cell0") == "pushlab/cell0/sensors/camera/color"
    assert split_key("pushlab/cell7/sim/clock") == ("cell7", "sim", "clock")
    assert split_key("other/cell7/sim/clock") is None
    assert split_key("pushlab/cell7") is None


@pytest.mark.parametrize("cell", ["", "a b", "*", "_hidden", "x/y", "@v"])
def test_invalid_key_parts_are_refused(cell):
    with pytest.raises(ValueError, match="invalid"):
        make_key(cell, "sim", "clock")


def test_a_key_binds_exactly_one_type():
    registry = TopicRegistry()
    registry.register(Topic("sim", "clock", Clock))
    registry.register(Topic("sim", "clock", Clock))  # the same declaration again is fine
    with pytest.raises(ValueError, match="already bound"):
        registry.register(Topic("sim", "clock", EchoRequest))


def test_resolving_keys_and_mirrors():
    assert TOPICS.resolve("pushlab/any/sim/clock") is CLOCK
    assert TOPICS.resolve("pushlab/any/nothing/here") is None
    assert TOPICS.resolve_mirror("pushlab/c/demo/echo/_request") == (DEMO_ECHO, "_request")
    assert TOPICS.resolve_mirror("pushlab/c/demo/echo/_reply") == (DEMO_ECHO, "_reply")
    assert TOPICS.resolve_mirror("pushlab/c/sim/clock/_reply") is None
    assert isinstance(DEMO_ECHO, Service) and DEMO_ECHO.reply is EchoReply
