"""Model-predictive pushing (ch. 5.1) and the plan-once open-loop baseline (ch. 5.2) as control laws.

``mpc`` solves the horizon every tick from the observed state (object pose from the proxy, the hand's pose) and
applies the first control; the object's reference is the goal's path when it has one, else the thesis's (ch. 5.1):
the vector from the object's current position to the goal, drawn again every tick. Its points are
``reference_speed_fraction`` of the speed limit apart per step, as the thesis chose them so the object, slightly
slower than the hand may go, can keep up. ``open_loop_naive`` plans the whole reference once, at `reset`, and
replays the controls by sim time, ignoring feedback. ``last_prediction`` holds the model's predicted next state,
for the control record.

The reference starts where the object is now, not where it started. A reference on the start-to-goal line asks
the naive model to bring an object that has drifted off the line back onto it within a step, so the law moves the
hand sideways across the push, often at its limit. A pushing hand cannot pull an object sideways: it slides along
the object's side and off it. Measured in the compare-controllers logs of `8a3855d` (camcorder and large brush,
where MPC's median was near 15 cm in truth): 47 % of the MPC ticks commanded more than 0.03 m/s across the
object-to-goal direction: 29-89 % of the ticks in each of the 12 trials that failed, 0-32 % in the 6 that
succeeded.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.executor.controllers import ControlState, Goal, HandTwist, Limits, register_controller
from workers.executor.dynamics import make_model
from workers.executor.mpc import ModelPredictiveController, MpcConfig, reference_along


def _state_vector(state: ControlState) -> np.ndarray:
    return np.array([state.object.x_m, state.object.y_m, state.object.theta_rad or 0.0, state.hand_x_m, state.hand_y_m,
                     state.hand_phi_rad])


def _path(state: ControlState, goal: Goal) -> np.ndarray:
    """The object's reference path: the goal's path, else the line from the object's position now to the goal."""
    return np.asarray(goal.path, dtype=float) if goal.path is not None else np.array([state.object_xy, goal.xy])


@register_controller
class ModelPredictive:
    name: ClassVar[str] = "mpc"
    needs_theta: ClassVar[bool] = False
    primitive_kinds: ClassVar[tuple[str, ...]] = ("push",)

    def __init__(self, model: str = "naive", config: MpcConfig | None = None, limits: Limits = Limits(),
                 reference_speed_fraction: float = 0.9) -> None:
        config = config or MpcConfig(u_max=(limits.max_speed_mps, limits.max_speed_mps, 0.1))
        self.mpc = ModelPredictiveController(make_model(model), config)
        self.step_m = reference_speed_fraction * min(config.u_max[:2]) * config.dt_s
        self.path: np.ndarray | None = None
        self.last_prediction: np.ndarray | None = None

    def reset(self, state: ControlState, goal: Goal) -> None:
        self.mpc.reset()
        self.path = _path(state, goal)

    def command(self, state: ControlState, goal: Goal) -> HandTwist:
        if self.path is None:
            self.reset(state, goal)
        reference = reference_along(_path(state, goal), state.object_xy, self.mpc.config.horizon, self.step_m)
        solution = self.mpc.solve(_state_vector(state), reference)
        if not solution.ok:
            raise RuntimeError(f"the MPC found no solution: OSQP status {solution.status}")
        self.last_prediction = solution.states[1]
        u = solution.controls[0]
        return HandTwist(float(u[0]), float(u[1]), float(u[2]))


@register_controller
class OpenLoopNaive(ModelPredictive):
    name: ClassVar[str] = "open_loop_naive"

    def reset(self, state: ControlState, goal: Goal) -> None:
        super().reset(state, goal)
        length = float(np.sum(np.linalg.norm(np.diff(self.path, axis=0), axis=1)))
        steps = max(2, int(np.ceil(length / self.step_m)) + 1)
        plan = self.mpc.plan_once(_state_vector(state), reference_along(self.path, state.object_xy, steps, self.step_m))
        if not plan.ok:
            raise RuntimeError(f"the open-loop plan failed: OSQP status {plan.status}")
        self.plan, self.start_s = plan, state.time_s

    def command(self, state: ControlState, goal: Goal) -> HandTwist:
        if self.path is None:
            self.reset(state, goal)
        index = int((state.time_s - self.start_s) / self.mpc.config.dt_s)
        if index >= len(self.plan.controls):
            self.last_prediction = self.plan.states[-1]
            return HandTwist()
        self.last_prediction = self.plan.states[index + 1]
        u = self.plan.controls[index]
        return HandTwist(float(u[0]), float(u[1]), float(u[2]))
