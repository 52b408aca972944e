"""The contact model's measured properties (issue figures, hil/README.md):
penetration, restitution, energy, Coulomb friction for fast and slow loads,
and each output channel's wrench against the daemon's effectiveness column.
Plant level: no MAVLink, no daemon."""

import math

import numpy as np
import pytest

from hil.physics.body import BodyState, RigidBody, quat_to_rot, rot_to_quat
from hil.physics.feet import FeetContact, Surface

UP_N = np.array([0.0, 0.0, -1.0])  # a floor's normal, NED
H = 0.0005  # s: the harness's contact sub-step (1 kHz physics, 2 sub-steps)
MASS = 4.5  # kg, about the paper's vehicle


class Block:
    """A rigid block on three spherical feet (120 deg apart, 5 cm) on a floor, gravity
    off; the CoM in the plane of the contact points so tangential loads do not tip it."""

    R_S = 0.005

    def __init__(self, mass=MASS, mu_s=0.6, mu_k=0.48, **surface):
        self.m = mass
        self.J = np.diag([0.05, 0.05, 0.09])
        self.body = RigidBody(mass, self.J)
        feet = np.array([[0.05 * math.cos(a), 0.05 * math.sin(a), -self.R_S] for a in np.radians([0, 120, 240])])
        surface.setdefault("c_t", 2.0 * math.sqrt(surface.get("k_t", 1.0e5) * mass / 3.0))  # as the plant sets it
        self.surface = Surface(P_W=np.zeros(3), n_W=UP_N, mu_s=mu_s, mu_k=mu_k, **surface)
        self.contact = FeetContact(feet, self.R_S, self.surface)
        z = -UP_N
        x = np.cross([0, 1.0, 0], z)
        self.s = BodyState(np.zeros(3), np.zeros(3), rot_to_quat(np.column_stack((x, np.cross(z, x), z))), np.zeros(3))

    def step(self, f_ext_W, dt=H):
        R = quat_to_rot(self.s.q)
        f_c, tau_c = self.contact.wrench(self.s.p_W, self.s.v_W, R, self.s.w_B)
        self.body.step(self.s, np.asarray(f_ext_W, float) - self.m * np.array([0, 0, 9.80665]), tau_c, dt, f_c)
        return f_c

    def settle(self, push_n, seconds=0.5):
        for _ in range(int(seconds / H)):
            self.step([0.0, 0.0, push_n])

    def contact_point(self):
        return np.mean([f.anchor for f in self.contact.feet if f.anchor is not None], axis=0)


def test_penetration_at_20_n_on_three_feet_is_under_0_1_mm():
    b = Block()
    b.settle(20.0)
    depth = [f.depth for f in b.contact.feet]
    assert max(depth) <= 1.0e-4
    assert np.sum([f.f_n for f in b.contact.feet]) == pytest.approx(20.0, rel=1e-3)


@pytest.mark.parametrize(("speed", "e_lo", "e_hi"), [(0.15, 0.18, 0.22), (0.05, 0.22, 0.6)])
def test_restitution(speed, e_lo, e_hi):
    """0.2 at 0.15 m/s by construction (Hunt–Crossley); a slower impact bounces more."""
    b = Block()
    b.s.p_W = np.array([0.0, 0.0, -0.001])  # 1 mm above, falling at ``speed``
    b.s.v_W = np.array([0.0, 0.0, speed])
    for _ in range(4000):
        b.step(np.zeros(3))
        assert all(f.f_n >= 0.0 for f in b.contact.feet)  # never pulls
    e = -b.s.v_W[2] / speed
    assert e_lo <= e <= e_hi


def _energy(b, push_n):
    s = b.s
    kin = 0.5 * b.m * float(s.v_W @ s.v_W) + 0.5 * float(s.w_B @ b.J @ s.w_B)
    spring = sum(0.5 * b.surface.k_n * f.depth**2 for f in b.contact.feet)
    return kin + spring - push_n * float(s.p_W[2])  # the push's potential (it acts along +z)


@pytest.mark.parametrize("spin", [0.0, 0.5])
def test_undamped_contact_neither_gains_nor_loses_energy(spin):
    """Restitution 1 and no tangential damping: a bouncing and rocking block keeps its
    energy (cycle averages over 10 s change < 1 % per second) at the harness's sub-step."""
    push = 20.0
    b = Block(restitution=1.0, c_t=0.0)
    b.settle(push, 0.05)
    b.s.v_W = np.array([0.0, 0.0, 0.02])  # into the floor
    b.s.w_B = np.array([spin, 0.0, 0.0])  # rocking across the feet
    means = []
    for _ in range(10):
        e = [(_energy(b, push), b.step([0.0, 0.0, push]))[0] for _ in range(int(1.0 / H))]
        means.append(np.mean(e))
    rate = abs(means[-1] - means[0]) / abs(means[0]) / 9.0
    assert rate < 0.01, (means[0], means[-1])
    assert all(f.f_n > 0 for f in b.contact.feet) or spin  # still in contact (no hidden loss)


def _tangential_run(load, seconds, push=20.0, **kw):
    b = Block(**kw)
    b.settle(push)
    x0 = b.contact_point().copy()
    travel = 0.0
    for k in range(int(seconds / H)):
        b.step([load(k * H), 0.0, push])
        travel = max(travel, float(np.linalg.norm((b.contact_point() - x0)[:2])))
    return b, travel


def test_step_load_at_0_9_mu_s_holds():
    mu = 0.6
    b, travel = _tangential_run(lambda t: 0.9 * mu * 20.0, 1.0)
    assert travel < 1.0e-4
    assert not any(f.sliding for f in b.contact.feet)


def test_25_hz_load_inside_the_cone_holds():
    mu = 0.6
    _, travel = _tangential_run(lambda t: (0.5 + 0.1 * math.sin(2 * math.pi * 25 * t)) * mu * 20.0, 2.0)
    assert travel < 1.0e-4


def test_breakaway_within_2_percent_then_kinetic_then_resticks():
    mu_s, mu_k, push = 0.6, 0.48, 20.0
    b = Block(mu_s=mu_s, mu_k=mu_k)
    b.settle(push)
    load, broke = 0.0, None
    for k in range(int(20.0 / H)):  # slow ramp: 1 % of mu_s F_n per 0.1 s
        load = mu_s * push * 0.1 * k * H
        b.step([load, 0.0, push])
        if any(f.sliding for f in b.contact.feet):
            broke = load / push
            break
    assert broke is not None and broke == pytest.approx(mu_s, rel=0.02)
    for _ in range(int(0.5 / H)):  # held a little above breakaway: slides at mu_k
        f_c = b.step([1.05 * mu_s * push, 0.0, push])
    assert all(f.sliding for f in b.contact.feet)
    assert abs(f_c[0]) / abs(f_c[2]) == pytest.approx(mu_k, rel=0.02)
    for _ in range(int(1.0 / H)):  # load back inside the cone: it stops and sticks
        b.step([0.5 * mu_s * push, 0.0, push])
    assert not any(f.sliding for f in b.contact.feet)
    x1 = b.contact_point().copy()
    for _ in range(int(0.5 / H)):
        b.step([0.5 * mu_s * push, 0.0, push])
    assert np.linalg.norm(b.contact_point() - x1) < 1e-5
