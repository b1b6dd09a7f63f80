"""The shared bus flags of every command (``--connect --listen --mode --cell``) and opening a bus from them.

Precedence: built-in defaults, then environment (``PUSHLAB_CONNECT``, ``PUSHLAB_LISTEN``, ``PUSHLAB_MODE``,
``PUSHLAB_CELL``; endpoints comma-separated), then the command line. The defaults match the embedded router: a client
connecting to ``tcp/127.0.0.1:7447`` in cell ``cell0``.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import asdict, dataclass, field

DEFAULT_ROUTER_ENDPOINT = "tcp/127.0.0.1:7447"
DEFAULT_CELL = "cell0"


def _endpoints(text: str | None) -> list[str]:
    return [e.strip() for e in (text or "").split(",") if e.strip()]


@dataclass
class BusConfig:
    """How a worker reaches the bus.

    Attributes:
        mode: ``client`` (to a router), ``peer`` or ``router``.
        connect: Endpoints to connect to.
        listen: Endpoints to listen on.
        cell: The cell (robot stack) the worker belongs to.
        shared_memory: Shared memory for large payloads between local processes.
    """

    mode: str = "client"
    connect: list[str] = field(default_factory=lambda: [DEFAULT_ROUTER_ENDPOINT])
    listen: list[str] = field(default_factory=list)
    cell: str = DEFAULT_CELL
    shared_memory: bool = True

    def to_dict(self) -> dict:
        """The config as plain data (for manifests)."""
        return asdict(self)


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds ``--connect --listen --mode --cell`` (defaults from the environment) to ``parser``."""
    group = parser.add_argument_group("bus")
    group.add_argument("--connect", action="append", metavar="ENDPOINT",
                       help="zenoh endpoint to connect to (repeatable; env PUSHLAB_CONNECT, comma-separated; "
                            f"default {DEFAULT_ROUTER_ENDPOINT})")
    group.add_argument("--listen", action="append", metavar="ENDPOINT",
                       help="zenoh endpoint to listen on (repeatable; env PUSHLAB_LISTEN)")
    group.add_argument("--mode", choices=["client", "peer", "router"],
                       help="zenoh session mode (env PUSHLAB_MODE; default client)")
    group.add_argument("--cell", help=f"robot cell name (env PUSHLAB_CELL; default {DEFAULT_CELL})")


def bus_config_from_args(args: argparse.Namespace, environ: dict[str, str] | None = None) -> BusConfig:
    """Resolves defaults, environment and flags into a `BusConfig`."""
    env = os.environ if environ is None else environ
    config = BusConfig()
    if env.get("PUSHLAB_CONNECT"):
        config.connect = _endpoints(env["PUSHLAB_CONNECT"])
    if env.get("PUSHLAB_LISTEN"):
        config.listen = _endpoints(env["PUSHLAB_LISTEN"])
    config.mode = env.get("PUSHLAB_MODE") or config.mode
    config.cell = env.get("PUSHLAB_CELL") or config.cell
    if getattr(args, "connect", None):
        config.connect = [e for item in args.connect for e in _endpoints(item)]
    if getattr(args, "listen", None):
        config.listen = [e for item in args.listen for e in _endpoints(item)]
    config.mode = getattr(args, "mode", None) or config.mode
    config.cell = getattr(args, "cell", None) or config.cell
    return config


def open_bus(config: BusConfig, source: str):
    """A `ZenohBus` for ``config``, publishing as ``source``."""
    from bus.zenoh_bus import ZenohBus

    return ZenohBus(config.cell, source, mode=config.mode, connect=config.connect, listen=config.listen,
                    shared_memory=config.shared_memory)
