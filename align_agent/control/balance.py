"""Load sharing of the three feet: what they say about the hold, and the torque that
evens them out (``control.foot_balance``; docs/architecture.md, "The hold").

With all three feet down the vehicle cannot turn about the released axes ``x_E``,
``y_E``: whatever torque the rotors, the disturbance and the model errors leave
there, the contact carries, by moving its centre of pressure (CoP) off the
tip-circle centre CC.  The feet measure it.  The surface pushes each foot back
along ``-a`` with its load ``f_j``, so about the CoM the contact's torque from the
CoP offset ``c`` (B, normal to ``a``) is ``F a x c``, ``F = sum f_j``.  Adding
that torque to the command moves the CoP back to CC and leaves every foot ``F/3``:
:class:`FootBalance` is a PI on it with rate damping on the released axes, each
bounded to a share of the three-foot tip-over torque ``F d_r / 2``, so that it can
never itself lift a foot.

Pure: no clock, time enters as ``dt``.
"""

from __future__ import annotations

import math

import numpy as np

MIN_LOAD_N = 1.0  # N: below this sum the feet say nothing about the load's distribution
# The PI with its damping never asks more than this share of the tip-over torque F d_r / 2
# (or control.foot_balance_max, if larger): the PI keeps its own bound for the disturbance
# it learns, the damping the rest up to this, and no foot is lifted.
TOTAL_SHARE_MAX = 0.8


def load_figures(forces_n, r_feet_B, r_cc_B, a_B) -> tuple[float, tuple[float, float, float]]:
    """``(foot_min_share, c_B)``: the least-loaded foot over ``F/3`` and the CoP's offset
    from the tip-circle centre (m, B, the part normal to ``a_B``).  ``(NaN, zeros)`` while
    the feet carry less than :data:`MIN_LOAD_N` together.  Python floats: it runs every
    cycle, and three-vectors are too small for numpy to pay off."""
    f1, f2, f3 = (float(x) for x in forces_n)
    total = f1 + f2 + f3
    if total < MIN_LOAD_N:
        return math.nan, (0.0, 0.0, 0.0)
    share = min(f1, f2, f3) * 3.0 / total
    (x1, y1, z1), (x2, y2, z2), (x3, y3, z3) = r_feet_B  # the core passes tuples of floats
    cx, cy, cz = r_cc_B
    ax, ay, az = a_B
    k = 1.0 / total
    ox = (f1 * x1 + f2 * x2 + f3 * x3) * k - cx
    oy = (f1 * y1 + f2 * y2 + f3 * y3) * k - cy
    oz = (f1 * z1 + f2 * z2 + f3 * z3) * k - cz
    along = ox * ax + oy * ay + oz * az
    return share, (ox - along * ax, oy - along * ay, oz - along * az)


class FootBalance:
    """PI on the contact torque ``F a x c`` about the released axes (N m, B).

    ``kp`` (N m per N m), ``ti`` (s) and ``kd`` (N m s/rad):
    ``tau = kp e + (1/ti) int e dt - kd w_perp`` with ``e = F a x c`` and ``w_perp`` the
    body rate across ``a``; the PI's norm and its integral are bounded to
    ``share_max F d_r / 2`` (no wind-up against the bound), the output's with the damping
    to :data:`TOTAL_SHARE_MAX` of ``F d_r / 2``.  :meth:`update` with
    ``active`` false holds the integral (a foot that dipped does not cost the
    learned disturbance) and returns zeros; :meth:`reset` forgets it (a new push).
    """

    def __init__(self, a_B: np.ndarray, d_r: float, share_max: float, kp: float, ti: float, kd: float = 0.0):
        self.a_B = np.asarray(a_B, dtype=float)
        self.half_d_r = 0.5 * float(d_r)
        self.share_max = float(share_max)
        self.kp = float(kp)
        self.ti = float(ti)
        self.kd = float(kd)  # N m s/rad, rate damping on the released axes while the balance acts
        self.integral = np.zeros(3)  # N m
        self.torque = np.zeros(3)  # N m, the last output (before the caller's fade)

    def reset(self) -> None:
        self.integral[:] = 0.0
        self.torque[:] = 0.0

    def damping(self, w_B: np.ndarray) -> np.ndarray:
        """``-kd`` times the body rate across ``a`` (N m, B): with three feet down the
        released axes can only rock on the feet's compliance, a mode the contact damps
        little, so the balance brings rate damping (no stiffness) with it."""
        w_perp = w_B - float(w_B @ self.a_B) * self.a_B
        return -self.kd * w_perp

    def update(self, total_n: float, c_B, dt: float, active: bool, w_B=None) -> np.ndarray:
        """The balancing torque (N m, B) for feet carrying ``total_n`` with CoP offset ``c_B``
        (m), damped by the body rate ``w_B`` (rad/s, B; None: no damping)."""
        if not active or not total_n >= MIN_LOAD_N:
            self.torque[:] = 0.0
            return self.torque
        e = total_n * np.cross(self.a_B, np.asarray(c_B, dtype=float))
        bound = self.share_max * total_n * self.half_d_r
        if dt > 0.0:
            self.integral = _bounded(self.integral + e * (dt / self.ti), bound)
        tau = _bounded(self.kp * e + self.integral, bound)
        if w_B is not None:
            total = max(self.share_max, TOTAL_SHARE_MAX) * total_n * self.half_d_r
            tau = _bounded(tau + self.damping(np.asarray(w_B, dtype=float)), total)
        self.torque = tau
        return self.torque


