"""The transport: the `Bus` protocol, its in-memory and Zenoh implementations, codec, router and launcher.

Workers receive a `Bus` and never import zenoh; only `bus.zenoh_bus` does.
"""

from bus.base import DEFAULT_QUERY_TIMEOUT_S, Bus, BusStats, RawSample, Subscription
from bus.config import BusConfig, add_bus_arguments, bus_config_from_args, open_bus
from bus.errors import (BusClosedError, BusError, DecodeError, QueryError, QueryFailed, QueryTimeout, ServiceError,
                        TopicError)
from bus.memory import InMemoryBus, InMemoryNetwork

__all__ = [
    "DEFAULT_QUERY_TIMEOUT_S", "Bus", "BusClosedError", "BusConfig", "BusError", "BusStats", "DecodeError",
    "InMemoryBus", "InMemoryNetwork", "QueryError", "QueryFailed", "QueryTimeout", "RawSample", "ServiceError",
    "Subscription", "TopicError", "add_bus_arguments", "bus_config_from_args", "open_bus",
]
