"""Contact indicators: hysteresis, beta, d_CC, delta, slip, normal learning."""

import math
import warnings

import numpy as np
import pytest

from align_agent import vehicle
from align_agent.control import (
    DeltaWindow,
    FootContactDetector,
    SlipMonitor,
    SurfaceNormal,
    beta_of,
    dcc_of,
    delta_of,
)
from align_agent.control.contact import beta_from_axis
from align_agent.geometry import euler_to_rot
from align_agent.load import load_config

CEILING_N_W = np.array([0.0, 0.0, 1.0])  # from the ceiling down towards the vehicle (NED)


@pytest.fixture(scope="module")
def ee():
    return vehicle.build(load_config("paper-hex")).ee


def test_hysteresis_and_sample_counter():
    d = FootContactDetector(on_n=0.6, off_n=0.3, samples=3)
    seq = [0.7, 0.7, 0.7, 0.5, 0.5, 0.2, 0.2, 0.7, 0.2, 0.2, 0.2]
    states = [bool(d.update([f, 0, 0])[0]) for f in seq]
    assert states == [False, False, True, True, True, True, True, True, True, True, False]


def test_single_noisy_sample_does_not_toggle():
    d = FootContactDetector(0.6, 0.3, 2)
    for f in [0.0, 5.0, 0.0, 5.0, 0.0]:
        d.update([f, f, f])
    assert d.n_contact == 0


@pytest.mark.parametrize("tilt_deg", [0.0, 3.0, 6.0, 11.0])
def test_beta_and_dcc_on_one_foot(ee, tilt_deg):
    R = euler_to_rot(0.0, math.radians(tilt_deg), 0.0)
    beta = beta_of(R, ee.a_B, CEILING_N_W)
    assert beta == pytest.approx(math.radians(tilt_deg), abs=1e-12)
    # i = 1 (foot 1 at +x_E): the paper's d_CC = |l_O| sin|beta| with |l_O| = d_r.
    assert dcc_of(R, ee.r_cc_B, ee.r_feet_B, CEILING_N_W, [True, False, False]) == pytest.approx(
        ee.d_r * math.sin(beta), abs=1e-12
    )
    assert math.isnan(dcc_of(R, ee.r_cc_B, ee.r_feet_B, CEILING_N_W, [False] * 3))


def test_dcc_on_two_feet_is_half_d_r(ee):
    R = euler_to_rot(0.0, -math.radians(4.0), 0.0)  # feet 2 and 3 (at -x_E) up
    d = dcc_of(R, ee.r_cc_B, ee.r_feet_B, CEILING_N_W, [False, True, True])
    assert d == pytest.approx(ee.d_r / 2 * math.sin(math.radians(4.0)), abs=1e-12)


def test_delta_zero_for_equal_share_and_the_papers_formula():
    w = DeltaWindow(size=100)
    for _ in range(50):
        w.push([5.0, 5.0, 5.0], 15.0)
    assert w.delta() == pytest.approx(0.0)
    rng = np.random.default_rng(0)
    feet = rng.uniform(0, 10, (80, 3))
    f_axis = feet.sum(axis=1) * rng.uniform(0.9, 1.1, 80)
    w.reset()
    for f, a in zip(feet, f_axis):
        w.push(f, a)
    s_ref = f_axis / 3
    expected = np.mean([np.sqrt(np.mean((feet[:, j] / s_ref - 1) ** 2)) for j in range(3)])
    assert w.delta() == pytest.approx(expected)
    assert delta_of(feet, f_axis) == pytest.approx(expected)


def test_delta_of_one_foot_carrying_all():
    assert delta_of(np.array([[15.0, 0, 0]]), np.array([15.0])) == pytest.approx((2 + 1 + 1) / 3)


def test_delta_window_ignores_tiny_loads_and_rolls_over():
    w = DeltaWindow(size=3, min_ref_n=1.0)
    w.push([0.1, 0.1, 0.1], 0.3)
    assert math.isnan(w.delta())
    for _ in range(5):
        w.push([3, 3, 3], 9)
    assert w.count == 3


