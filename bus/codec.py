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


def validate_structure(payload: bytes, cls: type[Message], key: str = "") -> None:
    """Raises `DecodeError` unless ``payload`` is a ``cls`` in every field (bulk bytes checked as strings)."""
    try:
        _structural_decoder(cls).decode(payload)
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
