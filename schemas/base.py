"""The message base every pushlab schema derives from.

Every message is a `msgspec.Struct` whose first field is a `Header`. A message type carries two class-level
identifiers:

* ``schema_name``: the stable, dotted pushlab name (``pushlab.<domain>.<Type>``);
* ``schema_version``: an integer bumped on every incompatible change. Evolve a type by *adding defaulted fields
  only*; anything else (renaming, retyping, removing a field) bumps the version.

Types shaped after one of Foxglove's well-known schemas also set ``foxglove_name`` (``foxglove.RawImage`` ...): the
MCAP schema record is then registered under that name so Foxglove's panels recognise the channel, while the
pushlab name and version travel in the JSON Schema's ``$id`` and in the channel metadata.

Subclasses register themselves in `SCHEMAS` when they are defined, so a schema name read from a log or from a
message attachment resolves to its type.
"""

from __future__ import annotations

import json
from typing import Any, ClassVar

import msgspec

# Simulation time is an integer count of nanoseconds since the simulator's reset.
NS_PER_S = 1_000_000_000

# Header.stamp_ns value meaning "stamp with the bus clock when published".
STAMP_AT_PUBLISH = -1


class Header(msgspec.Struct, kw_only=True):
    """First field of every message.

    Attributes:
        stamp_ns: Simulation time the data refers to, in nanoseconds since the simulator's reset. The default
            ``STAMP_AT_PUBLISH`` (-1) asks the bus to stamp the message with its current sim clock when it is
            published; any value >= 0 is kept as given.
        frame_id: The coordinate frame of the data (``torso_lift_link``, ``head_mount_kinect_rgb_optical_frame``);
            empty for data without a frame.
        seq: Per-publisher, per-key sequence number, assigned by the bus on publish (starting at 1). Gaps in it are
            how the recorder counts messages lost on latest-only topics.
        source: Name of the worker that published the message, filled in by the bus.
    """

    stamp_ns: int = STAMP_AT_PUBLISH
    frame_id: str = ""
    seq: int = 0
    source: str = ""


class Time(msgspec.Struct):
    """A timestamp split as Foxglove expects it (``{sec, nsec}``)."""

    sec: int = 0
    nsec: int = 0

    @classmethod
    def from_ns(cls, stamp_ns: int) -> "Time":
        """Splits an integer nanosecond stamp (negative stamps clamp to zero)."""
        stamp_ns = max(0, stamp_ns)
        return cls(stamp_ns // NS_PER_S, stamp_ns % NS_PER_S)

    def to_ns(self) -> int:
        """The stamp as integer nanoseconds."""
        return self.sec * NS_PER_S + self.nsec


class SchemaRegistry:
    """Maps schema names (and name + version) to message types.

    Every `Message` subclass with a ``schema_name`` is added here when its class is created; a second class with the
    same name and version is a programming error and raises at import time.
    """

    def __init__(self) -> None:
        self._by_name: dict[tuple[str, int], type[Message]] = {}

    def add(self, cls: type["Message"]) -> None:
        """Registers ``cls`` under its (schema_name, schema_version)."""
        ident = (cls.schema_name, cls.schema_version)
        existing = self._by_name.get(ident)
        if existing is not None and existing is not cls:
            raise TypeError(
                f"schema {cls.schema_name} v{cls.schema_version} is defined twice: "
                f"{existing.__module__}.{existing.__qualname__} and {cls.__module__}.{cls.__qualname__}"
            )
        self._by_name[ident] = cls

    def get(self, name: str, version: int) -> type["Message"] | None:
        """The type registered under ``name`` and ``version``, or None."""
        return self._by_name.get((name, version))

    def __iter__(self):
        return iter(sorted(self._by_name.values(), key=lambda c: (c.schema_name, c.schema_version)))

    def __len__(self) -> int:
        return len(self._by_name)


SCHEMAS = SchemaRegistry()


class Message(msgspec.Struct, kw_only=True):
    """Base of every pushlab message: a `Header` first, then the type's own fields.

    Subclasses set the class variables ``schema_name`` and ``schema_version`` (and ``foxglove_name`` when the type
    follows a Foxglove well-known schema). Field names carry their units (``x_m``, ``yaw_rad``, ``stamp_ns``) or
    state them in the class docstring.
    """

    schema_name: ClassVar[str] = ""
    schema_version: ClassVar[int] = 1
    foxglove_name: ClassVar[str | None] = None

    header: Header = msgspec.field(default_factory=Header)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("schema_name"):
            SCHEMAS.add(cls)


class FoxgloveStamped(Message, kw_only=True):
    """Base of the messages shaped after a Foxglove schema that has top-level ``timestamp`` and ``frame_id``.

    Foxglove reads those two fields; pushlab reads the header. They are kept equal: the bus fills ``timestamp`` and
    ``frame_id`` from the header when the message is published (`sync_foxglove_fields`), so a publisher sets only
    the header.
    """

    timestamp: Time = msgspec.field(default_factory=Time)
    frame_id: str = ""


def sync_foxglove_fields(message: Message) -> None:
    """Copies header stamp and frame into Foxglove's top-level fields (no-op for other messages)."""
    if isinstance(message, FoxgloveStamped):
        message.timestamp = Time.from_ns(message.header.stamp_ns)
        message.frame_id = message.header.frame_id


def schema_id(cls: type[Message]) -> str:
    """The identifier ``<schema_name>/v<version>`` used as JSON Schema ``$id``."""
    return f"{cls.schema_name}/v{cls.schema_version}"


def mcap_schema_name(cls: type[Message]) -> str:
    """The name the MCAP schema record gets: Foxglove's for Foxglove-shaped types, else the pushlab name."""
    return cls.foxglove_name or cls.schema_name


def json_schema(cls: type[Message]) -> dict[str, Any]:
    """A self-contained JSON Schema (draft 2020-12) for ``cls``, as MCAP's ``jsonschema`` encoding expects.

    The root is the type's own object schema (Foxglove requires ``"type": "object"`` at the top); other structs
    live under ``$defs`` and are referenced internally. Bytes fields are strings with ``contentEncoding: base64``,
    which is how both msgspec and Foxglove put binary data in JSON.
    """
    generated = msgspec.json.schema(cls)
    defs = dict(generated.get("$defs", {}))
    root_name = generated["$ref"].rsplit("/", 1)[-1]
    root = dict(defs.pop(root_name))
    # The root may be referenced recursively; keep a copy under $defs in that case.
    if json.dumps(defs).find(f'"#/$defs/{root_name}"') >= 0:
        defs[root_name] = dict(root)
    schema: dict[str, Any] = {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": schema_id(cls)}
    schema.update(root)
    schema["title"] = cls.schema_name
    if defs:
        schema["$defs"] = defs
    return schema
