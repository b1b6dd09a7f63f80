"""The OSQP model-predictive controller: limits, tracking a naive-model plant, any reference, the plan-once
baseline, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from workers.executor.controllers import ControlState, Goal, make_controller
from workers.executor.dynamics import NaiveModel, make_model
from workers.executor.mpc import ModelPredictiveController, MpcConfig, reference_along


def _run(mpc, x, path, ticks, model=NaiveModel(), step=None):
    step = step or 0.9 * mpc.config.u_max[0] * mpc.config.dt_s
    trajectory, controls = [x[:2]], []
    for _ in range(ticks):
        solution = mpc.solve(x, reference_along(path, x[:2], mpc.config.horizon, step))
        assert solution.ok, solution.status
        controls.append(solution.controls)
        x = model.predict(x, solution.controls[0], mpc.config.dt_s)
        trajectory.append(x[:2])
    return np.array(trajectory), np.concatenate(controls)


def test_the_controls_stay_within_their_limits_and_the_plant_reaches_the_goal():
    config = MpcConfig(u_max=(0.02, 0.03, 0.1))
    mpc = ModelPredictiveController(config=config)
    x = np.array([0.6, -0.2, 0.0, 0.5, -0.2, 0.0])
    trajectory, controls = _run(mpc, x, np.array([[0.6, -0.2], [0.9, 0.1]]), 150, step=0.01)  # too fast to follow
    assert np.all(np.abs(controls) <= np.array(config.u_max) + 1e-9)
    assert np.abs(controls[:, 0]).max() == pytest.approx(0.02, abs=1e-4)  # the limit binds while far away
    assert np.linalg.norm(trajectory[-1] - (0.9, 0.1)) < 1e-3


def test_a_curved_reference_is_followed():
    theta = np.linspace(0, np.pi / 2, 40)
    path = np.column_stack([0.7 + 0.2 * np.sin(theta), -0.2 + 0.2 * (1 - np.cos(theta))])  # a quarter circle
    mpc = ModelPredictiveController()
    trajectory, _ = _run(mpc, np.array([0.7, -0.2, 0.0, 0.6, -0.2, 0.0]), path, 200)
    deviation = [np.min(np.linalg.norm(path - p, axis=1)) for p in trajectory]
    assert max(deviation) < 0.01 and np.linalg.norm(trajectory[-1] - path[-1]) < 0.002


def test_reference_sampling_starts_at_the_nearest_point_and_stops_at_the_end():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    points = reference_along(path, np.array([0.5, 0.2]), 4, 0.25)
    assert np.allclose(points, [[0.75, 0.0], [1.0, 0.0], [1.0, 0.25], [1.0, 0.5]])
    assert np.allclose(reference_along(path, np.array([1.0, 0.9]), 3, 0.25)[-1], (1.0, 1.0))


def test_plan_once_reaches_the_goal_on_the_model_and_mpc_beats_it_on_a_different_plant():
    x0 = np.array([0.7, -0.2, 0.0, 0.6, -0.2, 0.0])
    path = np.array([x0[:2], [0.9, 0.0]])
    mpc = ModelPredictiveController()
    step = 0.9 * mpc.config.u_max[0] * mpc.config.dt_s
    plan = mpc.plan_once(x0, reference_along(path, x0[:2], 70, step))
    assert plan.ok and np.linalg.norm(plan.states[-1][:2] - (0.9, 0.0)) < 1e-3

    class Slipping(NaiveModel):  # the object moves 80 % as far as the hand and drifts sideways
        def predict(self, x, u, dt):
            x = super().predict(x, u, dt)
            x[0] -= 0.2 * u[0] * dt
            x[1] += 0.002
            return x

    plant = Slipping()
    x = x0.copy()
    for u in plan.controls:  # open loop
        x = plant.predict(x, u, mpc.config.dt_s)
    open_loop_error = np.linalg.norm(x[:2] - (0.9, 0.0))
    closed, _ = _run(ModelPredictiveController(), x0.copy(), path, 150, model=plant)
    assert np.linalg.norm(closed[-1] - (0.9, 0.0)) < 0.3 * open_loop_error


def test_bad_states_and_references_are_refused_and_unknown_models_named():
    mpc = ModelPredictiveController()
    with pytest.raises(ValueError, match="6 finite"):
        mpc.solve(np.array([np.nan, 0, 0, 0, 0, 0]), np.zeros((10, 2)))
    with pytest.raises(ValueError, match=r"\(10, 2\)"):
        mpc.solve(np.zeros(6), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="unknown dynamics model 'gp'"):
        make_model("gp")


def test_the_mpc_and_open_loop_laws_push_toward_the_goal():
    state = ControlState(x_m=0.7, y_m=-0.2, hand_x_m=0.6, hand_y_m=-0.2)
    for name in ("mpc", "open_loop_naive"):
        law = make_controller(name)
        law.reset(state, Goal(0.9, 0.0))
        twist = law.command(state, Goal(0.9, 0.0))
        assert twist.v_x_mps > 0.03 and twist.v_y_mps > 0.03 and law.last_prediction is not None
