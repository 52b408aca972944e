"""6-DoF rigid body: state and one integration step.

State: ``p_W`` (m, NED), ``v_W`` (m/s), quaternion ``q`` ([w,x,y,z], B->W),
``w_B`` (rad/s, FRD), about the *true* centre of mass.  Semi-implicit
Euler: velocity first, then position from the mean velocity for the smooth
forces (exact under a constant force, so free fall keeps its energy) and
from the new velocity for the stiff contact force (symplectic Euler, so a
contact spring neither gains nor loses energy over time); the attitude by an
exact quaternion exponential of the new rate (symplectic for contact
torques too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from align_agent.geometry import GRAVITY_M_S2, quat_mul
from align_agent.geometry import rot_to_quat as geometry_rot_to_quat
from align_agent.geometry import unit_quat_to_rot as quat_to_rot

G_W = np.array([0.0, 0.0, GRAVITY_M_S2])
_G = float(GRAVITY_M_S2)


def as_floats(v) -> list:
    """A vector (array or sequence) as a list of Python floats."""
    return v.tolist() if isinstance(v, np.ndarray) else [float(c) for c in v]


def cross3(a, b) -> np.ndarray:
    """Cross product of two 3-vectors; np.cross costs ~10 us a call, this ~1 us."""
    a0, a1, a2 = a.tolist() if hasattr(a, "tolist") else a
    b0, b1, b2 = b.tolist() if hasattr(b, "tolist") else b
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def rot_to_quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """:func:`align_agent.geometry.rot_to_quat` as a tuple of floats (the body's state)."""
    return tuple(float(c) for c in geometry_rot_to_quat(R))


@dataclass
class BodyState:
    p_W: np.ndarray
    v_W: np.ndarray
    q: tuple[float, float, float, float]
    w_B: np.ndarray

    def copy(self) -> BodyState:
        return BodyState(self.p_W.copy(), self.v_W.copy(), tuple(self.q), self.w_B.copy())

    @property
    def R_W_B(self) -> np.ndarray:
        return quat_to_rot(self.q)


class RigidBody:
    """Mass ``m`` (kg) and inertia ``J`` (3x3, kg m^2, B, about the CoM)."""

    def __init__(self, mass: float, J: np.ndarray):
        self.m = float(mass)
        self.J = np.array(J, dtype=float)
        self.J_inv = np.linalg.inv(self.J)
        self._J, self._J_inv = self.J.tolist(), self.J_inv.tolist()

    def step(self, s: BodyState, f_W: np.ndarray, tau_B: np.ndarray, dt: float, f_stiff_W=None) -> None:
        """Advance ``s`` in place by ``dt`` under world force ``f_W`` (gravity
        excluded, N), stiff (contact) force ``f_stiff_W`` (N, W) and body torque
        ``tau_B`` (N m)."""
        p, v, s.q, w = self.step_floats(
            s.p_W.tolist(),
            s.v_W.tolist(),
            s.q,
            s.w_B.tolist(),
            as_floats(f_W),
            as_floats(tau_B),
            dt,
            None if f_stiff_W is None else as_floats(f_stiff_W),
        )
        s.p_W, s.v_W, s.w_B = np.array(p), np.array(v), np.array(w)

    def step_floats(self, p, v, q, w, f_W, tau_B, dt: float, f_stiff_W=None) -> tuple:
        """:meth:`step` on a state of Python floats (``p``, ``v``, ``w`` 3-sequences, ``q``
        a 4-tuple); returns the new ``(p, v, q, w)`` as tuples. For 3-vectors several
        times cheaper than numpy calls (the plant's sub-steps)."""
        fx, fy, fz = f_W
        k = dt / self.m
        vx, vy, vz = v
        ux, uy, uz = vx + k * fx, vy + k * fy, vz + k * (fz + self.m * _G)
        px, py, pz = p
        h = 0.5 * dt
        if f_stiff_W is not None:
            sx, sy, sz = f_stiff_W
            cx, cy, cz = k * sx, k * sy, k * sz
            ux, uy, uz = ux + cx, uy + cy, uz + cz
            # mean velocity for the smooth part, new velocity for the stiff part
            px, py, pz = px + h * cx, py + h * cy, pz + h * cz
        v_new = (ux, uy, uz)
        p_new = (px + h * (vx + ux), py + h * (vy + uy), pz + h * (vz + uz))
        w0, w1, w2 = w
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = self._J
        j0, j1, j2 = a00 * w0 + a01 * w1 + a02 * w2, a10 * w0 + a11 * w1 + a12 * w2, a20 * w0 + a21 * w1 + a22 * w2
        t0, t1, t2 = tau_B
        e0, e1, e2 = t0 - (w1 * j2 - w2 * j1), t1 - (w2 * j0 - w0 * j2), t2 - (w0 * j1 - w1 * j0)
        (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = self._J_inv
        wx = w0 + dt * (b00 * e0 + b01 * e1 + b02 * e2)
        wy = w1 + dt * (b10 * e0 + b11 * e1 + b12 * e2)
        wz = w2 + dt * (b20 * e0 + b21 * e1 + b22 * e2)
        n = math.sqrt(wx * wx + wy * wy + wz * wz)
        if n > 1e-12:
            half = 0.5 * n * dt
            c = math.sin(half) / n
            q = quat_mul(q, (math.cos(half), wx * c, wy * c, wz * c))
            norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            q = (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)
        return p_new, v_new, q, (wx, wy, wz)
