"""PX4 >= 1.14's multicopter chain below an attitude setpoint, for the ``px4-1.15`` fake.

What the fake does with SET_ATTITUDE_TARGET (attitude + ``thrust_body``), as
PX4's modules do it:

- ``mc_att_control`` ``AttitudeControl::update``: reduced attitude (the body z
  axis first), yaw mixed in by ``MC_YAW_WEIGHT``, ``rate_sp = P * 2 imag(q^-1 qd)``
  with ``P = (MC_ROLL_P, MC_PITCH_P, MC_YAW_P / MC_YAW_WEIGHT)``, clamped to
  ``MC_*RATE_MAX``;
- ``mc_rate_control`` ``RateControl::update``: ``P e + I - D dw/dt + FF rate_sp``
  (gains times ``MC_*RATE_K``), the integrator weighted by
  ``1 - (e / 400 deg/s)^2``, clamped to ``MC_*_INT_LIM`` and frozen in the
  direction the allocator reports saturated; the rate derivative low-passed at
  30 Hz (``IMU_DGYRO_CUTOFF``);
- ``control_allocator`` with ``CA_METHOD`` automatic = sequential desaturation,
  ``MC_AIRMODE`` 0: the normalised pseudo-inverse of the ``CA_ROTOR*``
  effectiveness (:func:`align_agent.px4.allocation_scales`), thrust reduced
  only, then roll, pitch, then yaw with a 15 % margin, then clipping to [0, 1];
- the output stage: PX4's ``THR_MDL_FAC`` inversion from relative thrust to the
  motor command.

The geometry and gains come from the parameter file the fake serves (never
from the daemon's config); gains missing from the file take PX4's defaults
(:data:`align_agent.px4.MC_DEFAULTS`).  The loops run once per state period,
on the fake's own estimate.  Simplifications, stated: PX4 filters the rate
derivative with a 2nd-order filter and runs the rate loop at the gyro rate.
"""

from __future__ import annotations

import math

import numpy as np

from align_agent.geometry import quat_mul
from align_agent.px4 import MC_DEFAULTS, allocation_scales, px4_effectiveness

_DEFAULTS = {name: float(value) for name, value, _ in MC_DEFAULTS}
I_FACTOR_RATE = math.radians(400.0)  # rad/s: RateControl's integrator weighting
DGYRO_CUTOFF_HZ = 30.0  # IMU_DGYRO_CUTOFF default
MINIMUM_YAW_MARGIN = 0.15


def _qmul(a, b) -> np.ndarray:
    return np.array(quat_mul(a, b))


def _qinv(q) -> np.ndarray:
    return np.array((q[0], -q[1], -q[2], -q[3]))


def _canonical(q) -> np.ndarray:
    return -q if q[0] < 0.0 else q


def _dcm_z(q) -> np.ndarray:
    w, x, y, z = q
    return np.array((2 * (w * y + x * z), 2 * (y * z - w * x), w * w - x * x - y * y + z * z))


def _shortest_arc(src, dst) -> np.ndarray:
    """Quaternion rotating unit ``src`` onto unit ``dst`` (PX4 matrix::Quaternion(src, dst))."""
    cr = np.cross(src, dst)
    d = float(src @ dst)
    if np.linalg.norm(cr) < 1e-5 and d < 0.0:
        # 180 degrees: any axis normal to src
        axis = np.cross(src, (1.0, 0.0, 0.0) if abs(src[0]) < 0.9 else (0.0, 1.0, 0.0))
        axis /= np.linalg.norm(axis)
        return np.array((0.0, *axis))
    q = np.array((d, *cr))
    q[0] += np.linalg.norm(q)
    return q / np.linalg.norm(q)


