"""Driving the simulator's arms over a bus in lockstep: one command per arm per tick, then the tick's states.

The arm port of behaviours over the bus (`workers.executor.behaviour.ArmPort`), and the client of scripted motions
(evaluations, tests, demonstrations): a hand twist for some ticks, a pose move until the arm arrives, the ready
pose. It speaks only the arm topics (`sim/arm/<side>/cmd` and `.../state`), so it drives the simulator and a real
robot's driver alike.
"""

from __future__ import annotations

import threading

import numpy as np

from bus.base import Bus
from schemas.sim import ArmCommand, ArmState
from schemas.topics import ARM_COMMAND, ARM_STATE
from workers.arm.motion import MotionFailed, hand_position


class ArmDriver:
    """Sends lockstep commands for both arms and waits for each tick's states.

    Args:
        bus: The bus the simulator is on.
        timeout_s: How long to wait for a tick's states (wall time).
    """

    def __init__(self, bus: Bus, timeout_s: float = 30.0) -> None:
        self.bus, self.timeout_s = bus, timeout_s
        self.states: dict[str, ArmState] = {}
        self._tick = 0
        self._changed = threading.Condition()
        for side in "lr":
            bus.subscribe(ARM_STATE[side], lambda state, side=side: self._on_state(side, state))

    def _on_state(self, side: str, state: ArmState) -> None:
        with self._changed:
            self.states[side] = state
            self._tick = max(self._tick, state.tick)
            self._changed.notify_all()

    def step(self, right: dict | None = None, left: dict | None = None) -> dict[str, ArmState]:
        """One tick: the given ArmCommand fields for each arm (None: hold still with a zero twist)."""
        with self._changed:
            tick = self._tick + 1
        for side, fields in (("l", left), ("r", right)):
            self.bus.publish(ARM_COMMAND[side], ArmCommand(tick=tick, **(fields or {})))
        with self._changed:
            if not self._changed.wait_for(lambda: all(s in self.states and self.states[s].tick >= tick for s in "lr"),
                                          self.timeout_s):
                raise MotionFailed(f"no arm states for tick {tick} within {self.timeout_s:g} s")
            return dict(self.states)

    def hold(self, ticks: int) -> None:
        """Both arms still for ``ticks`` ticks."""
        for _ in range(ticks):
            self.step()

    def twist(self, side: str, v_xyz, ticks: int, w_z: float = 0.0) -> ArmState:
        """The hand of ``side`` at velocity ``v_xyz`` (m/s) for ``ticks`` ticks; the other arm still."""
        fields = dict(v_x_mps=float(v_xyz[0]), v_y_mps=float(v_xyz[1]), v_z_mps=float(v_xyz[2]), w_z_radps=w_z)
        for _ in range(ticks):
            state = self.step(**{("right" if side == "r" else "left"): fields})[side]
            if state.status == "rejected":
                raise MotionFailed(f"arm {side}: {state.reason}", "rejected")
        return state

    def move(self, side: str, fields: dict, limit_ticks: int = 300, stall_ticks: int = 30,
             stall_m: float = 0.001, stall_rad: float = 0.005) -> ArmState:
        """Repeats a pose move (``pose_command(...)`` or ``dict(ready=True)``) until the arm arrives.

        Raises:
            MotionFailed: ``rejected``; ``blocked`` when, short of arriving, over ``stall_ticks`` ticks a
                straight-line pose move came less than ``stall_m`` nearer its target, or no joint of the arm moved
                ``stall_rad``; ``timeout`` after ``limit_ticks``.
        """
        pose = fields.get("pose")
        target = None if pose is None else np.array([pose.position.x, pose.position.y, pose.position.z])
        straight = target is not None and not fields.get("joint_space", False)
        history = []
        for _ in range(limit_ticks):
            state = self.step(**{("right" if side == "r" else "left"): fields})[side]
            if state.status == "rejected":
                raise MotionFailed(f"arm {side}: {state.reason}", "rejected")
            if state.arrived:
                return state
            history.append((hand_position(state), np.asarray(state.positions_rad)))
            if len(history) <= stall_ticks:
                continue
            (before, joints_before), (now, joints) = history[-stall_ticks - 1], history[-1]
            distance = None if target is None else float(np.linalg.norm(now - target))
            no_progress = straight and float(np.linalg.norm(before - target)) - distance < stall_m
            if no_progress or np.max(np.abs(joints - joints_before)) < stall_rad:
                raise MotionFailed(f"arm {side} blocked at {np.round(now, 3)}" + (
                    "" if distance is None else f", {distance:.3f} m from its target"), "blocked", distance)
        raise MotionFailed(f"arm {side} did not arrive within {limit_ticks} ticks (hand at {hand_position(state)})")
