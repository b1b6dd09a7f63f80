"""One contract, every Bus: the same checks against InMemoryBus and against ZenohBus across processes.

The Zenoh variant runs the peer in its own process, connected through a `pushlab router` process on loopback,
with this process's bus in client mode: pub/sub, queries and liveliness all cross process boundaries.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time

import msgspec
import pytest

from bus import codec
from bus.errors import BusClosedError, QueryFailed, QueryTimeout, TopicError
from bus.memory import InMemoryBus, InMemoryNetwork
from schemas.base import Header
from schemas.demo import EchoReply, EchoRequest
from schemas.meta import Clock, ServiceEvent
from schemas.topics import CLOCK
from tests.support.peer import ECHO, PEER_NAME, PING, PONG, STATS, UNSERVED, attach_peer
from tests.support.processes import REPO, RouterProcess, poll, wait_until


class Pair:
    """This process's bus, the pongs it received, and how to reach the peer."""

    def __init__(self, bus, cell: str, make_bus) -> None:
        self.bus, self.cell, self.make_bus = bus, cell, make_bus
        self.pongs: list[EchoRequest] = []
        self.lock = threading.Lock()
        bus.subscribe(PONG, self._on_pong)

    def _on_pong(self, message: EchoRequest) -> None:
        with self.lock:
            self.pongs.append(message)

    def pong_texts(self) -> list[str]:
        with self.lock:
            return [p.text for p in self.pongs]

    def peer_stats(self) -> dict:
        return json.loads(self.bus.query(STATS, EchoRequest(text="stats"), timeout_s=5).text)


def _handshake(pair: Pair) -> None:
    """Waits until the peer answers queries and its pongs reach us: matching alone can precede a usable route."""
    wait_until(lambda: PEER_NAME in pair.bus.alive(0.5), 30, what="the peer's liveliness token")
    wait_until(lambda: pair.bus.query(ECHO, EchoRequest(text="hello"), timeout_s=2).text == "hello", 30,
               what="an echo reply")

    def warmed() -> bool:
        pair.bus.publish(PING, EchoRequest(text="warm-up"))
        return poll(lambda: "warm-up" in pair.pong_texts(), 0.3)

    wait_until(warmed, 30, what="a pong")
    with pair.lock:
        pair.pongs.clear()


@pytest.fixture(scope="module", params=["memory", "zenoh"])
def pair(request):
    if request.param == "memory":
        network = InMemoryNetwork()
        peer = InMemoryBus("contract", PEER_NAME, network)
        attach_peer(peer)
        pair = Pair(InMemoryBus("contract", "contract-test", network), "contract",
                    lambda source: InMemoryBus("contract", source, network))
        _handshake(pair)
        yield pair
        pair.bus.close()
        peer.close()
        return
    from bus.zenoh_bus import ZenohBus

    router = RouterProcess()
    peer = subprocess.Popen([sys.executable, "-m", "tests.support.peer", "--connect", router.endpoint,
                             "--cell", "contract"], cwd=REPO)
    bus = ZenohBus("contract", "contract-test", connect=[router.endpoint])
    pair = Pair(bus, "contract", lambda source: ZenohBus("contract", source, connect=[router.endpoint]))
    try:
        _handshake(pair)
        yield pair
    finally:
        bus.close()
        peer.terminate()
        assert peer.wait(20) == 0, "the peer process did not exit cleanly"
        router.close()


def test_pubsub_keeps_order_and_numbers_messages(pair):
    texts = [f"m{i}" for i in range(500)]
    for text in texts:
        pair.bus.publish(PING, EchoRequest(text=text))
    wait_until(lambda: len(pair.pong_texts()) >= len(texts), 30, what="500 pongs")
    assert pair.pong_texts() == texts
    with pair.lock:
        seqs = [p.header.seq for p in pair.pongs]
        sources = {p.header.source for p in pair.pongs}
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert sources == {PEER_NAME}
    with pair.lock:
        pair.pongs.clear()


def test_query_round_trip(pair):
    reply = pair.bus.query(ECHO, EchoRequest(text="round trip"), timeout_s=5)
    assert isinstance(reply, EchoReply)
    assert reply.text == "round trip"
    assert reply.served_by == PEER_NAME
    assert reply.header.source == PEER_NAME


def test_error_replies_raise_with_the_servers_reason(pair):
    with pytest.raises(QueryFailed) as failed:
        pair.bus.query(ECHO, EchoRequest(text="fail"), timeout_s=5)
    assert failed.value.code == "bad_request"
    assert failed.value.reason == "asked to fail"
    with pytest.raises(QueryFailed) as crashed:
        pair.bus.query(ECHO, EchoRequest(text="crash"), timeout_s=5)
    assert crashed.value.code == "handler_failed"
    assert "asked to crash" in crashed.value.reason
    # The server keeps serving after both.
    assert pair.bus.query(ECHO, EchoRequest(text="still there"), timeout_s=5).text == "still there"


