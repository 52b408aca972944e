"""The allocator contract shared by every implementation.

An allocator maps a desired body wrench ``w_B = [fx, fy, fz, tx, ty, tz]``
(N, N m, about the CoM, FRD) to actuator set-points within their limits.
When the wrench is not reachable it gives components up by priority
(DESIGN §4), never by clipping alone, and says so in ``saturated``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass
class AllocationResult:
    """What an allocator produced for one wrench request.

    Attributes
    ----------
    thrust_n : (n,) rotor thrusts, N, within each rotor's ``[thrust_min, thrust_max]``.
    command : (n,) normalised motor commands: [0, 1], or [-1, 1] for reversible rotors.
    tilt_rad : (n,) arm tilt angles, rad, or ``None`` for fixed-tilt vehicles.
    servo : (n,) normalised tilt-servo commands in [-1, 1], or ``None``.
    achieved_wrench : (6,) wrench the set-points produce, N and N m.
    saturated : True when the request could not be met exactly.
    """

    thrust_n: np.ndarray
    command: np.ndarray
    tilt_rad: np.ndarray | None
    servo: np.ndarray | None
    achieved_wrench: np.ndarray
    saturated: bool


@runtime_checkable
class Allocator(Protocol):
    """Contract: every allocator has these members (see tests/allocation/test_contract.py)."""

    n_motors: int
    n_servos: int
    attitude_first: bool  # when saturated, roll/pitch torques before the axial force

    def allocate(self, w_B: np.ndarray, up_B: np.ndarray | None = None) -> AllocationResult:
        """Set-points for ``w_B``; ``up_B`` is the unit vector against gravity in B
        (default ``[0, 0, -1]``), which sets the gravity-support priority."""
        ...

    def wrench(self, thrust_n: np.ndarray, tilt_rad: np.ndarray | None = None) -> np.ndarray:
        """Forward map: the body wrench produced by given thrusts (and tilts)."""
        ...
