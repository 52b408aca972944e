"""Wrench-space priorities for saturated allocation (DESIGN §4).

Highest first: (1) force along the EE axis (which, for a level top-mounted
EE, is the force that supports gravity), (2) torques about the passive axes
x_E, y_E together with the part of gravity support across the EE axis,
(3) the remaining lateral force, (4) torque about z_E (yaw).  DESIGN §4 puts
all of gravity support in (1); with the cross-axis part there, a vehicle
tilted 15-20 deg after an abort spent its rotors on holding its weight
sideways, could not turn back, and capsized (SITL, paper-fref10 seed 5):
attitude is what gives the weight support back.  They are realised as weights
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
# Gravity support across the EE axis gets full level-2 weight once the lateral
# part of "up" (w.r.t. the EE axis) exceeds this; below it the weight fades to
# level 3, so the basis has no discontinuity when up is parallel to the axis.
_GRAVITY_BLEND_SIN = math.sin(math.radians(10.0))


def weighted_basis(R_B_E: np.ndarray, up_B: np.ndarray, attitude_first: bool = False) -> np.ndarray:
    """6x6 matrix ``W Q``: rows are priority-weighted wrench directions in B.

    ``attitude_first``: the torques about x_E, y_E take level 1 and the force
    along the EE axis level 2 (an exit tilted beyond what the rotors can hold:
    turning back level is what gives the weight support back; sinking a little
    meanwhile is the lesser risk). Runs on saturated control cycles, so it works
    on Python floats.
    """
    w1, w2, w3, w4 = WEIGHTS
    wa, wt = (w2, w1) if attitude_first else (w1, w2)  # axial force, passive-axis torques
    (xx, yx, ax), (xy, yy, ay), (xz, yz, az) = R_B_E.tolist()
    ux, uy, uz = up_B.tolist()
    d = ux * ax + uy * ay + uz * az
    px, py, pz = ux - d * ax, uy - d * ay, uz - d * az
    s = math.sqrt(px * px + py * py + pz * pz)
    if s > 1e-9:
        e2 = (px / s, py / s, pz / s)
        e3 = (ay * e2[2] - az * e2[1], az * e2[0] - ax * e2[2], ax * e2[1] - ay * e2[0])
    else:
        e2, e3 = (xx, xy, xz), (yx, yy, yz)
    k2 = w3 + (w2 - w3) * min(1.0, s / _GRAVITY_BLEND_SIN)
    z = 0.0
    return np.array(
        (
            (wa * ax, wa * ay, wa * az, z, z, z),
            (k2 * e2[0], k2 * e2[1], k2 * e2[2], z, z, z),
            (w3 * e3[0], w3 * e3[1], w3 * e3[2], z, z, z),
            (z, z, z, wt * xx, wt * xy, wt * xz),
            (z, z, z, wt * yx, wt * yy, wt * yz),
            (z, z, z, w4 * ax, w4 * ay, w4 * az),
        )
    )
