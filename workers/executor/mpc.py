"""Model-predictive pushing (ch. 5.1, eqs. 21-23) as a quadratic program solved by OSQP, warm-started every tick.

Over a horizon of H steps of ``dt`` the controller chooses u[0..H-1] minimising

    sum_k ||x_O,y_O[k] - X^D[k]||^2 + r ||u[k]||^2      (eq. 21, with a small control penalty r)

subject to x[k+1] = A_k x[k] + B_k u[k] + c_k (the model's linearisation, eq. 22) and |u[k]| <= u_max elementwise.
Only the object's planar position is specified, as in the thesis (its orientation is free). The first control is
applied and the problem is solved again at the next tick from the newly observed state; the previous solution,
shifted by one step, is the warm start (the thesis's initialisation, ch. 5.5.1). The QP's sparsity pattern is
fixed at construction, so a time-varying model only updates the matrix values.

The thesis solved the same problem with SLSQP (scipy's fmin_slsqp, 10 iterations); `bench` compares the two.
`plan_once` is the ch. 5.2 open-loop baseline: one QP over the whole reference, replayed without feedback.
References need not be straight: `reference_along` follows any polyline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import osqp
from scipy import sparse

from workers.executor.dynamics import CONTROL_DIM, STATE_DIM, DynamicsModel, NaiveModel


@dataclass(frozen=True)
class MpcConfig:
    """The problem's parameters (defaults: H = 10 as the thesis; dt and the limits of the original implementation,
    except the speed limit, 0.05 m/s here as for every law, see `controllers.Limits`).

    Attributes:
        horizon: H, steps.
        dt_s: Step length (the original learned its models at 1/9 s).
        u_max: Limits of (v_x, v_y, v_phi), m/s, m/s, rad/s.
        control_weight: r, the control penalty against the squared position error.
        eps: OSQP's absolute and relative tolerance.
    """

    horizon: int = 10
    dt_s: float = 1.0 / 9.0
    u_max: tuple[float, float, float] = (0.05, 0.05, 0.1)
    control_weight: float = 1e-4
    eps: float = 1e-5


@dataclass
class MpcSolution:
    """A solved horizon: controls (H, 3), predicted states (H + 1, 6) from x[0], OSQP's status and solve time."""

    controls: np.ndarray
    states: np.ndarray
    status: str
    solve_time_s: float
    iterations: int

    @property
    def ok(self) -> bool:
        return self.status in ("solved", "solved inaccurate")


