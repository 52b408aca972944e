"""The interaction sequence at its edges: exits, timeouts, re-alignment, stale feet,
released axes, tilt limits and PUSH parameters (pure state machine and control core)."""

import dataclasses
import math

import numpy as np
import pytest

from align_agent import conditions as cond
from align_agent.control.core import ControlCore
from align_agent.control.dynamics import bias_wrench
from align_agent.control.law import HybridController
from align_agent.control.state import MotionReference, VehicleState
from align_agent.daemon.mavlink_io import request_from_command
from align_agent.daemon.state_machine import BACKOFF_FRACTION, ExitPhase, Request
from align_agent.geometry import euler_to_rot
from align_agent.load import load_config
from align_agent.wire import ACCEPTED, DENIED, Cmd, S
from tests.daemon.drive import DT, Drive

A_TOP = np.array([0.0, 0.0, -1.0])


def _release_then(d, **kw):
    d.step(Request("release"))
    return d.run(kw.pop("seconds", 0.5), **kw)


# ---------------------------------------------------------------- 1. exits end clear


def test_release_waits_for_the_retreat_and_holds_the_backed_off_pose(cfg):
    d = Drive(cfg)
    d.to_aligned()
    p0 = d.p.copy()
    _release_then(d, seconds=0.6)
    assert d.state == S.RELEASING  # feet still touching: no FREE_FLIGHT, whatever the blends say
    d.contact(0)
    for _ in range(int(3.0 / DT)):
        d.step()
        if d.state == S.FREE_FLIGHT:
            break
    assert d.state == S.FREE_FLIGHT
    retreat = -(d.p - p0) @ A_TOP
    assert retreat >= BACKOFF_FRACTION * cfg.sequence.backoff
    # FREE_FLIGHT holds the backed-off point, not wherever the vehicle happened to be.
    np.testing.assert_allclose(d.outs[-1].cmd.ref.p_W, p0 - cfg.sequence.backoff * A_TOP, atol=1e-9)
    rec = next(o.push_record for o in d.outs if o.push_record)
    assert rec.end_reason == "release" and rec.retreat_m >= BACKOFF_FRACTION * cfg.sequence.backoff


def test_abort_waits_for_the_retreat_too(cfg):
    d = Drive(cfg, follow=False)  # the vehicle does not move: it never retreats
    d.to_aligned()
    d.contact(3, slipped=True)
    d.step()
    assert d.state == S.ABORTING
    d.contact(0, slipped=False)
    d.run(cfg.sequence.release_timeout - 0.1)
    assert d.state == S.ABORTING  # no foot touching, but not backed off: still aborting


def test_a_release_that_cannot_clear_becomes_release_stuck_then_fault(cfg):
    d = Drive(cfg, follow=False)
    d.to_aligned()
    d.step(Request("release"))
    t0 = d.t
    while d.state == S.RELEASING:
        d.step()
    assert d.state == S.ABORTING and d.m.reason == "release-stuck"
    assert d.t - t0 == pytest.approx(cfg.sequence.release_timeout, abs=2 * DT)
    while d.state == S.ABORTING:
        d.step()
    assert d.state == S.FAULT and not d.outs[-1].stream  # the flight controller's failsafe takes over
    assert d.t - t0 == pytest.approx(2 * cfg.sequence.release_timeout, abs=3 * DT)
    assert any("abort-stuck" in e for e in d.events())
    assert next(o.push_record for o in d.outs if o.push_record).end_reason == "release-stuck"


def test_sigterm_release_with_a_stuck_foot_still_exits_within_a_bounded_time(cfg):
    d = Drive(cfg, follow=False)
    d.to_aligned()
    d.contact(1)
    out = d.step(sigterm=True)
    n = 0
    while not out.exit:
        out = d.step(sigterm=True)
        n += 1
        assert n * DT <= 2 * cfg.sequence.release_timeout + 0.1
    assert d.state == S.FAULT


