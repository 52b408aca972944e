"""Rotor-layout generators that expand to the canonical explicit rotor list.

A layout is a convenience: ``vehicle.rotor_layout`` in the config is expanded
here into the same entries a user would write under ``vehicle.rotors``, and
``align-agent check --json`` prints the expansion so it can be pasted back.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import axis_angle_to_rot

if TYPE_CHECKING:
    from .model import RotorLayout

LAYOUTS = ("hex_alternating", "tiltable_arms")


def expand_layout(lay: RotorLayout) -> list[dict]:
    """Rotor dicts (``position``, ``axis``, ``spin``, ...) for ``vehicle.rotor_layout``.

    ``hex_alternating``: ``count`` arms (even, >= 6) in the B x-y plane, arm i
    at azimuth ``first_arm_deg + i * 360/count``, thrust axis = body up
    (``-z_B``) tilted about the arm by ``+tilt_deg`` on even arms and
    ``-tilt_deg`` on odd ones; spins alternate starting with ``spin_first``.
    ``tiltable_arms``: same arms, untilted, each thrust axis rotatable about
    its arm (``tilt_axis`` = arm direction) within ``tilt_range_deg``.
    """
    kind, count, arm, height = lay.type, lay.count, lay.arm_length, lay.height
    first = math.radians(lay.first_arm_deg)
    spin_first = lay.spin_first
    common = {"torque_ratio": lay.torque_ratio, "thrust_min": lay.thrust_min, "thrust_max": lay.thrust_max}
    if kind == "hex_alternating":
        tilt = math.radians(lay.tilt_deg)
    else:
        tilt_range = lay.tilt_range_deg
    rotors = []
    up_B = np.array([0.0, 0.0, -1.0])
    for i in range(count):
        psi = first + 2.0 * math.pi * i / count
        e_r = np.array([math.cos(psi), math.sin(psi), 0.0])
        entry = {"position": [_r(arm * e_r[0]), _r(arm * e_r[1]), height]}
        if kind == "hex_alternating":
            sign = 1.0 if i % 2 == 0 else -1.0
            entry["axis"] = [_r(c) for c in axis_angle_to_rot(e_r, sign * tilt) @ up_B]
        else:
            entry["axis"] = [0.0, 0.0, -1.0]
            entry["tilt_axis"] = [_r(e_r[0]), _r(e_r[1]), 0.0]
            entry["tilt_range_deg"] = tilt_range
        entry["spin"] = spin_first * (1 if i % 2 == 0 else -1)
        entry.update(common)
        rotors.append(entry)
    return rotors


def _r(x: float) -> float:
    # Round so the expansion prints cleanly; 1e-12 is far below any tolerance.
    return round(float(x), 12) + 0.0
