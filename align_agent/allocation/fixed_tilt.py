"""Allocation for fixed-tilt multirotors (n >= 6 rotors, DESIGN §4)."""

from __future__ import annotations

import numpy as np

from ..geometry import clip
from ..vehicle import VehicleModel, effectiveness
from .base import AllocationResult
from .bvls import bvls
from .priority import weighted_basis
from .thrust_curve import thrust_to_command

_UP_DEFAULT = np.array([0.0, 0.0, -1.0])


class FixedTiltAllocator:
    """Exact allocation when feasible; prioritised bounded least squares when not.

    Feasible requests are solved with the pseudo-inverse (the unique solution
    for n = 6, the minimum-norm one beyond) in a single matrix product.  If
    that leaves the thrust box, a bounded least-squares problem on the
    priority-weighted wrench error is solved, warm-started from the previous
    saturated solution.
    """

    n_servos = 0

    def __init__(self, model: VehicleModel):
        rs = model.rotors
        self.A = effectiveness(rs.r_B, rs.u_B, rs.spin, rs.c)
        self.A_pinv = np.linalg.pinv(self.A)
        self.lo = np.array(rs.t_min)
        self.hi = np.array(rs.t_max)
        self.k = model.thrust_curve_k
        self.R_B_E = np.array(model.ee.R_B_E)
        self.n_motors = rs.n
        self.attitude_first = False  # set per cycle from the Command (priority.weighted_basis)
        self._tol = 1e-9 * float(self.hi.max())
        self._warm: np.ndarray | None = None
        # The box as Python floats, tolerance included: the feasibility test of every
        # cycle is then a few float comparisons, not two numpy reductions.
        self._box = list(zip((self.lo - self._tol).tolist(), (self.hi + self._tol).tolist()))

    def wrench(self, thrust_n: np.ndarray, tilt_rad: np.ndarray | None = None) -> np.ndarray:
        return self.A @ thrust_n

    def allocate(self, w_B: np.ndarray, up_B: np.ndarray | None = None) -> AllocationResult:
        T = self.A_pinv @ w_B
        lo, hi = self.lo, self.hi
        if all(a <= t <= b for t, (a, b) in zip(T.tolist(), self._box)):
            clip(T, lo, hi, out=T)
            self._warm = None
            achieved = self.A @ T
            saturated = False
        else:
            WQ = weighted_basis(self.R_B_E, _UP_DEFAULT if up_B is None else up_B, self.attitude_first)
            x0 = self._warm if self._warm is not None else T
            T = bvls(WQ @ self.A, WQ @ w_B, lo, hi, x0=x0)
            self._warm = T
            achieved = self.A @ T
            # A redundant vehicle can still meet the request exactly here (|e| <= 1e-6 max(1, |w|)).
            e = achieved - w_B
            saturated = float(e @ e) > 1e-12 * max(1.0, float(w_B @ w_B))
        return AllocationResult(
            thrust_n=T,
            command=thrust_to_command(T, hi, self.k),
            tilt_rad=None,
            servo=None,
            achieved_wrench=achieved,
            saturated=saturated,
        )