def test_slip_monitor_latches_on_tangential_travel(ee):
    sm = SlipMonitor(limit_m=0.005)
    R, w = np.eye(3), np.zeros(3)
    p = np.zeros(3)
    touching = [True, False, False]
    sm.update(p, R, w, ee.r_feet_B, touching, CEILING_N_W, 0.0)
    sm.update(p + [0, 0, 0.004], R, w, ee.r_feet_B, touching, CEILING_N_W, 0.1)  # normal: not slip
    assert not sm.slipped
    sm.update(p + [0.004, 0.0, 0.0], R, w, ee.r_feet_B, touching, CEILING_N_W, 0.2)
    assert not sm.slipped
    sm.update(p + [0.004, 0.004, 0.0], R, w, ee.r_feet_B, touching, CEILING_N_W, 0.3)
    assert sm.slipped and sm.slipped_foot == 0


def _pivot(sm, ee, r_f, degs, touching, R_est_error=None, dt=0.01):
    """The body turning about a foot pinned at P (pitch from degs[0] to degs[-1]),
    fed with its true rates; ``R_est_error(k)`` tilts the attitude *estimate* only."""
    P = np.array([0.0, 0.0, -3.0])
    prev = None
    for k, deg in enumerate(degs):
        R = euler_to_rot(0.0, math.radians(deg), 0.0)
        w_B = np.zeros(3) if prev is None else np.array([0.0, math.radians(deg - prev) / dt, 0.0])
        prev = deg
        R_est = R if R_est_error is None else R_est_error(k) @ R
        sm.update(P - R @ r_f, R_est, w_B, ee.r_feet_B, touching, CEILING_N_W, k * dt)


def test_pivoting_about_a_foot_is_not_slip(ee):
    sm = SlipMonitor(limit_m=0.005)
    _pivot(sm, ee, ee.r_feet_B[0], np.linspace(6, 0, 60), [True, False, False])
    assert not sm.slipped and sm.travel[0] < 2e-4  # rates integrated by Euler steps


def test_attitude_estimate_drift_is_not_slip(ee):
    """A 2 deg wander of the estimated tilt while pivoting (10 mm at the lever) is not slip:
    the lever is turned by the body rates, not re-read from the attitude estimate."""
    sm = SlipMonitor(limit_m=0.005)
    drift = lambda k: euler_to_rot(math.radians(2.0 * k / 60), 0.0, 0.0)  # noqa: E731
    _pivot(sm, ee, ee.r_feet_B[0], np.linspace(6, 0, 60), [True, False, False], drift)
    assert not sm.slipped and sm.travel[0] < 5e-4


def test_yaw_slip_with_three_feet_counts(ee):
    sm = SlipMonitor(limit_m=0.005)
    p, dt = np.array([0.0, 0.0, -3.0]), 0.01
    rate = math.radians(30.0)  # turning about the normal: the feet slide on their circle
    for k in range(40):
        R = euler_to_rot(0.0, 0.0, rate * k * dt)
        sm.update(p, R, np.array([0.0, 0.0, rate]), ee.r_feet_B, [True] * 3, CEILING_N_W, k * dt)
    assert sm.slipped


def test_anchor_forgets_slow_drift_but_not_a_slide(ee):
    R, w = np.eye(3), np.zeros(3)
    slow = SlipMonitor(limit_m=0.005, window_s=0.5)
    for k in range(2001):  # 1 mm/s for 20 s: 20 mm in all, 0.5 mm within a window
        slow.update(np.array([0.001 * k * 0.01, 0, 0]), R, w, ee.r_feet_B, [True] * 3, CEILING_N_W, k * 0.01)
    assert not slow.slipped and max(slow.travel) < 0.001
    fast = SlipMonitor(limit_m=0.005, window_s=0.5)
    for k in range(101):  # 30 mm/s: a slide
        fast.update(np.array([0.03 * k * 0.01, 0, 0]), R, w, ee.r_feet_B, [True] * 3, CEILING_N_W, k * 0.01)
    assert fast.slipped


def test_surface_normal_learned_at_full_contact(ee):
    sn = SurfaceNormal(samples=10)
    R = euler_to_rot(0.02, -0.01, 0.3)
    for _ in range(20):
        sn.observe(R, ee.a_B, n_contact=2)
    assert not sn.known
    for _ in range(10):
        sn.observe(R, ee.a_B, n_contact=3)
    assert sn.learned
    np.testing.assert_allclose(sn.n_W, -R @ ee.a_B)
    assert SurfaceNormal(CEILING_N_W).known