def test_timeouts(pair):
    started = time.monotonic()
    with pytest.raises(QueryTimeout) as nobody:
        pair.bus.query(UNSERVED, EchoRequest(text="anyone?"), timeout_s=0.5)
    assert "test/nobody" in str(nobody.value)
    assert time.monotonic() - started < 5
    with pytest.raises(QueryTimeout):
        pair.bus.query(ECHO, EchoRequest(text="sleep 0.6"), timeout_s=0.2)
    # A slow reply must not be taken for the answer to a later query.
    assert pair.bus.query(ECHO, EchoRequest(text="after"), timeout_s=5).text == "after"


def test_undecodable_payload_is_counted_and_the_subscriber_keeps_running(pair):
    key = PING.key(pair.cell)
    before = pair.peer_stats()["decode_errors"].get(key, 0)
    pair.bus.publish_raw(key, b'{"header": {"seq": "not a number"}}')
    pair.bus.publish_raw(key, b"\xff\xfe not json")
    pair.bus.publish(PING, EchoRequest(text="after garbage"))
    wait_until(lambda: "after garbage" in pair.pong_texts(), 10, what="a pong after garbage")
    assert pair.peer_stats()["decode_errors"].get(key, 0) == before + 2


def test_bad_messages_are_rejected_before_sending(pair):
    with pytest.raises(TopicError):
        pair.bus.publish(PING, EchoReply(text="wrong type"))
    with pytest.raises(TopicError):
        pair.bus.query(ECHO, EchoReply(text="wrong type"))


def test_served_queries_are_mirrored_for_the_recorder(pair):
    events: list = []
    subscription = pair.bus.subscribe_raw(f"pushlab/{pair.cell}/test/echo/*", events.append)

    def matched_pair():
        """The newest request and reply of one query (a fresh subscription may miss the first events)."""
        pair.bus.query(ECHO, EchoRequest(text="mirror me"), timeout_s=5)
        decoded = [codec.decode(e.payload, ServiceEvent, e.key) for e in list(events)]
        requests = {(d.client, d.request_seq): d for d in decoded if d.kind == "request"}
        replies = {(d.client, d.request_seq): d for d in decoded if d.kind == "reply"}
        both = sorted(set(requests) & set(replies), key=lambda ident: ident[1])
        return (requests[both[-1]], replies[both[-1]]) if both else None

    try:
        request_event, reply_event = wait_until(matched_pair, 15, what="a mirrored request and its reply")
    finally:
        subscription.close()
    request = msgspec.json.decode(request_event.payload, type=EchoRequest)
    reply = msgspec.json.decode(reply_event.payload, type=EchoReply)
    assert request.text == reply.text == "mirror me"
    assert request_event.client == "contract-test" and request_event.request_seq == request.header.seq
    assert request_event.service == reply_event.service == ECHO.key(pair.cell)


def test_sim_clock_follows_clock_messages(pair):
    pair.bus.publish(CLOCK, Clock(header=Header(stamp_ns=123_456_789), tick=1))
    assert pair.bus.now_ns() == 123_456_789
    wait_until(lambda: pair.peer_stats()["now_ns"] >= 123_456_789, 10, what="the peer's clock")
    pair.bus.publish(PING, EchoRequest(text="stamped"))
    wait_until(lambda: "stamped" in pair.pong_texts(), 10, what="a stamped pong")
    with pair.lock:
        stamped = [p for p in pair.pongs if p.text == "stamped"][-1]
    assert stamped.header.stamp_ns == 123_456_789


def test_close_is_idempotent_and_final(pair):
    extra = pair.make_bus("closer")
    received: list = []
    extra.subscribe(PONG, received.append)
    wait_until(lambda: (pair.bus.publish(PING, EchoRequest(text="before close")), received)[1], 15,
               what="a pong on the extra bus")
    extra.close()
    extra.close()
    count = len(received)
    pair.bus.publish(PING, EchoRequest(text="after close"))
    wait_until(lambda: "after close" in pair.pong_texts(), 10, what="a pong after close")
    assert len(received) == count
    with pytest.raises(BusClosedError):
        extra.publish(PING, EchoRequest(text="closed"))
    with pytest.raises(BusClosedError):
        extra.query(ECHO, EchoRequest(text="closed"))


def _publish_until_closed(bus, started: threading.Event, unexpected: list) -> None:
    while True:
        try:
            bus.publish(PING, EchoRequest(text="x" * 2000))
        except BusClosedError:
            return
        except BaseException as error:  # noqa: BLE001 - anything else is the failure under test
            unexpected.append(error)
            return
        started.set()


def test_closing_while_another_thread_publishes_ends_cleanly(pair):
    """A worker's callbacks publish on their own threads while its main thread closes the bus: every publish
    either goes out or raises BusClosedError, and close itself never fails (it once raised "Already borrowed" from
    undeclaring a publisher in use, and the worker exited 1)."""
    for round_ in range(5):
        extra, started, unexpected = pair.make_bus(f"closing-{round_}"), threading.Event(), []
        publishers = [threading.Thread(target=_publish_until_closed, args=(extra, started, unexpected))
                      for _ in range(3)]
        for thread in publishers:
            thread.start()
        assert started.wait(10)
        extra.close()
        for thread in publishers:
            thread.join(10)
            assert not thread.is_alive()
        assert unexpected == []
