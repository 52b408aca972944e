"""The state machine as a pure step function: every transition and abort."""

import dataclasses
import math

import numpy as np
import pytest

from align_agent.daemon.state_machine import (
    ACCEPTED,
    DENIED,
    TEMPORARILY_REJECTED,
    UNSUPPORTED,
    ExitPhase,
    Request,
    S,
)
from align_agent.geometry import euler_to_rot
from align_agent.touchdown import IMPACT_PEAK_S
from tests.daemon.drive import DT, Drive


def test_boot_waits_for_feet_then_idle_then_free_flight(cfg):
    d = Drive(cfg)
    d.step(feet_ok=False, armed=False, offboard=False)
    assert d.state == S.BOOT
    out = d.step(armed=False, offboard=False)
    assert d.state == S.IDLE and out.stream  # IDLE streams a hold so offboard can start
    d.step(armed=True, offboard=False)
    assert d.state == S.IDLE
    d.step()
    assert d.state == S.FREE_FLIGHT
    d.step(offboard=False)
    assert d.state == S.IDLE


def test_idle_reference_follows_the_vehicle(cfg):
    d = Drive(cfg)
    d.step(armed=False, offboard=False)
    d.p = np.array([1.0, 2.0, -3.0])
    out = d.step(armed=False, offboard=False)
    np.testing.assert_allclose(out.cmd.ref.p_W, d.p)


def test_leaving_handover_returns_to_the_held_position(cfg):
    """Disengaging holds where free flight held, not where the vehicle drifted to."""
    d = Drive(cfg, follow=False)
    d.to_free_flight()
    held = np.array(d.step().cmd.ref.p_W)
    assert d.step(Request("enable")).ack[0] == ACCEPTED and d.state == S.HANDOVER
    d.p = held + np.array([0.0, 0.0, 0.03])  # sagged 3 cm in HANDOVER
    assert d.step(Request("disable")).ack[0] == ACCEPTED and d.state == S.FREE_FLIGHT
    np.testing.assert_allclose(d.step().cmd.ref.p_W, held)


@pytest.mark.parametrize("kind", ["push", "release", "enable", "setpoint", "disable"])
def test_commands_in_idle_are_temporarily_rejected(cfg, kind):
    d = Drive(cfg)
    d.step(armed=False, offboard=False)
    out = d.step(Request(kind, xyz=(0, 0, -2)), armed=False, offboard=False)
    assert out.ack[0] == TEMPORARILY_REJECTED


