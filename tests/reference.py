"""Reference computations in numpy that more than one test module checks the core against."""

from __future__ import annotations

import numpy as np


def numpy_damped_step(jac: np.ndarray, e: np.ndarray, lam_rel: float) -> np.ndarray:
    """The damped least-squares step of rows e (m,) with Jacobian jac (m, nx), as
    ``lsq.damped_step`` defines it: -Jᵀ (J Jᵀ + λ I)⁻¹ e for m ≤ nx, else -(JᵀJ + λ I)⁻¹ Jᵀ e,
    λ = lam_rel·trace/min(m, nx) (+1e-300)."""
    m, nx = jac.shape
    if m <= nx:
        normal = jac @ jac.T
        return -jac.T @ np.linalg.solve(normal + (lam_rel * np.trace(normal) / m + 1e-300) * np.eye(m), e)
    normal = jac.T @ jac
    return -np.linalg.solve(normal + (lam_rel * np.trace(normal) / nx + 1e-300) * np.eye(nx), jac.T @ e)
