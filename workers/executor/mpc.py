"""Model-predictive pushing (ch. 5.1, eqs. 21-23) as a quadratic program solved by OSQP, warm-started every tick.

Over a horizon of H steps of ``dt`` the controller chooses u[0..H-1] minimising

    sum_k ||x_O,y_O[k] - X^D[k]||^2 + r ||u[k]||^2      (eq. 21, with a small control penalty r)

subject to x[k+1] = A_k x[k] + B_k u[k] + c_k (the model's linearisation, eq. 22) and |u[k]| <= u_max elementwise.
Only the object's planar position is specified, as in the thesis (its orientation is free). The first control is
applied and the problem is solved again at the next tick from the newly observed state; the previous solution,
shifted by one step, is the warm start (the thesis's initialisation, ch. 5.5.1).

The dynamics are eliminated (the condensed form): the states are an affine function of the controls, so the QP
is in the 3H controls alone, with box constraints only. Its Hessian depends on the model's matrices, not on the
state or the reference: for a linear model (naive, or learned linear time-varying: `DynamicsModel.linear`) the
problem is set up once and each tick changes only the linear term; a nonlinear model is linearised along the
shifted previous solution every tick and OSQP gets the new Hessian values (a new setup only if its sparsity
pattern grows).

The thesis solved the same problem with SLSQP (scipy's fmin_slsqp, 10 iterations); `bench` compares the two.
`plan_once` is the ch. 5.2 open-loop baseline: one QP over the whole reference, replayed without feedback.
References need not be straight: `reference_along` follows any polyline.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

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


@dataclass(frozen=True)
class _Condensed:
    """The horizon's states as an affine function of its controls, X = Phi x0 + Gamma U + C (X and U stacked
    step-major), and the QP in U alone: cost ||G U + F x0 + C_xy - R||^2 + r ||U||^2, G, F and C_xy the object
    position rows of Gamma, Phi and C."""

    phi: np.ndarray  # (6H, 6)
    gamma: np.ndarray  # (6H, 3H)
    offset: np.ndarray  # (6H,)
    hessian: np.ndarray  # P = 2 (G^T G + r I), (3H, 3H)
    gradient_of_error: np.ndarray  # 2 G^T, (3H, 2H): q = 2 G^T (F x0 + C_xy - R)
    position_phi: np.ndarray  # F, (2H, 6)
    position_offset: np.ndarray  # C_xy, (2H,)

    @classmethod
    def of(cls, A: np.ndarray, B: np.ndarray, c: np.ndarray, control_weight: float) -> "_Condensed":
        """From the model's (A (H, 6, 6), B (H, 6, 3), c (H, 6)): x[k+1] = A_k x[k] + B_k u[k] + c_k unrolled."""
        horizon, n, m = len(A), STATE_DIM, CONTROL_DIM
        phi, gamma, offset = np.zeros((horizon, n, n)), np.zeros((horizon, n, m * horizon)), np.zeros((horizon, n))
        phi_k, gamma_k, offset_k = np.eye(n), np.zeros((n, m * horizon)), np.zeros(n)
        for k in range(horizon):
            phi_k, gamma_k, offset_k = A[k] @ phi_k, A[k] @ gamma_k, A[k] @ offset_k + c[k]
            gamma_k[:, m * k:m * (k + 1)] += B[k]
            phi[k], gamma[k], offset[k] = phi_k, gamma_k, offset_k
        G = gamma[:, :2].reshape(2 * horizon, m * horizon)
        hessian = 2.0 * (G.T @ G + control_weight * np.eye(m * horizon))
        return cls(phi.reshape(-1, n), gamma.reshape(-1, m * horizon), offset.ravel(), hessian, 2.0 * G.T,
                   phi[:, :2].reshape(-1, n), offset[:, :2].ravel())

    def q(self, x0: np.ndarray, reference_xy: np.ndarray) -> np.ndarray:
        return self.gradient_of_error @ (self.position_phi @ x0 + self.position_offset - reference_xy.ravel())

    def states(self, x0: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """x[0..H] (H + 1, 6) under ``controls`` (H, 3)."""
        return np.vstack([x0, (self.phi @ x0 + self.gamma @ controls.ravel() + self.offset).reshape(-1, STATE_DIM)])


class ModelPredictiveController:
    """The MPC of the module docstring, for one dynamics model."""

    def __init__(self, model: DynamicsModel | None = None, config: MpcConfig = MpcConfig()) -> None:
        self.model = model or NaiveModel()
        self.config = config
        horizon = config.horizon
        self._previous: np.ndarray | None = None
        self._condensed: _Condensed | None = None  # kept for a linear model: the same every tick
        self._solver: osqp.OSQP | None = None
        self._hessian_pattern: tuple[np.ndarray, np.ndarray] | None = None
        self._hessian_mask: np.ndarray | None = None
        self._hessian: np.ndarray | None = None
        self._u_max = np.asarray(config.u_max, dtype=float)
        if self.model.linear:  # set up now, so the first tick is as quick as the others
            self._linearised(np.zeros(STATE_DIM), np.zeros((horizon, CONTROL_DIM)))

    def _linearised(self, x0: np.ndarray, u_nominal: np.ndarray) -> _Condensed:
        """The condensed problem along the model's rollout of ``u_nominal`` from ``x0``, loaded into OSQP; kept for
        a linear model, whose linearisation is the same along any nominal trajectory."""
        dt = self.config.dt_s
        x_nominal = [x0]
        for u in u_nominal:
            x_nominal.append(self.model.predict(x_nominal[-1], u, dt))
        condensed = _Condensed.of(*self.model.linearize(np.array(x_nominal), u_nominal, dt),
                                  self.config.control_weight)
        self._load(condensed.hessian)
        if self.model.linear:
            self._condensed = condensed
        return condensed

    def _load(self, hessian: np.ndarray) -> None:
        """Gives OSQP this tick's Hessian: new values in the same sparsity pattern, or (the first time, or a
        pattern that grew) a new setup."""
        if self._hessian is not None and np.array_equal(hessian, self._hessian):
            return
        nonzero = np.abs(hessian) > 0.0
        if self._solver is not None and not np.any(nonzero & ~self._hessian_mask):
            self._solver.update(Px=hessian[self._hessian_pattern])
        else:
            size = len(hessian)
            self._hessian_mask = nonzero | np.eye(size, dtype=bool)
            upper = sparse.triu(sparse.csc_matrix(self._hessian_mask.astype(float)), format="csc")
            upper.sort_indices()
            columns = np.repeat(np.arange(size), np.diff(upper.indptr))
            self._hessian_pattern = (upper.indices, columns)  # OSQP's (CSC) order of the upper triangle
            P = sparse.csc_matrix((hessian[self._hessian_pattern], upper.indices, upper.indptr), shape=upper.shape)
            u_max = np.tile(self._u_max, self.config.horizon)
            self._solver = osqp.OSQP()
            self._solver.setup(P, np.zeros(size), sparse.identity(size, format="csc"), -u_max, u_max,
                               eps_abs=self.config.eps, eps_rel=self.config.eps, warm_starting=True,
                               polishing=False, verbose=False)
        self._hessian = hessian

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
        horizon, n, m = self.config.horizon, STATE_DIM, CONTROL_DIM
        if x0.shape != (n,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"an MPC state is 6 finite numbers, got {x0!r}")
        if reference_xy.shape != (horizon, 2) or not np.all(np.isfinite(reference_xy)):
            raise ValueError(f"an MPC reference is ({horizon}, 2) finite positions, got shape {reference_xy.shape}")
        if self._previous is None:
            u_nominal = np.zeros((horizon, m))
        else:
            u_nominal = np.vstack([self._previous[1:], self._previous[-1:]])
        condensed = self._condensed or self._linearised(x0, u_nominal)
        self._solver.update(q=condensed.q(x0, reference_xy))
        self._solver.warm_start(x=u_nominal.ravel())
        result = self._solver.solve(raise_error=False)
        status = str(result.info.status)
        if result.x is None or not np.all(np.isfinite(result.x)):
            return MpcSolution(np.zeros((horizon, m)), condensed.states(x0, u_nominal), status,
                               float(result.info.solve_time), int(result.info.iter))
        controls = np.clip(result.x.reshape(horizon, m), -self._u_max, self._u_max)
        self._previous = controls
        return MpcSolution(controls, condensed.states(x0, controls), status, float(result.info.solve_time),
                           int(result.info.iter))

    def plan_once(self, x0: np.ndarray, reference_xy: np.ndarray) -> MpcSolution:
        """The open-loop baseline (ch. 5.2): one solve over the whole ``reference_xy`` (N, 2); replay its controls."""
        reference_xy = np.asarray(reference_xy, dtype=float).reshape(-1, 2)
        whole = ModelPredictiveController(self.model, replace(self.config, horizon=len(reference_xy)))
        return whole.solve(x0, reference_xy)