def test_push_before_enable_is_temporarily_rejected(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    assert d.step(Request("push", force=20)).ack[0] == TEMPORARILY_REJECTED


def test_handover_holds_the_pose_and_the_approach_hands_z_e_over_bumplessly(cfg):
    """HANDOVER tares at zero force with full pose control (nothing would hold the vehicle
    along a with z_E released); APPROACH fades z_E motion control out over handover_time
    while the force ramps from zero."""
    d = Drive(cfg)
    d.to_free_flight()
    d.step(Request("enable"))
    for _ in range(int((cfg.sequence.tare_time + cfg.sequence.handover_time) / DT) + 10):
        out = d.step()
        assert out.cmd.f_ref == 0.0 and out.cmd.s_ang == 0.0 and out.cmd.s_lin == 0.0
    assert any(o.bias == "freeze" for o in d.outs)
    d.step(Request("push"))
    s_lins, forces = [], []
    for _ in range(int(cfg.sequence.handover_time / DT) + 10):
        out = d.step()
        s_lins.append(out.cmd.s_lin)
        forces.append(out.cmd.f_ref)
    assert s_lins[0] > 0.0 and s_lins[-1] == 1.0
    assert max(np.diff(s_lins)) <= DT / cfg.sequence.handover_time + 1e-12  # a ramp, not a step
    assert forces[0] <= cfg.force.ramp * 2 * DT + 1e-9  # the push starts from zero


def test_enable_is_idempotent_and_disable_returns(cfg):
    d = Drive(cfg)
    d.to_handover()
    assert d.step(Request("enable")).ack == (ACCEPTED, "")
    assert d.state == S.HANDOVER
    assert d.step(Request("disable")).ack == (ACCEPTED, "")
    assert d.state == S.FREE_FLIGHT


def test_enable_denied_when_parameters_differ(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    out = d.step(Request("enable"), params_ok=False, params_note="COM_OF_LOSS_T 2 != 0.5")
    assert out.ack[0] == DENIED and "COM_OF_LOSS_T" in out.ack[1]
    assert d.state == S.FREE_FLIGHT


def test_implausible_tare_returns_to_free_flight(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    d.step(Request("enable"))
    d.step(tare_failed="foot 2 spread 3 N")
    assert d.state == S.FREE_FLIGHT
    assert any("tare implausible" in e for e in d.events())


def test_push_denied_with_condition2_numbers(cfg):
    d = Drive(cfg)
    d.to_handover()
    out = d.step(Request("push", force=5.0))
    assert out.ack[0] == DENIED
    assert out.ack[1] == "PUSH denied: Condition 2 needs >= 19.4 N, asked 5.0 N"
    assert d.state == S.HANDOVER


def test_push_denied_for_friction_and_allowed_when_unsafe(cfg):
    contact = dataclasses.replace(cfg.contact, mu_s=0.1)
    d = Drive(cfg, contact=contact)
    d.to_handover()
    out = d.step(Request("push", force=20.0))
    assert out.ack[0] == DENIED and "Condition 1 needs mu_S >= 0.53" in out.ack[1]
    unsafe = dataclasses.replace(cfg.interlocks, allow_unsafe=True)
    d = Drive(cfg, contact=contact, interlocks=unsafe)
    d.to_handover()
    assert d.step(Request("push", force=5.0)).ack[0] == ACCEPTED
    assert d.state == S.APPROACH


def test_push_over_max_force_denied_even_when_unsafe(cfg):
    d = Drive(cfg, interlocks=dataclasses.replace(cfg.interlocks, allow_unsafe=True))
    d.to_handover()
    out = d.step(Request("push", force=cfg.limits.max_force + 1))
    assert out.ack[0] == DENIED and "max_force" in out.ack[1]


def test_push_without_rotor_headroom_denied_naming_the_largest_accepted():
    """wall-hex: a 20 N push is inside limits.max_force (21 N) and both conditions, but
    leaves the busiest rotor 3 % of its range."""
    from align_agent.load import load_config

    wall = load_config("wall-hex")
    d = Drive(wall)
    d.to_handover()
    out = d.step(Request("push", force=20.0))
    assert out.ack[0] == DENIED and d.state == S.HANDOVER
    assert out.ack[1] == (
        "PUSH denied: 20.0 N leaves rotor 0 3 % of its range, limits.control_margin 12 %: "
        "at most 14.3 N at this attitude"
    )
    assert d.step(Request("push", force=14.0)).ack[0] == ACCEPTED
    assert d.state == S.APPROACH


def test_the_envelope_is_taken_at_the_current_attitude():
    """A wall vehicle pitched 3 deg nose-up has less room for the same push than level."""
    from align_agent.load import load_config

    wall = load_config("wall-hex")
    d = Drive(wall)
    d.to_handover()
    d.R = euler_to_rot(0.0, math.radians(3.0), 0.0)
    out = d.step(Request("push", force=14.0))
    assert out.ack[0] == DENIED and "at most" in out.ack[1]


def test_twist_about_the_ee_axis_aborts(cfg):
    """The tilt indicator cannot see a rotation about a (it does not move a): a separate limit."""
    d = Drive(cfg)
    d.to_aligned()
    lim = math.radians(cfg.limits.max_twist_deg)
    d.R = euler_to_rot(0.0, 0.0, 0.9 * lim)  # a = -z_B: yaw is the twist
    d.step()
    assert d.state == S.ALIGNED
    d.R = euler_to_rot(0.0, 0.0, -1.1 * lim)
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "twist"


def test_saturation_abort_drops_the_push_and_restarts_the_reference_where_the_vehicle_is(cfg):
    d = Drive(cfg, follow=False)
    d.to_aligned()
    d.run(0.5)
    d.p = d.p + np.array([0.05, -0.04, 0.0])  # the saturated push let the vehicle drift
    for _ in range(int(cfg.limits.saturation_time / DT) + 2):
        out = d.step(saturated=True)
    assert d.state == S.ABORTING and d.m.reason == "saturation"
    assert out.cmd.f_ref == 0.0
    np.testing.assert_allclose(out.cmd.ref.p_W, d.p, atol=1e-12)
    np.testing.assert_allclose(out.cmd.ref.R_W_B, d.R, atol=1e-12)


def test_approach_keeps_attitude_and_limits_speed(cfg):
    d = Drive(cfg)
    d.to_approach()
    out = d.run(cfg.sequence.handover_time + 0.01)
    assert out.cmd.s_ang == 0.0 and out.cmd.s_lin == 1.0
    assert out.cmd.approach_speed == cfg.approach.speed
    assert 0.0 < out.cmd.f_ref <= cfg.force.target


def test_first_contact_releases_passive_axes_and_records_impact(cfg):
    """The impact speed is the largest approach speed before the contact was detected
    (by then a stiff contact has stopped the vehicle), low-passed; the impact peak is the
    largest foot reading in the IMPACT_PEAK_S after it, not later ones."""
    d = Drive(cfg)
    d.to_approach()
    d.ind.v_axis = 0.04
    d.run(0.5)
    d.ind.v_axis = 0.14  # the last 40 ms before the feet show the touch
    d.run(0.04)
    d.ind.v_axis = 0.03
    d.step()
    d.contact(1, loads=[35.0, 0.0, 0.0], v_axis=0.0)
    out = d.step(f_cmd=1.5)
    assert d.state == S.CONTACT
    assert out.cmd.approach_speed is None
    assert d.m.blend.f_ref <= 1.5 + cfg.force.ramp * DT + 1e-9  # force ramps on from what was applied
    out = d.run(cfg.sequence.release_axes_time + 0.01)
    assert out.cmd.s_ang == pytest.approx(1.0)
    # 40 ms through a 10 ms low-pass: 0.04 + 0.10 (1 - e^-4) within the sampling.
    assert d.m.push.impact_speed_m_s == pytest.approx(0.138, abs=0.003)
    d.loads([52.0, 3.0, 0.0])
    d.step()
    d.loads([10.0, 3.0, 0.0])
    d.run(IMPACT_PEAK_S)
    d.loads([70.0, 3.0, 0.0])  # after the window: not the impact
    d.step()
    assert d.m.push.impact_peak_n == 52.0


def test_impact_speed_ignores_the_approach_before_the_window(cfg):
    """Only the last approach.impact_window counts: an early fast stretch is not the impact."""
    d = Drive(cfg)
    d.to_approach()
    d.ind.v_axis = 0.2
    d.run(0.3)
    d.ind.v_axis = 0.04
    d.run(cfg.approach.impact_window + 0.1)
    d.contact(1, v_axis=0.0)
    d.step()
    assert d.state == S.CONTACT
    assert d.m.push.impact_speed_m_s == pytest.approx(0.04, abs=1e-3)


def test_a_foot_reading_beyond_its_range_aborts_the_push(cfg):
    """feet.max_force_n is the sensor's range: beyond it, foot-overload, in every pushing state."""
    lim = cfg.feet.max_force_n
    for to in ("to_approach", "to_contact", "to_aligned"):
        d = Drive(cfg)
        getattr(d, to)()
        loads = [float(x) for x in d.ind.feet_n]
        loads[0] = lim  # at the range: fine
        d.loads(loads)
        d.step()
        assert d.state != S.ABORTING, to
        loads[0] = lim + 0.5
        d.loads(loads)
        d.step()
        assert d.state == S.ABORTING and d.m.reason == "foot-overload", to


def test_bounce_goes_back_to_approach_with_attitude_held(cfg):
    d = Drive(cfg)
    d.to_approach()
    d.contact(1)
    d.step()
    d.contact(0)
    out = d.run(cfg.sequence.contact_lost_time + 0.01)
    assert d.state == S.APPROACH and "bounced off" in d.events()[-1]
    out = d.run(cfg.sequence.release_axes_time + 0.01)
    assert out.cmd.s_ang == 0.0


def test_aligned_then_release_back_to_free_flight(cfg):
    d = Drive(cfg)
    d.to_aligned()
    out = d.run(1.0)
    assert out.cmd.f_ref == pytest.approx(cfg.force.target)
    assert d.step(Request("release")).ack == (ACCEPTED, "")
    assert d.state == S.RELEASING
    assert d.step(Request("release")).ack == (ACCEPTED, "")  # a retry
    out = d.run(cfg.force.target / cfg.force.ramp + 0.05)
    assert out.cmd.f_ref == 0.0
    d.contact(0)
    out = d.run(2 * cfg.sequence.restore_time + 0.05)
    assert d.state == S.FREE_FLIGHT
    assert out.cmd.s_lin == 0.0 and out.cmd.s_ang == 0.0
    rec = next(o.push_record for o in d.outs if o.push_record)
    assert rec.end_reason == "release" and rec.time_to_aligned_s > 0


def test_the_observer_bias_learns_over_each_free_flight_until_the_tare_ends(cfg):
    """The bias window opens at every FREE_FLIGHT entry (observer.bias_time of free flight,
    not the tare's 0.4 s, goes into it) and closes at the end of the HANDOVER's tare;
    ENABLE does not reopen it."""
    d = Drive(cfg)
    d.to_free_flight()
    assert [o.bias for o in d.outs if o.bias] == ["start"]
    d.run(3.0)
    out = d.step(Request("enable"))
    assert out.bias is None and d.state == S.HANDOVER
    d.run(cfg.sequence.tare_time + 0.05)
    assert [o.bias for o in d.outs if o.bias] == ["start", "freeze"]
    d.step(Request("push"))
    d.run(0.3)
    d.contact(3)
    d.run(cfg.sequence.aligned_dwell + 0.05)
    d.step(Request("release"))
    d.run(cfg.force.target / cfg.force.ramp + 0.05)
    d.contact(0)
    d.run(2 * cfg.sequence.restore_time + 0.05)
    assert d.state == S.FREE_FLIGHT
    assert [o.bias for o in d.outs if o.bias] == ["start", "freeze", "start"]  # learning again


def test_release_retreats_holding_the_tilt_then_restores_the_free_flight_attitude(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.R = euler_to_rot(0.05, 0.0, 0.0)  # the surface tilted the vehicle
    p0 = d.p.copy()
    d.step(Request("release"))
    d.run(cfg.force.target / cfg.force.ramp + 0.01)  # unloaded: the retreat has begun
    out = d.step()
    assert d.m.exit.phase == ExitPhase.RETREAT
    # The EE tip backed off along the approach's EE axis (up) from where it was, at the
    # free-flight (level) attitude.
    r_cc = d.m.r_cc_B
    tip_back = p0 + d.R @ r_cc - cfg.sequence.backoff * np.array([0.0, 0.0, -1.0])
    np.testing.assert_allclose(out.cmd.ref.p_W, tip_back - r_cc, atol=1e-9)
    np.testing.assert_allclose(out.cmd.ref.R_W_B, d.R, atol=1e-12)  # the tilt is held while touching
    d.contact(0)
    d.run(1.5)
    assert d.state == S.FREE_FLIGHT
    np.testing.assert_allclose(d.outs[-1].cmd.ref.R_W_B, np.eye(3), atol=1e-9)  # then the free-flight attitude


def test_hold_time_releases_by_itself(cfg):
    d = Drive(cfg)
    d.to_handover()
    d.step(Request("push", force=20.0, hold=0.5))
    d.contact(3)
    d.run(cfg.sequence.aligned_dwell + 0.05)
    assert d.state == S.ALIGNED
    d.run(0.5)
    assert d.state == S.RELEASING


@pytest.mark.parametrize(
    ("state_setup", "indicators", "inputs", "reason"),
    [
        ("aligned", {"slipped": True}, {}, "slip"),
        ("aligned", {"tilt": math.radians(20)}, {}, "tilt"),
        ("aligned", {"f_est": 45.0, "observer_valid": True}, {}, "over-force"),
        ("aligned", {}, {"feet_ok": False}, "feet-stale"),
        ("contact", {"slipped": True}, {}, "slip"),
    ],
)
def test_abort_triggers(cfg, state_setup, indicators, inputs, reason):
    d = Drive(cfg)
    if state_setup == "aligned":
        d.to_aligned()
    else:
        d.to_approach()
        d.contact(1)
        d.step()
    d.contact(d.ind.n_contact, **indicators)
    d.step(**inputs)
    assert d.state == S.ABORTING and d.m.reason == reason
    assert any(reason in e for e in d.events())


def test_contact_lost_after_aligned_aborts(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.contact(0)
    d.run(cfg.sequence.contact_lost_time + 0.01)
    assert d.state == S.ABORTING and d.m.reason == "contact-lost"


def test_sustained_saturation_aborts_but_a_short_one_does_not(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.run(cfg.limits.saturation_time / 2, saturated=True)
    d.step()
    assert d.state == S.ALIGNED
    d.run(cfg.limits.saturation_time + 0.01, saturated=True)
    assert d.state == S.ABORTING and d.m.reason == "saturation"


def test_gcs_abort_and_abort_completes(cfg):
    d = Drive(cfg)
    d.to_aligned()
    assert d.step(Request("abort")).ack == (ACCEPTED, "")
    assert d.state == S.ABORTING
    out = d.run(0.5)
    assert out.cmd.f_ref == 0.0
    d.contact(0)
    d.run(0.5)
    assert d.state == S.FREE_FLIGHT


def test_no_contact_within_the_approach_distance_aborts(cfg):
    d = Drive(cfg)
    d.to_approach()
    d.p = d.p + np.array([0.0, 0.0, -(cfg.approach.max_distance + 0.01)])  # moved up, along a
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "no-contact"


def test_align_timeout(cfg):
    d = Drive(cfg)
    d.to_approach()
    d.contact(2)
    d.run(cfg.sequence.align_timeout + 0.01)
    assert d.state == S.ABORTING and d.m.reason == "align-timeout"


def test_fc_stale_faults_stops_streaming_and_recovers_when_fc_took_over(cfg):
    d = Drive(cfg)
    d.to_aligned()
    out = d.step(fc_ok=False)
    assert d.state == S.FAULT and not out.stream
    assert not d.step(offboard=True).stream  # state back but still in offboard: stay out
    d.step(offboard=False)
    assert d.state == S.IDLE


@pytest.mark.parametrize(
    ("why", "text"),
    [
        ("", "flight-controller state stale"),
        ("fc-stale", "flight-controller state stale"),
        ("fc-state-invalid", "flight-controller state invalid"),
    ],
)
def test_fc_fault_names_its_reason(cfg, why, text):
    d = Drive(cfg)
    d.to_aligned()
    d.step(fc_ok=False, fc_why=why)
    assert d.state == S.FAULT
    assert f"ALIGNED -> FAULT: {text}" in d.events()
    assert [o.push_record.end_reason for o in d.outs if o.push_record] == [why or "fc-stale"]


def test_sigterm_without_state_exits_at_once(cfg):
    # Nothing can be released without state; the FC's failsafe flies. Waiting would hang.
    d = Drive(cfg)
    d.to_aligned()
    d.step(fc_ok=False)
    assert d.step(fc_ok=False, sigterm=True).exit
    d2 = Drive(cfg)
    d2.to_aligned()
    assert d2.step(fc_ok=False, sigterm=True).exit


def test_fc_leaving_offboard_ends_interaction(cfg):
    d = Drive(cfg)
    d.to_aligned()
    d.step(offboard=False)
    assert d.state == S.IDLE
    assert any(o.push_record and o.push_record.end_reason == "fc-mode" for o in d.outs)


def test_sigterm_while_touching_releases_first_then_exits(cfg):
    d = Drive(cfg)
    d.to_aligned()
    out = d.step(sigterm=True)
    assert d.state == S.RELEASING and not out.exit
    d.contact(0)
    out = d.run(3.0, sigterm=True)
    assert d.state == S.FREE_FLIGHT and out.exit


def test_sigterm_in_free_flight_exits_at_once(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    assert d.step(sigterm=True).exit


def test_setpoint_only_in_free_flight_and_validated(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    out = d.step(Request("setpoint", xyz=(1.0, 0.5, -2.5), yaw=math.pi / 2))
    assert out.ack == (ACCEPTED, "")
    np.testing.assert_allclose(out.cmd.ref.p_W, [1.0, 0.5, -2.5])
    assert out.cmd.ref.R_W_B[1, 0] == pytest.approx(1.0)
    out = d.step(Request("setpoint", xyz=(2.0, 0.0, -2.0)))  # NaN yaw keeps the heading
    assert out.cmd.ref.R_W_B[1, 0] == pytest.approx(1.0)
    assert d.step(Request("setpoint", xyz=(math.nan, 0, -2))).ack[0] == DENIED
    assert d.step(Request("setpoint", xyz=(50.0, 0, -2))).ack[0] == DENIED
    d.step(Request("enable"))
    assert d.step(Request("setpoint", xyz=(0, 0, -2))).ack[0] == TEMPORARILY_REJECTED


def test_unknown_request_unsupported(cfg):
    d = Drive(cfg)
    d.to_free_flight()
    assert d.step(Request("dance")).ack[0] == UNSUPPORTED


def test_known_surface_normal_turns_the_reference(cfg):
    n = (math.sin(math.radians(20)), 0.0, math.cos(math.radians(20)))
    d = Drive(cfg, contact=dataclasses.replace(cfg.contact, surface_normal=n))
    d.to_free_flight()
    out = d.step(Request("enable"))
    a_W = out.cmd.ref.R_W_B @ np.array([0.0, 0.0, -1.0])
    np.testing.assert_allclose(a_W, -np.array(n), atol=1e-9)


def test_a_foot_touching_in_handover_aborts_at_once_and_backs_off(cfg):
    """At zero force nothing should touch: a vehicle that drifted onto the surface leaves it
    through an abort (retreat, then FREE_FLIGHT), not only when HANDOVER is left."""
    d = Drive(cfg)
    d.to_handover()
    p0 = d.p.copy()
    d.contact(1)
    d.step()
    assert d.state == S.ABORTING and d.m.reason == "contact-in-handover"
    d.contact(0)
    d.run(3.0)
    assert d.state == S.FREE_FLIGHT
    assert -float((d.p - p0) @ np.array([0.0, 0.0, -1.0])) >= 0.8 * cfg.sequence.backoff


def test_handover_without_a_push_times_out_to_free_flight(cfg):
    d = Drive(cfg)
    d.to_handover()
    left = cfg.sequence.handover_timeout - (d.t - d.m.t_enter)
    d.run(left - 0.01)
    assert d.state == S.HANDOVER
    d.run(0.02)
    assert d.state == S.FREE_FLIGHT and any("handover-timeout" in e for e in d.events())


def test_contact_lateral_tip_holds_the_tip_circle_centre_while_pivoting(cfg):
    cfg = dataclasses.replace(cfg, control=dataclasses.replace(cfg.control, contact_lateral="tip"))
    d = Drive(cfg, follow=False)
    d.to_approach()
    d.run(0.3)
    d.contact(1, v_axis=0.12)
    d.step()
    assert d.state == S.CONTACT
    r_cc = d.m.r_cc_B
    tip0 = d.p + d.R @ r_cc
    d.R = euler_to_rot(math.radians(5.0), 0.0, 0.0)  # the vehicle pivots about the foot
    out = d.step()
    assert np.allclose(out.cmd.ref.p_W + d.R @ r_cc, tip0, atol=1e-12)  # the CoM reference swings about the tip
    d.contact(3)
    d.run(cfg.sequence.aligned_dwell + 2 * DT)
    assert d.state == S.ALIGNED and d.m.blend.tip_anchor is None


@pytest.mark.parametrize("leave", ["release", "abort"])
def test_an_exit_from_approach_unloads_from_the_force_applied(cfg, leave):
    """In APPROACH the speed limit holds the push below f_ref; an exit must ramp down from
    what was applied, never apply the full reference without the limit (it drove a vehicle
    released during its approach onto the ceiling)."""
    d = Drive(cfg)
    d.to_approach(force=20.0)
    d.run(1.0, f_cmd=0.8)
    assert d.m.blend.f_ref > 5.0  # the reference ramped on, the speed loop held the push at 0.8 N
    out = d.step(Request(leave), f_cmd=0.8)
    assert d.state in (S.RELEASING, S.ABORTING)
    assert out.cmd.f_ref <= 0.8 and out.cmd.approach_speed is None
    out = d.run(0.2, f_cmd=0.0)
    assert out.cmd.f_ref <= 0.8
