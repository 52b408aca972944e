"""The ``attitude_thrust`` output (PX4 >= 1.14): the hybrid wrench as an attitude
setpoint and a normalised 3-D body thrust (SET_ATTITUDE_TARGET, DESIGN §10).

PX4's attitude and rate loops make the torque, so the torque part of the
hybrid law becomes an attitude setpoint:

- free flight, APPROACH, RELEASING (``s_ang = 0``): the held attitude;
- while roll and pitch about ``x_E``, ``y_E`` are released (``s_ang = 1``): the
  estimate on those two axes, so PX4's attitude loop adds no stiffness there,
  with the rotation about the EE axis ``a`` still held.  Between the two the
  released part is blended by ``s_ang``.

Decomposition: ``E = R_ref^T R`` is split into a swing ``S`` (about an axis
normal to ``a_B``) and a twist ``T`` (about ``a_B``), ``E = S T``.  The setpoint
``R_sp = R_ref S^s_ang`` leaves, at ``s_ang = 1``, only the twist as error:
``R_sp^T R = T``.

The force part becomes ``thrust_body = f_B * thrust_scale``, where
``thrust_scale`` (1/N) is the normalisation PX4's allocator computes for the
``CA_ROTOR*`` geometry (:func:`align_agent.px4.thrust_scale`), derived here from
the same values ``align-agent px4-params`` writes.  MAVLink calls thrust_body
"normalised to -1 .. 1", but PX4 passes it to the allocator unclipped, and on a
tilted-rotor vehicle the normalisation's unit is less than the weight (paper-hex:
1 = 31.7 N, hover = 41.2 N, i.e. ``thrust_body[2] = -1.30``).  Clipping at 1 would
not even hover, so each component is bounded by the whole vehicle's thrust
(``thrust_scale * sum(CT)``) instead (docs/px4.md).  Pure.
"""

from __future__ import annotations

import math

import numpy as np

from ..config import ConfigError
from ..config.model import Config
from ..geometry import quat_mul, quat_to_rot, rot_to_quat
from ..px4 import px4_params, thrust_scale

# SET_ATTITUDE_TARGET type_mask: body rates ignored, 3-D thrust_body used (bit 32).
# PX4 refreshes offboard only from setpoints that carry thrust (PX4 PR #27627): always set.
TYPE_MASK_BODY_RATES_IGNORE = 1 | 2 | 4
TYPE_MASK_THRUST_BODY_SET = 32
TYPE_MASK = TYPE_MASK_BODY_RATES_IGNORE | TYPE_MASK_THRUST_BODY_SET


def swing_twist(q, a) -> tuple[tuple, tuple]:
    """``q = swing * twist`` with the twist about unit axis ``a`` (both [w, x, y, z])."""
    w, x, y, z = (float(c) for c in q)
    d = x * a[0] + y * a[1] + z * a[2]
    tw = (w, d * a[0], d * a[1], d * a[2])
    n = math.sqrt(sum(c * c for c in tw))
    tw = (1.0, 0.0, 0.0, 0.0) if n < 1e-12 else tuple(c / n for c in tw)
    swing = quat_mul((w, x, y, z), (tw[0], -tw[1], -tw[2], -tw[3]))
    return swing, tw


def _qpow(q, s: float):
    """``q^s`` for a unit quaternion (the same axis, ``s`` times the angle)."""
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    v = math.sqrt(x * x + y * y + z * z)
    if v < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    half = math.atan2(v, w) * s
    k = math.sin(half) / v
    return (math.cos(half), x * k, y * k, z * k)


def attitude_setpoint(R_W_B: np.ndarray, R_ref: np.ndarray, a_B, s_ang: float) -> np.ndarray:
    """Attitude setpoint ``[w, x, y, z]`` (B to W): ``R_ref`` with the swing about axes
    normal to ``a_B`` taken from the estimate ``R_W_B`` by the fraction ``s_ang`` in [0, 1]."""
    if s_ang <= 0.0:
        return rot_to_quat(R_ref)
    swing, _ = swing_twist(rot_to_quat(R_ref.T @ R_W_B), a_B)
    R_sp = R_ref @ quat_to_rot(_qpow(swing, min(1.0, s_ang)))
    return rot_to_quat(R_sp)


class AttitudeThrustOutput:
    """SET_ATTITUDE_TARGET fields for one cycle, for the config's vehicle.

    ``thrust_scale`` (1/N) comes from the ``CA_ROTOR*`` set :func:`align_agent.px4.px4_params`
    generates; a vehicle PX4's rotor geometry cannot describe (tiltable arms) is a config error.
    """

    def __init__(self, cfg: Config):
        try:
            rows = px4_params(cfg, "1.15")
        except ValueError as e:
            raise ConfigError("links.fc_output", f"attitude_thrust needs PX4's rotor geometry: {e}") from None
        values = {name: value for name, value, _ in rows}
        self.thrust_scale = thrust_scale(values)
        n = int(values["CA_ROTOR_COUNT"])
        self.limit = self.thrust_scale * sum(values[f"CA_ROTOR{i}_CT"] for i in range(n))

    def setpoint(self, R_W_B: np.ndarray, R_ref: np.ndarray, a_B, s_ang: float, f_B) -> tuple[list, list]:
        """``(q [w, x, y, z], thrust_body [3])`` for estimate ``R_W_B``, held attitude ``R_ref``,
        EE axis ``a_B``, release fraction ``s_ang`` and body force ``f_B`` (N)."""
        q = attitude_setpoint(R_W_B, R_ref, a_B, s_ang)
        k, lim = self.thrust_scale, self.limit
        t = [min(lim, max(-lim, float(c) * k)) for c in f_B]
        return [float(c) for c in q], t
