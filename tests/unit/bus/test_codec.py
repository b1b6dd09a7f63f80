"""The codec: validation errors name the field, attachments round-trip, foreign attachments are tolerated."""

from __future__ import annotations

from typing import Annotated

import msgspec
import numpy as np
import pytest

from bus import codec
from bus.errors import DecodeError
from schemas.base import Header, Message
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


def _reference_structure_check(payload: bytes, cls) -> bool:
    """msgspec's own check of the whole payload, the one the fast path must agree with."""
    try:
        codec._structural_decoder(cls).decode(payload)
    except (msgspec.ValidationError, msgspec.DecodeError):
        return False
    return True


def _passes(payload: bytes, cls) -> bool:
    try:
        codec.validate_structure(payload, cls)
    except DecodeError:
        return False
    return True


def _long_frames():
    from schemas.sensors import PointCloud, RawImage

    pixels = np.random.default_rng(3).integers(0, 256, (120, 300, 3), dtype=np.uint8)  # 144 kB of pixels
    image = codec.encode(RawImage.from_array(pixels, "rgb8", header=Header(stamp_ns=5, seq=2, source="sim")))
    xyz = np.random.default_rng(4).normal(size=(3, 8000)).astype(np.float32)
    cloud = codec.encode(PointCloud.from_arrays(x=xyz[0], y=xyz[1], z=xyz[2]))
    return [(image, RawImage), (cloud, PointCloud)]


def test_the_long_bulk_body_check_agrees_with_msgspec_on_every_edit_of_a_frame():
    """Long frames take the fast path; hand-made and 400 random edits are judged as msgspec judges them."""
    import random

    for payload, cls in _long_frames():
        assert codec._without_bulk_bodies(payload, cls) is not None  # the fast path applies to the intact frame
        body = payload.index(b'"data":"') + len(b'"data":"')
        edits = [
            payload,
            payload[:-1],                                                    # truncated
            payload[: body + 1000],                                          # cut inside the body
            payload[:body + 10] + b"\x01" + payload[body + 11:],            # a control character in the body
            payload[:body + 10] + b'"' + payload[body + 11:],               # a quote in the body
            payload[:body + 10] + b"\\u0041" + payload[body + 11:],         # an escape: valid JSON, slow path
            payload[:body + 10] + "é".encode() + payload[body + 12:],       # non-ASCII, valid UTF-8
            payload[:body + 10] + b"\xff" + payload[body + 11:],            # invalid UTF-8
            payload.replace(b'"data":"', b'"data":7,"x":"', 1),              # data is not a string
            payload.replace(b'"data":"', b'"data":"AAAA","data":"', 1),      # the key twice
            payload.replace(b'"data":"', b'"datum":"', 1),                   # the key renamed
            payload.replace(b',"data":"', b',"a\\",data":"', 1),             # the opening inside a key
            payload.replace(b'"header":{', b'"header":{"seq":"one",', 1),   # a wrong type elsewhere
        ]
        rng = random.Random(11)
        for _ in range(400):
            at = rng.choice([rng.randrange(len(payload)), rng.randrange(body - 40, body + 40),
                             rng.randrange(len(payload) - 60, len(payload))])
            edits.append(payload[:at] + bytes([rng.randrange(256)]) + payload[at + 1:])
        verdicts = [(_passes(edit, cls), _reference_structure_check(edit, cls)) for edit in edits]
        assert all(ours == reference for ours, reference in verdicts), \
            [i for i, (ours, reference) in enumerate(verdicts) if ours != reference]
        assert sum(reference for _, reference in verdicts) > 100  # many edits leave a valid frame: both sides tested
        assert not _passes(edits[3], cls) and _passes(edits[5], cls)


def test_a_frame_rejected_on_the_fast_path_gets_msgspecs_error_naming_the_field():
    payload, cls = _long_frames()[0]
    with pytest.raises(DecodeError, match=r"\$.height"):
        codec.validate_structure(payload.replace(b'"height":120', b'"height":"120"'), cls)


_Short = Annotated[str, msgspec.Meta(max_length=8)]


class _Inner(msgspec.Struct):
    data: _Short = ""


class Constrained(Message, kw_only=True):
    """A type whose strings next to its bulk field are constrained (no schema name: nothing is registered)."""

    tags: dict[str, _Short] = {}
    inner: _Inner = msgspec.field(default_factory=_Inner)
    data: bytes = b""


def test_the_fast_path_never_vouches_for_a_body_it_did_not_cut_from_the_top_level_field():
    """A ``"data":"`` inside a dict's key or a nested struct opens a string whose content the schema constrains;
    the fast path must leave those to msgspec."""
    body = b"A" * (codec.BULK_BODY_FAST_CHECK_BYTES + 10)
    valid = b'{"data":"' + body + b'"}'
    in_a_key = b'{"tags":{"x\\"data":"' + body + b'"}}'
    nested = b'{"inner":{"data":"' + body + b'"},"data":"' + body + b'"}'
    assert codec._without_bulk_bodies(valid, Constrained) is not None and _passes(valid, Constrained)
    for payload in (in_a_key, nested):
        assert not _reference_structure_check(payload, Constrained)
        assert not _passes(payload, Constrained)
