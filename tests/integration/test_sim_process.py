"""The simulator as a process on real Zenoh: services, lockstep ticks driven by a client, clean SIGTERM."""

from __future__ import annotations

import threading

import pytest

from bus.zenoh_bus import ZenohBus
from schemas.sim import ArmCommand, ListObjectsRequest, SpawnRequest
from schemas.topics import ARM_COMMAND, ARM_STATE, SIM_LIST, SIM_SPAWN
from tests.support.processes import pushlab, stop, wait_until

pytestmark = pytest.mark.integration


def test_the_simulator_serves_ticks_in_lockstep_and_exits_cleanly(router):
    sim = pushlab("sim", "--connect", router.endpoint, "--cell", "simproc", "--seed", "3", "--objects", "food_box")
    bus = ZenohBus("simproc", "controller", connect=[router.endpoint])
    states = []
    arrived = threading.Event()

    def on_state(state):
        states.append(state)
        arrived.set()

    try:
        bus.subscribe(ARM_STATE["r"], on_state)
        wait_until(lambda: "sim" in bus.alive(0.5), 60, what="the simulator's liveliness")
        listing = bus.query(SIM_LIST, ListObjectsRequest(), timeout_s=10)
        assert [p.name for p in listing.placed] == ["food_box"] and len(listing.library) == 26
        spawned = bus.query(SIM_SPAWN, SpawnRequest(name="mug", x_m=0.6, y_m=0.2), timeout_s=10)
        assert len(spawned.placed) == 2
        wait_until(lambda: bus.wait_for_subscribers(ARM_COMMAND["r"], 0.1), 20, what="the command subscription")
        first = len(states)
        next_tick = (states[-1].tick if states else 0) + 1
        for tick in range(next_tick, next_tick + 10):
            arrived.clear()
            bus.publish(ARM_COMMAND["l"], ArmCommand(tick=tick))
            bus.publish(ARM_COMMAND["r"], ArmCommand(tick=tick, v_z_mps=0.05))
            wait_until(lambda tick=tick: any(s.tick >= tick for s in states), 20, what=f"tick {tick}")
        driven = [s for s in states[first:] if s.tick >= next_tick]
        assert driven and all(s.status == "tracking" for s in driven)
    finally:
        bus.close()
        code, output = stop(sim, timeout_s=30)
    assert code == 0, output
