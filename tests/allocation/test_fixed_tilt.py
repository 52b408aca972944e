"""Fixed-tilt allocation: exactness, bounds, and agreement with a reference solver."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from align_agent import vehicle
from align_agent.allocation import FixedTiltAllocator
from align_agent.allocation.bvls import bvls
from align_agent.allocation.priority import weighted_basis
from align_agent.allocation.thrust_curve import command_to_thrust, thrust_to_command
from align_agent.geometry import euler_to_rot
from align_agent.load import load_config


@pytest.fixture(scope="module")
def model():
    return vehicle.build(load_config("paper-hex"))


def test_effectiveness_columns(model):
    rs = model.rotors
    A = vehicle.effectiveness(rs.r_B, rs.u_B, rs.spin, rs.c)
    i = 2
    np.testing.assert_allclose(A[:3, i], rs.u_B[i])
    np.testing.assert_allclose(A[3:, i], np.cross(rs.r_B[i], rs.u_B[i]) + rs.spin[i] * rs.c[i] * rs.u_B[i])


def test_feasible_wrenches_are_exact(model):
    alloc = FixedTiltAllocator(model)
    rng = np.random.default_rng(7)
    n = 0
    while n < 1000:
        T = rng.uniform(model.rotors.t_min, model.rotors.t_max)
        w = alloc.A @ T  # reachable by construction
        r = alloc.allocate(w)
        np.testing.assert_allclose(r.achieved_wrench, w, rtol=0, atol=1e-6 * np.linalg.norm(w))
        assert not r.saturated
        n += 1


def test_matches_reference_bounded_least_squares(model):
    """On 1000 random saturated requests our BVLS reaches lsq_linear's optimum."""
    alloc = FixedTiltAllocator(model)
    rng = np.random.default_rng(3)
    lo, hi = model.rotors.t_min, model.rotors.t_max
    checked = 0
    while checked < 1000:
        R = euler_to_rot(*rng.uniform(-0.3, 0.3, 3))
        up_B = R.T @ np.array([0.0, 0.0, -1.0])
        w = np.concatenate((rng.normal(0, 60, 3), rng.normal(0, 6, 3)))
        WQ = weighted_basis(model.ee.R_B_E, up_B)
        M, b = WQ @ alloc.A, WQ @ w
        ours = bvls(M, b, lo, hi, x0=np.clip(alloc.A_pinv @ w, lo, hi))
        ref = lsq_linear(M, b, bounds=(lo, hi), method="bvls", tol=1e-12)
        c_ours = np.sum((M @ ours - b) ** 2)
        c_ref = np.sum((M @ ref.x - b) ** 2)
        assert np.all(ours >= lo) and np.all(ours <= hi)
        assert c_ours <= c_ref * (1 + 1e-6) + 1e-6 * max(1.0, np.sum(b**2)) * 1e-9
        checked += 1


def test_warm_start_gives_the_same_answer(model):
    alloc = FixedTiltAllocator(model)
    w = np.array([80.0, 0, -60, 0, 0, 2])
    first = alloc.allocate(w).thrust_n
    again = alloc.allocate(w).thrust_n  # warm-started from the first
    np.testing.assert_allclose(first, again, atol=1e-9)


@pytest.mark.parametrize("k", [0.0, 0.35, 1.0])
def test_thrust_curve_round_trip(k):
    tmax = np.full(5, 22.0)
    T = np.array([0.0, 0.6, 5.0, 15.0, 22.0])
    u = thrust_to_command(T, tmax, k)
    assert np.all((u >= 0) & (u <= 1))
    np.testing.assert_allclose(command_to_thrust(u, tmax, k), T, atol=1e-9)
    np.testing.assert_allclose(thrust_to_command(-T, tmax, k), -u)  # reversible mirror
