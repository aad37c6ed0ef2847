"""The reference path: the model's state along a planned motion, and the reference model
that turns a jump of the reference into a trajectory."""

from __future__ import annotations

import control as ct
import numpy as np

from feeddrive.design.plant import DesignPlant
from feeddrive.exceptions import ParameterError

__all__ = ["reference_model", "reference_states"]


def reference_states(plant: DesignPlant) -> tuple[np.ndarray, np.ndarray]:
    """N_x (the rest state at x_p = 1 m) and M_x (the extra state per m/s of a steady ramp)."""
    A, B, C = plant.ss.A, plant.ss.B, plant.ss.C
    n = A.shape[0]
    eye = np.eye(n)
    lhs = np.block([[A - eye, B], [C, np.zeros((1, 1))]])
    sol = np.linalg.lstsq(lhs, np.concatenate([np.zeros(n), [1.0]]), rcond=None)[0]
    Nx = sol[:n]
    rhs = np.concatenate([Nx * plant.dt - B[:, 0] / plant.velocity_gain, [0.0]])
    Mx, *_ = np.linalg.lstsq(np.vstack([A - eye, C]), rhs, rcond=None)
    residual = np.linalg.norm(np.vstack([A - eye, C]) @ Mx - rhs) / max(np.linalg.norm(rhs), 1e-300)
    if residual > 1e-6:
        raise ParameterError(f"no steady ramp state for this model (residual {residual:.2g})")
    return Nx, Mx


def reference_model(w: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A critically damped second-order filter at ``w`` [rad/s], zero-order-hold discretized:
    state (position, velocity), input the position to reach."""
    model = ct.ss([[0.0, 1.0], [-(w**2), -2.0 * w]], [[0.0], [w**2]], np.eye(2), 0.0)
    d = ct.c2d(model, dt, "zoh")
    return np.asarray(d.A), np.asarray(d.B)
