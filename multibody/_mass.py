"""Split the aircraft's mass and inertia into a fuselage and three pistons.

The parameter set gives the whole aircraft: mass M, principal inertias (I_x, I_y, I_z) about the
CG, and (``m_piston_n``, ``m_piston_m``) the unsprung piston + wheel masses that are part of M.
The multibody model needs the fuselage alone. The split is done in the reference configuration
with every strut fully extended (piston CG = axle at ``z_i0`` below the CG), so that the five
bodies together have exactly the parameter set's mass, CG and inertia tensor there. When the
struts compress the total CG rises by Σ m_p s_p / M (a few mm): a deliberate difference to the
reduced model's massless wheels.

Each piston is given the inertia of a uniform sphere of the tyre radius, 2/5 m_p R², about its
CG: an order-of-magnitude value that only needs to be positive (the prismatic joint locks the
piston's rotation to the fuselage, so the piston inertia merely adds to the aircraft's).

Coordinates are Exudyn body axes (x forward, y left, z up) relative to the aircraft CG.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reduced_model import AircraftParameters

GEARS: tuple[str, ...] = ("n", "ml", "mr")
"""Gear names: nose, left main, right main (the reduced model's names)."""


@dataclass(frozen=True)
class MassSplit:
    """Masses [kg], CG offsets [m] and inertia tensors [kg m²] of the five bodies."""

    fuselage_mass: float
    fuselage_cg: np.ndarray
    """Fuselage CG relative to the aircraft CG (Exudyn body axes)."""
    fuselage_inertia: np.ndarray
    """Fuselage inertia tensor about its own CG (Exudyn body axes)."""
    piston_mass: dict[str, float]
    piston_inertia: dict[str, np.ndarray]
    axle: dict[str, np.ndarray]
    """Axle position at full extension relative to the aircraft CG (Exudyn body axes)."""


def axle_positions(params: AircraftParameters) -> dict[str, np.ndarray]:
    """Axle points at full strut extension, Exudyn body axes relative to the CG [m]."""
    p = params
    return {
        "n": np.array([p.a_n, 0.0, -p.z_n0]),
        "ml": np.array([-p.a_m, 0.5 * p.b_w, -p.z_m0]),  # left = +y in Exudyn axes
        "mr": np.array([-p.a_m, -0.5 * p.b_w, -p.z_m0]),
    }


def tyre_radius(params: AircraftParameters, gear: str) -> float:
    """Unloaded tyre radius of a gear [m]."""
    return params.R_n if gear == "n" else params.R_m


def _steiner(m: float, r: np.ndarray) -> np.ndarray:
    return m * (float(r @ r) * np.eye(3) - np.outer(r, r))


def split_mass(params: AircraftParameters) -> MassSplit:
    """Fuselage and piston mass properties that reproduce the aircraft's in the reference pose.

    Raises
    ------
    ValueError
        If the fuselage inertia left over is not positive definite (pistons too heavy or too far
        out for the given aircraft inertia); the message names the smallest eigenvalue.
    """
    p = params
    axle = axle_positions(p)
    m_p = {"n": p.m_piston_n, "ml": p.m_piston_m, "mr": p.m_piston_m}
    I_p = {g: 0.4 * m_p[g] * tyre_radius(p, g) ** 2 * np.eye(3) for g in GEARS}
    m_f = p.mass - sum(m_p.values())
    r_f = -sum(m_p[g] * axle[g] for g in GEARS) / m_f
    I_total = np.diag([p.Ix, p.Iy, p.Iz])  # principal axes; diag(1,-1,-1) leaves it unchanged
    I_f = I_total - _steiner(m_f, r_f)
    for g in GEARS:
        I_f = I_f - I_p[g] - _steiner(m_p[g], axle[g])
    I_f = 0.5 * (I_f + I_f.T)
    eig = np.linalg.eigvalsh(I_f)
    if eig[0] <= 0.0:
        raise ValueError(
            f"fuselage inertia not positive definite (smallest eigenvalue {eig[0]:.6g} kg m^2): "
            "m_piston_n / m_piston_m too large for Ix, Iy, Iz"
        )
    return MassSplit(m_f, r_f, I_f, m_p, I_p, axle)
