"""Physics of the plant: rigid body, stick/slip feet, load sharing, determinism."""

import math

import numpy as np
import pytest

from hil.physics.body import BodyState, RigidBody, quat_to_rot
from hil.physics.feet import FeetContact, Surface
from hil.physics.plant import Plant
from hil.scenario import load_scenario

G = 9.80665
UP_N = np.array([0.0, 0.0, -1.0])  # a floor's normal (towards the body above it), NED


def test_free_body_conserves_angular_momentum_and_energy():
    J = np.diag([0.09, 0.11, 0.16])
    body = RigidBody(4.0, J)
    s = BodyState(np.zeros(3), np.zeros(3), (1.0, 0.0, 0.0, 0.0), np.array([1.0, 0.2, 3.0]))
    L0 = quat_to_rot(s.q) @ J @ s.w_B
    E0 = 0.5 * s.w_B @ J @ s.w_B
    for _ in range(5000):
        body.step(s, np.array([0.0, 0.0, -4.0 * G]), np.zeros(3), 0.0002)  # gravity cancelled
    L1 = quat_to_rot(s.q) @ J @ s.w_B
    E1 = 0.5 * s.w_B @ J @ s.w_B
    np.testing.assert_allclose(L1, L0, rtol=5e-3)
    assert pytest.approx(E0, rel=5e-3) == E1
    np.testing.assert_allclose(s.p_W, 0.0, atol=1e-12)


def test_free_fall_energy():
    body = RigidBody(2.0, np.eye(3) * 0.05)
    s = BodyState(np.zeros(3), np.array([1.0, 0.0, -3.0]), (1.0, 0.0, 0.0, 0.0), np.zeros(3))
    e0 = 0.5 * 2.0 * s.v_W @ s.v_W - 2.0 * G * s.p_W[2]
    for _ in range(1000):
        body.step(s, np.zeros(3), np.zeros(3), 0.001)
    e1 = 0.5 * 2.0 * s.v_W @ s.v_W - 2.0 * G * s.p_W[2]
    assert e1 == pytest.approx(e0, rel=2e-3)


class Tripod:
    """A 1 kg block on three spherical feet (120 deg apart, r = 5 cm) on a plane.

    The CoM lies in the plane of the contact points, so sideways loads do
    not tip it and the three feet share every load equally.
    """

    R_S = 0.005

    def __init__(self, mu_s=0.6, mu_k=0.5, n_W=UP_N, mass=1.0):
        self.m = mass
        self.body = RigidBody(mass, np.eye(3) * 0.01)
        feet = np.array([[0.05 * math.cos(a), 0.05 * math.sin(a), -self.R_S] for a in np.radians([0, 120, 240])])
        self.surface = Surface(P_W=np.zeros(3), n_W=np.asarray(n_W, float), mu_s=mu_s, mu_k=mu_k)
        self.contact = FeetContact(feet, self.R_S, self.surface)
        R = self.tilt_R(n_W)
        self.s = BodyState(-0.0005 * np.asarray(n_W, float), np.zeros(3), _quat(R), np.zeros(3))

    @staticmethod
    def tilt_R(n_W):
        z = -np.asarray(n_W, float)  # body +z (down in the body) points into the plane
        x = np.cross([0, 1.0, 0], z)
        x /= np.linalg.norm(x)
        return np.column_stack((x, np.cross(z, x), z))

    def step(self, f_ext_W, dt=0.0002):
        R = quat_to_rot(self.s.q)
        f_c, tau_c = self.contact.wrench(self.s.p_W, self.s.v_W, R, self.s.w_B)
        self.body.step(self.s, f_ext_W + f_c, tau_c, dt)
        return f_c


def _quat(R):
    from hil.physics.body import rot_to_quat

    return rot_to_quat(R)


