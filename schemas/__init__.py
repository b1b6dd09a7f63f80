"""Typed, versioned message schemas (msgspec Structs), one module per domain, and the topic registry.

Importing this package registers every message type in `SCHEMAS` and every system key in `TOPICS`.
"""

from schemas import demo, experiment, geometry, learning, meta, planning, sensors, sim, visualization  # noqa: F401  (registers the types)
from schemas.base import SCHEMAS, STAMP_AT_PUBLISH, FoxgloveStamped, Header, Message, Time, json_schema
from schemas.topics import TOPICS, Delivery, Service, Topic

__all__ = ["SCHEMAS", "STAMP_AT_PUBLISH", "TOPICS", "Delivery", "FoxgloveStamped", "Header", "Message", "Service",
           "Time", "Topic", "json_schema"]