@pytest.mark.parametrize(
    ("indicators", "inputs", "reason"),
    [
        ({"tilt": math.radians(20)}, {}, "tilt"),
        ({"f_est": 45.0, "observer_valid": True}, {}, "over-force"),
        ({}, {"feet_ok": False}, "feet-stale"),
    ],
)
def test_releasing_has_abort_triggers(cfg, indicators, inputs, reason):
    d = Drive(cfg)
    d.to_aligned()
    d.step(Request("release"))
    d.contact(3, **indicators)
    d.step(**inputs)
    assert d.state == S.ABORTING and d.m.reason == reason


def test_retreat_holds_the_attitude_then_restores_after_clear(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.R = euler_to_rot(math.radians(5), 0.0, 0.0)  # an 5-deg surface tilted the vehicle
    _release_then(d, seconds=cfg.force.target / cfg.force.ramp + 0.05)
    assert d.m.exit.phase == ExitPhase.RETREAT
    np.testing.assert_allclose(d.outs[-1].cmd.ref.R_W_B, d.R, atol=1e-12)
    d.run(0.5)  # still touching: the attitude is not restored
    np.testing.assert_allclose(d.outs[-1].cmd.ref.R_W_B, d.R, atol=1e-12)
    d.contact(0)
    d.run(2.0)
    assert d.state == S.FREE_FLIGHT
    np.testing.assert_allclose(d.outs[-1].cmd.ref.R_W_B, np.eye(3), atol=1e-9)


def test_an_abort_tilted_beyond_free_flight_puts_attitude_first(cfg):
    """Tilted 18 deg when the push aborts: once no foot touches, the free-flight attitude
    comes back at once (not after contact_lost_time), the lateral reference follows the
    vehicle, and the allocator is told to keep roll/pitch torques before the axial force.
    A 5-deg tilt (inside EXIT_ATTITUDE_FIRST_DEG) keeps the ordinary exit."""
    from align_agent.daemon.state_machine import EXIT_ATTITUDE_FIRST_DEG

    for deg, first in ((18.0, True), (5.0, False)):
        d = Drive(cfg)
        d.to_aligned()
        d.R = euler_to_rot(math.radians(deg), 0.0, 0.0)
        d.contact(3, slipped=True)
        d.step()
        assert d.state == S.ABORTING
        d.contact(0, slipped=False)
        out = d.step()
        assert out.cmd.attitude_first is first and (deg > EXIT_ATTITUDE_FIRST_DEG) is first
        assert (d.m.exit.phase == ExitPhase.RESTORE) is first
        if first:
            lateral = out.cmd.ref.p_W - d.p
            a = d.m.exit.a_W
            np.testing.assert_allclose(lateral - (lateral @ a) * a, 0.0, atol=1e-12)  # follows across a


def _tilted_exit_with_feet_off_at_once(cfg, exit_kind, deg, follow_attitude=False):
    """A pivot tilts the vehicle ``deg`` about x, the exit starts, and the feet leave the
    surface on the same sample: the exit's end state and how far the EE tip is back along
    the approach's EE axis (the level ceiling's normal here)."""
    d = Drive(cfg)
    d.to_approach(20.0)
    d.run(0.3)
    d.contact(1)
    d.run(0.05)
    d.R = euler_to_rot(math.radians(deg), 0.0, 0.0)
    r_cc = d.m.r_cc_B
    tip0 = d.p + d.R @ r_cc
    if exit_kind == "abort":
        d.ind.tilt = d.m.limits.tilt + math.radians(0.5)  # the indicator crosses the runtime limit
        d.step()
        assert d.state == S.ABORTING and d.m.reason == "tilt"
    else:
        d.step(Request("release"))
        assert d.state == S.RELEASING
    d.contact(0)
    d.ind.tilt = 0.0
    d.follow_attitude = follow_attitude
    for _ in range(int(2.5 * cfg.sequence.release_timeout / DT)):
        d.step()
        if d.state in (S.FREE_FLIGHT, S.FAULT):
            break
    return d, -float((d.p + d.R @ r_cc - tip0) @ A_TOP)


@pytest.mark.parametrize("exit_kind", ["abort", "release"])
@pytest.mark.parametrize("deg", [7.5, 8.5, 10.0])
def test_a_tilted_exit_whose_feet_come_off_at_once_still_retreats(cfg, exit_kind, deg):
    """Either side of EXIT_ATTITUDE_FIRST_DEG (8 deg beyond free flight): restoring the
    attitude early must not skip the retreat, so the exit ends in FREE_FLIGHT at least
    RETREAT_FRACTION (0.9) of the backoff back, never in FAULT (abort-stuck)."""
    from align_agent.daemon.state_machine import EXIT_ATTITUDE_FIRST_DEG, RETREAT_FRACTION

    assert (deg > EXIT_ATTITUDE_FIRST_DEG) == (deg > 8.0)
    d, retreat = _tilted_exit_with_feet_off_at_once(cfg, exit_kind, deg)
    assert d.state == S.FREE_FLIGHT, d.events()
    assert retreat >= RETREAT_FRACTION * cfg.sequence.backoff - 1e-9
    record = next(o.push_record for o in d.outs if o.push_record is not None)
    assert record.end_reason == ("tilt" if exit_kind == "abort" else "release")


@pytest.mark.parametrize("exit_kind", ["abort", "release"])
def test_levelling_after_a_tilted_exit_keeps_the_tip_backed_off(cfg, exit_kind):
    """20 deg tilted, the vehicle levels as told: levelling swings the tip (0.3 m from the
    CoM) 1.8 cm back towards the ceiling, so clearance is judged at the tip, at the attitude
    the exit ends with. Must fail: clearance measured at the CoM (never clear: FAULT)."""
    from align_agent.daemon.state_machine import RETREAT_FRACTION

    d, tip_back = _tilted_exit_with_feet_off_at_once(cfg, exit_kind, 20.0, follow_attitude=True)
    assert d.state == S.FREE_FLIGHT, d.events()
    assert tip_back >= RETREAT_FRACTION * cfg.sequence.backoff - 2e-3  # (the attitude lags its reference)


def test_attitude_first_allocation_keeps_the_torque_when_saturated(cfg):
    """An infeasible wrench (weight held sideways at a 20-deg tilt plus a righting
    torque): with attitude first the torque is met better, the axial force worse."""
    core = ControlCore(cfg)
    alloc = core.allocator
    up = np.array([0.0, math.sin(math.radians(20)), -math.cos(math.radians(20))])
    w = np.array([0.0, 30.0, -40.0, 4.0, 0.0, 0.0])
    out = {}
    for first in (False, True):
        alloc.attitude_first = first
        r = alloc.allocate(w, up)
        assert r.saturated
        out[first] = r.achieved_wrench
    assert abs(out[True][3] - 4.0) < abs(out[False][3] - 4.0)
    assert abs(out[True][2] + 40.0) >= abs(out[False][2] + 40.0)


# ---------------------------------------------------------- 3. any end-effector axis


@pytest.mark.parametrize(
    ("config", "a_B"),
    [("paper-hex", (0.0, 0.0, -1.0)), ("wall-hex", (1.0, 0.0, 0.0)), ("incline-hex", (0.7071068, 0.0, -0.7071068))],
)
def test_tilt_is_measured_from_the_approach_axis_for_any_end_effector(config, a_B):
    cfg = load_config(config)
    core = ControlCore(cfg)
    np.testing.assert_allclose(core.a_B, a_B, atol=1e-6)
    R = euler_to_rot(0.0, 0.0, 0.4)
    st = VehicleState(0.0, np.zeros(3), np.zeros(3), R, np.zeros(3))
    assert core.sense(st, np.zeros(3)).tilt == pytest.approx(0.0, abs=1e-9)  # level: no tilt
    core.tilt_axis_W = R @ core.a_B  # as ENABLE sets it
    R2 = R @ euler_to_rot(math.radians(3), 0.0, 0.0)
    st2 = VehicleState(0.002, np.zeros(3), np.zeros(3), R2, np.zeros(3))
    tilt = core.sense(st2, np.array([5.0, 0.0, 0.0])).tilt
    a_W = R @ core.a_B
    expect = math.acos(float((R2 @ core.a_B) @ a_W))
    assert tilt == pytest.approx(expect, abs=1e-9) and tilt < math.radians(3.01)


def test_enable_hands_the_approach_axis_to_the_core(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    out = d.step(Request("enable"))
    np.testing.assert_allclose(out.tilt_axis_W, A_TOP)


# ------------------------------------------------------------- 4. re-alignment


def test_losing_a_foot_after_a_long_hold_times_from_its_own_contact_entry(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.run(cfg.sequence.align_timeout + 1.0)  # aligned longer than align_timeout
    d.contact(2)
    d.step()  # a foot off: CONTACT
    assert d.state == S.CONTACT
    d.run(cfg.sequence.realign_timeout - 0.05)
    assert d.state == S.CONTACT  # not align-timeout at once
    d.run(0.1)
    assert d.state == S.ABORTING and d.m.reason == "realign-timeout"


# ------------------------------------------------------------------ 5. stale feet


def test_push_denied_with_stale_or_untared_feet(cfg):
    d = Drive(cfg)
    d.to_handover()
    out = d.step(Request("push", force=20.0), feet_ok=False)
    assert out.ack[0] == DENIED and "foot data" in out.ack[1]
    assert d.state == S.HANDOVER


def test_stale_feet_abort_the_approach(cfg):
    d = Drive(cfg)
    d.to_approach()
    d.step(feet_ok=False)
    assert d.state == S.ABORTING and d.m.reason == "feet-stale"


# --------------------------------------------------------- 6. released axes in air


def test_axes_reengaged_within_release_axes_time_after_a_bounce(cfg):
    q = dataclasses.replace(cfg.sequence, contact_lost_time=0.5)  # longer than release_axes_time
    d = Drive(cfg, sequence=q)
    d.to_approach()
    d.contact(1)
    d.run(0.3)
    assert d.outs[-1].cmd.s_ang == pytest.approx(1.0)
    d.contact(0)
    d.run(cfg.sequence.release_axes_time + DT)
    assert d.state == S.CONTACT  # not yet "bounced off"
    assert d.outs[-1].cmd.s_ang == 0.0


# --------------------------------------------------- 7. the total force is clamped


@pytest.mark.parametrize("f_ff", [-30.0, 30.0])
def test_force_command_stays_within_zero_and_max_force(cfg, f_ff):
    core = ControlCore(cfg)
    law = HybridController(core.model.mass, core.model.J, core.model.ee.R_B_E, cfg.control.motion, cfg.force, 40.0)
    st = VehicleState(0.0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
    ref = MotionReference(p_W=np.zeros(3), R_W_B=np.eye(3))
    w = law.update(st, ref, 0.002, s_lin=1.0, f_ref=35.0, f_est=35.0, in_contact=True, f_ff=f_ff)
    g = bias_wrench(core.model.mass, core.model.J, st.v_B, st.w_B, st.R_W_B)
    f_axis = float(core.a_B @ (w[:3] - g[:3]))
    assert 0.0 <= f_axis <= 40.0 + 1e-9


# ------------------------------------------------------ 8. observer validity gates


def test_over_force_waits_for_a_valid_observer(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.contact(3, f_est=45.0, observer_valid=False)
    d.run(0.05)
    assert d.state == S.ALIGNED
    d.contact(3, observer_valid=True)
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "over-force"


def test_force_pi_frozen_while_the_observer_is_invalid(cfg):
    core = ControlCore(cfg)
    pi = core.law.force
    pi.update(20.0, 10.0, 0.01, integrate=True)
    held = pi.integral
    f = pi.update(20.0, 0.0, 0.01, integrate=True, valid=False)
    assert pi.integral == held and f == pytest.approx(20.0 - held)


# ------------------------------------------------------- 9. normal learned per push


def test_learned_normal_is_forgotten_at_each_push(cfg):
    core = ControlCore(cfg)
    R = euler_to_rot(math.radians(4), 0.0, 0.0)
    for k in range(200):
        core.sense(VehicleState(k * DT, np.zeros(3), np.zeros(3), R, np.zeros(3)), np.array([5.0, 5.0, 5.0]))
    assert core.normal.known
    core.new_push()
    assert not core.normal.known


def test_push_asks_the_core_to_forget_the_surface(cfg):
    d = Drive(cfg)
    d.to_handover()
    assert d.step(Request("push")).new_push


# ------------------------------------------- 10. tilt limit from Condition 1


def test_tilt_aborts_where_the_feet_slide_not_at_the_design_bound(cfg):
    """The runtime limit is Condition 1 at eta = 1 (where the feet physically slide with the
    configured mu_S), less limits.tilt_margin_deg; the eta-scaled design bound (6.74 deg for
    paper-hex) is the PUSH interlock only, so a push tilted inside the paper's design range
    and beyond that bound goes on."""
    design = cond.max_beta_for_friction(cfg.contact.mu_s, cfg.contact.eta)
    physical = cond.max_beta_for_friction(cfg.contact.mu_s, 1.0) - math.radians(cfg.limits.tilt_margin_deg)
    assert design < physical < math.radians(cfg.limits.max_tilt_deg)
    for tilt, aborts in ((design + 0.02, False), (physical - 0.002, False), (physical + 0.002, True)):
        d = Drive(cfg)
        d.to_aligned()
        d.contact(3, tilt=tilt)
        d.step()
        assert (d.state == S.ABORTING) == aborts, math.degrees(tilt)
    assert Drive(cfg).m.limits.tilt == pytest.approx(physical)


def test_a_high_friction_tilt_limit_is_capped_by_max_tilt(cfg):
    d = Drive(cfg, contact=dataclasses.replace(cfg.contact, mu_s=1.2))
    assert d.m.limits.tilt == pytest.approx(math.radians(cfg.limits.max_tilt_deg))


def test_allow_unsafe_keeps_only_max_tilt(cfg):
    d = Drive(cfg, interlocks=dataclasses.replace(cfg.interlocks, allow_unsafe=True))
    d.to_aligned()
    d.contact(3, tilt=math.radians(cfg.limits.max_tilt_deg - 0.5))
    d.step()
    assert d.state == S.ALIGNED


# ---------------------------------------------------- 12. PUSH parameters


@pytest.mark.parametrize(
    ("force", "ramp", "hold", "word"),
    [
        (-5.0, 0.0, 0.0, "force"),
        (math.inf, 0.0, 0.0, "force"),
        (20.0, -40.0, 0.0, "ramp"),
        (20.0, 1e12, 0.0, "force.max_ramp"),
        (20.0, math.inf, 0.0, "ramp"),
        (20.0, 0.0, -3.0, "hold"),
        (20.0, 0.0, 1e9, "sequence.max_hold"),
    ],
)
def test_malformed_push_parameters_are_denied(cfg, force, ramp, hold, word):
    d = Drive(cfg)
    d.to_handover()
    out = d.step(Request("push", force=force, ramp=ramp, hold=hold))
    assert out.ack[0] == DENIED and word in out.ack[1], out.ack
    assert d.state == S.HANDOVER


@pytest.mark.parametrize(("window", "word"), [(-1.0, "window must be > 0 s"), (math.inf, "window"), (1e6, "its limit")])
def test_a_measurement_window_out_of_range_is_denied(cfg, window, word):
    d = Drive(cfg)
    d.to_handover()
    out = d.step(Request("push", measure=True, measure_duration=window))
    assert out.ack[0] == DENIED and word in out.ack[1], out.ack
    assert d.state == S.HANDOVER


@pytest.mark.parametrize("window", [0.0, math.nan, 2.0])
def test_a_measurement_window_unset_or_in_range_is_accepted(cfg, window):
    d = Drive(cfg)
    d.to_handover()
    assert d.step(Request("push", measure=True, measure_duration=window)).ack == (ACCEPTED, "")


@pytest.mark.parametrize("unset", [0.0, math.nan])
def test_zero_and_nan_mean_the_defaults(cfg, unset):
    d = Drive(cfg)
    d.to_handover()
    out = d.step(Request("push", force=unset, ramp=unset, hold=unset))
    assert out.ack == (ACCEPTED, "")
    assert (d.m.f_target, d.m.ramp, d.m.hold) == (cfg.force.target, cfg.force.ramp, 0.0)


def test_command_parameters_reach_the_machine_as_sent():
    class Msg:  # a COMMAND_LONG's fields
        command, param1, param2, param3, param4, param5 = Cmd.PUSH, math.inf, -40.0, math.nan, 0.0, 0.0

    r = request_from_command(Msg())
    assert r.force == math.inf and r.ramp == -40.0 and math.isnan(r.hold)
    assert r.measure is False
    Msg.param4, Msg.param5 = 1.0, 2.5  # p4 1: measure; p5: the window's duration (s)
    r = request_from_command(Msg())
    assert r.measure is True and r.measure_duration == 2.5


# ------------------------------------- issue: tipping while released (rate, free air)


def test_tilt_limit_applies_in_free_air_while_axes_are_released(cfg):
    unsafe = dataclasses.replace(cfg.interlocks, allow_unsafe=True)
    q = dataclasses.replace(cfg.sequence, contact_lost_time=0.5)
    d = Drive(cfg, interlocks=unsafe, sequence=q)
    d.to_approach()
    d.contact(2)
    d.run(0.3)
    d.contact(0, tilt=math.radians(cfg.limits.max_tilt_deg + 1))  # the feet lifted as it tipped
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "tilt"


def test_rate_about_the_released_axes_aborts(cfg):
    d = Drive(cfg)
    d.to_approach()
    d.contact(2)
    d.run(0.3)
    w = math.radians(cfg.limits.max_release_rate_deg_s) * 1.1
    d.w = np.array([w, 0.0, 0.0])
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "tilt-rate"


def test_yaw_rate_is_not_a_release_rate(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.w = np.array([0.0, 0.0, math.radians(cfg.limits.max_release_rate_deg_s) * 2])  # about a
    d.step()
    assert d.state == S.ALIGNED


def test_abort_reengages_attitude_fast_and_ramps_the_force_down(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.run(1.0)
    d.R = euler_to_rot(math.radians(12), 0.0, 0.0)
    d.step(Request("abort"))
    np.testing.assert_allclose(d.outs[-1].cmd.ref.R_W_B, d.R)  # the attitude it has, held at once
    d.run(cfg.sequence.release_axes_time + DT)
    out = d.outs[-1]
    assert out.cmd.s_ang == 0.0  # within release_axes_time, not restore_time
    f0 = cfg.force.target
    assert out.cmd.f_ref == pytest.approx(
        max(0.0, f0 - cfg.sequence.abort_force_rate * (cfg.sequence.release_axes_time + 2 * DT)), abs=0.3
    )


@pytest.mark.parametrize(("mode", "follows"), [("follow", True), ("hold", False)])
def test_contact_lateral_reference_mode(cfg, mode, follows):
    d = Drive(cfg, follow=False, control=dataclasses.replace(cfg.control, contact_lateral=mode))
    d.to_approach()
    held = d.outs[-1].cmd.ref.p_W.copy()
    d.contact(1)
    d.p = d.p + np.array([0.02, -0.01, 0.0])
    out = d.step()
    np.testing.assert_allclose(out.cmd.ref.p_W, d.p if follows else held)


def test_tilt_during_the_restore_of_a_release_is_not_an_abort(cfg):
    # Feet off, attitude control back: restoring the free-flight attitude turns the EE axis
    # away from a tilted surface's normal; that is not the vehicle tipping on its feet.
    d = Drive(cfg)
    d.to_aligned()
    _release_then(d, seconds=cfg.force.target / cfg.force.ramp + 0.05)
    d.contact(0, tilt=math.radians(12))
    d.run(0.5)
    assert d.state in (S.RELEASING, S.FREE_FLIGHT) and d.m.reason == "release"
