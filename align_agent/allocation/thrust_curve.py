"""PX4's thrust model ``T / T_max = (1 - k) u + k u^2`` (parameter THR_MDL_FAC).

``u`` is the normalised motor command in [0, 1]; reversible rotors use the
same curve mirrored, ``u`` in [-1, 1].
"""

from __future__ import annotations

import math

import numpy as np


def thrust_to_command(thrust_n: np.ndarray, thrust_max_n: np.ndarray, k: float) -> np.ndarray:
    """Normalised command for each thrust (N); the inverse of :func:`command_to_thrust`."""
    # Python floats: for 6-12 rotors cheaper than five numpy calls (it runs every cycle).
    a = 1.0 - k
    out = []
    for t, m in zip(thrust_n.tolist(), thrust_max_n.tolist()):
        x = abs(t) / m
        if k > 1e-9:
            x = (math.sqrt(a * a + 4.0 * k * x) - a) / (2.0 * k)
        out.append(math.copysign(x if x < 1.0 else 1.0, t))
    return np.array(out)


def command_to_thrust(command: np.ndarray, thrust_max_n: np.ndarray, k: float) -> np.ndarray:
    """Thrust (N) for each normalised command."""
    u = np.abs(command)
    return np.copysign(thrust_max_n * ((1.0 - k) * u + k * u * u), command)