# Each indicator against a plain numpy statement of its definition, over random
# inputs (docs/testing.md: these kill the arithmetic mutants of contact.py that the
# axis-aligned cases above cannot tell apart).


def _random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


class _SlipReference:
    """SlipMonitor's documented behaviour, written with numpy vectors."""

    def __init__(self, limit_m, window_s):
        self.limit, self.window = limit_m, window_s
        self.anchor, self.rho = [None] * 3, [None] * 3
        self.travel, self.slipped, self.foot, self.t = [0.0] * 3, False, -1, None

    def update(self, p, R, w, r_feet, touching, n, t):
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        self.t = t
        leak = 1.0 - math.exp(-dt / self.window) if math.isfinite(self.window) else 0.0
        for j in range(3):
            if not touching[j]:
                self.anchor[j] = self.rho[j] = None
                self.travel[j] = 0.0
                continue
            rho = R @ r_feet[j] if self.rho[j] is None else self.rho[j] + R @ np.cross(w, r_feet[j]) * dt
            self.rho[j] = rho
            x = p + rho
            if self.anchor[j] is None:
                self.anchor[j] = x
                continue
            d = x - self.anchor[j]
            self.anchor[j] = self.anchor[j] + leak * d
            tangential = d - (d @ n) * n
            self.travel[j] = float(np.linalg.norm(tangential))
            if self.travel[j] >= self.limit and not self.slipped:
                self.slipped, self.foot = True, j


@pytest.mark.parametrize("seed", range(6))
def test_slip_monitor_matches_its_definition_on_random_motion(seed):
    rng = np.random.default_rng(seed)
    window = [math.inf, 0.3, 2.0][seed % 3]
    r_feet = rng.uniform(-0.3, 0.3, (3, 3))
    n = _unit(rng)
    sm, ref = SlipMonitor(limit_m=0.02, window_s=window), _SlipReference(0.02, window)
    p, R, touching = rng.normal(size=3), _random_rotation(rng), [True, False, True]
    t = 0.0
    for _ in range(400):
        if rng.random() < 0.05:  # a foot lifts or lands
            j = int(rng.integers(3))
            touching[j] = not touching[j]
        w = rng.normal(scale=0.5, size=3)
        t += float(rng.uniform(0.001, 0.02))
        p = p + rng.normal(scale=0.002, size=3)
        R = R @ euler_to_rot(*(w * 0.01))
        args = (p, R, w, r_feet, list(touching), n, t)
        sm.update(*args)
        ref.update(*args)
        np.testing.assert_allclose(sm.travel, ref.travel, rtol=1e-9, atol=1e-12)
        assert (sm.slipped, sm.slipped_foot) == (ref.slipped, ref.foot)
    assert ref.slipped or max(ref.travel) > 0.0  # the motion moved the feet along the surface


def test_slip_monitor_starts_and_restarts_clean(ee):
    sm = SlipMonitor(limit_m=0.005)
    assert sm.travel == [0.0, 0.0, 0.0] and sm.slipped is False and sm.slipped_foot == -1
    R, w = np.eye(3), np.zeros(3)
    sm.update(np.zeros(3), R, w, ee.r_feet_B, [True, True, True], CEILING_N_W, 0.0)
    sm.update(np.array([0.003, 0.0, 0.0]), R, w, ee.r_feet_B, [True, True, True], CEILING_N_W, 0.1)
    assert sm.travel == pytest.approx([0.003] * 3)
    sm.update(np.array([0.003, 0.0, 0.0]), R, w, ee.r_feet_B, [False, True, True], CEILING_N_W, 0.2)
    assert sm.travel[0] == 0.0
    # Foot 1 lands again: a new anchor, where it is now.
    sm.update(np.array([0.004, 0.0, 0.0]), R, w, ee.r_feet_B, [True, True, True], CEILING_N_W, 0.3)
    sm.update(np.array([0.005, 0.0, 0.0]), R, w, ee.r_feet_B, [True, True, True], CEILING_N_W, 0.4)
    assert sm.travel == pytest.approx([0.001, 0.005, 0.005])
    assert sm.slipped and sm.slipped_foot == 1  # 5 mm reaches the limit (inclusive)
    sm.reset()
    assert sm.travel == [0.0, 0.0, 0.0] and sm.slipped is False and sm.slipped_foot == -1


