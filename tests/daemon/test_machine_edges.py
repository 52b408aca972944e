"""The state machine at its edges: the exact words and severities an operator reads, the
push record's times, each threshold at its own value, and the paths out of HANDOVER
with a foot down.  Each test kills mutants of ``state_machine.py`` that the flows in
``test_state_machine.py`` cannot tell apart (docs/testing.md, "Mutation testing")."""

import math

import numpy as np
import pytest

from align_agent.daemon.state_machine import (
    SEV_CRITICAL,
    SEV_ERROR,
    SEV_INFO,
    SEV_NOTICE,
    SEV_WARNING,
    ExitPhase,
    Request,
    S,
)
from align_agent.geometry import euler_to_rot

from .drive import DT, Drive


def _at(d, text):
    """The sample time of the event whose text starts with ``text``."""
    return next(t for t, _, x in d.transcript() if x.startswith(text))


def _released(d):
    d.run(d.cfg.force.target / d.cfg.force.ramp + 0.05)
    d.contact(0)
    d.run(2 * d.cfg.sequence.restore_time + 0.05)
    assert d.state == S.FREE_FLIGHT


def _one_push(cfg):
    """A drive through one push, aligned, released and back in FREE_FLIGHT."""
    d = Drive(cfg)
    d.to_aligned()
    d.step(Request("release"))
    _released(d)
    return d


def test_a_push_cycle_reads_word_for_word_and_its_record_times_each_phase(cfg):
    d = _one_push(cfg)
    assert [(sev, text) for _, sev, text in d.transcript()] == [
        (SEV_INFO, "BOOT -> IDLE: links up"),
        (SEV_INFO, "IDLE -> FREE_FLIGHT: armed in offboard"),
        (SEV_INFO, "FREE_FLIGHT -> HANDOVER: interaction engaged"),
        (SEV_INFO, "HANDOVER -> APPROACH: push 20.0 N"),
        (SEV_INFO, "APPROACH -> CONTACT: 1 feet touching"),
        (SEV_INFO, "CONTACT -> ALIGNED: 3 feet loaded, least 1.00 of f/3"),
        (SEV_INFO, "ALIGNED -> RELEASING: release"),
        (SEV_INFO, "RELEASING -> FREE_FLIGHT: released"),
    ]
    assert d.entries_timed()
    (rec,) = [o.push_record for o in d.outs if o.push_record]
    t_push = _at(d, "HANDOVER -> APPROACH")
    assert rec.t_push == t_push and rec.target_force_n == 20.0
    assert rec.ramp_n_s == cfg.force.ramp and rec.hold_s == 0.0
    assert rec.time_to_contact_s == pytest.approx(_at(d, "APPROACH -> CONTACT") - t_push, abs=1e-12)
    assert rec.time_to_aligned_s == pytest.approx(_at(d, "CONTACT -> ALIGNED") - t_push, abs=1e-12)
    assert rec.t_end == _at(d, "RELEASING -> FREE_FLIGHT")
    assert rec.exit_s == pytest.approx(rec.t_end - _at(d, "ALIGNED -> RELEASING"), abs=1e-12)
    assert rec.end_reason == "release"


