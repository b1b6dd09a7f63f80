"""The contract suite's peer: the same behaviour on any Bus, in this process or as ``python -m tests.support.peer``.

It serves ``test/echo`` (``fail`` -> ServiceError, ``crash`` -> an exception, ``sleep S`` -> answers after S
seconds), ``test/stats`` (its decode-error counts and clock as JSON), and answers every ``test/ping`` with a
``test/pong`` carrying the same text.
"""

from __future__ import annotations

import argparse
import json
import threading
import time

from bus.base import Bus
from bus.errors import ServiceError
from schemas.demo import EchoReply, EchoRequest
from schemas.topics import TOPICS, Service, Topic

PING = TOPICS.register(Topic("test", "ping", EchoRequest, doc="contract suite: requests to the peer"))
PONG = TOPICS.register(Topic("test", "pong", EchoRequest, doc="contract suite: the peer's answers"))
ECHO = TOPICS.register(Service("test", "echo", EchoRequest, EchoReply, doc="contract suite: echo service"))
STATS = TOPICS.register(Service("test", "stats", EchoRequest, EchoReply, doc="contract suite: the peer's counters"))
UNSERVED = TOPICS.register(Service("test", "nobody", EchoRequest, EchoReply, doc="contract suite: never served"))
PEER_NAME = "contract-peer"


def attach_peer(bus: Bus) -> None:
    """Declares the peer's subscriptions and services on ``bus``."""
    def echo(request: EchoRequest) -> EchoReply:
        if request.text == "fail":
            raise ServiceError("bad_request", "asked to fail")
        if request.text == "crash":
            raise RuntimeError("asked to crash")
        if request.text.startswith("sleep "):
            time.sleep(float(request.text.split()[1]))
        return EchoReply(text=request.text, served_by=bus.source)

    def stats(request: EchoRequest) -> EchoReply:
        return EchoReply(text=json.dumps({"decode_errors": dict(bus.stats.decode_errors), "now_ns": bus.now_ns()}),
                         served_by=bus.source)

    bus.serve(ECHO, echo)
    bus.serve(STATS, stats)
    bus.subscribe(PING, lambda message: bus.publish(PONG, EchoRequest(text=message.text)))
    bus.declare_alive(PEER_NAME)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--connect", required=True)
    parser.add_argument("--cell", required=True)
    args = parser.parse_args()
    from bus.zenoh_bus import ZenohBus

    bus = ZenohBus(args.cell, PEER_NAME, connect=[args.connect])
    attach_peer(bus)
    stop = threading.Event()
    import signal

    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    stop.wait()
    bus.close()


if __name__ == "__main__":
    main()
