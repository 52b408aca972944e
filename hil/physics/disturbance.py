"""Bounded, band-limited disturbances: a torque (N m), optionally opposing
alignment, and a force (N).

``random``: each axis a first-order low-pass of white noise (cut-off
``bandwidth_hz``), scaled so that the vector magnitude stays within
``amplitude``.  With ``oppose_fraction`` > 0, time is cut into windows of
``1 / bandwidth_hz`` s; each window, with that probability, the torque is
``amplitude`` about the axis that turns the end-effector away from the
surface normal instead (the worst case of the paper's Condition 2).
The force is the same band-limited process (its own stream), in W.
"""

from __future__ import annotations

import math

import numpy as np

from .body import cross3


class TorqueDisturbance:
    def __init__(self, amplitude: float, bandwidth_hz: float, oppose_fraction: float, rng: np.random.Generator):
        self.A = float(amplitude)
        self.bw = max(1e-3, float(bandwidth_hz))
        self.frac = float(oppose_fraction)
        self.rng = rng
        self.x = np.zeros(3)
        self.window_end = 0.0
        self.opposing = False

    def sample(self, t: float, dt: float, axis_W: np.ndarray, n_W: np.ndarray) -> np.ndarray:
        """Disturbance torque in W at time ``t`` (s); ``axis_W`` is the EE axis, ``n_W`` the surface normal."""
        if self.A <= 0.0:
            return np.zeros(3)
        if t >= self.window_end:
            self.window_end = t + 1.0 / self.bw
            self.opposing = self.rng.random() < self.frac
        a = math.exp(-2.0 * math.pi * self.bw * dt)
        # Unit-variance stationary process per axis, in Python floats (three values).
        c = math.sqrt(1.0 - a * a)
        x0, x1, x2 = self.x.tolist()
        z0, z1, z2 = self.rng.standard_normal(3).tolist()
        x0, x1, x2 = a * x0 + c * z0, a * x1 + c * z1, a * x2 + c * z2
        self.x = np.array((x0, x1, x2))
        if self.opposing:
            k = cross3(axis_W, -n_W)  # rotating about k turns the axis towards -n
            nk = math.hypot(*k.tolist())
            if nk > 1e-6:
                return -self.A * k / nk
        v0, v1, v2 = x0 / 3.0, x1 / 3.0, x2 / 3.0  # |x| rarely exceeds 3 sigma; the clip below bounds it anyway
        m = math.hypot(v0, v1, v2)
        A = self.A
        if m <= 1.0:
            return np.array((A * v0, A * v1, A * v2))
        return np.array((A * (v0 / m), A * (v1 / m), A * (v2 / m)))


class ForceDisturbance:
    """A band-limited force in W, magnitude at most ``amplitude`` (N)."""

    def __init__(self, amplitude: float, bandwidth_hz: float, rng: np.random.Generator):
        self._proc = TorqueDisturbance(amplitude, bandwidth_hz, 0.0, rng)

    @property
    def rng(self):
        return self._proc.rng

    @rng.setter
    def rng(self, r):
        self._proc.rng = r

    def sample(self, t: float, dt: float) -> np.ndarray:
        """Force (N, W) at ``t``."""
        return self._proc.sample(t, dt, _Z, _Z)


_Z = np.zeros(3)


class Loads:
    """What acts on the body besides its rotors and contacts (the scenario's
    ``disturbance`` section): the random ``torque`` and ``force`` and a torque fixed in
    the body (a CoM offset or a steady aerodynamic moment) from ``constant_torque_start_s``."""

    def __init__(self, spec, rng: np.random.Generator):
        self.torque = TorqueDisturbance(spec.torque_amplitude, spec.bandwidth_hz, spec.oppose_fraction, rng)
        self.const_B = np.asarray(spec.constant_torque_body, dtype=float)  # N m, B
        self.const_t0 = float(spec.constant_torque_start_s)  # s
        self._const = bool(self.const_B.any())
        self.force = ForceDisturbance(spec.force_amplitude, spec.bandwidth_hz, rng)

    def sample(
        self, t: float, period: float, R: np.ndarray, axis_W: np.ndarray, n_W: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The torque (N m) and force (N), both in W, for the ``period`` s from ``t``, at
        attitude ``R`` with the EE axis ``axis_W`` and the surface normal ``n_W``."""
        tau_W = self.torque.sample(t, period, axis_W, n_W)
        if self._const and t >= self.const_t0:
            tau_W = tau_W + R @ self.const_B
        return tau_W, self.force.sample(t, period)
