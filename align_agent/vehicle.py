"""The vehicle and end-effector model derived from the configuration.

Everything here is expressed about the centre of mass (the origin of B), in
B coordinates (FRD).  Arrays are read-only: the model is shared by the
controller, the allocator and the tools.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config.model import Config
from .geometry import default_x_hint, orthonormal_frame


def _ro(a) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class EndEffectorModel:
    """End-effector geometry about the CoM.

    Attributes
    ----------
    a_B : (3,) unit EE axis, towards the surface.
    R_B_E : (3, 3) columns x_E, y_E, z_E (= a_B) in B.
    r_cc_B : (3,) m, tip-circle centre CC.
    r_feet_B : (3, 3) m, row j = nominal contact point of foot j+1 (on the tip plane).
    d_r : m, foot-circle radius.  foot_radius : m, sphere radius of a foot.
    """

    a_B: np.ndarray
    R_B_E: np.ndarray
    r_cc_B: np.ndarray
    r_feet_B: np.ndarray
    d_r: float
    foot_radius: float


@dataclass(frozen=True)
class RotorSet:
    """Rotor geometry about the CoM, one row per output channel."""

    r_B: np.ndarray  # (n, 3) m
    u_B: np.ndarray  # (n, 3) unit thrust axes (zero tilt for tiltable arms)
    spin: np.ndarray  # (n,) +-1
    c: np.ndarray  # (n,) m, torque/thrust ratio
    t_min: np.ndarray  # (n,) N
    t_max: np.ndarray  # (n,) N
    tilt_axis_B: np.ndarray | None  # (n, 3) for tiltable arms
    tilt_range: np.ndarray | None  # (n,) rad

    @property
    def n(self) -> int:
        return self.r_B.shape[0]


@dataclass(frozen=True)
class VehicleModel:
    mass: float  # kg
    J: np.ndarray  # (3, 3) kg m^2
    rotors: RotorSet
    ee: EndEffectorModel
    thrust_curve_k: float
    allocator: str

    @property
    def M(self) -> np.ndarray:
        """6x6 mass matrix diag(m I3, J)."""
        M = np.zeros((6, 6))
        M[:3, :3] = self.mass * np.eye(3)
        M[3:, 3:] = self.J
        return M


def effectiveness(r_B: np.ndarray, u_B: np.ndarray, spin: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Allocation matrix A (6 x n): column i = ``[u_i; r_i x u_i + s_i c_i u_i]`` (DESIGN §4)."""
    torque = np.cross(r_B, u_B) + (spin * c)[:, None] * u_B
    return np.vstack((u_B.T, torque.T))


def foot_points(R_B_E: np.ndarray, r_cc_B: np.ndarray, d_r: float, first_foot_rad: float) -> np.ndarray:
    """Contact points (3, 3) of the three feet, 120 deg apart on the tip circle."""
    pts = []
    for j in range(3):
        phi = first_foot_rad + j * 2.0 * math.pi / 3.0
        pts.append(r_cc_B + d_r * (math.cos(phi) * R_B_E[:, 0] + math.sin(phi) * R_B_E[:, 1]))
    return np.array(pts)


def build(cfg: Config) -> VehicleModel:
    """Vehicle model about the CoM from a validated :class:`Config`."""
    v, e = cfg.vehicle, cfg.end_effector
    com = np.array(v.com_offset)
    rot = v.rotors
    tiltable = v.allocator == "tiltable_arm"
    rotors = RotorSet(
        r_B=_ro([np.array(r.position) - com for r in rot]),
        u_B=_ro([np.array(r.axis) / np.linalg.norm(r.axis) for r in rot]),
        spin=_ro([r.spin for r in rot]),
        c=_ro([r.torque_ratio for r in rot]),
        t_min=_ro([r.thrust_min for r in rot]),
        t_max=_ro([r.thrust_max for r in rot]),
        tilt_axis_B=_ro([np.array(r.tilt_axis) / np.linalg.norm(r.tilt_axis) for r in rot]) if tiltable else None,
        tilt_range=_ro([math.radians(r.tilt_range_deg) for r in rot]) if tiltable else None,
    )
    a_B = np.array(e.axis) / np.linalg.norm(e.axis)
    hint = np.array(e.x_axis) if e.x_axis is not None else default_x_hint(a_B)
    R_B_E = orthonormal_frame(a_B, hint)
    r_cc = np.array(e.position) - com
    ee = EndEffectorModel(
        a_B=_ro(a_B),
        R_B_E=_ro(R_B_E),
        r_cc_B=_ro(r_cc),
        r_feet_B=_ro(foot_points(R_B_E, r_cc, e.d_r, math.radians(e.first_foot_deg))),
        d_r=e.d_r,
        foot_radius=e.foot_radius,
    )
    return VehicleModel(
        mass=v.mass,
        J=_ro(v.inertia),
        rotors=rotors,
        ee=ee,
        thrust_curve_k=v.thrust_curve_k,
        allocator=v.allocator,
    )
