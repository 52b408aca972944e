"""The push envelope: how hard the vehicle can push along its EE axis and keep
authority for attitude, position and the contact moments.

A push of ``f`` N along the EE axis at attitude ``R_W_B`` asks the rotors for
the steady wrench ``w = g(R_W_B) + f [a_B; 0]`` (gravity support plus the
push, about the CoM, as the hybrid law adds them).  Its *headroom* is the
smallest share of any rotor's thrust range left free on either side:
``min_i min(T_i - T_min,i, T_max,i - T_i) / (T_max,i - T_min,i)``.  A push is
inside the envelope when the headroom is at least ``limits.control_margin``.

Every function here is pure and uses its own allocator, so that the control
loop's warm start is never disturbed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config.model import Config
from ..geometry import GRAVITY_M_S2
from ..vehicle import VehicleModel, build
from . import make_allocator

_BISECT_STEPS = 40  # the force interval halved this often (21 N / 2^40: far below a newton's use)


@dataclass(frozen=True)
class Headroom:
    """The busiest rotor of one steady wrench: its free share of range and its index.

    ``share`` is negative when the allocator cannot meet the wrench at all.
    """

    share: float
    rotor: int


def steady_push_wrench(model: VehicleModel, R_W_B: np.ndarray, force_n: float) -> np.ndarray:
    """``g + f a_B`` (6,), N and N m: gravity support at ``R_W_B`` plus ``force_n`` N along a."""
    w = np.zeros(6)
    w[:3] = -model.mass * GRAVITY_M_S2 * np.asarray(R_W_B, dtype=float)[2] + float(force_n) * np.asarray(model.ee.a_B)
    return w


class PushEnvelope:
    """Headroom and the largest push for one vehicle and ``margin`` (share of range, 0..0.5)."""

    def __init__(self, model: VehicleModel, margin: float):
        self.model = model
        self.margin = float(margin)
        self._alloc = make_allocator(model)
        self._lo = np.asarray(model.rotors.t_min, dtype=float)
        self._hi = np.asarray(model.rotors.t_max, dtype=float)

    def headroom(self, R_W_B: np.ndarray, force_n: float) -> Headroom:
        """The busiest rotor for a steady push of ``force_n`` N at ``R_W_B``."""
        w = steady_push_wrench(self.model, R_W_B, force_n)
        res = self._alloc.allocate(w, -np.asarray(R_W_B)[2, :])
        lo, hi, T = self._lo, self._hi, res.thrust_n
        free = np.minimum(T - lo, hi - T) / (hi - lo)
        i = int(np.argmin(free))
        share = float(free[i])
        if res.saturated:
            share = min(share, 0.0) - 1e-3  # out of reach: below any margin
        return Headroom(share, i)

    def accepts(self, R_W_B: np.ndarray, force_n: float) -> bool:
        return self.headroom(R_W_B, force_n).share >= self.margin

    def max_force(self, R_W_B: np.ndarray, upper_n: float) -> float:
        """The largest push in ``[0, upper_n]`` N that keeps the margin at ``R_W_B`` (0 when
        even hover does not), by bisection.  With fixed-tilt rotors the accepted forces form
        one interval from 0: each rotor's thrust is affine in the force, so its free share is
        concave and so is their minimum."""
        if not self.accepts(R_W_B, 0.0):
            return 0.0
        if self.accepts(R_W_B, upper_n):
            return float(upper_n)
        lo, hi = 0.0, float(upper_n)
        for _ in range(_BISECT_STEPS):
            mid = 0.5 * (lo + hi)
            if self.accepts(R_W_B, mid):
                lo = mid
            else:
                hi = mid
        return lo


def config_envelope(cfg: Config, model: VehicleModel | None = None) -> dict:
    """``check``/``design`` figures: the largest steady push (N) at level attitude that leaves
    ``limits.control_margin`` of every rotor's range free, and whether the default push
    (``force.target``) fits inside it.

    ``limits.max_force`` is not held to the envelope: it is the over-force abort on the
    force estimate, which must sit above the largest push by the transients' tolerance;
    a PUSH beyond the envelope is denied at the attitude the vehicle has, whatever
    ``max_force`` allows.
    """
    lim = cfg.limits
    env = PushEnvelope(model or build(cfg), lim.control_margin)
    best = env.max_force(np.eye(3), 4.0 * max(lim.max_force, cfg.force.target))
    return {
        "push_envelope_n": best,
        "control_margin": lim.control_margin,
        "envelope_ok": bool(cfg.force.target <= best),
        "max_force_inside_envelope": bool(lim.max_force <= best),
    }


def wrench_reach(model: VehicleModel) -> tuple[np.ndarray, np.ndarray]:
    """How far each wrench component can go on top of hover at level attitude, alone.

    Returns ``(below, above)``, each (6,) N and N m, both >= 0: hover plus ``x e_i`` is
    within the rotors' limits for ``-below[i] <= x <= above[i]``.  The motion controller's
    command is bounded by these, so a large pose error cannot wind up into a demand the
    rotors could never give.
    """
    alloc = make_allocator(model)
    hover = steady_push_wrench(model, np.eye(3), 0.0)
    lo_T = np.asarray(model.rotors.t_min, dtype=float)
    hi_T = np.asarray(model.rotors.t_max, dtype=float)

    def feasible(w: np.ndarray) -> bool:
        res = alloc.allocate(w)
        return not res.saturated and bool(np.all(res.thrust_n >= lo_T - 1e-9) and np.all(res.thrust_n <= hi_T + 1e-9))

    reach = np.zeros((2, 6))
    top = 10.0 * model.mass * GRAVITY_M_S2
    for i in range(6):
        for k, sign in enumerate((-1.0, 1.0)):
            lo, hi = 0.0, top
            for _ in range(_BISECT_STEPS):
                mid = 0.5 * (lo + hi)
                w = hover.copy()
                w[i] += sign * mid
                lo, hi = (mid, hi) if feasible(w) else (lo, mid)
            reach[k, i] = lo
    return reach[0], reach[1]
