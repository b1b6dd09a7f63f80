"""The codec: validation errors name the field, attachments round-trip, foreign attachments are tolerated."""

from __future__ import annotations

import numpy as np
import pytest

from bus import codec
from bus.errors import DecodeError
from schemas.base import Header
from schemas.meta import Clock
from schemas.visualization import Color


def test_decode_error_names_key_type_and_field():
    with pytest.raises(DecodeError) as error:
        codec.decode(b'{"header": {"stamp_ns": "soon"}}', Clock, "pushlab/c/sim/clock")
    assert error.value.key == "pushlab/c/sim/clock"
    assert error.value.type_name == "pushlab.meta.Clock"
    assert "header.stamp_ns" in error.value.reason
    with pytest.raises(DecodeError, match="not a valid"):
        codec.decode(b"\x00garbage", Clock, "k")


def test_attachment_round_trip_and_foreign_bytes():
    clock = Clock(header=Header(stamp_ns=5, seq=3, source="sim"), tick=2)
    attachment = codec.attachment_for(clock)
    assert codec.decode_attachment(codec.encode_attachment(attachment)) == attachment
    assert codec.type_of(attachment) is Clock
    assert codec.decode_attachment(None) is None
    assert codec.decode_attachment(b"someone else's attachment") is None


def test_numpy_scalars_encode_as_numbers():
    assert codec.encode(Color(np.float64(0.5), np.float32(0.25), 1.0, 1.0)) == b'{"r":0.5,"g":0.25,"b":1.0,"a":1.0}'
    with pytest.raises(TypeError, match="cannot encode"):
        codec.encode(Color(object(), 0, 0, 0))


def test_service_event_schema_inlines_the_payload_types():
    import json

    from schemas.demo import EchoReply
    from schemas.meta import ErrorReply

    schema = json.loads(codec.service_event_schema((EchoReply, ErrorReply)))
    options = schema["properties"]["payload"]["anyOf"]
    assert {o["$ref"] for o in options} == {"#/$defs/pushlab_demo_EchoReply", "#/$defs/pushlab_meta_ErrorReply"}
    assert "text" in schema["$defs"]["pushlab_demo_EchoReply"]["properties"]
