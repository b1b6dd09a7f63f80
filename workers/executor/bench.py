"""`pushlab bench mpc`: OSQP MPC solve time against scipy's SLSQP (the thesis's solver) on the same problems.

A closed loop of ``ticks`` steps pushes a naive-model plant from (0.7, -0.2) toward (0.9, 0.0) along a straight
reference; at every step both solvers get the same state and reference (H = 10) and their own warm start (the
previous solution shifted by one step). SLSQP runs as the original implementation ran it (10 iterations, ftol
1e-4, analytic Jacobians) and to convergence (ftol 1e-10); the largest difference between its first control and
OSQP's is reported. A third run leaves the gradients to scipy's finite differences, to show what the Jacobians buy
(the speed-up target is against the original's settings).
The law's own latency (state in, twist out: reference sampling, QP update, solve) is measured the same way.
Closed-loop latency across the bus (without ``--quick``): the main job runs (`pushlab demo`, every worker its own
process over Zenoh), and in its recording each arm command is paired with the track of the same camera frame;
the difference of their receive times at the recorder is the time from the track reaching the bus to the command
reaching it (the executor's wait, state building, law and publish, plus one Zenoh hop).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from bus.measurement import stats_ms
from schemas.perception import ObjectState
from workers.executor.controllers import ControlState, Goal, make_controller
from workers.executor.dynamics import CONTROL_DIM, STATE_DIM, NaiveModel
from workers.executor.episode import EpisodeConfig
from workers.executor.mpc import ModelPredictiveController, MpcConfig, reference_along


def _slsqp(x0: np.ndarray, reference: np.ndarray, config: MpcConfig, guess: np.ndarray, maxiter: int,
           ftol: float, analytic: bool = True) -> tuple[np.ndarray, float]:
    """The thesis's formulation: q = (u_0, x_1, ..., u_{H-1}, x_H), dynamics as equality constraints, with the
    analytic Jacobians the original passed (``analytic``) or scipy's finite differences."""
    horizon, n, m, dt = config.horizon, STATE_DIM, CONTROL_DIM, config.dt_s
    b = np.vstack([dt * np.eye(3), dt * np.eye(3)])
    size = n + m

    def split(q):
        blocks = q.reshape(horizon, size)
        return blocks[:, :m], blocks[:, m:]

    def cost(q):
        u, x = split(q)
        return float(np.sum((x[:, :2] - reference) ** 2) + config.control_weight * np.sum(u ** 2))

    def cost_jac(q):
        u, x = split(q)
        grad = np.zeros((horizon, size))
        grad[:, :m] = 2 * config.control_weight * u
        grad[:, m:m + 2] = 2 * (x[:, :2] - reference)
        return grad.ravel()

    def dynamics(q):
        u, x = split(q)
        previous = np.vstack([x0, x[:-1]])
        return (x - previous - u @ b.T).ravel()

    jac = np.zeros((horizon * n, horizon * size))
    for k in range(horizon):
        jac[k * n:(k + 1) * n, k * size:k * size + m] = -b
        jac[k * n:(k + 1) * n, k * size + m:(k + 1) * size] = np.eye(n)
        if k > 0:
            jac[k * n:(k + 1) * n, (k - 1) * size + m:k * size] = -np.eye(n)
    bounds = [(-config.u_max[j], config.u_max[j]) if j < m else (None, None) for _ in range(horizon)
              for j in range(size)]
    started = time.perf_counter()
    constraint = {"type": "eq", "fun": dynamics, **({"jac": lambda q: jac} if analytic else {})}
    result = minimize(cost, guess, jac=cost_jac if analytic else None, method="SLSQP", bounds=bounds,
                      constraints=[constraint], options={"maxiter": maxiter, "ftol": ftol})
    return result.x, time.perf_counter() - started


def closed_loop_latency_ms(log: Path, proxy: str = EpisodeConfig().proxy) -> list[float]:
    """Track-to-command latencies (ms) in a recording of the main job (see the module docstring), pairing each
    command with the track of ``proxy`` (the main job's, by default) of the same frame."""
    from replay.reader import LogReader

    tracks, commands = {}, []
    for logged, message in LogReader(log).iter_messages():
        if logged.key.endswith("/perception/track") and message is not None and message.proxy == proxy:
            tracks[message.header.stamp_ns] = logged.log_time_ns
        elif "/sim/arm/" in logged.key and logged.key.endswith("/cmd") and message is not None and (
                message.v_x_mps or message.v_y_mps):
            commands.append((message.header.stamp_ns, logged.log_time_ns))
    return [(sent - tracks[stamp]) / 1e6 for stamp, sent in commands if stamp in tracks]


