"""Shared steps of the recording integration tests: a recorder process and a handshake with it."""

from __future__ import annotations

import threading
from pathlib import Path

from bus.zenoh_bus import ZenohBus
from schemas.meta import RecorderStatus
from schemas.topics import RECORDER_STATUS
from tests.support.processes import poll, pushlab, wait_until

WARMUP_KEY_SUFFIX = "itest/warmup"


class RecorderWatch:
    """Follows a recorder's `RecorderStatus` messages on a bus."""

    def __init__(self, bus: ZenohBus, name: str = "recorder") -> None:
        self.bus, self.name = bus, name
        self.latest: RecorderStatus | None = None
        self._lock = threading.Lock()
        bus.subscribe(RECORDER_STATUS, self._on_status)

    def _on_status(self, status: RecorderStatus) -> None:
        if status.header.source == self.name:
            with self._lock:
                self.latest = status

    def counts(self) -> dict[str, int]:
        """Received count per key in the newest status."""
        with self._lock:
            return {k.key: k.received for k in self.latest.keys} if self.latest else {}

    def handshake(self, *buses: ZenohBus) -> None:
        """Waits until the recorder is alive and has counted a warm-up sample from each bus."""
        wait_until(lambda: self.name in self.bus.alive(0.5), 30, what=f"{self.name}'s liveliness")
        for bus in buses:
            key = f"pushlab/{bus.cell}/{WARMUP_KEY_SUFFIX}/{bus.source}"

            def counted(bus: ZenohBus = bus, key: str = key) -> bool:
                bus.publish_raw(key, b"{}")
                return bool(poll(lambda: key in self.counts(), 0.5))

            wait_until(counted, 30, what=f"the recorder to count a warm-up sample from {bus.source}")


def start_recorder(endpoint: str, cell: str, out: Path, *extra: str, env: dict[str, str] | None = None):
    """``pushlab record`` into ``out`` as a subprocess (status every 0.2 s unless ``env`` says otherwise)."""
    return pushlab("record", "--out", str(out), "--connect", endpoint, "--cell", cell, *extra,
                   env={"PUSHLAB_RECORD_STATUS_INTERVAL_S": "0.2", **(env or {})})
