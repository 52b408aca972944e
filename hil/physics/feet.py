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


def _restitution(alpha: float) -> float:
    """Coefficient of restitution of the dimensionless Hunt–Crossley impact
    ``x'' = -x (1 + alpha x')`` from ``x = 0, x' = 1`` (force clipped at zero)."""

    def acc(xx, vv):  # the clipped force: once it would pull, the foot moves freely
        return -max(0.0, xx * (1.0 + alpha * vv))

    x, v, h = 0.0, 1.0, 4e-3  # RK4: restitution to 1e-9 (the impact lasts about pi)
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
    for _ in range(30):  # alpha to 1e-9 of its bracket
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
    anchor: tuple[float, float, float] | None = None  # W, the bristle's root
    sliding: bool = False
    slip_m: float = 0.0  # cumulative slip distance while in contact, m
    force_W: np.ndarray = field(default_factory=lambda: np.zeros(3))
    f_n: float = 0.0
    depth: float = 0.0  # m, penetration


class FeetContact:
    """Contact of the three feet; ``centres_B`` are the sphere centres about the true CoM."""

    def __init__(self, centres_B: np.ndarray, radius: float, surface: Surface):
        self.c_B = np.array(centres_B, dtype=float)
        self._c = [tuple(c) for c in self.c_B.tolist()]
        self.r = float(radius)
        self.peak_fn = [0.0, 0.0, 0.0]  # N, largest normal force per foot since reset_peaks
        self.peak_sum = 0.0  # N, and of the three together
        self.s = surface
        self.feet = [FootState() for _ in range(3)]

    def reset_peaks(self) -> None:
        self.peak_fn = [0.0, 0.0, 0.0]
        self.peak_sum = 0.0

    def reset(self) -> None:
        """Feet off the surface: contact state cleared, cumulative slip kept."""
        slips = [f.slip_m for f in self.feet]
        self.feet = [FootState(slip_m=s) for s in slips]

    def wrench(self, p_W, v_W, R_W_B, w_B) -> tuple[np.ndarray, np.ndarray]:
        """Total contact force (W, N) and torque about the CoM (B, N m); updates foot states."""
        f, tau = self.wrench_floats(p_W.tolist(), v_W.tolist(), R_W_B.tolist(), w_B.tolist())
        return np.array(f), np.array(tau)

    def wrench_floats(self, p_W, v_W, R_W_B, w_B) -> tuple[tuple, tuple]:
        """:meth:`wrench` on Python floats (3-sequences, ``R_W_B`` as rows), its results as
        tuples of floats.

        Written out in Python floats: for three 3-vectors per call, several times cheaper
        than numpy's per-call overhead (this is the harness's innermost loop in contact)."""
        s = self.s
        nx, ny, nz = s.n_W.tolist()
        Px, Py, Pz = s.P_W.tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R_W_B
        px, py, pz = p_W
        vx, vy, vz = v_W
        wx, wy, wz = w_B
        nbx, nby, nbz = r00 * nx + r10 * ny + r20 * nz, r01 * nx + r11 * ny + r21 * nz, r02 * nx + r12 * ny + r22 * nz
        rad, k_n, lam = self.r, s.k_n, s.lam
        fx = fy = fz = tx = ty = tz = 0.0
        fn_sum = 0.0
        peak = self.peak_fn
        for j, (cx, cy, cz) in enumerate(self._c):
            foot = self.feet[j]
            cwx = px + r00 * cx + r01 * cy + r02 * cz
            cwy = py + r10 * cx + r11 * cy + r12 * cz
            cwz = pz + r20 * cx + r21 * cy + r22 * cz
            depth = rad - (nx * (cwx - Px) + ny * (cwy - Py) + nz * (cwz - Pz))
            if depth <= 0.0:
                foot.anchor, foot.sliding, foot.f_n, foot.depth = None, False, 0.0, 0.0  # slip_m stays
                foot.force_W = np.zeros(3)
                continue
            bx, by, bz = cx - rad * nbx, cy - rad * nby, cz - rad * nbz  # contact point about the CoM, B
            xx, xy, xz = cwx - rad * nx, cwy - rad * ny, cwz - rad * nz  # contact point, W
            ax, ay, az = wy * bz - wz * by, wz * bx - wx * bz, wx * by - wy * bx
            ux = vx + r00 * ax + r01 * ay + r02 * az
            uy = vy + r10 * ax + r11 * ay + r12 * az
            uz = vz + r20 * ax + r21 * ay + r22 * az
            vn = nx * ux + ny * uy + nz * uz
            f_n = max(0.0, k_n * depth - lam * depth * vn)  # -vn is the penetration rate
            vtx, vty, vtz = ux - vn * nx, uy - vn * ny, uz - vn * nz
            ftx, fty, ftz = _friction(foot, s, f_n, (xx, xy, xz), (vtx, vty, vtz), (nx, ny, nz))
            Fx, Fy, Fz = f_n * nx + ftx, f_n * ny + fty, f_n * nz + ftz
            foot.f_n = f_n
            fn_sum += f_n
            if f_n > peak[j]:
                peak[j] = f_n
            foot.depth = depth
            foot.force_W = np.array((Fx, Fy, Fz))
            fx, fy, fz = fx + Fx, fy + Fy, fz + Fz
            gx, gy, gz = r00 * Fx + r10 * Fy + r20 * Fz, r01 * Fx + r11 * Fy + r21 * Fz, r02 * Fx + r12 * Fy + r22 * Fz
            tx, ty, tz = tx + by * gz - bz * gy, ty + bz * gx - bx * gz, tz + bx * gy - by * gx
        if fn_sum > self.peak_sum:
            self.peak_sum = fn_sum
        return (fx, fy, fz), (tx, ty, tz)

    @property
    def touching(self) -> list[bool]:
        return [f.f_n > 0.0 for f in self.feet]


