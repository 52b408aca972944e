"""Three spherical feet against a plane: spring-damper normal force and
Coulomb friction with real stick/slip.

Normal: each foot's spring gives ``F_n = k_n d + c_n d_dot`` for
penetration ``d`` of the foot sphere into the plane, never pulling.

Tangential: a stick anchor on the surface per touching foot.  While
sticking, a stiff tangential spring-damper ``F_t = -k_t s - c_t v_t`` holds
the foot to its anchor (``s`` = contact point minus anchor, in the plane);
it breaks away when ``|F_t| > mu_s F_n`` and then slides with
``F_t = -mu_k F_n v_t/|v_t|`` (anchor dragged along, spring at the kinetic
limit), sticking again once the slip speed falls below ``v_stick`` and the
spring can hold.  So the force ratio at breakaway equals ``mu_s`` up to the
damping term, and cumulative slip is the distance the anchor travelled.

Plane: a point ``P_W`` and unit normal ``n_W`` pointing from the surface
towards the vehicle.  All vectors in W unless suffixed otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .body import cross3


@dataclass
class Surface:
    P_W: np.ndarray
    n_W: np.ndarray
    mu_s: float
    mu_k: float
    k_n: float = 6000.0  # N/m per foot spring
    c_n: float = 60.0  # N s/m
    k_t: float = 20000.0  # N/m tangential stick stiffness
    c_t: float = 40.0  # N s/m
    v_stick: float = 0.002  # m/s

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
                foot.anchor, foot.sliding, foot.f_n = None, False, 0.0  # slip_m stays cumulative
                foot.force_W = np.zeros(3)
                continue
            r_cp_B = self.c_B[j] - self.r * n_B  # contact point about the CoM
            x_cp = c_W - self.r * n
            v_cp = v_W + R_W_B @ cross3(w_B, r_cp_B)
            vn = float(n @ v_cp)
            f_n = max(0.0, s.k_n * depth - s.c_n * vn)
            v_t = v_cp - vn * n
            if foot.anchor is None:
                foot.anchor = x_cp.copy()
            d = x_cp - foot.anchor
            d -= float(n @ d) * n
            f_t = -s.k_t * d - s.c_t * v_t
            ft_mag = math.sqrt(float(f_t @ f_t))
            speed = math.sqrt(float(v_t @ v_t))
            if foot.sliding and speed < s.v_stick and ft_mag <= s.mu_s * f_n:
                foot.sliding = False
            if not foot.sliding and ft_mag > s.mu_s * f_n:
                foot.sliding = True
            if foot.sliding:
                direction = v_t / speed if speed > 1e-9 else (-f_t / ft_mag if ft_mag > 0 else np.zeros(3))
                f_t = -s.mu_k * f_n * direction
                new_anchor = x_cp + f_t / s.k_t  # spring held at the kinetic limit
                foot.slip_m += float(np.linalg.norm(new_anchor - foot.anchor))
                foot.anchor = new_anchor
            f = f_n * n + f_t
            foot.f_n = f_n
            foot.force_W = f
            f_tot += f
            tau_B += cross3(r_cp_B, R_W_B.T @ f)
        return f_tot, tau_B

    @property
    def touching(self) -> list[bool]:
        return [f.f_n > 0.0 for f in self.feet]
