"""The paper's conditions: worked numbers, properties, domain errors."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from align_agent import conditions as c

DEG = math.pi / 180.0
betas = st.floats(min_value=0.0, max_value=30.0).map(lambda d: d * DEG)


@pytest.mark.parametrize(
    ("beta_deg", "expected", "paper"),
    [(6.0, 0.2129, 0.2), (11.0, 0.4059, 0.4)],
)
def test_mu_lim_matches_the_paper(beta_deg, expected, paper):
    v = c.mu_lim(beta_deg * DEG)
    assert v == pytest.approx(expected, abs=5e-4)
    assert round(v, 1) == paper  # the paper rounds to one decimal


def test_min_mu_s_matches_the_paper_rounding():
    assert c.min_mu_s(6 * DEG, 0.4) == pytest.approx(0.532, abs=1e-3)  # paper: 0.5
    assert c.min_mu_s(11 * DEG, 0.4) == pytest.approx(1.015, abs=1e-3)  # paper: 1


def test_min_force_is_the_papers_19_4_newton():
    f = c.min_force(6 * DEG, 0.0525, 0.5)
    assert f == pytest.approx(19.37, abs=0.01)
    assert c.condition2(20.0, 6 * DEG, 0.0525, 0.5)
    assert not c.condition2(19.0, 6 * DEG, 0.0525, 0.5)
    assert not c.condition2(f * (1 - 1e-9), 6 * DEG, 0.0525, 0.5)


def test_condition1_groups():
    assert not c.condition1(6 * DEG, 0.1, 0.4)  # group 1
    assert c.condition1(6 * DEG, 0.6, 0.4)  # group 2
    assert not c.condition1(11 * DEG, 0.6, 0.4)  # group 3
    assert c.condition1(11 * DEG, 1.2, 0.4)  # group 4


def test_mu_lim_is_zero_at_zero_and_symmetric():
    assert c.mu_lim(0.0) == 0.0
    assert c.mu_lim(-5 * DEG) == c.mu_lim(5 * DEG)


@pytest.mark.parametrize("beta", [c.BETA_DOMAIN_RAD, 40 * DEG, -40 * DEG, float("nan"), float("inf")])
def test_out_of_domain_beta_raises(beta):
    with pytest.raises(c.DomainError):
        c.mu_lim(beta)


@pytest.mark.parametrize(
    ("fn", "args"),
    [
        (c.min_force, (6 * DEG, -0.05, 0.5)),
        (c.min_force, (6 * DEG, 0.05, -0.5)),
        (c.min_d_r, (6 * DEG, 0.0, 0.5)),
        (c.min_mu_s, (6 * DEG, 0.0)),
        (c.min_mu_s, (6 * DEG, 1.5)),
        (c.condition1, (6 * DEG, -0.6, 0.4)),
        (c.max_beta_for_force, (5.0, 0.0525, 0.5)),  # no angle works
    ],
)
def test_invalid_inputs_raise_not_nan(fn, args):
    with pytest.raises(c.DomainError):
        fn(*args)


@given(b1=betas, b2=betas)
def test_mu_lim_increases_on_0_to_30_deg(b1, b2):
    lo, hi = sorted((b1, b2))
    assert c.mu_lim(lo) <= c.mu_lim(hi)


@given(beta=betas, d1=st.floats(0.01, 0.5), d2=st.floats(0.01, 0.5), tau=st.floats(0.01, 5.0))
def test_min_force_falls_as_d_r_grows(beta, d1, d2, tau):
    small, large = sorted((d1, d2))
    assert c.min_force(beta, large, tau) <= c.min_force(beta, small, tau)


@given(beta=betas, d_r=st.floats(0.01, 0.5), tau=st.floats(0.01, 5.0))
def test_min_force_and_min_d_r_invert_each_other(beta, d_r, tau):
    f = c.min_force(beta, d_r, tau)
    assert c.min_d_r(beta, f, tau) == pytest.approx(d_r, rel=1e-9)
    assert c.max_beta_for_force(f * (1 + 1e-9), d_r, tau) == pytest.approx(beta, abs=1e-4)


@given(beta=st.floats(0.01, 34.0).map(lambda d: d * DEG), eta=st.floats(0.05, 1.0))
def test_max_beta_for_friction_inverts_min_mu_s(beta, eta):
    mu = c.min_mu_s(beta, eta)
    assert c.max_beta_for_friction(mu, eta) == pytest.approx(beta, abs=1e-9)
    assert c.condition1(beta, mu * (1 + 1e-9), eta)
    assert not c.condition1(beta, mu * (1 - 1e-6), eta)


def test_the_disturbance_grows_by_the_lateral_forces_moment_about_the_tip_circle():
    assert c.disturbance_torque(0.3) == 0.3  # the paper's condition
    assert c.disturbance_torque(0.3, 0.6, 0.9) == pytest.approx(0.3 + 0.54)
    # the wider disturbance raises the force Condition 2 needs, in proportion
    assert c.min_force(0.1, 0.0525, c.disturbance_torque(0.3, 0.6, 0.9)) == pytest.approx(
        c.min_force(0.1, 0.0525, 0.3) * 0.84 / 0.3
    )


@pytest.mark.parametrize(("lever", "force", "name"), [(-0.1, 0.5, "lever"), (0.6, -0.5, "lateral_force")])
def test_a_negative_lever_or_lateral_force_is_named(lever, force, name):
    with pytest.raises(c.DomainError, match=name):
        c.disturbance_torque(0.3, lever, force)


def test_the_face_meets_the_surface_about_a_two_foot_edge_at_the_angle_worked_by_hand():
    """paper-hex: rim 60 mm, feet 6 mm spheres on 52.5 mm, face 15 mm behind the tips.
    About the edge (26.25 mm out) the rim is 33.75 mm beyond it and 9 mm behind the
    spheres' centres: atan(9 / 33.75) + asin(6 / 34.93) = 14.93 + 9.89 = 24.82 deg."""
    got = math.degrees(c.face_clearance(0.0525, 0.006, 0.06, 0.015))
    assert got == pytest.approx(24.82, abs=0.01)
    # Point feet: the rim's own angle; a deeper face clears more; none or within the edge: never.
    assert math.degrees(c.face_clearance(0.0525, 0.0, 0.06, 0.015)) == pytest.approx(
        math.degrees(math.atan2(15.0, 33.75)), abs=1e-9
    )
    assert c.face_clearance(0.0525, 0.006, 0.06, 0.025) > c.face_clearance(0.0525, 0.006, 0.06, 0.015)
    assert c.face_clearance(0.0525, 0.006, None, 0.015) == math.pi / 2
    assert c.face_clearance(0.0525, 0.006, 0.025, 0.015) == math.pi / 2