def test_an_abort_reads_critical_then_a_warning_naming_its_reason(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.step(Request("abort"))
    d.run(0.5)
    d.contact(0)
    d.run(1.0)
    assert d.state == S.FREE_FLIGHT
    assert [(sev, text) for _, sev, text in d.transcript()][-2:] == [
        (SEV_CRITICAL, "ALIGNED -> ABORTING: gcs-abort"),
        (SEV_WARNING, "ABORTING -> FREE_FLIGHT: abort complete (gcs-abort)"),
    ]
    (rec,) = [o.push_record for o in d.outs if o.push_record]
    assert rec.end_reason == "gcs-abort" and d.entries_timed()


def test_a_push_with_a_hold_releases_itself_at_the_hold_time(cfg):
    d = Drive(cfg)
    d.to_handover()
    d.step(Request("push", force=20.0, ramp=30.0, hold=1.0))
    d.run(0.3)
    d.contact(3)
    d.run(cfg.sequence.aligned_dwell + 2 * DT)
    assert d.state == S.ALIGNED
    t_aligned = d.m.timers.aligned
    d.t = t_aligned + 1.0 - DT  # just short of the hold
    d.step()
    assert d.state == S.ALIGNED
    d.t = t_aligned + 1.0  # exactly the hold
    d.step()
    assert d.state == S.RELEASING
    assert d.transcript()[-1][1:] == (SEV_INFO, "ALIGNED -> RELEASING: hold time elapsed")
    _released(d)
    (rec,) = [o.push_record for o in d.outs if o.push_record]
    assert rec.end_reason == "hold-complete" and rec.ramp_n_s == 30.0 and rec.hold_s == 1.0


@pytest.mark.parametrize(
    "leave, words",
    [
        (lambda d: d.step(Request("disable")), "HANDOVER -> FREE_FLIGHT: interaction disengaged"),
        (lambda d: d.step(Request("release")), "HANDOVER -> FREE_FLIGHT: release before push"),
    ],
)
def test_leaving_handover_names_why_and_aborts_instead_with_a_foot_down(cfg, leave, words):
    d = Drive(cfg)
    d.to_free_flight()
    d.step(Request("enable"))
    leave(d)
    assert d.state == S.FREE_FLIGHT and d.transcript()[-1][1:] == (SEV_INFO, words)
    assert d.m.t_enter == d.transcript()[-1][0]
    out = d.step()
    np.testing.assert_allclose(out.cmd.ref.R_W_B, d.m.R_free)  # held at the attitude it had
    # During the tare (a touch is not yet an abort) a foot comes down, then the operator leaves.
    d = Drive(cfg)
    d.to_free_flight()
    d.step(Request("enable"))
    d.contact(1)
    d.step()
    assert d.state == S.HANDOVER
    leave(d)
    assert d.state == S.ABORTING and d.transcript()[-1][2] == "HANDOVER -> ABORTING: contact-in-handover"


def test_the_handover_timeout_is_inclusive_and_counts_from_its_entry(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    d.t = 100.0
    d.step(Request("enable"))
    assert d.m.t_enter == 100.0
    d.run(cfg.sequence.tare_time + 0.05)
    d.t = 100.0 + cfg.sequence.handover_timeout - DT
    d.step()
    assert d.state == S.HANDOVER and d.m.tare_pending is False
    d.t = 100.0 + cfg.sequence.handover_timeout
    d.step()
    assert d.state == S.FREE_FLIGHT
    assert d.transcript()[-1][1:] == (SEV_NOTICE, "HANDOVER -> FREE_FLIGHT: handover-timeout: no PUSH")
    assert d.m.tare_pending is False


def test_the_first_alignment_times_from_the_first_touch_even_after_a_bounce(cfg):
    d = Drive(cfg)
    d.to_approach(20.0)
    d.run(0.3)
    d.contact(1)
    d.step()
    t_touch = _at(d, "APPROACH -> CONTACT")
    d.contact(0)
    d.run(cfg.sequence.contact_lost_time + 2 * DT)
    assert d.state == S.APPROACH  # bounced off
    d.contact(1)
    d.step()
    assert d.state == S.CONTACT and d.m.t_enter > t_touch
    d.t = t_touch + cfg.sequence.align_timeout  # at the bound: not yet
    d.step()
    assert d.state == S.CONTACT
    d.t = t_touch + cfg.sequence.align_timeout + DT
    d.step()
    assert d.state == S.ABORTING and d.transcript()[-1][2] == "CONTACT -> ABORTING: align-timeout"


def test_a_touch_in_a_slowed_approach_ramps_on_from_the_force_applied(cfg):
    d = Drive(cfg)
    d.to_approach(20.0)
    d.run(0.3)
    assert d.m.blend.f_ref > 1.0
    d.contact(1)
    d.step(f_cmd=0.5)
    # From the 0.5 N applied, then one sample of the ramp.
    assert d.state == S.CONTACT and d.m.blend.f_ref == pytest.approx(0.5 + cfg.force.ramp * DT)


@pytest.mark.parametrize("foot", [0, 1, 2])
def test_every_foot_must_carry_aligned_min_n_to_enter_and_a_touch_to_stay(cfg, foot):
    """A light push whose shares are even enough but one foot (each in turn) reads under
    ``contact.aligned_min_n``: not ALIGNED; at exactly that load: ALIGNED.  Once ALIGNED the
    foot may fall to ``contact.aligned_exit_n`` and it stays (the hysteresis); under it, CONTACT
    at once."""
    lo, on = cfg.contact.aligned_min_n, cfg.contact.aligned_exit_n
    assert cfg.feet.contact_on_n < on < lo
    d = Drive(cfg)
    d.to_contact(1)
    loads = [1.5 * lo, 1.5 * lo, 1.5 * lo]
    loads[foot] = lo - 0.01
    d.contact(3, loads=loads)
    d.run(cfg.sequence.aligned_dwell + 0.05)
    assert d.state == S.CONTACT
    loads[foot] = lo
    d.contact(3, loads=loads)
    d.run(cfg.sequence.aligned_dwell + 0.05)
    assert d.state == S.ALIGNED
    loads[foot] = on
    d.contact(3, loads=loads)
    d.run(cfg.sequence.aligned_dwell + 0.05)
    assert d.state == S.ALIGNED
    loads[foot] = on - 0.01
    d.contact(3, loads=loads)
    d.step()
    assert d.state == S.CONTACT


def test_the_share_limit_for_aligned_is_inclusive(cfg):
    d = Drive(cfg)
    d.to_contact(1)
    d.contact(3, loads=[6.0, 6.0, 6.0])
    d.ind.foot_min_share = cfg.contact.aligned_min_share  # exactly the limit
    d.run(cfg.sequence.aligned_dwell + 0.05)
    assert d.state == S.ALIGNED


def test_aligned_with_one_foot_left_goes_back_to_contact_saying_so(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.contact(1)
    d.run(cfg.sequence.aligned_dwell + 2 * DT)
    assert d.state == S.CONTACT
    assert d.transcript()[-1][1:] == (SEV_NOTICE, "ALIGNED -> CONTACT: 1 feet touching")


def test_the_tilt_beyond_the_free_flight_attitude_subtracts_that_attitude_s_own(cfg):
    d = Drive(cfg)
    m = d.m
    R = euler_to_rot(math.radians(12.0), 0.0, 0.0)
    assert m.tilt_beyond_free(R) == pytest.approx(12.0)  # no free-flight attitude yet: level
    m.R_free = euler_to_rot(0.0, math.radians(5.0), 0.0)
    assert m.tilt_beyond_free(R) == pytest.approx(12.0 - 5.0)
    assert m.tilt_beyond_free(np.diag([1.0, -1.0, -1.0])) == pytest.approx(180.0 - 5.0)  # upside down


def test_a_setpoint_is_refused_beyond_its_reach_and_sets_only_the_yaw(cfg):
    from align_agent.daemon.state_machine import SETPOINT_MAX_M

    d = Drive(cfg)
    d.to_free_flight()
    p = d.p.copy()
    far = p + np.array([SETPOINT_MAX_M + 0.01, 0.0, 0.0])
    assert d.step(Request("setpoint", xyz=tuple(far))).ack[0] != 0
    edge = p + np.array([0.0, -SETPOINT_MAX_M * 0.999, 0.0])
    assert d.step(Request("setpoint", xyz=tuple(edge), yaw=0.3)).ack[0] == 0
    np.testing.assert_allclose(d.m.ref.p_W, edge)
    np.testing.assert_allclose(d.m.ref.R_W_B, euler_to_rot(0.0, 0.0, 0.3), atol=1e-12)


@pytest.mark.parametrize(
    "request_kw, words",
    [
        (dict(force=45.0), "PUSH denied: force 45 N exceeds limits.max_force 40"),
        (dict(force=-1.0), "PUSH denied: force must be > 0 N (0 = default), asked -1"),
        (dict(ramp=250.0), "PUSH denied: ramp 250 N/s exceeds force.max_ramp 200"),
        (dict(hold=700.0), "PUSH denied: hold 700 s exceeds sequence.max_hold 600"),
        (dict(measure=True, measure_duration=601.0), "PUSH denied: window 601 s exceeds its limit 600"),
        (dict(measure=False, measure_duration=601.0), None),  # no window asked: its length is not checked
    ],
)
def test_each_push_parameter_is_denied_in_its_own_words(cfg, request_kw, words):
    assert (cfg.limits.max_force, cfg.force.max_ramp, cfg.sequence.max_hold) == (40.0, 200.0, 600.0)
    d = Drive(cfg)
    d.to_handover()
    ack = d.step(Request("push", **request_kw)).ack
    if words is None:
        assert ack[0] == 0 and d.state == S.APPROACH
    else:
        assert ack == (2, words) and d.state == S.HANDOVER


def test_push_with_stale_feet_and_setpoint_with_nan_are_denied_in_their_own_words(cfg):
    d = Drive(cfg)
    d.to_handover()
    assert d.step(Request("push", force=20.0), feet_ok=False).ack == (
        2,
        "PUSH denied: foot data stale, faulty or untared",
    )
    d = Drive(cfg)
    d.to_free_flight()
    assert d.step(Request("setpoint", xyz=(0.0, float("nan"), -2.0))).ack == (
        2,
        "SETPOINT denied: x, y, z must be finite",
    )
    d.step(Request("enable"))
    assert d.step(Request("disable")).ack == (0, "")


def test_a_bounce_and_an_uneven_hold_are_notices_in_their_own_words(cfg):
    d = Drive(cfg)
    d.to_contact(1)
    d.contact(0)
    d.run(cfg.sequence.contact_lost_time + 2 * DT)
    assert d.transcript()[-1][1:] == (SEV_NOTICE, "CONTACT -> APPROACH: bounced off")
    assert d.m.t_enter == d.transcript()[-1][0]
    d = Drive(cfg)
    d.to_aligned()
    d.contact(3, loads=[0.9, 14.0, 14.0])  # three touching, one at 0.09 of f/3 (over aligned_exit_n)
    d.run(cfg.sequence.aligned_dwell + 2 * DT)
    assert d.transcript()[-1][1:] == (SEV_NOTICE, "ALIGNED -> CONTACT: a foot at 0.09 of f/3")


def _stuck_abort(cfg):
    """A drive whose vehicle does not move, aborted from ALIGNED until the abort gives up."""
    d = Drive(cfg, follow=False)
    d.to_aligned()
    d.step(Request("abort"))
    while d.state == S.ABORTING:
        d.step()
    return d


def test_a_stuck_abort_is_a_critical_fault_naming_its_reason(cfg):
    d = _stuck_abort(cfg)
    t, sev, text = d.transcript()[-1]
    assert (sev, text) == (SEV_CRITICAL, "ABORTING -> FAULT: abort-stuck (gcs-abort): cannot clear the surface")
    assert d.m.t_enter == t


def test_push_is_rejected_during_the_tare_and_a_denial_is_not_undone_by_the_measure_flag(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    d.step(Request("enable"))
    assert d.step(Request("push", force=20.0)).ack[0] == 1  # TEMPORARILY_REJECTED: still taring
    d.run(cfg.sequence.tare_time + 0.05)
    ack = d.step(Request("push", force=45.0, measure=True, measure_duration=2.0)).ack
    assert ack == (2, "PUSH denied: force 45 N exceeds limits.max_force 40") and d.state == S.HANDOVER


def test_disable_in_free_flight_is_accepted_as_a_retry(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    assert d.step(Request("disable")).ack == (0, "") and d.state == S.FREE_FLIGHT


def _exact(cfg, **seq):
    """The config with sequence times that are exact in binary, so a sample can land on a bound."""
    import dataclasses

    return dataclasses.replace(cfg, sequence=dataclasses.replace(cfg.sequence, **seq))


def _held(d, t0, n, loads=None, seconds=0.125):
    """``n`` feet (``loads``) from ``t0`` and again exactly ``seconds`` later; the state then."""
    d.contact(n, loads=loads)
    d.t = t0
    d.step()
    d.t = t0 + seconds
    d.step()
    return d.state


def test_every_dwell_and_timeout_is_inclusive_at_its_own_value(cfg):
    cfg = _exact(cfg, aligned_dwell=0.125, contact_lost_time=0.125, align_timeout=8.0)
    d = Drive(cfg)
    d.to_approach(20.0)
    d.t = 64.0
    d.contact(1)
    d.step()
    assert d.state == S.CONTACT
    # Bounce: off for exactly contact_lost_time.
    assert _held(d, 64.5, 0) == S.APPROACH
    assert d.transcript()[-1][2] == "CONTACT -> APPROACH: bounced off"
    d.t = 66.0
    d.contact(1)
    d.step()
    assert _held(d, 67.0, 3) == S.ALIGNED  # three feet even for exactly aligned_dwell
    assert _held(d, 68.0, 3, [0.6, 9.0, 9.0]) == S.CONTACT  # one foot light as long: back
    assert _held(d, 69.0, 3) == S.ALIGNED  # even again: the timers were cleared, not left half-set
    assert _held(d, 70.0, 1) == S.CONTACT
    assert _held(d, 71.0, 0) == S.APPROACH  # bounced twice: the contact-lost timer was cleared too


def test_the_align_timeout_is_exclusive_at_its_own_value(cfg):
    cfg = _exact(cfg, align_timeout=8.0)
    d = Drive(cfg)
    d.to_approach(20.0)
    d.t = 64.0
    d.contact(1)
    d.step()
    d.t = 72.0  # exactly the timeout: still trying
    d.step()
    assert d.state == S.CONTACT
    d.t = 72.0 + DT
    d.step()
    assert d.state == S.ABORTING


def test_a_second_push_retreats_from_its_own_start(cfg):
    d = _one_push(cfg)
    d.p = d.p + np.array([0.5, 0.0, 0.0])  # flown elsewhere
    d.run(0.5)
    d.step(Request("enable"))
    d.run(cfg.sequence.tare_time + 0.05)
    d.step(Request("push", force=20.0))
    d.run(0.3)
    d.contact(3)
    d.run(cfg.sequence.aligned_dwell + 0.05)
    assert d.state == S.ALIGNED
    d.step(Request("release"))
    _released(d)
    recs = [o.push_record for o in d.outs if o.push_record]
    assert len(recs) == 2
    for rec in recs:
        assert rec.retreat_m == pytest.approx(recs[0].retreat_m, abs=0.01)
    assert d.m.exit.phase == ExitPhase.NONE


def test_the_tilt_beyond_free_is_clamped_against_rounding(cfg):
    m = Drive(cfg).m
    assert m.tilt_beyond_free(np.diag([1.0, 1.0, 1.0000000001])) == 0.0
    assert m.tilt_beyond_free(np.diag([1.0, -1.0, -1.0000000001])) == pytest.approx(180.0)


def test_a_setpoint_exactly_at_its_reach_is_accepted(cfg):
    from align_agent.daemon.state_machine import SETPOINT_MAX_M

    d = Drive(cfg)
    d.to_free_flight()
    d.p = np.array([0.0, 0.0, -2.0])
    target = (0.0, 0.0, -2.0 + SETPOINT_MAX_M)
    assert float(np.linalg.norm(np.array(target) - d.p)) == SETPOINT_MAX_M
    assert d.step(Request("setpoint", xyz=target)).ack[0] == 0


def test_a_fault_commands_nothing(cfg):
    d = _stuck_abort(cfg)
    out = d.step()
    assert d.state == S.FAULT and not out.stream
    assert (out.cmd.f_ref, out.cmd.s_lin, out.cmd.s_ang, out.cmd.balance) == (0.0, 0.0, 0.0, 0.0)


# ---------------------------------------------------------------- the exits' phases


def test_an_abort_with_stale_feet_completes_on_the_retreat_alone(cfg):
    """With foot data stale the feet are assumed off: the retreat distance decides alone,
    and the abort ends in FREE_FLIGHT rather than waiting for feet it cannot read."""
    d = Drive(cfg)
    d.to_aligned()
    d.step(feet_ok=False)
    assert d.state == S.ABORTING and d.m.reason == "feet-stale"
    d.run(3.0, feet_ok=False)  # the contact indicators still say 3 feet: they are stale
    assert d.state == S.FREE_FLIGHT


def test_the_feet_must_stay_off_for_contact_lost_time_before_an_exit_is_clear(cfg):
    # (release_timeout long: the clock jumps below, and the exit must not time out meanwhile)
    cfg = _exact(cfg, contact_lost_time=0.125, release_timeout=2000.0)
    d = Drive(cfg)
    d.to_aligned()
    d.step(Request("release"))
    d.run(cfg.force.target / cfg.force.ramp + 0.05)
    d.run(1.0)  # retreating with a foot still down: the retreat target is reached
    assert d.state == S.RELEASING and d.m.exit.phase == ExitPhase.RETREAT
    d.t = 1000.0  # a late clock: the dwell must count from the last touch, not from zero
    d.contact(1)
    d.step()  # the last sample touching, one foot
    d.contact(0)
    d.t = 1000.125 - DT
    d.step()
    assert d.m.exit.phase == ExitPhase.RETREAT  # off, but not yet for contact_lost_time
    d.t = 1000.125
    d.step()
    assert d.m.exit.phase == ExitPhase.RESTORE


@pytest.mark.parametrize("force_rate", [100.0, 1.0e5])
def test_an_abort_retreats_only_once_unloaded_and_with_the_attitude_engaged(cfg, force_rate):
    """The retreat starts on the sample after the force reached 0 and the released axes
    were back under attitude control (s_ang 0), not before either: at 100 N/s the axes
    are back first and the force passes through 1 N on the way; at 1e5 N/s the force is
    gone at once and the axes are still released."""
    d = Drive(_exact(cfg, abort_force_rate=force_rate))
    d.to_aligned()
    d.step(Request("abort"))
    seen = [(d.m.exit.phase, d.m.blend.f_ref, d.m.blend.s_ang)]
    while d.m.exit.phase == ExitPhase.UNLOAD:
        d.step()
        seen.append((d.m.exit.phase, d.m.blend.f_ref, d.m.blend.s_ang))
    k = next(i for i, (ph, _, _) in enumerate(seen) if ph == ExitPhase.RETREAT)
    _, f_before, s_before = seen[k - 1]
    assert f_before <= 0.0 and s_before <= 0.0
    unloading = seen[:k]
    if force_rate == 100.0:
        assert any(0.0 < f <= 1.0 and s <= 0.0 for _, f, s in unloading)
    else:
        assert any(f <= 0.0 and s > 0.0 for _, f, s in unloading)


def _exit_tilted(cfg, kind, roll):
    """Aligned with the surface tilting the vehicle by ``roll`` (rad), then ``kind`` (release | abort)."""
    d = Drive(cfg)
    d.to_aligned()
    d.R = euler_to_rot(roll, 0.0, 0.0)
    d.step(Request(kind))
    return d


def test_a_release_holds_the_attitude_it_has_and_a_touch_mid_restore_holds_the_restore_s(cfg):
    d = _exit_tilted(cfg, "release", 0.05)
    tilted = euler_to_rot(0.05, 0.0, 0.0)
    d.run(cfg.force.target / cfg.force.ramp + 0.05)
    assert d.m.exit.phase == ExitPhase.RETREAT
    np.testing.assert_allclose(d.m.ref.R_W_B, tilted)  # held as it was when unloaded
    d.contact(0)
    d.run(cfg.sequence.contact_lost_time + 0.05)
    assert d.m.exit.phase == ExitPhase.RESTORE
    d.run(0.5 * cfg.sequence.restore_time)
    mid = np.array(d.m.ref.R_W_B)
    assert 0.0 < d.m.blend.restore_s < 1.0
    d.contact(1)  # touched again mid-restore
    d.step()
    assert d.m.exit.phase == ExitPhase.RETREAT
    np.testing.assert_allclose(d.m.exit.R_hold, mid, atol=1e-12)  # held where the restore had got to
    d.run(0.3)
    np.testing.assert_allclose(d.m.ref.R_W_B, mid, atol=1e-12)
    d.contact(0)
    d.run(cfg.sequence.contact_lost_time + 0.05)
    assert d.m.exit.phase == ExitPhase.RESTORE and d.m.blend.restore_s < 0.5  # the restore starts over
    d.run(2 * cfg.sequence.restore_time)
    assert d.state == S.FREE_FLIGHT


def test_each_exit_state_is_bounded_at_exactly_release_timeout(cfg):
    cfg = _exact(cfg, release_timeout=4.0)
    d = Drive(cfg, follow=False)
    d.to_aligned()
    d.t = 512.0
    d.step(Request("release"))
    d.t = 516.0 - DT
    d.step()
    assert d.state == S.RELEASING
    d.t = 516.0
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "release-stuck"


def test_the_tilt_rate_abort_is_at_its_configured_rate(cfg):
    import dataclasses

    lim = dataclasses.replace(cfg.limits, max_release_rate_deg_s=30.0)
    d = Drive(cfg, limits=lim)
    d.to_contact(1)
    d.w = np.array([math.radians(20.0), 0.0, 0.0])  # 20 deg/s about a released axis: under 30
    d.run(0.05)
    assert d.state == S.CONTACT
    d.w = np.array([math.radians(40.0), 0.0, 0.0])
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "tilt-rate"


def test_enable_turns_the_reference_to_face_a_configured_surface(cfg):
    """With ``contact.surface_normal`` configured, ENABLE turns the reference by the smallest
    rotation that points a at the surface; the free-flight attitude remembered is that one."""
    import dataclasses

    n_W = np.array([math.sin(math.radians(10.0)), 0.0, math.cos(math.radians(10.0))])  # a ceiling tilted 10 deg
    d = Drive(cfg, contact=dataclasses.replace(cfg.contact, surface_normal=tuple(n_W)))
    d.to_free_flight()
    d.step(Request("enable"))
    a_W = d.m.ref.R_W_B @ d.m.a_B
    np.testing.assert_allclose(a_W, -n_W, atol=1e-12)
    np.testing.assert_allclose(d.m.R_free, d.m.ref.R_W_B)
    # The smallest rotation: a turn of 10 deg about the axis a x (-n), nothing about a.
    R = d.m.ref.R_W_B
    assert math.degrees(math.acos((np.trace(R) - 1.0) / 2.0)) == pytest.approx(10.0)


# ---------------------------------------------------------------- links and SIGTERM


def test_sigterm_reads_as_a_warning_in_its_own_words(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.step(sigterm=True)
    assert d.transcript()[-1][1:] == (SEV_WARNING, "ALIGNED -> RELEASING: SIGTERM: releasing first")
    assert d.m.reason == "sigterm"
    d = Drive(cfg)
    d.to_handover()
    d.step(sigterm=True)
    assert d.state == S.FREE_FLIGHT and d.transcript()[-1][1:] == (SEV_WARNING, "HANDOVER -> FREE_FLIGHT: SIGTERM")
    assert d.entries_timed()


def test_the_flight_controller_taking_over_or_going_silent_is_said_and_answered(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.step(offboard=False)
    assert d.transcript()[-1][1:] == (SEV_WARNING, "ALIGNED -> IDLE: flight controller not armed in offboard")
    assert d.entries_timed()
    d = Drive(cfg)
    d.to_aligned()
    out = d.step(Request("release"), fc_ok=False)
    assert d.transcript()[-1][1:] == (SEV_CRITICAL, "ALIGNED -> FAULT: flight-controller state stale")
    assert out.stream is False and out.ack == (1, "release rejected in FAULT")
    assert out.cmd.ref is not None  # a defined command is still produced, not streamed
    out = d.step(Request("abort"))  # state back, still in offboard: the FC's failsafe has not taken over
    assert d.state == S.FAULT and out.stream is False and out.ack == (1, "abort rejected in FAULT")
    assert d.step(sigterm=True).exit is True  # SIGTERM in FAULT: out at once, the FC flies
    d = Drive(cfg)
    d.to_aligned()
    d.step(fc_ok=False)
    out = d.step(offboard=False)
    assert d.transcript()[-1][1:] == (SEV_INFO, "FAULT -> IDLE: flight-controller state back")
    assert (out.cmd.f_ref, out.cmd.s_lin, out.cmd.s_ang, out.cmd.balance) == (0.0, 0.0, 0.0, 0.0)
    assert d.entries_timed()


def test_an_implausible_tare_is_an_error_in_its_own_words(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    d.step(Request("enable"))
    d.step(tare_failed="foot 2 spread 3 N")
    assert d.transcript()[-1][1:] == (SEV_ERROR, "HANDOVER -> FREE_FLIGHT: tare implausible: foot 2 spread 3 N")


def test_the_tare_ends_at_exactly_tare_time_and_resets_the_contact_indicators(cfg):
    cfg = _exact(cfg, tare_time=0.375)
    d = Drive(cfg)
    d.to_free_flight()
    d.t = 256.0
    d.step(Request("enable"))
    d.t = 256.375 - DT
    out = d.step()
    assert d.m.tare_pending and not out.reset_contact
    d.t = 256.375
    out = d.step()
    assert d.m.tare_pending is False and out.reset_contact is True and out.bias == "freeze"


def test_enable_is_refused_in_its_own_words(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    assert d.step(Request("enable"), params_ok=False, params_note="").ack == (2, "ENABLE denied: FC parameters differ")
    d.step(sigterm=True)
    d = Drive(cfg)
    d.to_free_flight()
    d.m.exiting = True  # shutting down, already out of every interaction
    assert d.step(Request("enable")).ack == (1, "ENABLE rejected: shutting down")


def test_a_gap_in_the_state_moves_a_ramp_by_at_most_a_tenth_of_a_second(cfg):
    d = Drive(cfg)
    d.to_approach(20.0)
    f0 = d.m.blend.f_ref
    d.t += 0.9  # the state arrives 0.9 s late
    d.step()
    assert d.m.blend.f_ref - f0 == pytest.approx(cfg.force.ramp * 0.1, rel=1e-6)


def test_a_slip_abort_counts_one_slip_in_the_push_record(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.contact(3, slipped=True)
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "slip"
    d.contact(0, slipped=False)
    d.run(3.0)
    (rec,) = [o.push_record for o in d.outs if o.push_record]
    assert rec.slips == 1 and rec.end_reason == "slip"


def test_a_tilt_with_the_feet_off_and_the_attitude_back_is_no_abort(cfg):
    """Restoring the free-flight attitude during a release turns a away from the surface
    normal: once no foot touches and the axes are engaged again, the tilt indicator is not
    an abort reason."""
    d = Drive(cfg)
    d.to_aligned()
    d.step(Request("release"))
    d.run(cfg.force.target / cfg.force.ramp + 0.05)
    d.contact(0)
    d.run(cfg.sequence.contact_lost_time + cfg.sequence.release_axes_time + 0.05)
    assert d.m.exit.phase == ExitPhase.RESTORE and d.m.blend.s_ang == 0.0
    d.ind.tilt = math.radians(cfg.limits.max_tilt_deg + 5.0)
    d.step()
    assert d.state == S.RELEASING


# ---------------------------------------------------------------- the command's blends


def test_the_restore_ends_at_the_free_flight_attitude_and_an_abort_restores_faster(cfg):
    assert cfg.sequence.release_axes_time < cfg.sequence.restore_time
    for kind, seconds in (("release", cfg.sequence.restore_time), ("abort", cfg.sequence.release_axes_time)):
        d = Drive(cfg, follow=False)  # never clear: the restore runs on and must stop at 1
        d.to_aligned()
        d.R = euler_to_rot(0.06, 0.0, 0.0)  # tilted by the surface
        d.step(Request(kind))
        d.contact(0)
        while d.m.exit.phase != ExitPhase.RESTORE:
            d.step()
        n = 0
        while d.m.blend.restore_s < 1.0:
            d.step()
            n += 1
        assert n * DT == pytest.approx(seconds, abs=2 * DT), kind
        d.run(3 * cfg.sequence.restore_time)
        assert d.m.blend.restore_s == 1.0
        np.testing.assert_allclose(d.outs[-1].cmd.ref.R_W_B, d.m.R_free, atol=1e-12)


def test_a_release_unloads_at_the_push_ramp_with_the_axes_still_released(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.step(Request("release"))
    f = d.m.blend.f_ref
    for _ in range(5):
        out = d.step()
        assert d.m.exit.phase == ExitPhase.UNLOAD
        assert d.m.blend.f_ref == pytest.approx(f - cfg.force.ramp * DT)  # the push's ramp, not the abort's
        assert out.cmd.s_ang == 1.0 and out.cmd.s_lin == 1.0  # released and force-controlled while unloading
        f = d.m.blend.f_ref


def test_contact_blends_stop_at_one_and_the_balance_acts_down_to_half_the_share(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.run(1.0)
    out = d.step()
    assert (out.cmd.s_lin, out.cmd.s_ang) == (1.0, 1.0)
    assert out.cmd.balance == 1.0
    d.contact(3, loads=[1.0, 9.0, 9.0])  # a foot at 0.16 of f/3: over half the 0.2 share, still ALIGNED
    d.run(0.5)
    out = d.step()
    assert d.state == S.ALIGNED and out.cmd.balance == 1.0


def test_the_touchdown_brake_holds_the_force_for_its_dwell(cfg):
    import dataclasses

    d = Drive(cfg, approach=dataclasses.replace(cfg.approach, touchdown_dwell=0.125))
    d.to_approach(20.0)
    d.run(0.3)
    d.t = 128.0
    d.contact(1)
    d.step(f_cmd=3.0)
    assert d.state == S.CONTACT
    held = d.m.blend.f_ref
    d.t = 128.0 + 0.125 - DT
    out = d.step()
    assert out.cmd.approach_speed == 0.0 and d.m.blend.f_ref == held  # braking: the force waits
    d.t = 128.125
    out = d.step()
    assert out.cmd.approach_speed is None and d.m.blend.f_ref > held


def test_the_tip_lateral_mode_swings_the_com_reference_about_the_held_tip(cfg):
    import dataclasses

    d = Drive(cfg, control=dataclasses.replace(cfg.control, contact_lateral="tip"))
    d.to_contact(1)
    R0 = np.array(d.m.ref.R_W_B)
    tip = d.m.blend.tip_anchor.copy()
    d.R = euler_to_rot(0.05, 0.0, 0.0)  # pivoting
    out = d.step()
    np.testing.assert_allclose(out.cmd.ref.R_W_B, R0)  # the attitude reference is kept
    np.testing.assert_allclose(out.cmd.ref.p_W + d.R @ d.m.r_cc_B, tip, atol=1e-12)


# ---------------------------------------------------------------- abort triggers at their limits


def _limits(cfg, **kw):
    import dataclasses

    return dataclasses.replace(cfg, limits=dataclasses.replace(cfg.limits, **kw))


def test_contact_lost_and_saturation_abort_at_exactly_their_times(cfg):
    cfg = _exact(_limits(cfg, saturation_time=0.25), contact_lost_time=0.125)
    d = Drive(cfg)
    d.to_aligned()
    assert _held(d, 256.0, 0, seconds=0.125 - DT) == S.ALIGNED
    d.t = 256.125
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "contact-lost"
    d = Drive(cfg)
    d.to_aligned()
    d.t = 512.0
    d.step(saturated=True)
    d.t = 512.25 - DT
    d.step(saturated=True)
    assert d.state == S.ALIGNED
    d.t = 512.25
    d.step(saturated=True)
    assert d.state == S.ABORTING and d.m.reason == "saturation"


@pytest.mark.parametrize("which", ["tilt", "tilt-away", "tilt-rate", "over-force"])
def test_an_abort_limit_is_not_crossed_at_its_own_value(cfg, which):
    d = Drive(cfg)
    d.to_contact(1)
    m = d.m

    def at(scale):
        if which == "tilt":
            d.ind.tilt = m.limits.tilt * scale
        elif which == "tilt-away":
            d.ind.tilt_away = m.limits.tilt_away * scale
        elif which == "tilt-rate":
            d.w = np.array([m.limits.release_rate * scale, 0.0, 0.0])
        else:
            d.ind.observer_valid, d.ind.f_est = True, cfg.limits.max_force * scale
        d.step()

    at(1.0)
    assert d.state == S.CONTACT, which
    at(1.0 + 1e-9)
    assert d.state == S.ABORTING and d.m.reason == which


def test_an_exit_clear_only_at_its_bound_ends_there_in_free_flight(cfg):
    """The retreat is done but a foot stayed down until just before release_timeout: at
    the bound the exit is clear, though the restore has not finished, and ends there."""
    cfg = _exact(cfg, release_timeout=4.0, contact_lost_time=0.125)
    d = Drive(cfg)
    d.to_aligned()
    d.t = 512.0
    d.step(Request("release"))
    d.contact(1)
    while d.t < 515.5:
        d.step()
    assert d.state == S.RELEASING  # a foot down: not clear
    d.contact(0)
    d.t = 515.5
    d.step()
    d.t = 515.75
    d.step()  # off for 0.25 s: RESTORE has begun, the restore takes restore_time
    d.t = 516.0
    d.step()
    assert d.state == S.FREE_FLIGHT and d.transcript()[-1][2] == "RELEASING -> FREE_FLIGHT: released"


def test_an_abort_retreats_holding_the_attitude_it_had_when_it_began(cfg):
    d = _exit_tilted(cfg, "abort", 0.04)
    R0 = euler_to_rot(0.04, 0.0, 0.0)
    d.R = euler_to_rot(0.08, 0.0, 0.0)  # turned further while unloading
    while d.m.exit.phase == ExitPhase.UNLOAD:
        d.step()
    np.testing.assert_allclose(d.m.exit.R_hold, R0, atol=1e-12)


def test_when_several_abort_limits_are_crossed_at_once_the_first_in_priority_names_it(cfg):
    """Tilt, tilt rate and over-force in the same sample: ``ABORT_TRIGGERS``' order decides
    (tilt comes first), not the last check that fired."""
    d = Drive(cfg)
    d.to_contact(1)
    m = d.m
    d.ind.tilt = m.limits.tilt * 1.1
    d.w = np.array([m.limits.release_rate * 1.1, 0.0, 0.0])
    d.ind.observer_valid, d.ind.f_est = True, cfg.limits.max_force * 1.1
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "tilt"