@pytest.mark.parametrize("seed", range(4))
def test_dcc_matches_its_definition_on_random_geometry(seed):
    rng = np.random.default_rng(100 + seed)
    for _ in range(50):
        R, n = _random_rotation(rng), _unit(rng)
        r_cc, r_feet = rng.normal(size=3), rng.normal(size=(3, 3))
        touching = rng.random(3) < 0.6
        got = dcc_of(R, r_cc, r_feet, n, touching)
        if not touching.any():
            assert math.isnan(got)
            continue
        want = np.mean([abs(n @ (R @ (r_cc - r_feet[j]))) for j in range(3) if touching[j]])
        assert got == pytest.approx(want, rel=1e-12, abs=1e-15)


def test_beta_is_clamped_against_rounding():
    axis = np.array([0.0, 0.0, 1.0])
    assert beta_from_axis(axis, np.array([0.0, 0.0, -1.0000000001])) == 0.0
    assert beta_from_axis(axis, np.array([0.0, 0.0, 1.0000000001])) == math.pi


def test_delta_of_skips_unloaded_samples_without_warnings():
    feet = np.array([[1.0, 0.5, 0.5], [0.0, 0.0, 0.0], [0.4, 0.3, 0.2]])
    f_axis = np.array([2.0, 0.0, 0.9])  # S_ref 0.67, 0, 0.3 N: only the zero is skipped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = delta_of(feet, f_axis)
        assert math.isnan(delta_of(np.zeros((4, 3)), np.zeros(4)))
    ok = [0, 2]
    e = feet[ok] / (f_axis[ok, None] / 3) - 1
    assert got == pytest.approx(np.mean(np.sqrt(np.mean(e * e, axis=0))))


def test_delta_window_default_and_its_load_threshold():
    w = DeltaWindow()
    for _ in range(600):
        w.push([5.0, 5.0, 5.0], 15.0)
    assert w.count == 500  # 1 s at the 500 Hz cycle
    w = DeltaWindow(size=10, min_ref_n=1.0)
    w.push([1.0, 1.0, 1.0], 3.0)  # S_ref exactly at the threshold counts
    assert w.count == 1


def test_contact_detector_thresholds_and_counters():
    with pytest.raises(ValueError, match=r"^need 0 < off_n < on_n$"):
        FootContactDetector(on_n=0.6, off_n=0.0, samples=2)
    with pytest.raises(ValueError, match=r"^need 0 < off_n < on_n$"):
        FootContactDetector(on_n=0.6, off_n=0.6, samples=2)
    d = FootContactDetector(on_n=0.6, off_n=0.3, samples=2)
    assert d.touching.dtype == bool and d.touching.shape == (3,) and d.n_contact == 0
    for _ in range(5):
        d.update([0.6, 0.6, 0.6])  # at on_n: not above it
    assert d.n_contact == 0
    d.update([0.7, 0.7, 0.7])
    assert d.n_contact == 0  # one sample of two
    d.update([0.7, 0.7, 0.7])
    assert list(d.update([0.3, 0.3, 0.3])) == [True] * 3  # at off_n: not below it, and the count restarted
    d.update([0.2, 0.2, 0.2])
    assert d.n_contact == 3  # one below off_n of two
    d.update([0.2, 0.2, 0.2])
    assert d.n_contact == 0
    d.update([0.7, 0.7, 0.7])
    assert d.n_contact == 0  # the count restarted at the toggle: one sample again is not enough
    d.reset()
    d.update([0.7, 0.7, 0.7])
    assert d.n_contact == 0


def test_surface_normal_defaults():
    sn = SurfaceNormal()
    assert not sn.known and sn.learned is False
    R = euler_to_rot(0.02, -0.01, 0.3)
    a_B = np.array([0.0, 0.0, -1.0])
    for k in range(50):
        assert not sn.known, k
        sn.observe(R, a_B, n_contact=3)
    assert sn.known and sn.learned is True
    sn.forget()  # a learned normal is dropped, and learning starts over
    assert not sn.known and sn.learned is False
    for k in range(50):
        assert not sn.known, k
        sn.observe(R, -a_B, n_contact=3)
    np.testing.assert_allclose(sn.n_W, R @ a_B)  # the new surface's, nothing of the old one's sum
    configured = SurfaceNormal([0, 0, 1])
    assert configured.n_W.dtype == float and list(configured.n_W) == [0.0, 0.0, 1.0] and configured.learned is False
    configured.forget()
    assert configured.known  # a configured normal is kept


