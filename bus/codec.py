"""The one codec of the system: msgspec JSON payloads, a compact attachment, and the JSON Schemas recorded in MCAP.

Payloads are UTF-8 JSON documents (bytes as base64 strings), the encoding MCAP calls ``json`` with a ``jsonschema``
schema: Foxglove, the ``mcap`` CLI and any JSON library read them without pushlab. Decoding validates against the
type (msgspec), so a malformed payload fails loudly with the field that is wrong.

Every sample the bus publishes carries an `Attachment` beside its payload: schema name and version, and the header's
stamp, sequence number and source. The recorder uses it to fill MCAP's ``publish_time`` and ``sequence`` and to pick
the channel schema without decoding the payload first.
"""

from __future__ import annotations

import json
from functools import lru_cache
from typing import Any, TypeVar

import msgspec
import numpy as np

from bus.errors import DecodeError
from schemas.base import SCHEMAS, Message, json_schema, mcap_schema_name, schema_id
from schemas.meta import ServiceEvent

M = TypeVar("M", bound=Message)

ENCODING_JSON = "application/json"
MCAP_MESSAGE_ENCODING = "json"
MCAP_SCHEMA_ENCODING = "jsonschema"

def _encode_extra(value: Any) -> Any:
    """Numpy scalars (``np.float64(0.1)`` from array math) encode as the Python numbers they hold."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot encode objects of type {type(value).__name__}")


_encoder = msgspec.json.Encoder(enc_hook=_encode_extra)


class Attachment(msgspec.Struct, array_like=True, frozen=True):
    """Metadata sent beside each payload (msgpack, as a 5-element array).

    Attributes:
        schema: Schema name of the payload (``pushlab.sensors.RawImage``).
        version: Schema version.
        stamp_ns: The payload header's sim-time stamp.
        seq: The payload header's sequence number.
        source: The payload header's source worker.
    """

    schema: str
    version: int
    stamp_ns: int
    seq: int
    source: str


_attachment_encoder = msgspec.msgpack.Encoder()
_attachment_decoder = msgspec.msgpack.Decoder(Attachment)


def encode(message: Message) -> bytes:
    """The JSON payload of ``message``."""
    return _encoder.encode(message)


@lru_cache(maxsize=None)
def _decoder(cls: type) -> msgspec.json.Decoder:
    return msgspec.json.Decoder(cls)


def decode(payload: bytes, cls: type[M], key: str = "") -> M:
    """Decodes and validates ``payload`` as ``cls``; raises `DecodeError` naming the key and the problem."""
    try:
        return _decoder(cls).decode(payload)
    except (msgspec.ValidationError, msgspec.DecodeError) as error:
        raise DecodeError(key, cls.schema_name or cls.__name__, str(error)) from None


@lru_cache(maxsize=None)
def _structural_decoder(cls: type) -> msgspec.json.Decoder:
    """A decoder for a twin of ``cls`` whose top-level ``bytes`` fields are plain strings.

    It checks every field's presence and type like `decode`, but leaves the base64 body of bulk fields
    undecoded: on a 1.5 MiB image that is most of the decoding time.
    """
    bulk = [f for f in msgspec.structs.fields(cls) if f.type is bytes]
    if not bulk:
        return _decoder(cls)
    twin = msgspec.defstruct(f"{cls.__name__}Structure", [(f.name, str, "") for f in bulk], bases=(cls,),
                             kw_only=True)
    return msgspec.json.Decoder(twin)


# A bulk body this long or longer is checked by `_without_bulk_bodies` rather than by msgspec's scan of the string.
BULK_BODY_FAST_CHECK_BYTES = 64 * 1024
_BASE64_LOWEST, _BASE64_HIGHEST = ord("+"), ord("z")  # the base64 alphabet's lowest and highest byte


@lru_cache(maxsize=None)
def _bulk_keys(cls: type) -> tuple[tuple[str, bytes], ...]:
    """Each top-level ``bytes`` field's attribute name, with the bytes that open its value: ``"name":"``."""
    return tuple((f.name, f'"{f.encode_name}":"'.encode()) for f in msgspec.structs.fields(cls)
                 if f.type is bytes)


