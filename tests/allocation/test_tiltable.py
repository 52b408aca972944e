"""Tiltable-arm allocation: thrust/tilt decomposition."""

import numpy as np
import pytest

from align_agent import vehicle
from align_agent.allocation import TiltableArmAllocator

from .test_contract import tiltable_cfg


def test_lateral_force_without_attitude_change_is_exact():
    model = vehicle.build(tiltable_cfg())
    alloc = TiltableArmAllocator(model)
    w = np.array([15.0, -10.0, -41.0, 0.3, -0.2, 0.1])
    r = alloc.allocate(w)
    assert not r.saturated
    np.testing.assert_allclose(r.achieved_wrench, w, atol=1e-6 * np.linalg.norm(w))
    assert r.tilt_rad is not None and np.any(np.abs(r.tilt_rad) > 0.05)


def test_servo_range_is_enforced():
    cfg = tiltable_cfg()
    model = vehicle.build(cfg)
    alloc = TiltableArmAllocator(model)
    alloc.tilt_range = np.full(alloc.n_motors, np.radians(10.0))
    r = alloc.allocate(np.array([40.0, 0.0, -41.0, 0, 0, 0]))
    assert np.all(np.abs(r.tilt_rad) <= np.radians(10.0) + 1e-12)
    assert r.saturated


@pytest.mark.parametrize("lateral", [0.0, 10.0, 20.0, 40.0])
@pytest.mark.parametrize("servo_deg", [5.0, 10.0, 20.0])
def test_servo_limits_do_not_invert_the_priorities(lateral, servo_deg):
    # The push along the EE axis (top priority) stays within 5 % of the request when the
    # servos clamp; the lateral force (a lower level) yields instead.
    model = vehicle.build(tiltable_cfg())
    alloc = TiltableArmAllocator(model)
    alloc.tilt_range = np.full(alloc.n_motors, np.radians(servo_deg))
    a_B = np.array(model.ee.R_B_E)[:, 2]
    w = np.array([lateral, 0.0, -61.2, 0.0, 0.0, 0.0])
    r = alloc.allocate(w)
    asked, got = float(a_B @ w[:3]), float(a_B @ r.achieved_wrench[:3])
    assert abs(got - asked) <= 0.05 * abs(asked), (asked, got)
    assert np.all(np.abs(r.tilt_rad) <= np.radians(servo_deg) + 1e-12)
    assert np.all(r.thrust_n <= np.array(model.rotors.t_max) + 1e-9)
