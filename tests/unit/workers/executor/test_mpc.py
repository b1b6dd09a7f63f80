"""The OSQP model-predictive controller: limits, tracking a naive-model plant, any reference, the plan-once
baseline, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from schemas.perception import ObjectState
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
    state = ControlState(object=ObjectState(x_m=0.7, y_m=-0.2), hand_x_m=0.6, hand_y_m=-0.2)
    for name in ("mpc", "open_loop_naive"):
        law = make_controller(name)
        law.reset(state, Goal(0.9, 0.0))
        twist = law.command(state, Goal(0.9, 0.0))
        assert twist.v_x_mps > 0.03 and twist.v_y_mps > 0.03 and law.last_prediction is not None


def test_the_mpc_law_pushes_from_where_the_object_is_now_and_follows_a_given_path_back_to_it():
    start = ControlState(object=ObjectState(x_m=0.7, y_m=-0.2), hand_x_m=0.6, hand_y_m=-0.2)
    drifted = ControlState(object=ObjectState(x_m=0.75, y_m=-0.17), hand_x_m=0.69, hand_y_m=-0.17)
    goal = Goal(0.9, -0.2)
    law = make_controller("mpc")
    law.reset(start, goal)
    twist = law.command(drifted, goal)
    heading, to_goal = np.arctan2(twist.v_y_mps, twist.v_x_mps), np.arctan2(-0.03, 0.15)
    # ch. 5.1: the reference breaks the vector from the object's current pose to the goal, so the hand goes on
    # toward the goal; a reference on the start-to-goal line would have it dash sideways (-y at the limit) to
    # bring the object back onto the line, which a pushing hand cannot do
    assert abs(heading - to_goal) < np.radians(3) and twist.v_x_mps > 0.04
    along_path = Goal(0.9, -0.2, path=np.array([[0.7, -0.2], [0.9, -0.2]]))
    law.reset(start, along_path)
    twist = law.command(drifted, along_path)
    assert twist.v_y_mps < -0.04  # a path given is followed: back onto it


class _TimeVarying:
    """A linear, time-varying model with coupled states and a drift: what a learned model (ch. 5.3) looks like."""

    name = "time_varying"
    linear = True

    def __init__(self, horizon, seed=0):
        rng = np.random.default_rng(seed)
        self.A = np.eye(6) + 0.05 * rng.standard_normal((horizon, 6, 6))
        self.B = 0.11 * np.vstack([np.eye(3), np.eye(3)])[None] + 0.03 * rng.standard_normal((horizon, 6, 3))
        self.c = 0.002 * rng.standard_normal((horizon, 6))

    def predict(self, x, u, dt):  # noqa: ARG002 - the step is the model's own
        return self.A[0] @ x + self.B[0] @ u + self.c[0]

    def linearize(self, x_nominal, u_nominal, dt):  # noqa: ARG002
        return self.A, self.B, self.c


def test_the_qp_over_a_time_varying_model_has_the_optimum_of_its_rollout_cost():
    from scipy.optimize import minimize

    config = MpcConfig(u_max=(0.05, 0.05, 0.1))
    model = _TimeVarying(config.horizon)
    mpc = ModelPredictiveController(model, config)
    x0 = np.array([0.7, -0.2, 0.1, 0.6, -0.2, 0.0])
    reference = np.column_stack([np.linspace(0.71, 0.8, 10), np.linspace(-0.19, -0.1, 10)])
    solution = mpc.solve(x0, reference)

    def rollout(U):  # x[k+1] = A_k x[k] + B_k u[k] + c_k, step by step
        xs, x = [], x0
        for A, B, c, u in zip(model.A, model.B, model.c, U.reshape(10, 3)):
            x = A @ x + B @ u + c
            xs.append(x)
        return np.array(xs)

    def cost(U):
        return np.sum((rollout(U)[:, :2] - reference) ** 2) + config.control_weight * np.sum(U ** 2)

    best = minimize(cost, np.zeros(30), method="L-BFGS-B", bounds=[(-b, b) for b in config.u_max] * 10,
                    options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 5000})
    assert solution.ok
    assert np.allclose(solution.states[1:], rollout(solution.controls.ravel()), atol=1e-9)
    assert cost(solution.controls.ravel()) <= best.fun + 1e-7
    assert np.allclose(solution.controls, best.x.reshape(10, 3), atol=2e-3)


def test_a_nonlinear_model_is_linearised_every_tick_and_a_hessian_that_gains_entries_gets_a_new_setup():
    class ContactAfterFirstTick(NaiveModel):  # first linearisation: no contact, the object stands still
        linear = False
        calls = 0

        def linearize(self, x_nominal, u_nominal, dt):
            A, B, c = super().linearize(x_nominal, u_nominal, dt)
            type(self).calls += 1
            if type(self).calls == 1:
                B = B.copy()
                B[:, :3] = 0.0
            return A, B, c

    mpc = ModelPredictiveController(ContactAfterFirstTick())
    x = np.array([0.7, -0.2, 0.0, 0.6, -0.2, 0.0])
    reference = np.column_stack([np.linspace(0.702, 0.72, 10), np.full(10, -0.2)])  # within the limits
    first = mpc.solve(x, reference)
    assert first.ok and np.allclose(first.controls, 0.0, atol=1e-6)  # nothing it does moves the object
    second = mpc.solve(x, reference)
    assert ContactAfterFirstTick.calls == 2
    naive = ModelPredictiveController().solve(x, reference)  # what the model now is, solved afresh
    assert second.ok and np.abs(second.controls).max() < 0.04
    assert np.allclose(second.controls, naive.controls, atol=1e-5)
