"""Small rigid-body helpers: rotations, quaternions, hat/vee.

Conventions (DESIGN §2): quaternions are ``[w, x, y, z]``, Hamilton, and
rotate body (B) coordinates into world (W) coordinates, so
``v_W = R_W_B @ v_B``.  All functions are pure and allocation-light; they are
called inside the control cycle.
"""

from __future__ import annotations

import math

import numpy as np

GRAVITY_M_S2 = 9.80665
"""Standard gravity, m/s^2.  In NED the gravity vector is ``[0, 0, +g]``."""


def clip(x, lo, hi, out: np.ndarray | None = None) -> np.ndarray:
    """``np.clip(x, lo, hi, out=out)`` without its Python-level wrapper, which costs more
    than the clipping on the few elements of a per-cycle vector."""
    return np.minimum(np.maximum(x, lo, out=out), hi, out=out)


def hat(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix ``[v]x`` such that ``hat(a) @ b == cross(a, b)``."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    return np.array(((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0)))


def vee(m: np.ndarray) -> np.ndarray:
    """Inverse of :func:`hat` for a skew-symmetric 3x3 matrix."""
    return np.array((m[2, 1], m[0, 2], m[1, 0]))


def cross(a, b) -> np.ndarray:
    """3-vector cross product; faster than ``np.cross`` for single vectors."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def quat_mul(a, b) -> tuple[float, float, float, float]:
    """Hamilton product ``a * b`` of quaternions ``[w, x, y, z]`` (floats in, a tuple out)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_to_rot(q) -> np.ndarray:
    """Rotation matrix ``R_W_B`` from a unit quaternion ``[w, x, y, z]``.

    The quaternion is normalised first, so slightly denormalised estimator
    output is accepted.
    """
    w, x, y, z = (float(c) for c in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n == 0.0 or not math.isfinite(n):
        raise ValueError("quaternion has zero or non-finite norm")
    return unit_quat_to_rot((w / n, x / n, y / n, z / n))


def unit_quat_to_rot(q) -> np.ndarray:
    """:func:`quat_to_rot` of a quaternion already of unit norm (not checked: the plant's
    integrator keeps its own at unit norm, and calls this every step)."""
    return np.array(unit_quat_to_rows(q))


def unit_quat_to_rows(q) -> tuple:
    """:func:`unit_quat_to_rot` as three row tuples of Python floats (no array: for loops
    that work on floats)."""
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` (w >= 0) from a rotation matrix."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0.0:
        s = math.sqrt(t + 1.0) * 2.0
        q = (0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s)
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2.0
        q = ((R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s)
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2.0
        q = ((R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s)
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2.0
        q = ((R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s)
    qa = np.array(q)
    return -qa if qa[0] < 0 else qa


def axis_angle_to_rot(axis, angle_rad: float) -> np.ndarray:
    """Rotation matrix of ``angle_rad`` about the unit vector ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = hat(a)
    return np.eye(3) + math.sin(angle_rad) * K + (1.0 - math.cos(angle_rad)) * (K @ K)


def blend_rotation(R0: np.ndarray, R1: np.ndarray, s: float) -> np.ndarray:
    """The rotation a fraction ``s`` (0..1) of the way from ``R0`` to ``R1`` along the geodesic."""
    E = R0.T @ R1
    c = max(-1.0, min(1.0, 0.5 * (float(np.trace(E)) - 1.0)))
    ang = math.acos(c)
    if ang < 1e-9 or s >= 1.0:
        return np.array(R1)
    axis = vee(E - E.T)
    n = float(np.linalg.norm(axis))
    if n < 1e-12:
        # The trace says a small angle that the skew part rounds to nothing (or a half
        # turn, which has no skew part): R1 itself, never a NaN axis.
        return np.array(R1)
    return R0 @ axis_angle_to_rot(axis / n, s * ang)


def euler_to_rot(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``R_W_B`` from aerospace ZYX Euler angles (rad): yaw, then pitch, then roll."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        (
            (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr),
        )
    )


def yaw_of(R: np.ndarray) -> float:
    """ZYX yaw (rad) of ``R_W_B``."""
    return math.atan2(R[1, 0], R[0, 0])


def orthonormal_frame(z_axis, x_hint) -> np.ndarray:
    """Columns ``[x, y, z]`` of a right-handed frame with ``z = z_axis``.

    ``x`` is ``x_hint`` with its component along ``z`` removed.  Raises
    ``ValueError`` if the hint is (nearly) parallel to the axis.
    """
    z = np.asarray(z_axis, dtype=float)
    z = z / np.linalg.norm(z)
    x = np.asarray(x_hint, dtype=float)
    x = x - (x @ z) * z
    n = np.linalg.norm(x)
    if n < 1e-6:
        raise ValueError("x hint is parallel to the z axis")
    x = x / n
    return np.column_stack((x, np.cross(z, x), z))


def default_x_hint(z_axis) -> np.ndarray:
    """The body axis least aligned with ``z_axis``: a deterministic x hint."""
    z = np.abs(np.asarray(z_axis, dtype=float))
    return np.eye(3)[int(np.argmin(z))]