class AttitudeControl:
    """``mc_att_control``'s quaternion P loop: attitude setpoint -> body rate setpoint (rad/s)."""

    def __init__(self, p: dict[str, float]):
        self.yaw_w = min(1.0, max(0.0, p["MC_YAW_WEIGHT"]))
        gain = np.array((p["MC_ROLL_P"], p["MC_PITCH_P"], p["MC_YAW_P"]))
        if self.yaw_w > 1e-4:
            gain[2] /= self.yaw_w  # compensates the yaw weight's rescaling of the error
        self.gain = gain
        self.rate_limit = np.radians((p["MC_ROLLRATE_MAX"], p["MC_PITCHRATE_MAX"], p["MC_YAWRATE_MAX"]))

    def update(self, q, qd) -> np.ndarray:
        q = np.asarray(q, dtype=float) / np.linalg.norm(q)
        qd = np.asarray(qd, dtype=float) / np.linalg.norm(qd)
        e_z, e_z_d = _dcm_z(q), _dcm_z(qd)
        qd_red = _shortest_arc(e_z, e_z_d)
        if abs(qd_red[1]) > 1.0 - 1e-5 or abs(qd_red[2]) > 1.0 - 1e-5:
            qd_red = qd
        else:
            qd_red = _qmul(qd_red, q)
        q_mix = _canonical(_qmul(_qinv(qd_red), qd))
        w = min(1.0, max(-1.0, q_mix[0]))
        z = min(1.0, max(-1.0, q_mix[3]))
        qd = _qmul(qd_red, (math.cos(self.yaw_w * math.acos(w)), 0.0, 0.0, math.sin(self.yaw_w * math.asin(z))))
        qe = _canonical(_qmul(_qinv(q), qd))
        rate_sp = 2.0 * qe[1:] * self.gain
        return np.clip(rate_sp, -self.rate_limit, self.rate_limit)


class RateControl:
    """``mc_rate_control``'s PID: body rate setpoint -> normalised torque setpoint."""

    AXES = (("ROLLRATE", "RR"), ("PITCHRATE", "PR"), ("YAWRATE", "YR"))

    def __init__(self, p: dict[str, float]):
        k = np.array([p[f"MC_{a}_K"] for a, _ in self.AXES])
        self.P = k * [p[f"MC_{a}_P"] for a, _ in self.AXES]
        self.I = k * [p[f"MC_{a}_I"] for a, _ in self.AXES]
        self.D = k * [p[f"MC_{a}_D"] for a, _ in self.AXES]
        self.FF = np.array([p[f"MC_{a}_FF"] for a, _ in self.AXES])
        self.int_lim = np.array([p[f"MC_{s}_INT_LIM"] for _, s in self.AXES])
        self.integral = np.zeros(3)
        self.accel = np.zeros(3)
        self._w_prev: np.ndarray | None = None
        self.sat_pos = np.zeros(3, dtype=bool)
        self.sat_neg = np.zeros(3, dtype=bool)

    def reset(self) -> None:
        self.integral[:] = 0.0
        self._w_prev = None
        self.accel[:] = 0.0

    def update(self, w, rate_sp, dt: float) -> np.ndarray:
        w = np.asarray(w, dtype=float)
        if self._w_prev is not None and dt > 0.0:
            alpha = 1.0 - math.exp(-2.0 * math.pi * DGYRO_CUTOFF_HZ * dt)
            self.accel += alpha * ((w - self._w_prev) / dt - self.accel)
        self._w_prev = w.copy()
        e = rate_sp - w
        torque = self.P * e + self.integral - self.D * self.accel + self.FF * rate_sp
        # Integrator after the output, as RateControl::updateIntegral.
        for i in range(3):
            if (self.sat_pos[i] and e[i] > 0.0) or (self.sat_neg[i] and e[i] < 0.0):
                continue
            f = max(0.0, 1.0 - (e[i] / I_FACTOR_RATE) ** 2)
            v = self.integral[i] + f * self.I[i] * e[i] * dt
            if math.isfinite(v):
                self.integral[i] = min(self.int_lim[i], max(-self.int_lim[i], v))
        return torque


