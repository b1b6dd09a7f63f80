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


def test_structural_validation_checks_every_field_but_leaves_bulk_bytes_encoded():
    from schemas.sensors import RawImage

    image = codec.encode(RawImage(width=2, height=1, step=6, data=b"abcdef"))
    codec.validate_structure(image, RawImage)
    with pytest.raises(DecodeError, match=r"\$.width"):
        codec.validate_structure(image.replace(b'"width":2', b'"width":"2"'), RawImage)
    with pytest.raises(DecodeError, match=r"\$.data"):
        codec.validate_structure(image.replace(b'"data":"YWJjZGVm"', b'"data":7'), RawImage)
    # Base64 content is the one thing left unchecked; full decoding still rejects it.
    corrupt = image.replace(b'"data":"YWJjZGVm"', b'"data":"not base64!"')
    codec.validate_structure(corrupt, RawImage)
    with pytest.raises(DecodeError):
        codec.decode(corrupt, RawImage)