def run(quick: bool = False) -> list[dict]:
    ticks = 20 if quick else 100
    config = MpcConfig()
    model, mpc = NaiveModel(), ModelPredictiveController(config=config)
    x = np.array([0.7, -0.2, 0.0, 0.6, -0.2, 0.0])
    path = np.array([x[:2], [0.9, 0.0]])
    step = 0.9 * config.u_max[0] * config.dt_s
    osqp_s, osqp_wall_s, slsqp_s, converged_s, numeric_s, differences = [], [], [], [], [], []
    guesses = {"original": None, "converged": None, "numeric": None}
    size = STATE_DIM + CONTROL_DIM
    for _ in range(ticks):
        reference = reference_along(path, x[:2], config.horizon, step)
        started = time.perf_counter()
        solution = mpc.solve(x, reference)
        osqp_wall_s.append(time.perf_counter() - started)
        osqp_s.append(solution.solve_time_s)
        firsts = {}
        for name, maxiter, ftol, samples in (("original", 10, 1e-4, slsqp_s), ("converged", 200, 1e-10, converged_s),
                                             ("numeric", 10, 1e-4, numeric_s)):
            guess = guesses[name]
            if guess is None:
                guess = np.zeros((config.horizon, size))
                guess[:, CONTROL_DIM:] = x
            q, elapsed = _slsqp(x, reference, config, guess.ravel(), maxiter, ftol, analytic=name != "numeric")
            samples.append(elapsed)
            blocks = q.reshape(config.horizon, size)
            guesses[name] = np.vstack([blocks[1:], blocks[-1:]])
            firsts[name] = blocks[0, :CONTROL_DIM]
        differences.append(float(np.max(np.abs(firsts["converged"] - solution.controls[0]))))
        x = model.predict(x, solution.controls[0], config.dt_s)
    law = make_controller("mpc")
    state = ControlState(object=ObjectState(x_m=0.7, y_m=-0.2), hand_x_m=0.6, hand_y_m=-0.2)
    goal = Goal(0.9, 0.0)
    law.reset(state, goal)
    latency_s = []
    for _ in range(ticks):
        started = time.perf_counter()
        twist = law.command(state, goal)
        latency_s.append(time.perf_counter() - started)
        moved = ObjectState(x_m=state.object.x_m + twist.v_x_mps * config.dt_s,
                            y_m=state.object.y_m + twist.v_y_mps * config.dt_s)
        state = ControlState(object=moved, hand_x_m=state.hand_x_m + twist.v_x_mps * config.dt_s,
                             hand_y_m=state.hand_y_m + twist.v_y_mps * config.dt_s)
    osqp_median = float(np.median(osqp_wall_s))
    return [
        {"bench": "mpc.osqp", "horizon": config.horizon, "solves": ticks, "solver_ms": stats_ms(osqp_s),
         "wall_ms_including_update": stats_ms(osqp_wall_s), "target_median_ms": 0.3,
         "meets_target": float(np.median(osqp_wall_s)) * 1e3 <= 0.3},
        {"bench": "mpc.slsqp", "settings": "original (maxiter 10, ftol 1e-4)", "wall_ms": stats_ms(slsqp_s),
         "osqp_speedup_median": round(float(np.median(slsqp_s)) / osqp_median, 1), "target_speedup": 100.0},
        {"bench": "mpc.slsqp", "settings": "converged (ftol 1e-10)", "wall_ms": stats_ms(converged_s),
         "osqp_speedup_median": round(float(np.median(converged_s)) / osqp_median, 1),
         "max_first_control_difference_mps": float(np.max(differences))},
        {"bench": "mpc.slsqp", "settings": "original iterations, finite-difference gradients (not the original's: it "
         "passed analytic Jacobians)", "wall_ms": stats_ms(numeric_s),
         "osqp_speedup_median": round(float(np.median(numeric_s)) / osqp_median, 1)},
        {"bench": "mpc.latency", "what": "mpc law: state in -> twist out (reference sampling, QP update and solve)",
         "ms": stats_ms(latency_s)},
    ] + ([] if quick else [_main_job_latency()])


def _main_job_latency() -> dict:
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "push"
        done = subprocess.run([sys.executable, "-m", "workers.cli", "demo", "--out", str(out)], capture_output=True,
                              text=True, timeout=900)
        if done.returncode != 0:
            return {"bench": "executor.closed_loop_latency", "error": done.stdout[-2000:] + done.stderr[-2000:]}
        samples = closed_loop_latency_ms(out)
    if not samples:
        return {"bench": "executor.closed_loop_latency", "error": f"no arm command in the main job's log paired with "
                f"a {EpisodeConfig().proxy} track of its frame"}
    return {"bench": "executor.closed_loop_latency", "what": "track on the bus -> arm command on the bus, main job "
            "(centroid alignment, processes over Zenoh)", "commands": len(samples),
            "ms": {"median": round(float(np.median(samples)), 3), "p99": round(float(np.percentile(samples, 99)), 3)}}
