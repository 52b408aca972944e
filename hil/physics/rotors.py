"""Rotors: first-order thrust lag, PX4's thrust curve, limits, body wrench.

The plant's rotors are the config's rotors with the plant's mismatch:
positions about the *true* CoM, and thrust scaled by ``thrust_scale``
(propeller/battery differences the controller does not know).
"""

from __future__ import annotations

import math

import numpy as np


class RotorBank:
    def __init__(self, r_B, u_B, spin, c, t_min, t_max, curve_k, tau_s, thrust_scale=1.0):
        self.r_B = np.array(r_B, dtype=float)
        self.u_B = np.array(u_B, dtype=float)
        self.n = self.r_B.shape[0]
        self.spin = np.array(spin, dtype=float)
        self.c = np.array(c, dtype=float)
        self.t_min = np.array(t_min, dtype=float)
        self.t_max = np.array(t_max, dtype=float)
        self.k = float(curve_k)
        self.tau = float(tau_s)
        self.scale = float(thrust_scale)
        # Effectiveness about the true CoM: thrust -> body wrench.
        torque = np.cross(self.r_B, self.u_B) + (self.spin * self.c)[:, None] * self.u_B
        self.A = np.vstack((self.u_B.T, torque.T))
        self.thrust = np.zeros(self.n)  # N, current (lagged) thrust

    def target_thrust(self, command: np.ndarray, armed: bool) -> np.ndarray:
        """Thrust (N) the ESCs settle to for normalised ``command``."""
        if not armed:
            return np.zeros(self.n)
        u = np.clip(command, -1.0 if self.t_min.min() < 0 else 0.0, 1.0)
        mag = np.abs(u)
        t = np.copysign(self.t_max * ((1.0 - self.k) * mag + self.k * mag * mag), u)
        return np.clip(t, self.t_min, self.t_max) * self.scale

    def step(self, target: np.ndarray, dt: float) -> None:
        a = 1.0 - math.exp(-dt / self.tau) if self.tau > 0 else 1.0
        self.thrust += a * (target - self.thrust)

    def wrench_B(self) -> np.ndarray:
        return self.A @ self.thrust
