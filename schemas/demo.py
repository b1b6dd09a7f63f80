"""Messages of the demo publisher (the main job until the robot exists): an echo service."""

from __future__ import annotations

from schemas.base import Message


class EchoRequest(Message, kw_only=True):
    """Asks the demo's echo service to send ``text`` back."""

    schema_name = "pushlab.demo.EchoRequest"

    text: str = ""


class EchoReply(Message, kw_only=True):
    """The echo service's answer: the request's text and who served it."""

    schema_name = "pushlab.demo.EchoReply"

    text: str = ""
    served_by: str = ""