@pytest.mark.parametrize("mu_s", [0.3, 0.6, 1.2])
def test_breakaway_ratio_is_mu_s(mu_s):
    tp = Tripod(mu_s=mu_s, mu_k=0.8 * mu_s)
    push_n = 20.0  # extra normal load
    for _ in range(3000):  # settle
        tp.step(np.array([0.0, 0.0, push_n]))
    ratio_at_break, last_stick_ratio = None, 0.0
    for k in range(60000):
        f_t = mu_s * (push_n + G) * (k / 30000)  # slow ramp to 2 mu_s F_n over 12 s
        f_c = tp.step(np.array([f_t, 0.0, push_n]))
        ratio = np.linalg.norm(f_c - (f_c @ UP_N) * UP_N) / float(f_c @ UP_N)
        if any(f.sliding for f in tp.contact.feet):
            ratio_at_break = f_t / (push_n + G)
            break
        last_stick_ratio = ratio
    assert ratio_at_break is not None, "the tripod never slid"
    assert ratio_at_break == pytest.approx(mu_s, rel=0.02)  # applied load ratio at breakaway
    assert last_stick_ratio == pytest.approx(mu_s, rel=0.02)  # the surface's ratio just before
    assert last_stick_ratio <= mu_s * (1 + 1e-6)
    for _ in range(5000):  # and once sliding, kinetic friction
        f_c = tp.step(np.array([f_t, 0.0, push_n]))
    assert np.linalg.norm(f_c - (f_c @ UP_N) * UP_N) / float(f_c @ UP_N) == pytest.approx(0.8 * mu_s, rel=0.02)


@pytest.mark.parametrize(("factor", "slides"), [(0.9, False), (1.1, True)])
def test_block_on_incline(factor, slides):
    """Gravity is turned slowly to the incline angle (as tilting a board gently),
    then held: the block sticks below atan(mu_S) and slides above."""
    mu_s = 0.5
    theta = math.atan(mu_s) * factor
    tp = Tripod(mu_s=mu_s, mu_k=0.8 * mu_s)
    steps_ramp, steps_hold = 20000, 15000  # 4 s, 3 s
    for k in range(steps_ramp + steps_hold):
        th = theta * min(1.0, k / steps_ramp)
        tp.step(tp.m * G * np.array([math.sin(th), 0.0, math.cos(th) - 1.0]))  # gravity tilted by th
    travel = max(f.slip_m for f in tp.contact.feet)
    if slides:
        assert travel > 0.05
    else:
        assert travel < 0.001


def test_centred_load_is_shared_equally():
    tp = Tripod(mu_s=0.8, mu_k=0.6)
    for _ in range(20000):
        tp.step(np.array([0.0, 0.0, 30.0]))
    fn = np.array([f.f_n for f in tp.contact.feet])
    np.testing.assert_allclose(fn, (30.0 + G) / 3, rtol=0.01)


def test_feet_never_pull():
    tp = Tripod()
    for _ in range(2000):
        tp.step(np.array([0.0, 0.0, 5.0]))
    for _ in range(2000):
        tp.step(np.array([0.0, 0.0, -30.0]))  # lift off hard
        assert all(f.f_n >= 0.0 for f in tp.contact.feet)


def _run_plant(seed):
    scn = load_scenario("paper-fref20", seed=seed)
    pl = Plant(scn.config, scn, np.random.default_rng(seed))
    cmd = np.full(6, 0.55)
    for _ in range(500):
        pl.step(0.001, cmd, True, 2)
    return np.concatenate((pl.state.p_W, pl.state.v_W, pl.state.w_B, pl.loads.torque.x))


def test_same_seed_same_trajectory():
    np.testing.assert_array_equal(_run_plant(3), _run_plant(3))
    assert not np.array_equal(_run_plant(3), _run_plant(4))


def test_hull_crossing_is_a_crash():
    scn = load_scenario("paper-group2")
    pl = Plant(scn.config, scn, np.random.default_rng(0))
    pl.state.p_W = pl.state.p_W - 0.6 * pl.surface.n_W  # push the whole vehicle through the ceiling
    pl.step(0.001, np.zeros(6), True)
    assert pl.crashed and "surface" in pl.crash_reason
