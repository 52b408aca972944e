"""ALIGNED means three loaded feet (hysteresis and dwell), the foot balance's fade, and
the hold figures a push record carries."""

import dataclasses

import pytest

from align_agent.daemon.state_machine import Request, S
from tests.daemon.drive import DT, Drive


def in_contact(cfg, **patch):
    d = Drive(cfg, **patch)
    d.to_approach()
    d.run(0.3)
    d.contact(1, v_axis=0.12)
    d.step()
    assert d.state == S.CONTACT
    return d


def with_balance(cfg, mode):
    return dataclasses.replace(cfg, control=dataclasses.replace(cfg.control, foot_balance=mode))


def test_three_feet_touching_but_one_barely_loaded_is_not_aligned(cfg):
    share = cfg.contact.aligned_min_share
    d = in_contact(cfg)
    # 18 N in all, foot 1 at 0.9 of its share: touching (over contact_on_n), not loaded enough.
    low = 0.9 * share * 6.0
    d.contact(3, loads=[low, (18.0 - low) / 2, (18.0 - low) / 2])
    d.run(1.0)
    assert d.state == S.CONTACT
    d.contact(3, loads=[1.1 * share * 6.0, 8.0, 8.0])
    d.run(cfg.sequence.aligned_dwell - 0.01)
    assert d.state == S.CONTACT  # loaded, not yet for the dwell
    d.run(0.02)
    assert d.state == S.ALIGNED
    assert d.m.push.time_to_aligned_s is not None


def test_an_even_blip_shorter_than_the_dwell_does_not_align(cfg):
    d = in_contact(cfg)
    for _ in range(5):
        d.contact(3)
        d.run(cfg.sequence.aligned_dwell / 2)
        d.contact(2)
        d.run(0.05)
    assert d.state == S.CONTACT and d.m.push.time_to_aligned_s is None


def test_aligned_is_left_only_after_a_foot_stays_under_half_its_share(cfg):
    share, dwell = cfg.contact.aligned_min_share, cfg.sequence.aligned_dwell
    d = in_contact(cfg)
    d.contact(3)
    d.run(dwell + 2 * DT)
    assert d.state == S.ALIGNED
    # Between half the share and the share: still ALIGNED (hysteresis).  The loads are
    # heavy enough that the light foot stays over feet.contact_on_n, which leaves at once.
    d.contact(3, loads=[0.7 * share * 30.0, 40.0, 40.0])
    d.run(1.0)
    assert d.state == S.ALIGNED
    # Under half of it, briefly: still ALIGNED; for the dwell: CONTACT.
    d.contact(3, loads=[0.4 * share * 30.0, 40.0, 40.0])
    d.run(dwell - 0.02)
    assert d.state == S.ALIGNED
    d.contact(3)
    d.run(0.1)
    d.contact(3, loads=[0.4 * share * 30.0, 40.0, 40.0])
    d.run(dwell + 2 * DT)
    assert d.state == S.CONTACT
    assert any("ALIGNED -> CONTACT: a foot at 0.09 of f/3" in e for e in d.events())


def test_a_foot_off_or_light_leaves_aligned_at_once_and_no_foot_is_contact_lost(cfg):
    """A lifted foot, or one under ``feet.contact_on_n``, is not alignment, however brief
    (the dwell is for a low share on a loaded foot); the daemon's ALIGNED must not outlast
    it.  All feet off stays ALIGNED for the contact-lost abort to judge."""
    d = in_contact(cfg)
    on = cfg.feet.contact_on_n
    light = (3, [0.99 * on, 8.0, 8.0], f"a foot heading to {0.99 * on:.2f} N")
    for n, loads, why in ((2, None, "2 feet touching"), light):
        d.contact(3)
        d.run(cfg.sequence.aligned_dwell - 0.01)
        assert d.state == S.CONTACT  # in only after the dwell of three loaded feet
        d.run(0.02)
        assert d.state == S.ALIGNED
        d.contact(n, loads=loads)  # a foot off; a foot touching under a touch's load
        d.step()
        assert d.state == S.CONTACT
        assert any(f"ALIGNED -> CONTACT: {why}" in e for e in d.events())
    d.contact(3)
    d.run(cfg.sequence.aligned_dwell + 2 * DT)
    assert d.state == S.ALIGNED
    d.contact(0)
    d.step()
    assert d.state == S.ALIGNED
    d.run(cfg.sequence.contact_lost_time + 2 * DT)
    assert d.state == S.ABORTING and d.m.reason == "contact-lost"