def _without_bulk_bodies(payload: bytes, cls: type) -> bytes | None:
    """``payload`` with the body of each long bulk string cut out (``"data":""``), or None when that is not safe.

    Safe means: each body is plainly valid JSON string content (no escape, every byte within the base64 alphabet's
    range, so ASCII with no control character and no quote), and it opens with ``"name":"`` right after ``{`` or
    ``,`` (outside any string: inside one, a quote is escaped). Then ``payload`` is a valid ``cls`` exactly when
    the cut document is one whose bulk fields are empty. The body's bytes are checked with vectorised numpy
    reductions and ``bytes.find`` (memchr) instead of msgspec's byte-by-byte scan, a fifth of its time on a frame.
    """
    if not isinstance(payload, bytes):
        return None
    spans = []
    for _, opening in _bulk_keys(cls):
        start = payload.find(opening)
        if start <= 0 or payload[start - 1] not in b"{,":
            return None
        body_start = start + len(opening)
        body_end = payload.find(b'"', body_start)
        if body_end - body_start < BULK_BODY_FAST_CHECK_BYTES or payload.find(b"\\", body_start, body_end) >= 0:
            return None
        body = np.frombuffer(payload, np.uint8, body_end - body_start, body_start)
        if body.min() < _BASE64_LOWEST or body.max() > _BASE64_HIGHEST:
            return None
        spans.append((body_start, body_end))
    if not spans:
        return None
    spans.sort()
    pieces, at = [], 0
    for body_start, body_end in spans:
        if body_start < at:
            return None
        pieces.append(payload[at:body_start])
        at = body_end
    pieces.append(payload[at:])
    return b"".join(pieces)


def validate_structure(payload: bytes, cls: type[Message], key: str = "") -> None:
    """Raises `DecodeError` unless ``payload`` is a ``cls`` in every field (bulk bytes checked as strings).

    Long bulk bodies are checked by `_without_bulk_bodies` when it applies; any payload it does not vouch for, and
    every error message, comes from msgspec on the whole payload.
    """
    decoder = _structural_decoder(cls)
    cut = _without_bulk_bodies(payload, cls) if len(payload) >= BULK_BODY_FAST_CHECK_BYTES else None
    if cut is not None:
        try:
            twin = decoder.decode(cut)
        except (msgspec.ValidationError, msgspec.DecodeError):
            pass
        else:
            if all(getattr(twin, name) == "" for name, _ in _bulk_keys(cls)):
                return
    try:
        decoder.decode(payload)
    except (msgspec.ValidationError, msgspec.DecodeError) as error:
        raise DecodeError(key, cls.schema_name or cls.__name__, str(error)) from None


def encode_attachment(attachment: Attachment) -> bytes:
    """The attachment's wire form."""
    return _attachment_encoder.encode(attachment)


def decode_attachment(data: bytes | None) -> Attachment | None:
    """The attachment, or None when it is missing or not ours (foreign publishers send none or their own)."""
    if not data:
        return None
    try:
        return _attachment_decoder.decode(data)
    except (msgspec.ValidationError, msgspec.DecodeError):
        return None


def attachment_for(message: Message) -> Attachment:
    """The attachment describing an already stamped ``message``."""
    h = message.header
    return Attachment(type(message).schema_name, type(message).schema_version, h.stamp_ns, h.seq, h.source)


def type_of(attachment: Attachment | None) -> type[Message] | None:
    """The message type an attachment names, if that schema is known to this process."""
    return None if attachment is None else SCHEMAS.get(attachment.schema, attachment.version)


@lru_cache(maxsize=None)
def schema_document(cls: type[Message]) -> bytes:
    """The JSON Schema of ``cls`` as bytes, for an MCAP schema record."""
    return json.dumps(json_schema(cls), separators=(",", ":")).encode()


@lru_cache(maxsize=None)
def service_event_schema(payload_types: tuple[type[Message], ...]) -> bytes:
    """The JSON Schema of a `ServiceEvent` whose ``payload`` is one of ``payload_types``.

    A service's ``_request`` mirror embeds its request type; its ``_reply`` mirror the reply type or `ErrorReply`.
    The payload schemas are inlined under ``$defs`` so standard tools decode the embedded document too.
    """
    envelope = json_schema(ServiceEvent)
    defs: dict[str, Any] = dict(envelope.get("$defs", {}))
    options = []
    for cls in payload_types:
        inner = json_schema(cls)
        defs.update(inner.pop("$defs", {}))
        for meta_key in ("$schema", "$id"):
            inner.pop(meta_key, None)
        name = cls.schema_name.replace(".", "_")
        defs[name] = inner
        options.append({"$ref": f"#/$defs/{name}"})
    envelope["properties"]["payload"] = options[0] if len(options) == 1 else {"anyOf": options}
    envelope["$defs"] = defs
    return json.dumps(envelope, separators=(",", ":")).encode()


__all__ = [
    "Attachment", "ENCODING_JSON", "MCAP_MESSAGE_ENCODING", "MCAP_SCHEMA_ENCODING", "attachment_for", "decode",
    "decode_attachment", "encode", "encode_attachment", "mcap_schema_name", "schema_document", "schema_id",
    "service_event_schema", "type_of",
]
