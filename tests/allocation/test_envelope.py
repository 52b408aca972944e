"""The push envelope (limits.control_margin) and the motion command's reach, per built-in config."""

import math

import numpy as np
import pytest

from align_agent.allocation import make_allocator
from align_agent.allocation.envelope import PushEnvelope, config_envelope, steady_push_wrench, wrench_reach
from align_agent.geometry import euler_to_rot
from align_agent.load import load_config
from align_agent.vehicle import build

BUILTIN = ("paper-hex", "wall-hex", "incline-hex")


@pytest.mark.parametrize("name", BUILTIN)
def test_no_builtin_config_defaults_to_a_push_beyond_its_margin(name):
    """The default push, and the largest push the envelope accepts, leave every rotor at
    least limits.control_margin of its range at level attitude, by the allocator itself."""
    cfg = load_config(name)
    model = build(cfg)
    alloc = make_allocator(model)
    lo, hi = np.array(model.rotors.t_min), np.array(model.rotors.t_max)
    env = config_envelope(cfg, model)
    assert env["envelope_ok"]
    for f in (cfg.force.target, env["push_envelope_n"]):
        res = alloc.allocate(steady_push_wrench(model, np.eye(3), f))
        free = np.minimum(res.thrust_n - lo, hi - res.thrust_n) / (hi - lo)
        assert not res.saturated and free.min() >= cfg.limits.control_margin - 1e-9, (f, free)


@pytest.mark.parametrize("name", BUILTIN)
def test_the_largest_push_is_the_edge_of_the_margin(name):
    cfg = load_config(name)
    env = PushEnvelope(build(cfg), cfg.limits.control_margin)
    R = euler_to_rot(math.radians(1.0), math.radians(-2.0), 0.7)
    f = env.max_force(R, 200.0)
    assert 0.0 < f < 200.0
    assert env.headroom(R, f).share == pytest.approx(cfg.limits.control_margin, abs=1e-6)
    assert env.accepts(R, f) and not env.accepts(R, f + 0.01)


def test_wall_push_of_20_n_leaves_the_busiest_rotor_almost_nothing():
    """The figures behind the margin: wall-hex at 14 / 20 / 21 N (hover + push along x)."""
    env = PushEnvelope(build(load_config("wall-hex")), 0.12)
    shares = [env.headroom(np.eye(3), f).share for f in (14.0, 20.0, 21.0)]
    assert shares[0] > 0.12 > 0.05 > shares[1] > shares[2] > 0.0


def test_hover_without_the_margin_accepts_nothing():
    cfg = load_config("paper-hex")
    env = PushEnvelope(build(cfg), 0.49)  # hover sits at 34 % of the range: no push keeps 49 %
    assert env.max_force(np.eye(3), 40.0) == 0.0


@pytest.mark.parametrize("name", BUILTIN)
def test_wrench_reach_is_feasible_on_top_of_hover_and_not_beyond(name):
    model = build(load_config(name))
    below, above = wrench_reach(model)
    alloc = make_allocator(model)
    hover = steady_push_wrench(model, np.eye(3), 0.0)
    assert (below > 0).all() and (above > 0).all()
    for i in range(6):
        for sign, reach in ((-1.0, below[i]), (1.0, above[i])):
            w = hover.copy()
            w[i] += sign * reach * 0.999
            assert not alloc.allocate(w).saturated
            w[i] = hover[i] + sign * reach * 1.01
            assert alloc.allocate(w).saturated
