"""Allocation for tiltable-arm vehicles (Voliro-style): n rotors + n tilt servos.

Kamel et al. 2018 decomposition: rotor i's force ``T_i u_i(alpha_i)``, with
``u_i(alpha) = cos(alpha) u0_i + sin(alpha) v_i`` and ``v_i = t_i x u0_i``
(``t_i`` the arm's tilt axis), is linear in ``x_i = T_i cos(alpha_i)`` and
``y_i = T_i sin(alpha_i)``.  The 6 x 2n map from ``(x, y)`` to the wrench is
constant, so the static problem is linear; thrust and tilt follow as
``T_i = hypot(x_i, y_i)``, ``alpha_i = atan2(y_i, x_i)``.

Limits: ``|T_i| <= T_max`` is a disc per arm.  When the pseudo-inverse
leaves a disc, the wrench is split into the DESIGN §4 priority levels
(``priority.py``'s basis) and added level by level, each scaled by the
largest factor in [0, 1] that keeps every arm inside its disc (closed form
per arm), so a lower level yields first.  The tilt range is enforced by
clamping alpha.  Both are flagged as ``saturated``.
"""

from __future__ import annotations

import math

import numpy as np

from ..vehicle import VehicleModel, effectiveness
from .base import AllocationResult
from .bvls import bvls
from .priority import weighted_basis
from .thrust_curve import thrust_to_command

_UP_DEFAULT = np.array([0.0, 0.0, -1.0])


class TiltableArmAllocator:
    def __init__(self, model: VehicleModel):
        rs = model.rotors
        if rs.tilt_axis_B is None:
            raise ValueError("tiltable-arm allocation needs a tilt_axis on every rotor")
        self.u0 = np.array(rs.u_B)
        self.v = np.cross(rs.tilt_axis_B, self.u0)
        r, spin, c = np.array(rs.r_B), np.array(rs.spin), np.array(rs.c)
        self.A = np.hstack((effectiveness(r, self.u0, spin, c), effectiveness(r, self.v, spin, c)))
        self.A_pinv = np.linalg.pinv(self.A)  # columns of A: x_1..x_n, y_1..y_n
        self.t_min = np.array(rs.t_min)
        self.t_max = np.array(rs.t_max)
        self.tilt_range = np.array(rs.tilt_range)
        self.k = model.thrust_curve_k
        self.R_B_E = np.array(model.ee.R_B_E)
        self.n_motors = self.n_servos = rs.n
        self.attitude_first = False  # set per cycle from the Command (priority.weighted_basis)

    def wrench(self, thrust_n: np.ndarray, tilt_rad: np.ndarray | None = None) -> np.ndarray:
        a = np.zeros(self.n_motors) if tilt_rad is None else tilt_rad
        return self.A @ np.concatenate((thrust_n * np.cos(a), thrust_n * np.sin(a)))

    def _polar(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Thrust (N) and tilt (rad) of each arm from its ``(x, y)``.

        Unidirectional rotors: negative x is reached by tilting, so T >= 0.
        Reversible rotors: the smaller tilt with a negative thrust is preferred.
        """
        n = self.n_motors
        alpha = np.arctan2(xy[n:], xy[:n])
        T = np.hypot(xy[:n], xy[n:])
        if self.t_min.min() < 0:
            flip = np.abs(alpha) > math.pi / 2
            alpha = np.where(flip, alpha - np.copysign(math.pi, alpha), alpha)
            T = np.where(flip, -T, T)
        return T, alpha

    def allocate(self, w_B: np.ndarray, up_B: np.ndarray | None = None) -> AllocationResult:
        T, alpha = self._polar(self.A_pinv @ w_B)
        over = bool(np.any(self.t_max * (1 + 1e-9) < np.abs(T)))
        out_of_range = bool(np.any(np.abs(alpha) > self.tilt_range + 1e-12))
        saturated = over or out_of_range
        if saturated:
            T, alpha = self._prioritised(w_B, _UP_DEFAULT if up_B is None else up_B)
        if self.t_min.min() >= 0:
            # A below-idle thrust is lifted to idle along its direction.
            T = np.maximum(T, self.t_min)
        clamped = np.clip(alpha, -self.tilt_range, self.tilt_range)
        T = np.clip(T, self.t_min, self.t_max)
        achieved = self.wrench(T, clamped)
        if not saturated:
            # Idle lifting can leave the request unmet; say so.
            saturated = bool(np.linalg.norm(achieved - w_B) > 1e-6 * max(1.0, float(np.linalg.norm(w_B))))
        return AllocationResult(
            thrust_n=T,
            command=thrust_to_command(T, self.t_max, self.k),
            tilt_rad=clamped,
            servo=clamped / self.tilt_range,
            achieved_wrench=achieved,
            saturated=saturated,
        )

    def _prioritised(self, w_B: np.ndarray, up_B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Thrusts (N) and tilts (rad) that meet the DESIGN §4 priorities within both limits.

        First the priority levels are added one by one, each scaled by the
        largest factor that keeps every arm inside its thrust disc.  If that
        leaves a tilt outside its servo range, the tilts are fixed at the
        clamped angles and the thrusts re-solved as a weighted bounded least
        squares over the same priority basis: clamping the tilt after the
        levels were shared out would hand the error to whichever level the arm
        served, often the top one (the push along the EE axis).
        """
        n = self.n_motors
        WQ = weighted_basis(self.R_B_E, up_B, self.attitude_first)
        weights = np.linalg.norm(WQ, axis=1)
        Q = WQ / weights[:, None]  # orthonormal rows
        order = np.argsort(-weights, kind="stable")
        xy = np.zeros(2 * n)
        i = 0
        while i < 6:  # rows of equal weight form one level
            j = i
            while j < 6 and weights[order[j]] == weights[order[i]]:
                j += 1
            rows = order[i:j]
            d = self.A_pinv @ (Q[rows].T @ (Q[rows] @ w_B))
            xy = xy + _largest_step(xy, d, self.t_max, n) * d
            i = j
        T, alpha = self._polar(xy)
        if not np.any(np.abs(alpha) > self.tilt_range + 1e-12):
            return T, alpha
        alpha = np.clip(alpha, -self.tilt_range, self.tilt_range)
        A_dir = self.A[:, :n] * np.cos(alpha) + self.A[:, n:] * np.sin(alpha)
        lo = np.where(self.t_min >= 0, self.t_min, -self.t_max)
        T = bvls(WQ @ A_dir, WQ @ w_B, lo, self.t_max, x0=np.clip(T, lo, self.t_max))
        return T, alpha


def _largest_step(xy: np.ndarray, d: np.ndarray, t_max: np.ndarray, n: int) -> float:
    """Largest s in [0, 1] with |(x_i, y_i) + s (dx_i, dy_i)| <= t_max_i for every arm."""
    cx, cy, dx, dy = xy[:n], xy[n:], d[:n], d[n:]
    dd = dx * dx + dy * dy
    cd = cx * dx + cy * dy
    cc = cx * cx + cy * cy - t_max * t_max
    s = 1.0
    for i in range(n):
        if dd[i] <= 1e-18:
            continue
        disc = cd[i] * cd[i] - dd[i] * cc[i]
        root = (-cd[i] + math.sqrt(max(disc, 0.0))) / dd[i]
        s = min(s, max(0.0, root))
    return s
