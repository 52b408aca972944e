"""PX4's thrust model ``T / T_max = (1 - k) u + k u^2`` (parameter THR_MDL_FAC).

``u`` is the normalised motor command in [0, 1]; reversible rotors use the
same curve mirrored, ``u`` in [-1, 1].
"""

from __future__ import annotations

import numpy as np


def thrust_to_command(thrust_n: np.ndarray, thrust_max_n: np.ndarray, k: float) -> np.ndarray:
    """Normalised command for each thrust (N); the inverse of :func:`command_to_thrust`."""
    t = np.abs(thrust_n) / thrust_max_n
    if k > 1e-9:
        a = 1.0 - k
        t = (np.sqrt(a * a + 4.0 * k * t) - a) / (2.0 * k)
    np.minimum(t, 1.0, out=t)
    return np.copysign(t, thrust_n, out=t)


def command_to_thrust(command: np.ndarray, thrust_max_n: np.ndarray, k: float) -> np.ndarray:
    """Thrust (N) for each normalised command."""
    u = np.abs(command)
    return np.copysign(thrust_max_n * ((1.0 - k) * u + k * u * u), command)
