"""The one place where the Exudyn frame meets the reduced model's frame.

Exudyn model (global and body): x forward, y **left**, z **up**; gravity (0, 0, -g); runway z = 0.
Reduced model (model_spec §1): x forward, y **right**, z **down**.

The two are related by the proper rotation by π about x, ``T = diag(1, -1, -1)``, so every vector,
polar or axial, maps component-wise as ``(x, y, z) -> (x, -y, -z)``:

* positions, velocities, forces: ``X, u, F_x`` unchanged, ``Y, v, F_y`` and ``Z, w, F_z`` flip;
* angular velocity and moments: ``p, L`` unchanged, ``q, M`` and ``r, N`` flip;
* rotation matrices: ``C_red = T A_exu T``, hence roll φ is unchanged, pitch θ and heading ψ flip;
* sideslip β = atan2(v, u) flips; the steering angle about the strut axis flips
  (``δ_exu = -θ_l``: a positive θ_l turns the wheel right, i.e. about -z_exu).

``T`` is its own inverse, so the same functions map in both directions.
"""

from __future__ import annotations

import numpy as np

FLIP = np.array([1.0, -1.0, -1.0])
"""Diagonal of T = diag(1, -1, -1): multiplies a 3-vector to change frames (either direction)."""


def flip(v: np.ndarray) -> np.ndarray:
    """Map a 3-vector (or an array of them along the last axis) between the two frames."""
    return np.asarray(v, dtype=float) * FLIP


def rotation_to_exudyn(C: np.ndarray) -> np.ndarray:
    """Reduced-frame rotation matrix (body to ground) -> Exudyn rotation matrix (either way)."""
    return FLIP[:, None] * np.asarray(C, dtype=float) * FLIP[None, :]


def reduced_rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body-to-ground matrix C_gb of the reduced model for 3-2-1 angles (model_spec §1)."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array(
        [
            [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
            [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
            [-st, sf * ct, cf * ct],
        ]
    )


def euler_from_exudyn(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reduced-model 3-2-1 angles (φ, θ, ψ) from Exudyn rotation matrices.

    Parameters
    ----------
    A : ndarray, shape (..., 3, 3)
        Exudyn body-to-global rotation matrices (z up, y left).

    Returns
    -------
    phi, theta, psi : ndarray
        Roll, pitch (nose up positive) and heading (right positive) of the reduced model [rad];
        ψ wraps at ±π (unwrap a time series with ``numpy.unwrap``).
    """
    C = FLIP[:, None] * np.asarray(A, dtype=float) * FLIP[None, :]
    psi = np.arctan2(C[..., 1, 0], C[..., 0, 0])
    theta = -np.arcsin(np.clip(C[..., 2, 0], -1.0, 1.0))
    phi = np.arctan2(C[..., 2, 1], C[..., 2, 2])
    return phi, theta, psi


def steer_to_exudyn(steer_angle: float) -> float:
    """Reduced steering angle θ_l (positive right) -> rotation about the Exudyn strut axis z."""
    return -steer_angle
