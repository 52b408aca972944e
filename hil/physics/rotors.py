"""Rotors: first-order thrust lag (faster up than down), PX4's thrust curve,
limits, body wrench.

The plant's rotors are the config's rotors with the plant's mismatch:
positions about the *true* CoM, axes and thrust per rotor as drawn for the
seed, and thrust scaled by ``thrust_scale`` (propeller/battery differences
the controller does not know).  ``gain`` multiplies each rotor's thrust on
top (the ceiling effect), set by the plant per state period.
"""

from __future__ import annotations

import math

import numpy as np

from align_agent.geometry import clip


class RotorBank:
    def __init__(self, r_B, u_B, spin, c, t_min, t_max, curve_k, tau_s, thrust_scale=1.0, tau_down_s=None):
        self.r_B = np.array(r_B, dtype=float)
        self.u_B = np.array(u_B, dtype=float)
        self.n = self.r_B.shape[0]
        self.spin = np.array(spin, dtype=float)
        self.c = np.array(c, dtype=float)
        self.t_min = np.array(t_min, dtype=float)
        self.t_max = np.array(t_max, dtype=float)
        self.t_cap = self.t_max.copy()  # what each ESC and motor really reach (a weak rotor: less)
        self._u_min = -1.0 if self.t_min.min() < 0 else 0.0  # reversible rotors take -1
        self.k = float(curve_k)
        self.tau = float(tau_s)
        self.tau_down = float(tau_s if tau_down_s is None else tau_down_s)
        self.scale = np.broadcast_to(np.asarray(thrust_scale, dtype=float), (self.n,)).copy()
        self.gain = np.ones(self.n)
        self._a = {}
        self.set_axes(self.u_B)
        self.thrust = np.zeros(self.n)  # N, current (lagged) thrust

    def set_axes(self, u_B) -> None:
        """Rotor thrust axes (unit, B); effectiveness about the true CoM: thrust -> body wrench."""
        self.u_B = np.array(u_B, dtype=float)
        torque = np.cross(self.r_B, self.u_B) + (self.spin * self.c)[:, None] * self.u_B
        self.A = np.vstack((self.u_B.T, torque.T))

    def target_thrust(self, command: np.ndarray, armed: bool) -> np.ndarray:
        """Thrust (N) the ESCs settle to for normalised ``command``."""
        if not armed:
            return np.zeros(self.n)
        u = clip(command, self._u_min, 1.0)
        mag = np.abs(u)
        t = np.copysign(self.t_max * ((1.0 - self.k) * mag + self.k * mag * mag), u)
        return clip(t, self.t_min, self.t_cap) * self.scale

    def _alpha(self, dt: float) -> tuple[float, float]:
        a = self._a.get(dt)
        if a is None:
            a = self._a[dt] = (1.0 - math.exp(-dt / self.tau), 1.0 - math.exp(-dt / self.tau_down))
        return a

    def step(self, target: np.ndarray, dt: float) -> None:
        up, down = self._alpha(dt)
        # Python floats per rotor (a handful): t + alpha (target - t), alpha by direction.
        self.thrust = np.array(
            [t + (up if g - t > 0.0 else down) * (g - t) for t, g in zip(self.thrust.tolist(), target.tolist())]
        )

    def wrench_B(self) -> np.ndarray:
        return self.A @ (self.gain * self.thrust)
