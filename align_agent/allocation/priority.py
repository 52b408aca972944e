"""Wrench-space priorities for saturated allocation (DESIGN §4).

Highest first: (1) force along the EE axis and the force that supports
gravity, (2) torques about the passive axes x_E, y_E, (3) the remaining
lateral force, (4) torque about z_E (yaw).  They are realised as weights
on the wrench error expressed in a basis built from the EE frame and the
gravity direction; each level weighs ``LEVEL_RATIO`` times the next, so a
lower level yields first (weighted least squares in the manner of
Haerkegaard's WLS allocation).
"""

from __future__ import annotations

import math

import numpy as np

LEVEL_RATIO = 30.0
WEIGHTS = (LEVEL_RATIO**3, LEVEL_RATIO**2, LEVEL_RATIO, 1.0)
# Gravity support gets full level-1 weight once the lateral part of "up"
# (w.r.t. the EE axis) exceeds this; below it the weight fades to level 3,
# so the basis has no discontinuity when up is parallel to the axis.
_GRAVITY_BLEND_SIN = math.sin(math.radians(10.0))


def weighted_basis(R_B_E: np.ndarray, up_B: np.ndarray) -> np.ndarray:
    """6x6 matrix ``W Q``: rows are priority-weighted wrench directions in B."""
    w1, w2, w3, w4 = WEIGHTS
    x_E, y_E, a = R_B_E[:, 0], R_B_E[:, 1], R_B_E[:, 2]
    up_perp = up_B - float(up_B @ a) * a
    s = float(np.linalg.norm(up_perp))
    if s > 1e-9:
        e2 = up_perp / s
        e3 = np.cross(a, e2)
    else:
        e2, e3 = x_E, y_E
    sigma = min(1.0, s / _GRAVITY_BLEND_SIN)
    WQ = np.zeros((6, 6))
    WQ[0, :3] = w1 * a
    WQ[1, :3] = (w3 + (w1 - w3) * sigma) * e2
    WQ[2, :3] = w3 * e3
    WQ[3, 3:] = w2 * x_E
    WQ[4, 3:] = w2 * y_E
    WQ[5, 3:] = w4 * a
    return WQ
