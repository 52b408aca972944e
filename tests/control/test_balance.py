"""The feet as feedback: load figures, the balancing PI against a static three-foot
contact, and the hold statistics of a push."""

import math

import numpy as np
import pytest

from align_agent import vehicle
from align_agent.control.balance import TOTAL_SHARE_MAX, FootBalance, HoldQuality, load_figures
from align_agent.load import load_config


@pytest.fixture(scope="module")
def ee():
    return vehicle.build(load_config("paper-hex")).ee


def three_feet(ee, total_n, tau_B):
    """Foot loads (N) of a vehicle held by three feet, pushing ``total_n`` along a with
    ``tau_B`` (N m, B) about the tip-circle centre from everything but the contact:
    sum f_j = F and tau + sum (r_j - r_cc) x (-f_j a) = 0, solved for the three loads."""
    a = np.array(ee.a_B)
    arms = np.array(ee.r_feet_B) - np.array(ee.r_cc_B)
    cols = [np.cross(a, r) for r in arms]  # torque per N on each foot
    x_E, y_E = np.array(ee.R_B_E)[:, 0], np.array(ee.R_B_E)[:, 1]
    A = np.array([[1.0, 1.0, 1.0], [c @ x_E for c in cols], [c @ y_E for c in cols]])
    b = np.array([total_n, -tau_B @ x_E, -tau_B @ y_E])
    return np.linalg.solve(A, b)


def test_even_feet_have_share_one_and_the_cop_at_the_centre(ee):
    share, c = load_figures([5.0, 5.0, 5.0], np.array(ee.r_feet_B), np.array(ee.r_cc_B), np.array(ee.a_B))
    assert share == pytest.approx(1.0) and np.linalg.norm(c) < 1e-12


def test_one_unloaded_foot_moves_the_cop_half_way_to_the_others(ee):
    r = np.array(ee.r_feet_B)
    share, c = load_figures([0.0, 6.0, 6.0], r, np.array(ee.r_cc_B), np.array(ee.a_B))
    assert share == 0.0
    # The CoP is on the chord between feet 2 and 3: d_r / 2 from the centre.
    assert np.linalg.norm(c) == pytest.approx(ee.d_r / 2, rel=1e-9)


def test_too_little_load_says_nothing(ee):
    share, _ = load_figures([0.2, 0.3, 0.1], np.array(ee.r_feet_B), np.array(ee.r_cc_B), np.array(ee.a_B))
    assert math.isnan(share)


def test_the_balance_evens_the_feet_against_a_constant_disturbance(ee):
    F, tau_d = 20.0, np.array([0.15, -0.1, 0.05])  # 0.18 N m normal to a: inside the 0.26 N m bound
    bal = FootBalance(np.array(ee.a_B), ee.d_r, 0.5, 0.3, 0.3)
    r, cc, a = np.array(ee.r_feet_B), np.array(ee.r_cc_B), np.array(ee.a_B)
    loads = three_feet(ee, F, tau_d)
    before, _ = load_figures(loads, r, cc, a)
    tau = np.zeros(3)
    for _ in range(1500):  # 3 s at 500 Hz
        loads = three_feet(ee, F, tau_d + tau)
        _, c = load_figures(loads, r, cc, a)
        tau = bal.update(F, c, 0.002, True)
    share, _ = load_figures(loads, r, cc, a)
    assert before < 0.85 and share > 0.99
    # It stands for the disturbance's part normal to a.
    tau_perp = tau_d - (tau_d @ a) * a
    assert np.allclose(tau, -tau_perp, atol=1e-3)


def test_the_balance_is_bounded_and_cannot_lift_a_foot(ee):
    F = 10.0
    bal = FootBalance(np.array(ee.a_B), ee.d_r, 0.5, 0.3, 0.3)
    c = np.array(ee.r_feet_B[0]) - np.array(ee.r_cc_B)  # the CoP pinned at foot 1: far beyond the bound
    for _ in range(2000):
        tau = bal.update(F, c, 0.002, True)
    assert np.linalg.norm(tau) == pytest.approx(0.5 * F * ee.d_r / 2, rel=1e-9)
    loads = three_feet(ee, F, tau)  # the balance alone, on level feet: all three still down
    assert loads.min() > 0.0


def test_the_damping_is_bounded_too(ee):
    """Rate damping across a, the PI's output with it bounded to TOTAL_SHARE_MAX of the
    tip-over torque: a jolt cannot lift a foot."""
    F, a = 20.0, np.array(ee.a_B)
    bal = FootBalance(a, ee.d_r, 0.5, 0.0, 0.3, kd=40.0)
    across = np.cross(a, [1.0, 0.0, 0.0])
    across /= np.linalg.norm(across)
    slow = 0.002 * across + 0.5 * a  # rad/s; the part along a is not damped
    assert np.allclose(bal.update(F, np.zeros(3), 0.002, True, slow), -40.0 * 0.002 * across)
    jolt = bal.update(F, np.zeros(3), 0.002, True, 1.0 * across)
    assert np.linalg.norm(jolt) == pytest.approx(TOTAL_SHARE_MAX * F * ee.d_r / 2, rel=1e-9)
    assert three_feet(ee, F, jolt).min() > 0.0


def test_inactive_holds_the_integral_and_gives_nothing(ee):
    bal = FootBalance(np.array(ee.a_B), ee.d_r, 0.5, 0.0, 0.3)
    c = np.array([0.01, 0.0, 0.0])
    for _ in range(100):
        bal.update(20.0, c, 0.002, True)
    kept = bal.integral.copy()
    assert np.linalg.norm(kept) > 0
    assert not bal.update(20.0, c, 0.002, False).any()
    assert np.array_equal(bal.integral, kept)
    bal.reset()
    assert not bal.integral.any()


def test_hold_quality_figures():
    q = HoldQuality()
    for k in range(100):  # 1 s: 0.8 s ALIGNED with even feet, 0.2 s CONTACT with one foot at half
        aligned = k < 80
        forces = [6.0, 6.0, 6.0] if aligned else [3.0, 7.5, 7.5]
        share = min(forces) * 3 / sum(forces)
        q.add(0.01, aligned, forces, share, 0.0 if aligned else 10.0)
    f = q.figures()
    assert f["aligned_share"] == pytest.approx(0.8)
    assert f["foot_min_share_p5"] == pytest.approx(0.505, abs=0.006)  # the uneven 20 %: share 0.5
    assert f["cop_mm_p95"] == pytest.approx(10.25)
    e2 = [(0.5 - 1) ** 2, (1.25 - 1) ** 2, (1.25 - 1) ** 2]
    assert f["delta_mean"] == pytest.approx(np.mean([math.sqrt(0.2 * e) for e in e2]))


def test_no_hold_no_figures():
    assert HoldQuality().figures() == {
        "aligned_share": None,
        "foot_min_share_p5": None,
        "cop_mm_p95": None,
        "delta_mean": None,
    }
