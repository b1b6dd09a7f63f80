"""How `ZenohBus` answers queries, through a `pushlab router` process on loopback: the client has its reply before
the server publishes the reply's mirror, the mirrors still keep the conversation's order, queries in flight each
have a thread, and idle threads are reused."""

from __future__ import annotations

import threading

import msgspec
import pytest

from bus import codec
from bus.errors import QueryTimeout
from bus.zenoh_bus import ZenohBus
from schemas.demo import EchoReply, EchoRequest
from schemas.meta import ServiceEvent
from schemas.topics import TOPICS, Service
from tests.support.processes import RouterProcess, wait_until

HELD = TOPICS.register(Service("test", "held", EchoRequest, EchoReply,
                               doc="zenoh query tests: a handler that can wait for another query"))
HANDLER_THREAD = "zenoh query handler"


@pytest.fixture(scope="module")
def buses():
    router = RouterProcess()
    server = ZenohBus("queries", "held-server", connect=[router.endpoint])
    client = ZenohBus("queries", "held-client", connect=[router.endpoint])
    waiting, released = threading.Event(), threading.Event()

    def handle(request: EchoRequest) -> EchoReply:
        if request.text == "wait":
            waiting.set()
            assert released.wait(20), "the releasing query never reached its handler"
        elif request.text == "release":
            released.set()
        return EchoReply(text=request.text, served_by="held-server")

    server.serve(HELD, handle)

    def answers() -> bool:
        try:
            return client.query(HELD, EchoRequest(text="ready"), timeout_s=2).text == "ready"
        except QueryTimeout:  # no route to the queryable yet
            return False

    wait_until(answers, 30, what="a first reply")
    try:
        yield server, client, waiting, released
    finally:
        client.close()
        server.close()
        router.close()


def _handler_threads() -> int:
    return sum(thread.name == HANDLER_THREAD for thread in threading.enumerate())


def test_the_client_has_its_reply_before_the_server_publishes_the_replys_mirror(buses, monkeypatch):
    server, client, _, _ = buses
    client_has_reply, order = threading.Event(), []
    publish_mirror = server._publish_mirror

    def mirror_after_the_client(key, suffix, kind, request, payload):
        if kind == "reply" and request.text == "first":  # (an earlier query's mirror may still be on its way)
            # Were the final reply sent only after the mirror, the client would get nothing before this gives up.
            order.append("published" if client_has_reply.wait(15) else "gave up waiting for the client")
        publish_mirror(key, suffix, kind, request, payload)

    monkeypatch.setattr(server, "_publish_mirror", mirror_after_the_client)
    assert client.query(HELD, EchoRequest(text="first"), timeout_s=30).text == "first"
    client_has_reply.set()
    wait_until(lambda: order, 20, what="the reply's mirror")
    assert order == ["published"]


def test_queries_in_flight_each_have_a_thread_and_idle_threads_are_reused(buses):
    _, client, waiting, released = buses
    waited: list[str] = []
    held = threading.Thread(target=lambda: waited.append(
        client.query(HELD, EchoRequest(text="wait"), timeout_s=30).text))
    held.start()
    assert waiting.wait(10), "the waiting query's handler did not start"
    # The first handler holds its thread until this second query has been answered on another one.
    assert client.query(HELD, EchoRequest(text="release"), timeout_s=10).text == "release"
    held.join(30)
    assert waited == ["wait"]
    threads = _handler_threads()
    assert threads >= 2
    for index in range(30):
        assert client.query(HELD, EchoRequest(text=f"again {index}"), timeout_s=10).text == f"again {index}"
    assert _handler_threads() == threads, "sequential queries started new threads instead of reusing idle ones"


def test_the_mirrors_keep_the_conversations_order_when_a_replys_mirror_is_slow(buses, monkeypatch):
    """The next query reaches another handler thread while the reply before it is still being mirrored: its
    request's mirror waits, so the recorded conversation reads request, reply, request, reply."""
    from bus import zenoh_bus

    server, client, _, _ = buses
    arrived = threading.Condition()
    arrivals = [0]  # queries handed to a handler thread since the patch below (the server's: the client serves none)
    events: list = []
    subscription = client.subscribe_raw("pushlab/queries/test/held/*", events.append)
    try:
        wait_until(lambda: (client.query(HELD, EchoRequest(text="warm"), timeout_s=5), len(events) >= 2)[1], 15,
                   what="the first mirrors")
        publish_mirror = server._publish_mirror

        submit = zenoh_bus._query_threads.submit

        def counted_submit(task):
            with arrived:
                arrivals[0] += 1
                arrived.notify_all()
            submit(task)

        def reply_mirror_after_the_next_query(key, suffix, kind, request, payload):
            if kind == "reply" and request.text in texts[:-1]:
                # held until the next query has reached the server (before its request's mirror is published)
                following = texts.index(request.text) + 2
                with arrived:
                    assert arrived.wait_for(lambda: arrivals[0] >= following, 10), "the next query never arrived"
            publish_mirror(key, suffix, kind, request, payload)

        texts = [f"in order {index}" for index in range(8)]
        monkeypatch.setattr(zenoh_bus._query_threads, "submit", counted_submit)
        monkeypatch.setattr(server, "_publish_mirror", reply_mirror_after_the_next_query)
        events.clear()
        for text in texts:
            assert client.query(HELD, EchoRequest(text=text), timeout_s=10).text == text
        wait_until(lambda: sum(texts[-1].encode() in event.payload for event in events) >= 2, 15,
                   what="the last query's mirrors")
    finally:
        subscription.close()
    decoded = [codec.decode(event.payload, ServiceEvent, event.key) for event in events]
    conversation = [(event.kind, msgspec.json.decode(event.payload, type=EchoRequest if event.kind == "request"
                                                     else EchoReply).text) for event in decoded]
    # the warm-up's last mirrors may arrive after the clear
    assert [turn for turn in conversation if turn[1] in texts] == [
        (kind, text) for text in texts for kind in ("request", "reply")]
