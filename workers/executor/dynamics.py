"""Dynamics models the MPC plans with (ch. 5): x[k+1] = A_k x[k] + B_k u[k] + c_k about a nominal trajectory.

State x = (x_O, y_O, theta_O, x_EE, y_EE, phi_EE) (object and hand poses in the robot frame), control
u = (v_x, v_y, v_phi) (the hand's velocities). A model gives its one-step prediction and, for the optimiser, its
linearisation along a nominal trajectory, one (A_k, B_k, c_k) per step: the same at every step for a linear
time-invariant model, per step for a learned time-varying one (ch. 5.3). A model that declares itself ``linear``
(its linearisation does not depend on the nominal trajectory) lets the MPC set its problem up once.
"""

from __future__ import annotations

from typing import ClassVar, Protocol

import numpy as np

STATE_DIM = 6
CONTROL_DIM = 3


class DynamicsModel(Protocol):
    """What the MPC needs of a model."""

    name: ClassVar[str]
    linear: ClassVar[bool]  # its linearisation does not depend on the nominal trajectory (LTI or LTV)

    def predict(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """The next state (6,) from state ``x`` (6,) under control ``u`` (3,) for ``dt`` seconds."""

    def linearize(self, x_nominal: np.ndarray, u_nominal: np.ndarray, dt: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A (H, 6, 6), B (H, 6, 3), c (H, 6)) along the nominal states (H + 1, 6) and controls (H, 3)."""


class NaiveModel:
    """The naive model of eq. (23): rigid contact, the object moves exactly as the hand does.

    x[k+1] = x[k] + [dt I; dt I] u[k]: it knows nothing of forces, contact or friction, and is right only while the
    push is stable (ch. 5.2). It is also the analytic Jacobian the original optimiser used.
    """

    name: ClassVar[str] = "naive"
    linear: ClassVar[bool] = True

    def __init__(self) -> None:
        self._b_of_dt: dict[float, np.ndarray] = {}

    def _b(self, dt: float) -> np.ndarray:
        b = self._b_of_dt.get(dt)
        if b is None:
            b = self._b_of_dt[dt] = np.vstack([dt * np.eye(3), dt * np.eye(3)])  # eq. (23)
            b.setflags(write=False)
        return b

    def predict(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        return np.asarray(x, dtype=float) + np.concatenate([u, u]) * dt  # eq. (23): [dt I; dt I] u

    def linearize(self, x_nominal: np.ndarray, u_nominal: np.ndarray, dt: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        horizon = len(u_nominal)
        return (np.repeat(np.eye(STATE_DIM)[None], horizon, axis=0), np.repeat(self._b(dt)[None], horizon, axis=0),
                np.zeros((horizon, STATE_DIM)))


# Models by name (learned ones register here as they arrive).
DYNAMICS_MODELS: dict[str, type] = {NaiveModel.name: NaiveModel}


def make_model(name: str) -> DynamicsModel:
    """A dynamics model by registered name."""
    try:
        return DYNAMICS_MODELS[name]()
    except KeyError:
        raise ValueError(f"unknown dynamics model {name!r}; known: {', '.join(sorted(DYNAMICS_MODELS))}") from None
