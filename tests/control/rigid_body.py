"""A small rigid-body integrator for closed-loop tests (not the harness's physics)."""

import numpy as np

from align_agent.control import VehicleState
from align_agent.geometry import GRAVITY_M_S2, axis_angle_to_rot

G_W = np.array([0.0, 0.0, GRAVITY_M_S2])


def integrate_rotation(R, w_B, dt):
    n = np.linalg.norm(w_B)
    if n < 1e-12:
        return R
    R = R @ axis_angle_to_rot(w_B / n, n * dt)
    u, _, vt = np.linalg.svd(R)  # stay on SO(3)
    return u @ vt


def free_step(s: VehicleState, w_B: np.ndarray, mass, J, dt) -> VehicleState:
    """Semi-implicit Euler of a free rigid body under body wrench ``w_B`` plus gravity."""
    R = s.R_W_B
    v_W = s.v_W + dt * (R @ w_B[:3] / mass + G_W)
    w = s.w_B + dt * np.linalg.solve(J, w_B[3:] - np.cross(s.w_B, J @ s.w_B))
    R_new = integrate_rotation(R, w, dt)
    return VehicleState.from_world_velocity(s.t + dt, s.p_W + dt * v_W, v_W, R_new, w)


def pivot_step(s: VehicleState, w_B, tau_d_B, mass, J, r_foot_B, P_W, dt) -> VehicleState:
    """The body rotating about a foot pinned at ``P_W`` (ideal non-slipping pivot)."""
    r = np.asarray(r_foot_B)
    J_P = J + mass * (r @ r * np.eye(3) - np.outer(r, r))
    f = w_B[:3] + mass * s.R_W_B.T @ G_W
    tau = w_B[3:] + tau_d_B + np.cross(-r, f)
    w = s.w_B + dt * np.linalg.solve(J_P, tau - np.cross(s.w_B, J_P @ s.w_B))
    R_new = integrate_rotation(s.R_W_B, w, dt)
    p = P_W - R_new @ r
    v_B = np.cross(w, -r)
    return VehicleState(s.t + dt, p, v_B, R_new, w)
