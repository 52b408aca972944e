"""Momentum-based wrench observer: step response, drift, gaps, bias."""

import math

import numpy as np
import pytest

from align_agent import vehicle
from align_agent.control import MomentumObserver, VehicleState, ee_force_on_surface
from align_agent.control.dynamics import coriolis, gravity
from align_agent.load import load_config

from .rigid_body import free_step

DT = 0.002


@pytest.fixture(scope="module")
def model():
    return vehicle.build(load_config("paper-hex"))


def _fly(model, obs, w_ext_of_t, t_end, noise=0.0, seed=0):
    """Free flight with a gravity/Coriolis-cancelling controller; returns (t, estimates)."""
    rng = np.random.default_rng(seed)
    s = VehicleState(0.0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
    w_prev = np.zeros(6)
    ts, est = [], []
    for _ in range(int(t_end / DT)):
        meas = VehicleState(s.t, s.p_W, s.v_B + rng.normal(0, noise, 3), s.R_W_B, s.w_B + rng.normal(0, noise / 2, 3))
        est.append(obs.update(meas, w_prev).copy())
        ts.append(s.t)
        w_a = coriolis(model.mass, model.J, s.v_B, s.w_B) + gravity(model.mass, s.R_W_B)
        w_a[:3] -= 2.0 * model.mass * s.v_B  # a little damping keeps the flight bounded
        w_a[3:] -= 0.5 * s.w_B
        s = free_step(s, w_a + w_ext_of_t(s.t), model.mass, model.J, DT)
        w_prev = w_a
    return np.array(ts), np.array(est)


@pytest.mark.parametrize("gain", [10.0, 25.0, 100.0])
def test_step_recovered_with_designed_time_constant(model, gain):
    obs = MomentumObserver(model.mass, model.J, [gain] * 6, max_gap=0.05)
    step = np.array([0, 0, 10.0, 0.5, 0, 0])
    t, est = _fly(model, obs, lambda t: step if t >= 0.5 else np.zeros(6), 0.5 + 10.0 / gain)
    for ch in (2, 3):
        frac = est[:, ch] / step[ch]
        k = int(np.argmax((t >= 0.5) & (frac >= 1 - math.exp(-1))))
        tau = t[k] - 0.5
        assert tau == pytest.approx(1.0 / gain, rel=0.10)
        assert frac[-1] == pytest.approx(1.0, abs=0.01)


def test_no_drift_with_zero_wrench_and_noise(model):
    obs = MomentumObserver(model.mass, model.J, [25.0] * 6, max_gap=0.05)
    t, est = _fly(model, obs, lambda t: np.zeros(6), 30.0, noise=0.01, seed=4)
    early = est[(t > 2) & (t < 7)].mean(axis=0)
    late = est[t > 25].mean(axis=0)
    assert np.all(np.abs(early) < 0.15) and np.all(np.abs(late) < 0.15)
    assert np.all(np.abs(late - early) < 0.2)


def test_bias_is_removed(model):
    obs = MomentumObserver(model.mass, model.J, [25.0] * 6, max_gap=0.05)
    bias = np.array([1.0, -0.5, 2.0, 0.1, 0.0, -0.05])  # e.g. thrust or CoM mismatch
    obs.start_bias()
    _fly(model, obs, lambda t: bias, 0.2)  # let it converge first
    obs.start_bias()
    _fly(model, obs, lambda t: bias, 1.0)
    assert obs.freeze_bias() > 0
    _, est = _fly(model, obs, lambda t: bias, 0.5)
    assert np.all(np.abs(est[-1]) < 0.05)


def test_gap_reanchors_and_holds(model):
    obs = MomentumObserver(model.mass, model.J, [25.0] * 6, max_gap=0.05, settle=3)
    s = VehicleState(0.0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
    hover = -gravity(model.mass, s.R_W_B)
    for k in range(50):
        obs.update(VehicleState(k * DT, s.p_W, s.v_B, s.R_W_B, s.w_B), hover + np.array([0, 0, 5.0, 0, 0, 0]))
    held = obs.estimate.copy()
    assert obs.valid
    # The next sample comes 0.2 s late with a sudden velocity: no spike, held estimate.
    late = VehicleState(50 * DT + 0.2, s.p_W, np.array([0, 0, 1.0]), s.R_W_B, s.w_B)
    np.testing.assert_allclose(obs.update(late, hover), held)
    assert not obs.valid and obs.reanchors == 1
    # Backwards timestamps are treated the same way.
    obs.update(VehicleState(0.01, s.p_W, s.v_B, s.R_W_B, s.w_B), hover)
    assert obs.reanchors == 2


def test_ee_force_sign():
    # The surface pushes the vehicle down (+z_B) while the EE (a = -z_B) pushes up.
    assert ee_force_on_surface(np.array([0, 0, 12.0, 0, 0, 0]), np.array([0, 0, -1.0])) == 12.0


def test_the_bias_is_the_steady_error_of_the_last_bias_time_of_free_flight(model):
    """A model error that changes after 10 s (1 N, 0.1 N m, then 2 N, -0.1 N m) under a
    torque swinging +-0.2 N m at 0.5 Hz: after 16 s of learning, the bias is the second
    error (about the last bias_time = 2 s), the swing averaged out.  A plain mean of the
    whole flight would sit between the two errors."""
    first = np.array([0.0, 0.0, 1.0, 0.1, 0.0, 0.0])
    second = np.array([0.0, 0.0, 2.0, -0.1, 0.0, 0.0])

    def w_ext(t):
        swing = np.array([0, 0, 0, 0, 0.2 * math.sin(2 * math.pi * 0.5 * t), 0])
        return (first if t < 10.0 else second) + swing

    obs = MomentumObserver(model.mass, model.J, [25.0] * 6, max_gap=0.05, bias_time=2.0)
    obs.start_bias()
    _fly(model, obs, w_ext, 16.0)
    assert obs.freeze_bias() == int(16.0 / DT) - 1
    # e^-3 of the step is left after 6 s (0.05 N), the swing's residue is smaller; the
    # plain mean of the flight would be 0.6 N off.
    assert np.abs(obs.bias - second).max() < 0.08, obs.bias
    # Until it spans bias_time, the running mean is the plain mean of what it saw.
    plain = MomentumObserver(model.mass, model.J, [25.0] * 6, max_gap=0.05, bias_time=60.0)
    plain.start_bias()
    _, est = _fly(model, plain, w_ext, 1.0)
    plain.freeze_bias()
    np.testing.assert_allclose(plain.bias, est[1:].mean(axis=0), rtol=1e-9, atol=1e-12)
