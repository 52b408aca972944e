"""The paper's passive-aligning design conditions (section IV), as pure functions.

Symbols follow the paper:

- ``beta`` (rad): angle between the driving force ``f_B`` (along the
  end-effector axis) and the inward surface normal ``-n``.
- ``mu_lim(|beta|) = tan|beta| * sqrt(1 + 3 / (1 - 3 sin^2|beta|))``: upper
  bound of the contact force ratio ``|f_C^t| / |f_C^n|`` while pivoting
  (eq. mulim).
- Condition 1 (friction): ``mu_lim(|beta|max) <= eta * mu_S``.
- Condition 2 (rotation): ``|f_B| sqrt(1 - 3 sin^2|beta|max) d_r / 2 > |tau_d|max``.

:func:`disturbance_torque` widens the paper's ``|tau_d|max`` by the moment, about
the tip circle, of a force across the end-effector axis at the CoM that the
controller does not see in contact (docs/conditions.md, "The lateral force").

The bound only exists while ``1 - 3 sin^2|beta| > 0``, i.e. ``|beta| <``
:data:`BETA_DOMAIN_RAD` (about 35.26 deg); outside that the functions raise
:class:`DomainError` instead of returning NaN.  Angles are radians; forces N;
lengths m; torques N m.
"""

from __future__ import annotations

import math

BETA_DOMAIN_RAD = math.asin(1.0 / math.sqrt(3.0))
"""Largest |beta| (exclusive) for which the paper's bounds are defined, rad."""


class DomainError(ValueError):
    """An input is outside the domain where the paper's conditions hold."""


def _check_beta(beta_rad: float) -> float:
    b = abs(float(beta_rad))
    if not math.isfinite(b):
        raise DomainError(f"beta must be finite, got {beta_rad!r}")
    if b >= BETA_DOMAIN_RAD:
        raise DomainError(
            f"|beta| = {math.degrees(b):.2f} deg is outside the domain of the conditions "
            f"(1 - 3 sin^2|beta| must be > 0, i.e. |beta| < {math.degrees(BETA_DOMAIN_RAD):.2f} deg)"
        )
    return b


def _check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        need = ">= 0" if allow_zero else "> 0"
        raise DomainError(f"{name} must be finite and {need}, got {value!r}")
    return v


def cos_theta_max(beta_rad: float) -> float:
    """Lower bound of ``cos(theta_max) = sqrt(1 - 3 sin^2|beta|)`` (eq. max_theta)."""
    b = _check_beta(beta_rad)
    return math.sqrt(1.0 - 3.0 * math.sin(b) ** 2)


def mu_lim(beta_rad: float) -> float:
    """Upper bound of the contact force ratio while pivoting at ``|beta|`` (eq. mulim)."""
    b = _check_beta(beta_rad)
    s2 = math.sin(b) ** 2
    return math.tan(b) * math.sqrt(1.0 + 3.0 / (1.0 - 3.0 * s2))


def condition1(beta_max_rad: float, mu_s: float, eta: float) -> bool:
    """Condition 1: ``mu_lim(|beta|max) <= eta * mu_S``."""
    _check_positive("mu_s", mu_s)
    _check_eta(eta)
    return mu_lim(beta_max_rad) <= eta * mu_s


def condition2(force_n: float, beta_max_rad: float, d_r_m: float, tau_d_max_nm: float) -> bool:
    """Condition 2: ``|f_B| sqrt(1 - 3 sin^2|beta|max) d_r / 2 > |tau_d|max``."""
    f = _check_positive("force", force_n, allow_zero=True)
    d = _check_positive("d_r", d_r_m)
    t = _check_positive("tau_d_max", tau_d_max_nm, allow_zero=True)
    return f * cos_theta_max(beta_max_rad) * d / 2.0 > t


def disturbance_torque(tau_d_max_nm: float, lever_m: float = 0.0, lateral_force_n: float = 0.0) -> float:
    """The torque (N m) Condition 2 must exceed: ``|tau_d|max + lever * F_lat``.

    ``lever_m``: the CoM's distance from the tip circle along the end-effector axis,
    m; ``lateral_force_n``: the largest force across that axis at the CoM that the
    controller leaves unopposed in contact, N.  Its moment about the touching feet
    acts on the released axes just as ``tau_d`` does.
    """
    t = _check_positive("tau_d_max", tau_d_max_nm, allow_zero=True)
    lev = _check_positive("lever", lever_m, allow_zero=True)
    f = _check_positive("lateral_force", lateral_force_n, allow_zero=True)
    return t + lev * f


