"""Three spherical feet against a plane: Hunt–Crossley normal force and
Coulomb friction with a bristle (elasto-plastic) stick phase.

Normal, per foot, for penetration ``d`` of the foot sphere into the plane and
penetration rate ``d_dot``::

    F_n = max(0, k_n d (1 + (lam / k_n) d_dot))

Hunt–Crossley damping: it grows with penetration, so the force is
continuous at touchdown and never pulls, and the coefficient of restitution
it gives depends on the impact speed only, not on the mass (``lam`` is set
from ``restitution`` at ``v_ref``; slower impacts bounce a little more, as
real contacts do).

Tangential: a stick anchor on the surface per touching foot.  While
sticking, an elastic "bristle" ``F_el = -k_t s`` (``s`` = contact point
minus anchor, in the plane) plus a damper ``-c_t v_t`` holds the foot.  The
foot breaks away when the *elastic* part exceeds ``mu_s F_n`` (the bristle's
deflection, not the transient damper force, decides, as in LuGre/Dahl
models); the total is clipped to the cone while sticking, so a fast load
inside the cone does not make the damper overshoot into a slide.  Sliding:
``F_t = -mu_k F_n v_t/|v_t|`` with the anchor dragged along; the foot
sticks again once its speed falls below ``v_stick`` with the bristle inside
the cone.  ``c_t`` defaults to critical damping of the bristle on a third of
the vehicle's mass.

Plane: a point ``P_W`` and unit normal ``n_W`` pointing from the surface
towards the vehicle.  All vectors in W unless suffixed otherwise.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .body import cross3


def _restitution(alpha: float) -> float:
    """Coefficient of restitution of the dimensionless Hunt–Crossley impact
    ``x'' = -x (1 + alpha x')`` from ``x = 0, x' = 1`` (force clipped at zero)."""

    def acc(xx, vv):  # the clipped force: once it would pull, the foot moves freely
        return -max(0.0, xx * (1.0 + alpha * vv))

    x, v, h = 0.0, 1.0, 1e-3
    for _ in range(200000):
        if x < 0.0:
            return -v
        k1x, k1v = v, acc(x, v)
        k2x, k2v = v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v)
        k3x, k3v = v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v)
        k4x, k4v = v + h * k3v, acc(x + h * k3x, v + h * k3v)
        x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if x > 0.0 and x * (1.0 + alpha * v) <= 0.0 and v < 0.0:
            return -v  # the force reached zero on the way out: the foot leaves at this speed
    return 0.0


@functools.lru_cache(maxsize=64)
def hunt_crossley_alpha(e: float) -> float:
    """Dimensionless damping ``alpha = lam v_in / k`` giving restitution ``e`` (0 < e <= 1)."""
    if not 0.0 < e <= 1.0:
        raise ValueError(f"restitution must be in (0, 1], got {e}")
    if e >= 1.0:
        return 0.0
    lo, hi = 0.0, 1.0
    while _restitution(hi) > e:
        hi *= 2.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _restitution(mid) > e else (lo, mid)
    return 0.5 * (lo + hi)


@dataclass
class Surface:
    P_W: np.ndarray
    n_W: np.ndarray
    mu_s: float
    mu_k: float
    k_n: float = 1.0e5  # N/m per foot: a hard foot tip on a rigid panel
    restitution: float = 0.2  # at v_ref
    v_ref: float = 0.15  # m/s, impact speed at which ``restitution`` holds
    k_t: float = 1.0e5  # N/m per foot, tangential bristle
    c_t: float = 400.0  # N s/m per foot (the plant sets critical damping)
    v_stick: float = 0.002  # m/s
    lam: float = field(init=False)  # N s/m^2, Hunt–Crossley damping

    def __post_init__(self):
        self.lam = hunt_crossley_alpha(self.restitution) * self.k_n / self.v_ref

    def distance(self, x_W: np.ndarray) -> float:
        """Signed distance (m) of a point from the plane, positive on the vehicle's side."""
        return float(self.n_W @ (x_W - self.P_W))


@dataclass
class FootState:
    anchor: np.ndarray | None = None
    sliding: bool = False
    slip_m: float = 0.0  # cumulative slip distance while in contact, m
    force_W: np.ndarray = field(default_factory=lambda: np.zeros(3))
    f_n: float = 0.0
    depth: float = 0.0  # m, penetration


class FeetContact:
    """Contact of the three feet; ``centres_B`` are the sphere centres about the true CoM."""

    def __init__(self, centres_B: np.ndarray, radius: float, surface: Surface):
        self.c_B = np.array(centres_B, dtype=float)
        self.r = float(radius)
        self.s = surface
        self.feet = [FootState() for _ in range(3)]

    def reset(self) -> None:
        """Feet off the surface: contact state cleared, cumulative slip kept."""
        slips = [f.slip_m for f in self.feet]
        self.feet = [FootState(slip_m=s) for s in slips]

    def wrench(self, p_W, v_W, R_W_B, w_B) -> tuple[np.ndarray, np.ndarray]:
        """Total contact force (W, N) and torque about the CoM (B, N m); updates foot states."""
        s = self.s
        n = s.n_W
        n_B = R_W_B.T @ n
        f_tot = np.zeros(3)
        tau_B = np.zeros(3)
        for j in range(3):
            foot = self.feet[j]
            c_W = p_W + R_W_B @ self.c_B[j]
            depth = self.r - s.distance(c_W)
            if depth <= 0.0:
                foot.anchor, foot.sliding, foot.f_n, foot.depth = None, False, 0.0, 0.0  # slip_m stays
                foot.force_W = np.zeros(3)
                continue
            r_cp_B = self.c_B[j] - self.r * n_B  # contact point about the CoM
            x_cp = c_W - self.r * n
            v_cp = v_W + R_W_B @ cross3(w_B, r_cp_B)
            vn = float(n @ v_cp)
            f_n = max(0.0, s.k_n * depth - s.lam * depth * vn)  # -vn is the penetration rate
            v_t = v_cp - vn * n
            if foot.anchor is None:
                foot.anchor = x_cp.copy()
            d = x_cp - foot.anchor
            d -= float(n @ d) * n
            f_el = -s.k_t * d
            el_mag = math.sqrt(float(f_el @ f_el))
            speed = math.sqrt(float(v_t @ v_t))
            limit = s.mu_s * f_n
            if foot.sliding and speed < s.v_stick and el_mag <= limit:
                foot.sliding = False
            if not foot.sliding and el_mag > limit:
                foot.sliding = True
            if foot.sliding:
                if speed > 1e-9:
                    direction = v_t / speed
                else:
                    direction = -f_el / el_mag if el_mag > 0 else np.zeros(3)
                f_t = -s.mu_k * f_n * direction
                new_anchor = x_cp + f_t / s.k_t  # bristle held at the kinetic limit
                foot.slip_m += float(np.linalg.norm(new_anchor - foot.anchor))
                foot.anchor = new_anchor
            else:
                f_t = f_el - s.c_t * v_t
                ft_mag = math.sqrt(float(f_t @ f_t))
                if ft_mag > limit:  # the damper saturates at the cone; the foot still sticks
                    f_t = f_t * (limit / ft_mag)
            f = f_n * n + f_t
            foot.f_n = f_n
            foot.depth = depth
            foot.force_W = f
            f_tot += f
            tau_B += cross3(r_cp_B, R_W_B.T @ f)
        return f_tot, tau_B

    @property
    def touching(self) -> list[bool]:
        return [f.f_n > 0.0 for f in self.feet]