class SequentialDesaturation:
    """``ControlAllocationSequentialDesaturation`` with ``MC_AIRMODE`` 0 (motors in [0, 1])."""

    def __init__(self, E: np.ndarray):
        self.E = E
        self.mix, self.scale = allocation_scales(E)
        self.n = E.shape[1]
        self.act_min = np.zeros(self.n)
        self.act_max = np.ones(self.n)

    def _gain(self, vec, sp, act_max) -> float:
        k_min = k_max = 0.0
        for i in range(self.n):
            if abs(vec[i]) < np.finfo(np.float32).eps:
                continue
            if sp[i] < self.act_min[i]:
                k = (self.act_min[i] - sp[i]) / vec[i]
                k_min, k_max = min(k_min, k), max(k_max, k)
            if sp[i] > act_max[i]:
                k = (act_max[i] - sp[i]) / vec[i]
                k_min, k_max = min(k_min, k), max(k_max, k)
        return k_min + k_max

    def _desaturate(self, sp, vec, increase_only=False, act_max=None) -> None:
        act_max = self.act_max if act_max is None else act_max
        g = self._gain(vec, sp, act_max)
        if increase_only and g < 0.0:
            return
        sp += g * vec
        sp += 0.5 * self._gain(vec, sp, act_max) * vec

    def allocate(self, c: np.ndarray) -> np.ndarray:
        """Relative rotor thrusts in [0, 1] for normalised ``c = [torque(3), thrust(3)]``."""
        m = self.mix
        sp = m[:, 0] * c[0] + m[:, 1] * c[1] + m[:, 3] * c[3] + m[:, 4] * c[4] + m[:, 5] * c[5]
        self._desaturate(sp, m[:, 5].copy(), increase_only=True)
        self._desaturate(sp, m[:, 0].copy())
        self._desaturate(sp, m[:, 1].copy())
        sp += m[:, 2] * c[2]
        wide = self.act_max + (self.act_max - self.act_min) * MINIMUM_YAW_MARGIN
        self._desaturate(sp, m[:, 2].copy(), act_max=wide)
        self._desaturate(sp, m[:, 5].copy(), increase_only=True)
        return np.clip(sp, self.act_min, self.act_max)

    def normalised_achieved(self, sp: np.ndarray) -> np.ndarray:
        """The control the clipped setpoint achieves, in the normalised units."""
        return (self.E @ sp) * self.scale


def motor_command(rel_thrust: np.ndarray, thr_mdl_fac: float) -> np.ndarray:
    """PX4's output stage: relative thrust -> motor command for ``THR_MDL_FAC`` in (0, 1]."""
    a = float(thr_mdl_fac)
    if not 0.0 < a <= 1.0:
        return np.asarray(rel_thrust, dtype=float)
    b = 1.0 - a
    t = np.maximum(np.asarray(rel_thrust, dtype=float), 0.0)
    return -b / (2 * a) + np.sqrt(b * b / (4 * a * a) + t / a)


class Px4Multicopter:
    """Attitude P, rate PID and allocator of PX4 >= 1.14 from a parameter set.

    ``step(q, w, q_sp, thrust_body, dt)``: estimate attitude ``q`` ([w, x, y, z], B to
    W), body rates ``w`` (rad/s), attitude setpoint ``q_sp``, normalised 3-D thrust
    ``thrust_body`` and period ``dt`` (s) -> the motor commands in [0, 1].
    """

    def __init__(self, params: dict[str, float]):
        p = dict(_DEFAULTS)
        p.update(params)
        self.att = AttitudeControl(p)
        self.rate = RateControl(p)
        self.alloc = SequentialDesaturation(px4_effectiveness(p))
        self.thr_mdl_fac = float(p.get("THR_MDL_FAC", 0.0))
        self.last_torque_sp = np.zeros(3)
        self.last_rel_thrust = np.zeros(self.alloc.n)

    def reset(self) -> None:
        self.rate.reset()

    def step(self, q, w, q_sp, thrust_body, dt: float) -> np.ndarray:
        rate_sp = self.att.update(q, q_sp)
        torque = self.rate.update(w, rate_sp, dt)
        c = np.concatenate((torque, np.asarray(thrust_body, dtype=float)))
        rel = self.alloc.allocate(c)
        unallocated = torque - self.alloc.normalised_achieved(rel)[:3]
        # ControlAllocator's torque_setpoint_achieved: |unallocated|^2 < 1e-6
        achieved = float(unallocated @ unallocated) < 1e-6
        eps = np.finfo(np.float32).eps
        self.rate.sat_pos = (unallocated > eps) & (not achieved)
        self.rate.sat_neg = (unallocated < -eps) & (not achieved)
        self.last_torque_sp = torque
        self.last_rel_thrust = rel
        return motor_command(rel, self.thr_mdl_fac)