def reference_along(path: np.ndarray, position: np.ndarray, count: int, step_m: float) -> np.ndarray:
    """``count`` points along the polyline ``path`` (n, 2), ``step_m`` apart in arc length, starting one step past
    the point of the path nearest ``position``; they stop at the path's end."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(path) == 1:
        return np.repeat(path, count, axis=0)
    segments = np.diff(path, axis=0)
    lengths = np.linalg.norm(segments, axis=1)
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    best_s, best_d = 0.0, np.inf
    for i, (start, segment, length) in enumerate(zip(path[:-1], segments, lengths)):
        t = 0.0 if length < 1e-12 else float(np.clip((position - start) @ segment / length ** 2, 0.0, 1.0))
        distance = float(np.linalg.norm(start + t * segment - position))
        if distance < best_d:
            best_s, best_d = cumulative[i] + t * length, distance
    arc = np.minimum(best_s + step_m * np.arange(1, count + 1), cumulative[-1])
    return np.column_stack([np.interp(arc, cumulative, path[:, 0]), np.interp(arc, cumulative, path[:, 1])])


class ModelPredictiveController:
    """The MPC of the module docstring, for one dynamics model."""

    def __init__(self, model: DynamicsModel | None = None, config: MpcConfig = MpcConfig()) -> None:
        self.model = model or NaiveModel()
        self.config = config
        self._horizon = config.horizon
        self._previous: np.ndarray | None = None
        self._setup(config.horizon)

    def _setup(self, horizon: int) -> None:
        config, n, m = self.config, STATE_DIM, CONTROL_DIM
        self._horizon = horizon
        nx, nu = n * horizon, m * horizon
        q_state = np.zeros(n)
        q_state[:2] = 1.0
        P = sparse.block_diag([sparse.diags(np.tile(2.0 * q_state, horizon)),
                               sparse.diags(np.full(nu, 2.0 * config.control_weight))], format="csc")
        # Dynamics rows: x[k+1] - A_k x[k] - B_k u[k] = c_k (with x[0] known, moved to the right-hand side).
        rows, cols = [], []
        for k in range(horizon):
            for i in range(n):
                rows.append(k * n + i), cols.append(k * n + i)  # +x[k+1]
                if k > 0:
                    for j in range(n):
                        rows.append(k * n + i), cols.append((k - 1) * n + j)  # -A_k x[k]
                for j in range(m):
                    rows.append(k * n + i), cols.append(nx + k * m + j)  # -B_k u[k]
        rows += list(range(nx, nx + nu))
        cols += list(range(nx, nx + nu))
        self._pattern = (np.array(rows), np.array(cols))
        values = np.ones(len(rows))
        A = sparse.csc_matrix((values, self._pattern), shape=(nx + nu, nx + nu))
        # OSQP keeps A's values in CSC order: remember where each (row, col) lands.
        order = sparse.csc_matrix((np.arange(1, len(rows) + 1, dtype=float), self._pattern), shape=A.shape)
        self._csc_index = order.data.astype(int) - 1
        u_max = np.tile(np.asarray(config.u_max, dtype=float), horizon)
        self._l = np.concatenate([np.zeros(nx), -u_max])
        self._u = np.concatenate([np.zeros(nx), u_max])
        self._solver = osqp.OSQP()
        self._solver.setup(P, np.zeros(nx + nu), A, self._l, self._u, eps_abs=config.eps, eps_rel=config.eps,
                           warm_starting=True, polishing=False, verbose=False)
        self._previous = None
        self._model_matrices: tuple[np.ndarray, np.ndarray] | None = None

    def _matrix_values(self, A_k: np.ndarray, B_k: np.ndarray) -> np.ndarray:
        """The constraint matrix's values in OSQP's (CSC) order, for this step's model matrices."""
        n, horizon = STATE_DIM, self._horizon
        first = np.concatenate([np.ones((n, 1)), -B_k[0]], axis=1).ravel()  # x[1] rows: no A term
        rest = np.concatenate([np.ones((horizon - 1, n, 1)), -A_k[1:], -B_k[1:]], axis=2).ravel()
        return np.concatenate([first, rest, np.ones(CONTROL_DIM * horizon)])[self._csc_index]

    def reset(self) -> None:
        """Forgets the warm start (a new behaviour)."""
        self._previous = None

    def solve(self, x0: np.ndarray, reference_xy: np.ndarray) -> MpcSolution:
        """The controls over the horizon from state ``x0`` (6,) toward ``reference_xy`` (H, 2) of object positions.

        Raises:
            ValueError: a state or reference that is not finite or of the wrong shape.
        """
        x0 = np.asarray(x0, dtype=float)
        reference_xy = np.asarray(reference_xy, dtype=float)
        horizon, n, m = self._horizon, STATE_DIM, CONTROL_DIM
        if x0.shape != (n,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"an MPC state is 6 finite numbers, got {x0!r}")
        if reference_xy.shape != (horizon, 2) or not np.all(np.isfinite(reference_xy)):
            raise ValueError(f"an MPC reference is ({horizon}, 2) finite positions, got shape {reference_xy.shape}")
        dt = self.config.dt_s
        if self._previous is None:
            u_nominal = np.zeros((horizon, m))
        else:
            u_nominal = np.vstack([self._previous[1:], self._previous[-1:]])
        x_nominal = [x0]
        for u in u_nominal:
            x_nominal.append(self.model.predict(x_nominal[-1], u, dt))
        x_nominal = np.array(x_nominal)
        A_k, B_k, c_k = self.model.linearize(x_nominal, u_nominal, dt)
        equality = c_k.copy()
        equality[0] += A_k[0] @ x0
        q_state = np.zeros((horizon, n))
        q_state[:, :2] = -2.0 * reference_xy
        l, u = self._l.copy(), self._u.copy()
        l[:n * horizon] = u[:n * horizon] = equality.ravel()
        update = dict(q=np.concatenate([q_state.ravel(), np.zeros(m * horizon)]), l=l, u=u)
        if self._model_matrices is None or not (np.array_equal(A_k, self._model_matrices[0])
                                                and np.array_equal(B_k, self._model_matrices[1])):
            update["Ax"] = self._matrix_values(A_k, B_k)  # a time-varying model: new values, same pattern
            self._model_matrices = (A_k, B_k)
        self._solver.update(**update)
        self._solver.warm_start(x=np.concatenate([x_nominal[1:].ravel(), u_nominal.ravel()]))
        result = self._solver.solve(raise_error=False)
        status = str(result.info.status)
        if result.x is None or not np.all(np.isfinite(result.x)):
            return MpcSolution(np.zeros((horizon, m)), x_nominal, status, float(result.info.solve_time),
                               int(result.info.iter))
        controls = np.clip(result.x[n * horizon:].reshape(horizon, m), -np.asarray(self.config.u_max),
                           np.asarray(self.config.u_max))
        states = np.vstack([x0, result.x[:n * horizon].reshape(horizon, n)])
        self._previous = controls
        return MpcSolution(controls, states, status, float(result.info.solve_time), int(result.info.iter))

    def plan_once(self, x0: np.ndarray, reference_xy: np.ndarray) -> MpcSolution:
        """The open-loop baseline (ch. 5.2): one solve over the whole ``reference_xy`` (N, 2); replay its controls."""
        reference_xy = np.asarray(reference_xy, dtype=float).reshape(-1, 2)
        horizon = self._horizon
        self._setup(len(reference_xy))
        try:
            return self.solve(x0, reference_xy)
        finally:
            self._setup(horizon)
