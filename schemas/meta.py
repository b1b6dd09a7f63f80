"""Infrastructure messages: the sim clock, episodes, worker configs and status, recorder counters, service
records and error replies.
"""

from __future__ import annotations

import msgspec

from schemas.base import Message


class Clock(Message, kw_only=True):
    """The simulation clock. ``header.stamp_ns`` is the current sim time (ns since reset).

    Attributes:
        tick: Control-tick index since reset.
        lockstep: True when the simulator waits for each tick's commands before advancing.
        camera_stamp_ns: Sim time of the newest camera frame at or before this tick (None: no camera, or no frame
            yet). Timing travels as data: a client that must wait for the perception of the current frame (the
            executor, in lockstep) reads which frame that is here, not from a configured camera rate.
    """

    schema_name = "pushlab.meta.Clock"

    tick: int = 0
    lockstep: bool = False
    camera_stamp_ns: int | None = None


class EpisodeEvent(Message, kw_only=True):
    """Marks the start or end of an episode; the reader's episode filter and the extraction API use these.

    Attributes:
        episode_id: Identifier unique within a run (``explore/food_box/3``, or a counter).
        event: ``start`` or ``end``.
        seed: The seed the episode was generated from.
        description: Free text (object, behaviour, goal).
        labels: What a learner filters on, as strings: a behaviour's ``object``, ``arm``, ``proxy``, ``controller``,
            ``primitive``, ``trial``, ``attempt``, ``seed`` (what the requester knew), ``behaviour_id``; on the end
            marker also ``outcome`` and ``success``.
    """

    schema_name = "pushlab.meta.EpisodeEvent"

    episode_id: str
    event: str
    seed: int = 0
    description: str = ""
    labels: dict[str, str] = {}


class WorkerConfig(Message, kw_only=True):
    """A worker's resolved configuration, published once at start; the recorder puts it in the run manifest.

    Attributes:
        worker: The worker's name (``recorder``, ``sim``).
        config_json: The resolved config (defaults, then file, then env, then CLI) as a JSON object.
        seed: The worker's seed, when it has one.
        argv: The command line it was started with.
        host: Host name.
        pid: Process id.
    """

    schema_name = "pushlab.meta.WorkerConfig"

    worker: str
    config_json: str = "{}"
    seed: int | None = None
    argv: list[str] = []
    host: str = ""
    pid: int = 0


class WorkerStatus(Message, kw_only=True):
    """A worker's health: its state and how many messages it could not decode, per key.

    Attributes:
        worker: The worker's name.
        state: ``running``, ``degraded`` (errors were counted) or ``stopping``.
        decode_errors: Undecodable messages per key since start.
        message: The last problem, in words.
    """

    schema_name = "pushlab.meta.WorkerStatus"

    worker: str
    state: str = "running"
    decode_errors: dict[str, int] = {}
    message: str = ""


class KeyCounts(msgspec.Struct, kw_only=True):
    """What the recorder saw on one key.

    Attributes:
        key: The Zenoh key.
        received: Samples received.
        written: Samples written to MCAP (typed or raw); equals ``received`` unless the writer failed.
        undecodable: Samples whose payload did not decode as the key's type (kept raw all the same).
        lost: Samples missing from the publishers' sequence numbers (gaps), as on latest-only topics.
        bytes: Payload bytes received.
    """

    key: str
    received: int = 0
    written: int = 0
    undecodable: int = 0
    lost: int = 0
    bytes: int = 0


class RecorderStatus(Message, kw_only=True):
    """The recorder's counters, published about once a second and once more at close.

    Attributes:
        path: The MCAP file being written.
        files: Files written so far in this run (rotation).
        bytes_written: Bytes written to disk so far, all files.
        keys: Per-key counters.
        queue_depth: Samples received but not yet written.
    """

    schema_name = "pushlab.meta.RecorderStatus"

    path: str = ""
    files: int = 0
    bytes_written: int = 0
    keys: list[KeyCounts] = []
    queue_depth: int = 0


class ErrorReply(Message, kw_only=True):
    """The payload of an error reply to a query.

    Attributes:
        code: A short machine-readable reason (``bad_request``, ``unknown_object``, ``handler_failed``).
        reason: The explanation, for a person.
    """

    schema_name = "pushlab.meta.ErrorReply"

    code: str = "error"
    reason: str = ""


class ServiceEvent(Message, kw_only=True):
    """A record of one query or its reply, published by the serving bus so the recorder keeps service traffic.

    The request and the reply of service ``pushlab/<cell>/<domain>/<name>`` appear on the keys
    ``.../<name>/_request`` and ``.../<name>/_reply``. ``payload`` holds the exact bytes that crossed the wire
    (a JSON document of the service's request type, reply type, or `ErrorReply`), embedded unchanged.

    Attributes:
        service: The service key.
        kind: ``request``, ``reply`` or ``error``.
        client: ``source`` of the request's header.
        request_seq: ``seq`` of the request's header; a request and its reply share (client, request_seq).
        payload: The request or reply document.
    """

    schema_name = "pushlab.meta.ServiceEvent"

    service: str
    kind: str
    payload: msgspec.Raw
    client: str = ""
    request_seq: int = 0
