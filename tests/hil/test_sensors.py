"""What the vehicle's sensors report: the Gauss–Markov estimate error's statistics,
and the foot sensors' gain error, hysteresis, drift and in-order USB latency."""

import math

import numpy as np
import pytest

from hil.scenario import load_scenario
from hil.sensors import GaussMarkov, PressureSensors


def test_gauss_markov_has_its_sigma_and_correlation_time():
    rng = np.random.default_rng(3)
    gm = GaussMarkov((0.5,), 5.0, rng)
    dt, n = 0.05, 200_000
    x = np.array([gm.at(k * dt)[0] for k in range(n)])
    assert x.std() == pytest.approx(0.5, rel=0.1)
    lag = int(5.0 / dt)
    r = np.corrcoef(x[:-lag], x[lag:])[0, 1]
    assert r == pytest.approx(math.exp(-1.0), abs=0.08)  # e^-1 at one correlation time


def _sensors(**noise):
    base = load_scenario("paper-group2").noise
    import dataclasses

    spec = dataclasses.replace(base, feet_noise_n=0.0, feet_offset_counts=(0.0, 0.0), **noise)
    return PressureSensors([0.001, 0.001, 0.001], spec, np.random.default_rng(1))


def test_frames_arrive_after_the_latency_in_order():
    s = _sensors(feet_latency=0.003, feet_jitter=0.002, feet_gain_error=0.0, feet_hysteresis_n=0.0)
    for k in range(100):
        s.sample(k * 0.002, np.array([1.0, 2.0, 3.0]))
    assert list(s.due(0.0029)) == []  # nothing before the latency
    got = list(s.due(1.0))
    assert len(got) == 100 and [t for t, _, _ in got] == sorted(t for t, _, _ in got)


def test_gain_error_hysteresis_and_drift():
    s = _sensors(feet_gain_error=0.02, feet_hysteresis_n=0.2, feet_drift_n_per_s=0.0, feet_latency=0.0, feet_jitter=0.0)
    assert np.all(np.abs(s.gain_error) <= 0.02) and np.any(s.gain_error != 0.0)
    up = [s.raw(np.full(3, f), t=0.0)[0] * 0.001 for f in (0.0, 5.0, 10.0)]
    down = s.raw(np.full(3, 9.95), t=0.0)[0] * 0.001  # back by less than the play: the output holds
    assert down == pytest.approx(up[-1], abs=0.002)
    assert up[-1] == pytest.approx((1 + s.gain_error[0]) * 10.0 - 0.1, abs=0.002)  # loading: lags by h/2
    d = _sensors(feet_drift_n_per_s=0.01, feet_latency=0.0, feet_jitter=0.0, feet_hysteresis_n=0.0)
    vals = [d.raw(np.zeros(3), t=k * 1.0)[0] * 0.001 for k in range(400)]
    assert np.std(np.diff(vals)) == pytest.approx(0.01, rel=0.2)  # a random walk of 0.01 N/sqrt(s)