@pytest.mark.parametrize("mode", ["on", "off"])
def test_foot_balance_fades_in_when_aligned_and_goes_at_once_when_a_foot_drops(cfg, mode):
    d = in_contact(with_balance(cfg, mode))
    d.contact(3)
    d.run(cfg.sequence.aligned_dwell - 0.01)  # CONTACT, three feet: pivoting, never balanced
    assert d.state == S.CONTACT and d.outs[-1].cmd.balance == 0.0
    d.run(0.02)
    assert d.state == S.ALIGNED
    first = d.outs[-1].cmd.balance
    d.run(cfg.sequence.release_axes_time / 2)
    half = d.outs[-1].cmd.balance
    d.run(cfg.sequence.release_axes_time)
    full = d.outs[-1].cmd.balance
    if mode == "off":
        assert first == half == full == 0.0
        return
    assert 0.0 < first <= 0.2 and half == pytest.approx(first + 0.5, abs=0.03) and full == 1.0
    d.contact(3, loads=[0.4 * cfg.contact.aligned_min_share * 30.0, 40.0, 40.0])
    d.step()
    assert d.state == S.ALIGNED and d.outs[-1].cmd.balance == 0.0  # at once, before ALIGNED is left


def test_the_push_record_carries_the_hold(cfg):
    dwell = cfg.sequence.aligned_dwell
    d = in_contact(cfg)
    d.contact(3)
    d.run(dwell + 2 * DT)
    d.run(1.0 - dwell)  # ~1 s ALIGNED, even
    d.contact(2, loads=[0.0, 9.0, 9.0])
    d.run(1.0)  # 1 s on two feet: CONTACT at once
    assert d.state == S.CONTACT
    d.step(Request("release"))
    d.contact(0)
    d.run(3.0)
    rec = next(o.push_record for o in d.outs if o.push_record)
    # ALIGNED from dwell to 1 s (left with the foot), the window from dwell to 2 s.
    assert rec.aligned_share == pytest.approx((1.0 - dwell) / (2.0 - dwell), abs=0.01)
    assert rec.foot_min_share_p5 == pytest.approx(0.005)  # the lowest bin: a foot at 0
    assert rec.delta_mean > 0.3
    assert rec.cop_mm_p95 is None  # the driver gives no CoP


def test_a_foot_falling_fast_leaves_aligned_before_its_load_is_light(cfg):
    """The exit reads each foot's load ``contact.aligned_exit_lead`` s ahead on its
    falling rate: a foot still at 2 N that the core sees heading under the exit load
    leaves ALIGNED now; the same load steady or rising stays."""
    d = in_contact(cfg)
    d.contact(3)
    d.run(cfg.sequence.aligned_dwell + 2 * DT)
    assert d.state == S.ALIGNED
    d.loads([2.0, 8.0, 8.0])  # steady: stays
    d.run(0.1)
    assert d.state == S.ALIGNED
    d.loads([2.0, 8.0, 8.0], ahead=[0.5, 8.0, 8.0])
    d.step()
    assert d.state == S.CONTACT
    assert any("ALIGNED -> CONTACT: a foot heading to 0.50 N" in e for e in d.events())


def test_the_core_carries_only_a_falling_load_ahead(cfg):
    """``feet_ahead_n`` is the load plus lead x rate for a falling foot, the load itself for
    a rising or steady one, and the load as read without rates."""
    import numpy as np

    from align_agent.control.core import ControlCore
    from align_agent.control.state import VehicleState

    core = ControlCore(cfg)
    lead = cfg.contact.aligned_exit_lead
    st = VehicleState(0.0, np.array([0.0, 0.0, -2.0]), np.zeros(3), np.eye(3), np.zeros(3))
    ind = core.sense(st, np.array([2.0, 5.0, 5.0]), (-150.0, 40.0, 0.0))
    assert ind.feet_ahead_n == pytest.approx((2.0 - 150.0 * lead, 5.0, 5.0))
    st = VehicleState(0.002, st.p_W, st.v_B, st.R_W_B, st.w_B)
    assert core.sense(st, np.array([2.0, 5.0, 5.0])).feet_ahead_n == pytest.approx((2.0, 5.0, 5.0))