def _friction(foot: FootState, s: Surface, f_n: float, x_W, vt_W, n_W) -> tuple[float, float, float]:
    """The tangential force (N, W) of a foot pressed with ``f_n`` at the contact point ``x_W``
    moving at ``vt_W`` along the surface (normal ``n_W``): a bristle from its anchor that
    holds inside the static cone and slides at the kinetic limit (``foot``'s anchor,
    sliding flag and slip are updated)."""
    k_t, c_t = s.k_t, s.c_t
    xx, xy, xz = x_W
    vtx, vty, vtz = vt_W
    nx, ny, nz = n_W
    if foot.anchor is None:
        foot.anchor = (xx, xy, xz)
    ox, oy, oz = foot.anchor
    dx, dy, dz = xx - ox, xy - oy, xz - oz
    dn = nx * dx + ny * dy + nz * dz
    ex, ey, ez = -k_t * (dx - dn * nx), -k_t * (dy - dn * ny), -k_t * (dz - dn * nz)  # the bristle
    el_mag = math.sqrt(ex * ex + ey * ey + ez * ez)
    speed = math.sqrt(vtx * vtx + vty * vty + vtz * vtz)
    limit = s.mu_s * f_n
    if foot.sliding and speed < s.v_stick and el_mag <= limit:
        foot.sliding = False
    if not foot.sliding and el_mag > limit:
        foot.sliding = True
    if foot.sliding:
        if speed > 1e-9:
            gx, gy, gz = vtx / speed, vty / speed, vtz / speed
        elif el_mag > 0:
            gx, gy, gz = -ex / el_mag, -ey / el_mag, -ez / el_mag
        else:
            gx = gy = gz = 0.0
        k = -s.mu_k * f_n
        ftx, fty, ftz = k * gx, k * gy, k * gz
        ax_, ay_, az_ = xx + ftx / k_t, xy + fty / k_t, xz + ftz / k_t  # bristle held at the kinetic limit
        foot.slip_m += math.sqrt((ax_ - ox) ** 2 + (ay_ - oy) ** 2 + (az_ - oz) ** 2)
        foot.anchor = (ax_, ay_, az_)
    else:
        ftx, fty, ftz = ex - c_t * vtx, ey - c_t * vty, ez - c_t * vtz
        ft_mag = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
        if ft_mag > limit:  # the damper saturates at the cone; the foot still sticks
            q = limit / ft_mag
            ftx, fty, ftz = ftx * q, fty * q, ftz * q
    return ftx, fty, ftz
