"""Rigid-body terms of ``M dv + C v + g = w_a + w_e`` (paper eq. em), body frame.

``v = [v_B; w_B]`` (m/s, rad/s).  With B's origin at the CoM:
``C v = [m w x v_B; w x J w]`` and ``g = [-m R_W_B^T g_W; 0]`` with
``g_W = [0, 0, +9.80665]`` m/s^2 (NED).

These run twice per control cycle (observer and law share one evaluation
through :func:`bias_wrench`), so they work on Python floats: for 3-vectors
that is several times cheaper than numpy calls.
"""

from __future__ import annotations

import numpy as np

from ..geometry import GRAVITY_M_S2


def bias_wrench(mass: float, J: np.ndarray, v_B: np.ndarray, w_B: np.ndarray, R_W_B: np.ndarray) -> np.ndarray:
    """``C v + g`` (6,), N and N m: what the actuators must add to hold ``dv = 0``."""
    vx, vy, vz = v_B.tolist()
    wx, wy, wz = w_B.tolist()
    jx, jy, jz = (J @ w_B).tolist()
    mg = mass * GRAVITY_M_S2
    r = R_W_B[2].tolist()  # R^T [0,0,g] = g * third row of R
    return np.array(
        (
            mass * (wy * vz - wz * vy) - mg * r[0],
            mass * (wz * vx - wx * vz) - mg * r[1],
            mass * (wx * vy - wy * vx) - mg * r[2],
            wy * jz - wz * jy,
            wz * jx - wx * jz,
            wx * jy - wy * jx,
        )
    )


def coriolis(mass: float, J: np.ndarray, v_B: np.ndarray, w_B: np.ndarray) -> np.ndarray:
    """``C v`` (6,), N and N m."""
    return bias_wrench(mass, J, v_B, w_B, np.zeros((3, 3)))


def gravity(mass: float, R_W_B: np.ndarray) -> np.ndarray:
    """``g`` (6,): the gravity term as it stands on the left of eq. em, N."""
    out = np.zeros(6)
    out[:3] = -mass * GRAVITY_M_S2 * R_W_B[2, :]
    return out