def _bounded(v: np.ndarray, bound: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v * (bound / n) if n > bound else v


class HoldQuality:
    """One push's hold, from its first ALIGNED to the start of its exit, one sample a cycle.

    Fixed histograms keep it O(1) in time and memory however long the hold:
    ``foot_min_share`` in bins of :data:`SHARE_BIN` up to 3, ``cop_mm`` in bins of
    :data:`COP_BIN_MM` up to :data:`COP_MAX_MM` (the last bin takes the rest).
    """

    SHARE_BIN = 0.01
    COP_BIN_MM = 0.5
    COP_MAX_MM = 200.0

    def __init__(self):
        self._share = np.zeros(int(round(3.0 / self.SHARE_BIN)) + 1, dtype=np.int64)
        self._cop = np.zeros(int(round(self.COP_MAX_MM / self.COP_BIN_MM)) + 1, dtype=np.int64)
        self.reset()

    def reset(self) -> None:
        self._share[:] = 0
        self._cop[:] = 0
        self.t_window = 0.0  # s since the first ALIGNED
        self.t_aligned = 0.0  # s of it ALIGNED
        self._e2 = [0.0, 0.0, 0.0]  # sum of (S_j / S_ref - 1)^2
        self._n_delta = 0

    def add(self, dt: float, aligned: bool, forces_n, share: float, cop_mm: float) -> None:
        """One cycle of ``dt`` s in the window; ``aligned``: the daemon said ALIGNED."""
        self.t_window += dt
        if aligned:
            self.t_aligned += dt
        if share == share:  # NaN: the feet carry too little to say
            self._share[min(len(self._share) - 1, int(share / self.SHARE_BIN))] += 1
            if cop_mm == cop_mm:
                self._cop[min(len(self._cop) - 1, int(cop_mm / self.COP_BIN_MM))] += 1
            s_ref = sum(float(f) for f in forces_n) / 3.0
            for j in range(3):
                e = float(forces_n[j]) / s_ref - 1.0
                self._e2[j] += e * e
            self._n_delta += 1

    def figures(self) -> dict:
        """``aligned_share``, ``foot_min_share_p5``, ``cop_mm_p95``, ``delta_mean`` (None: no window)."""
        n = self._n_delta
        return {
            "aligned_share": self.t_aligned / self.t_window if self.t_window > 0.0 else None,
            "foot_min_share_p5": _quantile(self._share, 0.05, self.SHARE_BIN) if n else None,
            "cop_mm_p95": _quantile(self._cop, 0.95, self.COP_BIN_MM) if self._cop.any() else None,
            # The paper's delta over the whole hold window.
            "delta_mean": float(np.mean([math.sqrt(e / n) for e in self._e2])) if n else None,
        }


def _quantile(hist: np.ndarray, q: float, width: float) -> float:
    """The ``q`` quantile of a histogram, to the middle of its bin."""
    c = np.cumsum(hist)
    k = int(np.searchsorted(c, q * c[-1], side="left"))
    return (k + 0.5) * width
