"""The allocator contract, checked over every implementation."""

import numpy as np
import pytest
import yaml

from align_agent import vehicle
from align_agent.allocation import Allocator, FixedTiltAllocator, TiltableArmAllocator, make_allocator
from align_agent.config import builtin_path
from align_agent.geometry import GRAVITY_M_S2
from align_agent.load import load_config, load_mapping


def tiltable_cfg():
    raw = yaml.safe_load(builtin_path("paper-hex").read_text())
    del raw["vehicle"]["rotors"]
    raw["vehicle"]["allocator"] = "tiltable_arm"
    raw["vehicle"]["rotor_layout"] = {
        "type": "tiltable_arms",
        "arm_length": 0.32,
        "thrust_max": 22.0,
        "thrust_min": 0.6,
        "tilt_range_deg": 180,
    }
    return load_mapping(raw)


CONFIGS = {"fixed_tilt": lambda: load_config("paper-hex"), "tiltable_arm": tiltable_cfg}


@pytest.fixture(params=sorted(CONFIGS))
def setup(request):
    model = vehicle.build(CONFIGS[request.param]())
    return model, make_allocator(model)


def test_satisfies_the_protocol(setup):
    _, alloc = setup
    assert isinstance(alloc, Allocator)
    assert isinstance(alloc, (FixedTiltAllocator, TiltableArmAllocator))


def test_hover_is_exact_and_unsaturated(setup):
    model, alloc = setup
    w = np.array([0, 0, -model.mass * GRAVITY_M_S2, 0, 0, 0])
    r = alloc.allocate(w)
    assert not r.saturated
    np.testing.assert_allclose(r.achieved_wrench, w, atol=1e-6 * np.linalg.norm(w))


def test_result_is_consistent_and_within_bounds(setup):
    model, alloc = setup
    rng = np.random.default_rng(1)
    rs = model.rotors
    for _ in range(300):
        w = np.concatenate((rng.normal(0, 40, 3), rng.normal(0, 4, 3)))
        r = alloc.allocate(w)
        assert r.thrust_n.shape == (alloc.n_motors,)
        assert np.all(r.thrust_n >= rs.t_min - 1e-9) and np.all(r.thrust_n <= rs.t_max + 1e-9)
        np.testing.assert_allclose(alloc.wrench(r.thrust_n, r.tilt_rad), r.achieved_wrench, atol=1e-9)
        lo = -1.0 if rs.t_min.min() < 0 else 0.0
        assert np.all(r.command >= lo - 1e-12) and np.all(r.command <= 1.0 + 1e-12)
        if not r.saturated:
            np.testing.assert_allclose(r.achieved_wrench, w, atol=1e-6 * max(1.0, np.linalg.norm(w)))
        if alloc.n_servos:
            assert r.servo is not None and np.all(np.abs(r.servo) <= 1.0 + 1e-12)


def test_ee_axis_force_kept_under_saturation(setup):
    """A push with an impossible lateral demand: the push survives, the lateral part yields."""
    model, alloc = setup
    a = model.ee.a_B
    w = np.array([0, 0, -model.mass * GRAVITY_M_S2, 0, 0, 0], dtype=float)
    w[:3] += 20.0 * a
    w[0] += 150.0  # far beyond any rotor set of this size
    r = alloc.allocate(w)
    assert r.saturated
    assert float(a @ r.achieved_wrench[:3]) == pytest.approx(float(a @ w[:3]), rel=0.05)
    assert abs(r.achieved_wrench[0]) < 150.0
