"""The bus's exceptions. `BusError` is the base of all of them.

Each pickles with its own fields (``__reduce__``), so one raised in a worker process reaches the parent intact: the
default pickling calls the class with the formatted message alone, and a multiprocessing pool that gets such an
error cannot rebuild it and hangs.
"""

from __future__ import annotations


class BusError(Exception):
    """Base of every error raised by `bus`."""


class BusClosedError(BusError):
    """The bus was used after `close()`."""


class TopicError(BusError):
    """A key is not declared, or a message does not match the type its key is bound to."""


class DecodeError(BusError):
    """A payload does not decode as the type its key carries.

    Attributes:
        key: The key the payload arrived on.
        type_name: The schema it should have had.
        reason: msgspec's explanation (the field path and what was wrong).
    """

    def __init__(self, key: str, type_name: str, reason: str) -> None:
        super().__init__(f"payload on {key} is not a valid {type_name}: {reason}")
        self.key, self.type_name, self.reason = key, type_name, reason

    def __reduce__(self):
        return type(self), (self.key, self.type_name, self.reason)


class QueryError(BusError):
    """Base of the errors a query can end with.

    Attributes:
        key: The service key that was queried.
        reason: Why the query failed, in words.
    """

    def __init__(self, key: str, reason: str) -> None:
        super().__init__(f"query {key}: {reason}")
        self.key, self.reason = key, reason

    def __reduce__(self):
        return type(self), (self.key, self.reason)


class QueryTimeout(QueryError):
    """No reply arrived within the timeout (no server, or a server slower than the timeout)."""


class QueryFailed(QueryError):
    """The server answered with an error reply.

    Attributes:
        code: The error reply's machine-readable code (``bad_request``, ``handler_failed``, ...).
    """

    def __init__(self, key: str, code: str, reason: str) -> None:
        super().__init__(key, f"{code}: {reason}")
        self.code = code
        self.reason = reason

    def __reduce__(self):
        return type(self), (self.key, self.code, self.reason)


class ServiceError(BusError):
    """Raised by a service handler to answer with an error reply instead of a reply.

    Attributes:
        code: A short machine-readable reason sent to the client.
        reason: The explanation sent to the client.
    """

    def __init__(self, code: str, reason: str) -> None:
        super().__init__(f"{code}: {reason}")
        self.code, self.reason = code, reason