# ------------------------------------------------------------ tilt away


def _away_setup():
    from align_agent.control.contact import TiltAway

    m = vehicle.build(load_config("paper-hex"))
    a = np.array(m.ee.a_B)
    lateral = np.array(m.ee.r_feet_B) - np.array(m.ee.r_cc_B)
    lateral = lateral - np.outer(lateral @ a, a)
    return TiltAway(m.ee.a_B, m.ee.r_cc_B, m.ee.r_feet_B), a, lateral / np.linalg.norm(lateral, axis=1)[:, None]


def _tilted_towards(a, u, deg):
    """Attitude that turns the EE axis ``deg`` towards the unit direction ``u`` (across a)."""
    from align_agent.geometry import axis_angle_to_rot

    k = np.cross(a, u)
    return axis_angle_to_rot(k / np.linalg.norm(k), math.radians(deg))


def _turned(a, u, deg):
    """``u`` turned ``deg`` about the EE axis ``a``."""
    from align_agent.geometry import axis_angle_to_rot

    return axis_angle_to_rot(a, math.radians(deg)) @ u


@pytest.mark.parametrize("towards_deg", [0.0, 30.0, -55.0])
def test_a_pivot_into_the_first_feet_wedge_is_not_tilt_away(towards_deg):
    """Turning towards the first foot, or anywhere within 60 deg of it, is what a pivot does."""
    ta, a, c = _away_setup()
    one = np.array([True, False, False])
    assert ta.update(np.eye(3), one) == 0.0
    for deg in (2.0, 6.0, 11.0):
        assert ta.update(_tilted_towards(a, _turned(a, c[0], towards_deg), deg), one) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("psi_deg, share", [(90.0, 0.5), (120.0, math.sin(math.radians(60.0))), (180.0, 1.0)])
def test_a_turn_outside_the_wedge_counts_its_distance_from_it(psi_deg, share):
    """5 deg at psi from the first foot's direction: 5 sin(psi - 60 deg), all of it beyond 150."""
    ta, a, c = _away_setup()
    one = np.array([True, False, False])
    ta.update(np.eye(3), one)
    got = ta.update(_tilted_towards(a, _turned(a, c[0], psi_deg), 5.0), one)
    assert math.degrees(got) == pytest.approx(5.0 * share, rel=1e-3)


def test_two_feet_first_make_the_wedge_about_their_midpoint():
    ta, a, c = _away_setup()
    two = np.array([True, True, False])
    mid = (c[0] + c[1]) / np.linalg.norm(c[0] + c[1])
    ta.update(np.eye(3), two)
    assert ta.update(_tilted_towards(a, _turned(a, mid, 59.0), 8.0), two) == pytest.approx(0.0, abs=1e-12)
    assert math.degrees(ta.update(_tilted_towards(a, -mid, 4.0), two)) == pytest.approx(4.0, rel=1e-3)


def test_tilt_away_waits_for_a_foot_and_is_forgotten_at_reset():
    ta, a, c = _away_setup()
    none, one = np.zeros(3, bool), np.array([True, False, False])
    away = _tilted_towards(a, -c[0], 6.0)
    assert ta.update(away, none) == 0.0  # before any foot: the approach's own attitude
    ta.update(np.eye(3), one)
    assert math.degrees(ta.update(away, one)) == pytest.approx(6.0, rel=1e-3)
    assert math.degrees(ta.update(away, none)) == pytest.approx(6.0, rel=1e-3)  # a bounce keeps it
    ta.reset()
    assert ta.angle == 0.0 and ta.update(away, none) == 0.0


def test_three_feet_at_once_give_no_direction_to_leave():
    ta, a, c = _away_setup()
    ta.update(np.eye(3), np.ones(3, bool))
    assert ta.update(_tilted_towards(a, -c[0], 6.0), np.ones(3, bool)) == 0.0
