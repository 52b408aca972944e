"""The fake flight controller's own position hold (its offboard-loss failsafe and
non-offboard flight): a plain PD on position and attitude, allocated with the
pseudo-inverse of the nominal rotor geometry.  Independent of the daemon."""

from __future__ import annotations

import math

import numpy as np

G = 9.80665


class HoldController:
    def __init__(self, cfg):
        v = cfg.vehicle
        self.m = v.mass
        self.J = np.array(v.inertia, dtype=float)
        com = np.asarray(v.com_offset, dtype=float)
        r = np.array([np.asarray(x.position) - com for x in v.rotors])
        u = np.array([np.asarray(x.axis) / np.linalg.norm(x.axis) for x in v.rotors])
        torque = np.cross(r, u) + np.array([x.spin * x.torque_ratio for x in v.rotors])[:, None] * u
        self.A_pinv = np.linalg.pinv(np.vstack((u.T, torque.T)))
        self.t_min = np.array([x.thrust_min for x in v.rotors])
        self.t_max = np.array([x.thrust_max for x in v.rotors])
        self.k = v.thrust_curve_k
        self.p_ref = np.zeros(3)
        self.yaw_ref = 0.0
        self.i_W = np.zeros(3)  # m/s^2: integral of the position error (as PX4's velocity loop has)
        self._t = None
        self.last = np.zeros(len(v.rotors))  # the last command (normalised per rotor)

    def engage(self, p_W, R_W_B) -> None:
        self.p_ref = np.array(p_W, dtype=float)
        self.i_W[:] = 0.0
        self.yaw_ref = math.atan2(R_W_B[1, 0], R_W_B[0, 0])

    def command(self, p_W, v_W, R_W_B, w_B, integrate: bool = True) -> np.ndarray:
        # Called once per 2 ms state period; the integral removes the sag a mass or
        # thrust mismatch would leave (limited to 3 m/s^2).
        if integrate:
            self.i_W = np.clip(self.i_W + 0.002 * 2.0 * (self.p_ref - p_W), -3.0, 3.0)
        f_W = self.m * (4.0 * (self.p_ref - p_W) - 4.0 * v_W + self.i_W - np.array([0.0, 0.0, G]))
        c, s = math.cos(self.yaw_ref), math.sin(self.yaw_ref)
        Rr = np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))
        E = Rr.T @ R_W_B
        e_R = 0.5 * np.array((E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]))
        tau = self.J @ (-40.0 * e_R - 10.0 * w_B)
        T = np.clip(self.A_pinv @ np.concatenate((R_W_B.T @ f_W, tau)), self.t_min, self.t_max)
        t = np.abs(T) / self.t_max
        if self.k > 1e-9:
            t = (np.sqrt((1 - self.k) ** 2 + 4 * self.k * t) - (1 - self.k)) / (2 * self.k)
        self.last = np.copysign(np.clip(t, 0.0, 1.0), T)
        return self.last
