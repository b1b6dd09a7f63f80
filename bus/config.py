"""The shared bus flags of every command (``--connect --listen --mode --cell``) and opening a bus from them.

Precedence: built-in defaults, then environment (``PUSHLAB_CONNECT``, ``PUSHLAB_LISTEN``, ``PUSHLAB_MODE``,
``PUSHLAB_CELL``; endpoints comma-separated; ``PUSHLAB_SHM_POOL_MB``, the shared-memory pool, has no flag), then the
command line. The defaults match the embedded router: a client connecting to ``tcp/127.0.0.1:7447`` in cell
``cell0``.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import asdict, dataclass, field

DEFAULT_ROUTER_ENDPOINT = "tcp/127.0.0.1:7447"
DEFAULT_CELL = "cell0"
SHARED_MEMORY_POOL_ENV = "PUSHLAB_SHM_POOL_MB"

# Zenoh puts payloads over 3 KiB for local peers into shared memory, from a pool per session: Zenoh's default is
# 16 MiB, which holds 7 frames of 2 MB. While a subscriber lags (a recorder), the frames in flight fill it; later
# ones fall back to TCP and the router copies each (28 % of its time in `memmove`). A session that publishes camera
# frames (the simulator, `pushlab bench bus`) asks for a larger pool; every other session keeps Zenoh's, because a
# pool's pages all become resident as its allocator cycles through them (seen: five sessions of 512 MiB held
# 2.6 GB of /dev/shm in one main job). `pushlab bench bus`, 1.5 MiB frames with the recorder attached, none lost,
# alternating runs on one machine: every session given the same pool, 230 and 251 msg/s with 16 MiB, 317 and 312
# with 256 MiB, 367 and 372 with 512 MiB; on another machine, the publisher alone given 256 MiB, 385, 399, 420 and
# 408 msg/s against 362, 388, 374 and 364 with 16 MiB.
FRAME_PUBLISHER_POOL_MB = 256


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
        shared_memory_pool_mb: The session's shared-memory pool in MiB; None: the worker's own choice (a publisher
            of camera frames asks for more, `FRAME_PUBLISHER_POOL_MB`), else Zenoh's 16 MiB.
    """

    mode: str = "client"
    connect: list[str] = field(default_factory=lambda: [DEFAULT_ROUTER_ENDPOINT])
    listen: list[str] = field(default_factory=list)
    cell: str = DEFAULT_CELL
    shared_memory: bool = True
    shared_memory_pool_mb: float | None = None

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


def _pool_megabytes(text: str) -> float:
    try:
        megabytes = float(text)
    except ValueError:
        megabytes = -1.0
    if not 0 < megabytes < float("inf"):
        raise ValueError(f"{SHARED_MEMORY_POOL_ENV}={text!r}: give the shared-memory pool in MiB, a positive number")
    return megabytes


def bus_config_from_args(args: argparse.Namespace, environ: dict[str, str] | None = None) -> BusConfig:
    """Resolves defaults, environment and flags into a `BusConfig`.

    Raises:
        ValueError: ``PUSHLAB_SHM_POOL_MB`` is not a positive number.
    """
    env = os.environ if environ is None else environ
    config = BusConfig()
    if env.get("PUSHLAB_CONNECT"):
        config.connect = _endpoints(env["PUSHLAB_CONNECT"])
    if env.get("PUSHLAB_LISTEN"):
        config.listen = _endpoints(env["PUSHLAB_LISTEN"])
    config.mode = env.get("PUSHLAB_MODE") or config.mode
    config.cell = env.get("PUSHLAB_CELL") or config.cell
    if env.get(SHARED_MEMORY_POOL_ENV):
        config.shared_memory_pool_mb = _pool_megabytes(env[SHARED_MEMORY_POOL_ENV])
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
                    shared_memory=config.shared_memory, shared_memory_pool_mb=config.shared_memory_pool_mb)
