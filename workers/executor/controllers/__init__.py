"""Control laws (ch. 3.2, 4.2.2, 5.1): state and goal in, a hand twist out.

A law is a class with a ``name``, registered with `register_controller`; every module of this package is imported
when the registry is first used, so adding a law is adding one file here. Each law declares what it needs
(``needs_theta``: an orientation from the proxy) and which kinds of behaviour primitive it drives
(``primitive_kinds``: ``push``, ``pull``; each primitive says its kind), so adding a primitive of a known kind
touches no law. A law that turns the wrist itself says so (``steers_wrist``, False when absent); for the others a
push behaviour keeps the hand facing the goal.

Contract (`Controller`): ``reset(state, goal)`` at the start of a behaviour (laws that remember the initial
orientation or plan once do it here); ``command(state, goal)`` each tick returns a `HandTwist` in the robot frame,
already within ``max_speed_mps`` and ``max_turn_radps``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from schemas.perception import ObjectState
from workers.registry import Registry


@dataclass
class ControlState:
    """What a law sees each tick, robot frame (metres, radians, per second).

    Attributes:
        object: The object's state from the proxy (`schemas.perception.ObjectState`, as the tracker publishes it:
            theta unwrapped, None with theta_dot for position-only proxies).
        hand_x_m, hand_y_m: The hand (gripper tool frame) position.
        hand_phi_rad: The hand's heading about the vertical.
        time_s: Sim time.
    """

    object: ObjectState
    hand_x_m: float
    hand_y_m: float
    hand_phi_rad: float = 0.0
    time_s: float = 0.0

    @property
    def object_xy(self) -> np.ndarray:
        return self.object.xy

    @property
    def hand_xy(self) -> np.ndarray:
        return np.array([self.hand_x_m, self.hand_y_m])


@dataclass
class Goal:
    """Where the object should go: a position and, for orientation laws, a heading; MPC may follow a path.

    Attributes:
        x_m, y_m: The goal position.
        theta_rad: The goal heading (rotate to heading).
        path: (n, 2) reference trajectory of the object's position ending at the goal; None: the straight line
            from where the object is now.
    """

    x_m: float
    y_m: float
    theta_rad: float | None = None
    path: np.ndarray | None = None

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m])


@dataclass
class HandTwist:
    """The command: hand velocity (v_x, v_y) and turn rate w_phi about the vertical, robot frame."""

    v_x_mps: float = 0.0
    v_y_mps: float = 0.0
    w_phi_radps: float = 0.0


@dataclass(frozen=True)
class Limits:
    """Speed limits every law's output is clipped to (the original's u_max 0.015 m/s is slower still)."""

    max_speed_mps: float = 0.05
    max_turn_radps: float = 0.5


class Controller(Protocol):
    name: ClassVar[str]
    needs_theta: ClassVar[bool]
    primitive_kinds: ClassVar[tuple[str, ...]]
    steers_wrist: ClassVar[bool]

    def reset(self, state: ControlState, goal: Goal) -> None: ...

    def command(self, state: ControlState, goal: Goal) -> HandTwist: ...


def clip(v_xy: np.ndarray, w_phi: float, limits: Limits) -> HandTwist:
    """The twist with its linear speed scaled into ``max_speed_mps`` (direction kept) and its turn clipped."""
    speed = float(np.linalg.norm(v_xy))
    if speed > limits.max_speed_mps:
        v_xy = v_xy * (limits.max_speed_mps / speed)
    return HandTwist(float(v_xy[0]), float(v_xy[1]), float(np.clip(w_phi, -limits.max_turn_radps,
                                                                  limits.max_turn_radps)))


CONTROLLERS = Registry("controller", __name__)
register_controller = CONTROLLERS.register
controller_names = CONTROLLERS.names
controller_class = CONTROLLERS.get  # the class: ``needs_theta``, ``primitive_kinds``


def make_controller(name: str, **options: Any) -> Controller:
    """A new law of the registered ``name``, with ``options`` (gains, limits)."""
    return CONTROLLERS.make(name, **options)
