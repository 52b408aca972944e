"""Touchdown: the first foot's force peak, predicted from the approach and recorded in flight.

A foot that lands at speed ``v`` on a contact of stiffness ``k`` (foot and surface
in series, N/m) stops the mass it carries.  The first foot carries nearly all of
it (its effective mass along the surface normal is the vehicle's mass less what
rotating about the foot leaves free: 4.0 of 4.2 kg on paper-hex), so an
elastic impact peaks at ``F = v sqrt(k m)``.  :data:`TOUCHDOWN_MARGIN` covers
what that bound leaves out: the speed loop's overshoot of ``approach.speed``
and the contact's damping, which raises the peak of a stiff contact.  Both
plants were measured (docs/touchdown.md).

The force peaks a few milliseconds after the touch, sooner than a foot frame
reaches the daemon and far sooner than the rotors can answer: the approach
speed is what bounds it.  Units: m/s, kg, N/m, N, s.
"""

from __future__ import annotations

import math
from collections import deque

TOUCHDOWN_MARGIN = 2.0
"""Ratio kept between ``feet.max_force_n`` and the elastic bound ``v sqrt(k m)``."""

IMPACT_PEAK_S = 0.3
"""s after the first contact over which the impact peak is taken (daemon and ground truth)."""

SPEED_FILTER_S = 0.01
"""s, time constant of the low-pass on the approach speed before its largest value is taken:
the largest of 25 raw samples is biased up by about twice the estimate's noise."""


def touchdown_peak_n(speed: float, mass: float, stiffness: float) -> float:
    """Elastic one-foot impact peak, N.

    Parameters
    ----------
    speed : float
        Approach speed along the surface normal, m/s.
    mass : float
        Vehicle mass, kg (the first foot's effective mass is at most this).
    stiffness : float
        Foot and surface in series, N/m.
    """
    return speed * math.sqrt(stiffness * mass)


def max_touchdown_speed(max_force: float, mass: float, stiffness: float, margin: float = TOUCHDOWN_MARGIN) -> float:
    """Largest approach speed (m/s) whose elastic peak times ``margin`` stays at ``max_force``.

    Parameters
    ----------
    max_force : float
        Per-foot force limit, N (the sensor's range).
    mass : float
        Vehicle mass, kg.
    stiffness : float
        Foot and surface in series, N/m.
    margin : float
        Ratio kept between ``max_force`` and the elastic peak.
    """
    return max_force / (margin * math.sqrt(stiffness * mass))


def touchdown_figures(cfg, mass: float) -> dict:
    """The config's touchdown figures for ``check`` and ``design`` (keys in N, m/s).

    ``touchdown_peak_n``: the elastic peak at ``approach.speed``;
    ``max_approach_speed_m_s``: the largest speed keeping the peak under
    ``feet.max_force_n`` with :data:`TOUCHDOWN_MARGIN`; ``touchdown_ok``: the
    configured speed is within it; ``foot_range_ok``: ``limits.max_force`` fits one
    foot's range (a vehicle pivoting on one foot puts the whole push on it).
    """
    k, f_max, v = cfg.feet.contact_stiffness_n_m, cfg.feet.max_force_n, cfg.approach.speed
    v_max = max_touchdown_speed(f_max, mass, k)
    return {
        "touchdown_peak_n": touchdown_peak_n(v, mass, k),
        "touchdown_margin": TOUCHDOWN_MARGIN,
        "max_approach_speed_m_s": v_max,
        "approach_speed_m_s": v,
        "foot_max_force_n": f_max,
        "contact_stiffness_n_m": k,
        "touchdown_ok": v <= v_max,
        "foot_range_ok": cfg.limits.max_force <= f_max,
    }


class ImpactRecord:
    """The daemon's record of a push's touchdowns (pure: time enters as arguments).

    ``approach(t, v_axis)`` every sample while no foot touches; ``touched(t)`` on the
    sample that detects the contact, which returns the impact speed: the largest
    approach speed (low-passed, :data:`SPEED_FILTER_S`) in the last ``window`` s (the
    detection lags the touch by the feet's debounce and latency, and a stiff contact
    has stopped the vehicle by then);
    ``after(t, feet_n)`` every sample after it keeps the largest foot reading in
    :data:`IMPACT_PEAK_S`.  One record serves every push: ``touched`` starts each
    touchdown afresh, and approach samples older than ``window`` never count.
    """

    def __init__(self, window: float):
        self.window = float(window)
        self._v: deque[tuple[float, float]] = deque()
        self._v_lp: float | None = None
        self.t_touch: float | None = None
        self.speed: float | None = None  # m/s
        self.peak_n: float | None = None  # N, largest single-foot reading

    def approach(self, t: float, v_axis: float) -> None:
        if self._v_lp is None or not self._v:
            self._v_lp = v_axis
        else:
            dt = max(0.0, t - self._v[-1][0])
            self._v_lp += min(1.0, dt / SPEED_FILTER_S) * (v_axis - self._v_lp)
        self._v.append((t, self._v_lp))
        while self._v and self._v[0][0] < t - self.window:
            self._v.popleft()

    def touched(self, t: float) -> float:
        self.speed = max([0.0] + [v for _, v in self._v])
        self._v.clear()
        self.t_touch, self.peak_n = t, 0.0
        return self.speed

    def after(self, t: float, feet_n) -> None:
        if self.t_touch is not None and t - self.t_touch <= IMPACT_PEAK_S:
            self.peak_n = max(self.peak_n, float(max(feet_n)))
