"""Allocation for tiltable-arm vehicles (Voliro-style): n rotors + n tilt servos.

Kamel et al. 2018 decomposition: rotor i's force ``T_i u_i(alpha_i)``, with
``u_i(alpha) = cos(alpha) u0_i + sin(alpha) v_i`` and ``v_i = t_i x u0_i``
(``t_i`` the arm's tilt axis), is linear in ``x_i = T_i cos(alpha_i)`` and
``y_i = T_i sin(alpha_i)``.  The 6 x 2n map from ``(x, y)`` to the wrench is
constant, so the static problem is linear; thrust and tilt follow as
``T_i = hypot(x_i, y_i)``, ``alpha_i = atan2(y_i, x_i)``.

Limits: ``|T_i| <= T_max`` is a disc per arm, handled by bounded least
squares on the box of the disc followed by up to three tightenings of the box
to the disc along each offending arm's current direction (then a final radial
scaling); the tilt range is enforced by clamping alpha.  Both are priority
weighted like the fixed-tilt allocator, and flagged as ``saturated``.
"""

from __future__ import annotations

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
        self.r, self.spin, self.c = np.array(rs.r_B), np.array(rs.spin), np.array(rs.c)
        A_x = effectiveness(self.r, self.u0, self.spin, self.c)
        A_y = effectiveness(self.r, self.v, self.spin, self.c)
        self.A = np.hstack((A_x, A_y))  # columns: x_1..x_n, y_1..y_n
        self.A_pinv = np.linalg.pinv(self.A)
        self.t_min = np.array(rs.t_min)
        self.t_max = np.array(rs.t_max)
        self.tilt_range = np.array(rs.tilt_range)
        self.k = model.thrust_curve_k
        self.R_B_E = np.array(model.ee.R_B_E)
        self.n_motors = self.n_servos = rs.n

    def wrench(self, thrust_n: np.ndarray, tilt_rad: np.ndarray | None = None) -> np.ndarray:
        a = np.zeros(self.n_motors) if tilt_rad is None else tilt_rad
        return self.A @ np.concatenate((thrust_n * np.cos(a), thrust_n * np.sin(a)))

    def allocate(self, w_B: np.ndarray, up_B: np.ndarray | None = None) -> AllocationResult:
        n = self.n_motors
        xy = self.A_pinv @ w_B
        T = np.hypot(xy[:n], xy[n:])
        saturated = False
        if np.any(self.t_max * (1 + 1e-9) < T):
            saturated = True
            WQ = weighted_basis(self.R_B_E, _UP_DEFAULT if up_B is None else up_B)
            M, b = WQ @ self.A, WQ @ w_B
            bx = by = self.t_max.copy()
            for _ in range(3):
                lo, hi = -np.concatenate((bx, by)), np.concatenate((bx, by))
                xy = bvls(M, b, lo, hi, x0=xy)
                T = np.hypot(xy[:n], xy[n:])
                over = self.t_max * (1 + 1e-9) < T
                if not over.any():
                    break
                ang = np.arctan2(xy[n:], xy[:n])
                bx = np.where(over, self.t_max * np.abs(np.cos(ang)) + 1e-9, bx)
                by = np.where(over, self.t_max * np.abs(np.sin(ang)) + 1e-9, by)
            scale = np.minimum(1.0, self.t_max / np.maximum(T, 1e-12))
            xy = xy * np.concatenate((scale, scale))
        alpha = np.arctan2(xy[n:], xy[:n])
        T = np.hypot(xy[:n], xy[n:])
        if self.t_min.min() >= 0:
            # Unidirectional rotors: a negative x is reached by tilting, so T >= 0;
            # lift below-idle thrusts to idle along their direction.
            low = self.t_min > T
            if low.any():
                T = np.where(low, self.t_min, T)
                saturated = saturated or bool(np.any(self.t_min[low] > 1e-9))
        else:
            # Reversible rotors: prefer the smaller tilt and a negative thrust.
            flip = np.abs(alpha) > np.pi / 2
            alpha = np.where(flip, alpha - np.copysign(np.pi, alpha), alpha)
            T = np.where(flip, -T, T)
        clamped = np.clip(alpha, -self.tilt_range, self.tilt_range)
        if np.any(clamped != alpha):
            saturated = True
        alpha = clamped
        T = np.clip(T, self.t_min, self.t_max)
        achieved = self.wrench(T, alpha)
        return AllocationResult(
            thrust_n=T,
            command=thrust_to_command(T, self.t_max, self.k),
            tilt_rad=alpha,
            servo=alpha / self.tilt_range,
            achieved_wrench=achieved,
            saturated=saturated,
        )
