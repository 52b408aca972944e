"""Condition interlocks for PUSH (DESIGN §5.2): pure checks with the numbers."""

from __future__ import annotations

import math

import numpy as np

from .. import conditions as cond
from ..allocation.envelope import PushEnvelope
from ..config.model import Config


def com_lever(cfg: Config) -> float:
    """The CoM's distance from the tip circle along the end-effector axis, m."""
    ee = cfg.end_effector
    a = np.asarray(ee.axis, dtype=float)
    r = np.asarray(ee.position, dtype=float) - np.asarray(cfg.vehicle.com_offset, dtype=float)
    return abs(float(a @ r)) / float(np.linalg.norm(a))


def condition2_torque(cfg: Config) -> float:
    """The disturbance (N m) Condition 2 is checked against: ``contact.tau_d_max`` plus
    ``contact.lateral_force_max`` times :func:`com_lever`."""
    return cond.disturbance_torque(cfg.contact.tau_d_max, com_lever(cfg), cfg.contact.lateral_force_max)


def push_denial(cfg: Config, force_n: float) -> str | None:
    """Why a push of ``force_n`` (N) must be denied, or None when allowed.

    Condition 1 depends on the configured friction, Condition 2 on the
    asked force.  ``interlocks.allow_unsafe`` lifts both (as the paper's
    deliberate failure experiments did); the limit on ``limits.max_force``
    always applies.
    """
    if not math.isfinite(force_n) or force_n <= 0.0:
        return f"PUSH denied: force must be > 0 N, asked {force_n:.1f} N"
    if force_n > cfg.limits.max_force:
        return f"PUSH denied: {force_n:.1f} N exceeds limits.max_force {cfg.limits.max_force:.1f} N"
    if cfg.interlocks.allow_unsafe:
        return None
    c = cfg.contact
    beta = math.radians(c.beta_max_deg)
    if not cond.condition1(beta, c.mu_s, c.eta):
        return f"PUSH denied: Condition 1 needs mu_S >= {cond.min_mu_s(beta, c.eta):.2f}, configured {c.mu_s:.2f}"
    tau = condition2_torque(cfg)
    if not cond.condition2(force_n, beta, cfg.end_effector.d_r, tau):
        need = cond.min_force(beta, cfg.end_effector.d_r, tau)
        return f"PUSH denied: Condition 2 needs >= {need:.1f} N, asked {force_n:.1f} N"
    return None


def envelope_denial(env: PushEnvelope, R_W_B: np.ndarray, force_n: float, upper_n: float) -> str | None:
    """Why a steady push of ``force_n`` N at attitude ``R_W_B`` leaves the rotors too little
    range (``limits.control_margin``), naming the largest push that would be accepted; or None.
    Rotors are numbered from 0, as ``align-agent allocate`` prints them."""
    room = env.headroom(R_W_B, force_n)
    if room.share >= env.margin:
        return None
    best = env.max_force(R_W_B, upper_n)
    return (
        f"PUSH denied: {force_n:.1f} N leaves rotor {room.rotor} {max(0.0, room.share) * 100:.0f} % of its "
        f"range, limits.control_margin {env.margin * 100:.0f} %: at most {best:.1f} N at this attitude"
    )


def tilt_limit(cfg: Config) -> tuple[float, str]:
    """The runtime tilt abort (rad) and what sets it.

    The design interlock (Condition 1 with the safety factor η, at PUSH and in
    ``check``) decides whether a push may start; this limit is where the feet
    physically begin to slide: Condition 1 at η = 1 with the configured μ_S,
    less ``limits.tilt_margin_deg`` (pivot overshoot and the attitude estimate's
    error), and never beyond ``limits.max_tilt_deg``.  With
    ``interlocks.allow_unsafe`` the operator has accepted that the friction may
    not hold, so only ``limits.max_tilt_deg`` applies.
    """
    lim = cfg.limits
    by_config = math.radians(lim.max_tilt_deg)
    if cfg.interlocks.allow_unsafe:
        return by_config, "limits.max_tilt_deg (interlocks.allow_unsafe)"
    by_friction = cond.max_beta_for_friction(cfg.contact.mu_s, 1.0) - math.radians(lim.tilt_margin_deg)
    if by_friction < by_config:
        return max(0.0, by_friction), "Condition 1 at eta 1 (contact.mu_s) less limits.tilt_margin_deg"
    return by_config, "limits.max_tilt_deg"


def push_parameter(value: float, default: float, name: str, unit: str, upper: float, upper_key: str):
    """One PUSH parameter: ``(value, None)`` or ``(None, why)``.

    MAVLink's convention for an unset parameter: 0 and NaN mean ``default``.
    Anything else must be finite, positive and at most ``upper``.
    """
    if value == 0.0 or math.isnan(value):
        return default, None
    if not math.isfinite(value) or value <= 0.0:
        return None, f"PUSH denied: {name} must be > 0 {unit} (0 = default), asked {value:g}"
    if value > upper:
        return None, f"PUSH denied: {name} {value:g} {unit} exceeds {upper_key} {upper:g}"
    return value, None
