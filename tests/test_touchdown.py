"""Touchdown figures and the daemon's impact record, with plain values."""

import math

import pytest

from align_agent.touchdown import (
    IMPACT_PEAK_S,
    SPEED_FILTER_S,
    TOUCHDOWN_MARGIN,
    ImpactRecord,
    max_touchdown_speed,
    touchdown_peak_n,
)


def test_elastic_peak_is_v_sqrt_k_m():
    # 4.2 kg at 0.1 m/s on 1e5 N/m: sqrt(4.2e5) = 648.1 N s/m.
    assert touchdown_peak_n(0.1, 4.2, 1.0e5) == pytest.approx(64.81, abs=0.01)
    assert touchdown_peak_n(0.2, 4.2, 1.0e5) == pytest.approx(2 * touchdown_peak_n(0.1, 4.2, 1.0e5))


def test_max_speed_keeps_the_margin():
    v = max_touchdown_speed(100.0, 4.2, 1.0e5)
    assert TOUCHDOWN_MARGIN * touchdown_peak_n(v, 4.2, 1.0e5) == pytest.approx(100.0)
    assert max_touchdown_speed(100.0, 4.2, 4.0e5) == pytest.approx(v / 2)


def test_impact_speed_is_the_largest_filtered_speed_in_the_window():
    r = ImpactRecord(window=0.05)
    t = 0.0
    for _ in range(500):  # 1 s at 0.05 m/s
        r.approach(t, 0.05)
        t += 0.002
    for _ in range(10):  # 20 ms at 0.1 m/s, then stopped by the contact before detection
        r.approach(t, 0.1)
        t += 0.002
    for _ in range(5):
        r.approach(t, 0.0)
        t += 0.002
    expect = 0.05 + 0.05 * (1 - math.exp(-0.018 / SPEED_FILTER_S))  # the filter has seen 9 steps
    assert r.touched(t) == pytest.approx(expect, rel=0.05)


def test_old_speeds_leave_the_window_and_noise_is_filtered():
    r = ImpactRecord(window=0.05)
    t = 0.0
    for _ in range(50):
        r.approach(t, 0.3)
        t += 0.002
    for k in range(100):  # 0.04 m/s with +-0.01 m/s alternating noise
        r.approach(t, 0.04 + (0.01 if k % 2 else -0.01))
        t += 0.002
    assert r.touched(t) == pytest.approx(0.04, abs=0.004)


def test_peak_counts_only_the_window_after_the_touch():
    r = ImpactRecord(window=0.05)
    r.approach(0.0, 0.05)
    r.touched(1.0)
    r.after(1.0, [10.0, 0.0, 0.0])
    r.after(1.1, [0.0, 42.0, 1.0])
    r.after(1.0 + IMPACT_PEAK_S + 0.01, [90.0, 0.0, 0.0])
    assert r.peak_n == 42.0