def face_clearance(d_r_m: float, foot_radius_m: float, face_radius_m: float | None, protrusion_m: float) -> float:
    """Tilt (rad) about the edge between two feet at which the EE face meets a flat surface.

    The face is a disc of ``face_radius_m`` whose plane is ``protrusion_m`` behind the
    foot tips; the feet are spheres of ``foot_radius_m`` on a circle of ``d_r_m`` (all m).
    About that edge (``d_r / 2`` from the centre) the rim is ``L = face_radius - d_r / 2``
    beyond it and ``h = protrusion - foot_radius`` behind the spheres' centres, and it
    reaches the surface where ``foot_radius + h cos(t) = L sin(t)``.  That edge is the
    worst direction: about a single foot the rim is only ``face_radius - d_r`` beyond the
    pivot and clears a steeper tilt.  ``pi / 2`` when there is no face (None) or it lies
    within the edge.
    """
    d = _check_positive("d_r", d_r_m)
    rho = _check_positive("foot_radius", foot_radius_m, allow_zero=True)
    if face_radius_m is None:
        return math.pi / 2.0
    L = _check_positive("face_radius", face_radius_m) - d / 2.0
    h = _check_positive("protrusion", protrusion_m, allow_zero=True) - rho
    if L <= 0.0:
        return math.pi / 2.0
    r = math.hypot(h, L)
    return min(math.pi / 2.0, math.atan2(h, L) + math.asin(min(1.0, rho / r)))


def _check_eta(eta: float) -> float:
    e = float(eta)
    if not (math.isfinite(e) and 0.0 < e <= 1.0):
        raise DomainError(f"eta must be in (0, 1], got {eta!r}")
    return e


def min_mu_s(beta_max_rad: float, eta: float) -> float:
    """Smallest static friction coefficient meeting Condition 1."""
    return mu_lim(beta_max_rad) / _check_eta(eta)


def min_force(beta_max_rad: float, d_r_m: float, tau_d_max_nm: float) -> float:
    """Force (N) above which Condition 2 holds (the bound itself is excluded)."""
    d = _check_positive("d_r", d_r_m)
    t = _check_positive("tau_d_max", tau_d_max_nm, allow_zero=True)
    return 2.0 * t / (d * cos_theta_max(beta_max_rad))


def min_d_r(beta_max_rad: float, force_n: float, tau_d_max_nm: float) -> float:
    """Foot-circle radius (m) above which Condition 2 holds for ``force_n``."""
    f = _check_positive("force", force_n)
    t = _check_positive("tau_d_max", tau_d_max_nm, allow_zero=True)
    return 2.0 * t / (f * cos_theta_max(beta_max_rad))


def max_beta_for_force(force_n: float, d_r_m: float, tau_d_max_nm: float) -> float:
    """Largest |beta| (rad) for which Condition 2 still holds (supremum).

    Raises :class:`DomainError` when no angle works (``f d_r / 2 <= tau``).
    """
    f = _check_positive("force", force_n)
    d = _check_positive("d_r", d_r_m)
    t = _check_positive("tau_d_max", tau_d_max_nm, allow_zero=True)
    c = 2.0 * t / (f * d)  # required cos(theta_max)
    if c >= 1.0:
        raise DomainError(
            f"Condition 2 fails even at beta = 0: f d_r / 2 = {f * d / 2:.4g} N m <= tau_d_max = {t:.4g} N m"
        )
    return math.asin(math.sqrt((1.0 - c * c) / 3.0))


def max_beta_for_friction(mu_s: float, eta: float) -> float:
    """Largest |beta| (rad) for which Condition 1 holds: the inverse of ``mu_lim``.

    ``mu_lim`` rises monotonically from 0 to infinity on the domain, so any
    positive ``eta * mu_s`` has exactly one solution; bisection to 1e-12 rad.
    """
    target = _check_positive("mu_s", mu_s) * _check_eta(eta)
    lo, hi = 0.0, BETA_DOMAIN_RAD * (1.0 - 1e-12)
    if mu_lim(hi) <= target:
        return hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mu_lim(mid) <= target:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-13:
            break
    return lo
