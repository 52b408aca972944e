"""The px4-1.15 fake: PX4's attitude P, rate PID, allocator and output stage, and the
offboard rules of a PX4 without the actuator-controls handler."""

import math

import numpy as np
import pytest

from align_agent.geometry import axis_angle_to_rot, rot_to_quat
from align_agent.mavlink_ext import SetAttitudeTargetMessage
from align_agent.params import read_params as read_values
from align_agent.px4 import MC_DEFAULTS, px4_effectiveness
from hil.fc import FakeFlightController
from hil.links import mavlink2 as mav
from hil.params import default_params_dir, read_params
from hil.physics.rotors import RotorBank
from hil.px4_control import AttitudeControl, Px4Multicopter, RateControl, SequentialDesaturation, motor_command

P115 = default_params_dir() / "px4-v1.15-paper-hex.params"
DEFAULTS = {n: float(v) for n, v, _ in MC_DEFAULTS}


def _values():
    return {k: p.value for k, p in read_values(P115).items()}


def test_attitude_loop_roll_error_gives_roll_rate_at_mc_roll_p():
    att = AttitudeControl(DEFAULTS)
    q = (1.0, 0.0, 0.0, 0.0)
    qd = rot_to_quat(axis_angle_to_rot(np.array((1.0, 0.0, 0.0)), 0.1))
    rate = att.update(q, qd)
    # 2 sin(0.05) * 6.5 about x, nothing else
    assert rate[0] == pytest.approx(2 * math.sin(0.05) * 6.5, rel=1e-6)
    assert abs(rate[1]) < 1e-9 and abs(rate[2]) < 1e-9


def test_attitude_loop_yaw_error_is_weighted_and_rates_are_limited():
    att = AttitudeControl(DEFAULTS)
    qd = rot_to_quat(axis_angle_to_rot(np.array((0.0, 0.0, 1.0)), 0.2))
    rate = att.update((1.0, 0.0, 0.0, 0.0), qd)
    # the yaw weight scales the angle, the gain is MC_YAW_P / MC_YAW_WEIGHT
    assert rate[2] == pytest.approx(2 * math.sin(0.4 * 0.1) * 2.8 / 0.4, rel=1e-6)
    big = rot_to_quat(axis_angle_to_rot(np.array((0.0, 1.0, 0.0)), 2.5))
    assert abs(att.update((1.0, 0.0, 0.0, 0.0), big)[1]) == pytest.approx(math.radians(220.0))


def test_rate_loop_p_term_and_integrator_limit():
    rc = RateControl(DEFAULTS)
    torque = rc.update(np.zeros(3), np.array((1.0, 0.0, 0.0)), 0.002)
    assert torque[0] == pytest.approx(0.15)
    for _ in range(20000):
        rc.update(np.zeros(3), np.array((1.0, 0.0, 0.0)), 0.002)
    assert rc.integral[0] == pytest.approx(0.3)
    rc.sat_pos[:] = True
    before = rc.integral.copy()
    rc.reset()
    assert not rc.integral.any() and before[0] > 0


def test_allocator_desaturates_into_the_motor_range_and_keeps_roll_pitch_first():
    E = px4_effectiveness(_values())
    alloc = SequentialDesaturation(E)
    s = alloc.scale[3]
    hover = np.array((0.0, 0.0, 0.0, 0.0, 0.0, -41.2 * s))
    rel = alloc.allocate(hover + np.array((0.0, 0.0, 5.0, 0.0, 0.0, 0.0)))  # a yaw demand it cannot meet
    assert np.all((rel >= 0.0) & (rel <= 1.0))
    ach = alloc.normalised_achieved(rel)
    assert abs(ach[0]) < 1e-6 and abs(ach[1]) < 1e-6  # yaw gave way, not roll/pitch
    rel = alloc.allocate(np.array((0.0, 0.0, 0.0, 0.0, 0.0, -500.0 * s)))  # more thrust than exists
    assert np.all(rel <= 1.0)


def test_output_stage_inverts_the_plants_thrust_curve():
    k = _values()["THR_MDL_FAC"]
    bank = RotorBank(
        np.zeros((3, 3)), np.tile((0, 0, -1.0), (3, 1)), [1, -1, 1], [0.0] * 3, [0.0] * 3, [22.0] * 3, k, 0.02
    )
    rel = np.array((0.1, 0.36, 0.9))
    assert np.allclose(bank.target_thrust(motor_command(rel, k), True), 22.0 * rel)


def test_chain_holds_a_hover_attitude_with_thrust_along_the_setpoint():
    m = Px4Multicopter(_values())
    s = m.alloc.scale[3]
    u = m.step((1.0, 0.0, 0.0, 0.0), np.zeros(3), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, -41.2 * s), 0.002)
    assert np.allclose(u, u[0]) and 0.0 < u[0] < 1.0
    assert np.allclose(m.last_torque_sp, 0.0)


class _Link:
    def __init__(self):
        self.mav = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        self.sent = []

    def send(self, msg):
        self.sent.append(msg)

    def forward(self, msg):
        pass


def _fake(firmware):
    links = {"companion": _Link(), "gcs": _Link()}
    return FakeFlightController(read_params(P115), links, 6, 500.0, firmware=firmware)


def _decoded(msg):
    buf = msg.pack(mav.MAVLink(None, srcSystem=1, srcComponent=191))
    return mav.MAVLink(None).decode(bytearray(buf))


def test_px4_115_ignores_actuator_controls_and_flies_attitude_targets():
    fc = _fake("px4-1.15")
    act = _decoded(mav.MAVLink_set_actuator_control_target_message(1000, 0, 1, 1, [0.5] * 8))
    fc.handle("companion", act, 0.0)
    assert fc.sp.count == 0 and fc.sp.ignored == 1
    # no thrust_body: PX4 does not refresh offboard from it
    no_thrust = _decoded(SetAttitudeTargetMessage(2, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.5))
    fc.handle("companion", no_thrust, 0.0)
    assert fc.sp.count == 0 and not fc.setpoints_fresh(0.0)
    sp = _decoded(SetAttitudeTargetMessage(3, 1, 1, 39, [1, 0, 0, 0], 0, 0, 0, 0, [0.0, 0.0, -1.3]))
    fc.handle("companion", sp, 0.01)
    assert fc.sp.count == 1 and fc.sp.time_usec == 3000 and fc.setpoints_fresh(0.01)
    assert np.allclose(fc.thrust_body, (0.0, 0.0, -1.3), atol=1e-6)
    u = fc.control((0.0, np.zeros(3), np.zeros(3), (1.0, 0.0, 0.0, 0.0), np.zeros(3)), 0.002)
    assert np.all(u > 0.0)


def test_px4_113_flies_actuator_controls_and_not_attitude_targets():
    fc = _fake("px4-1.13")
    sp = _decoded(SetAttitudeTargetMessage(3, 1, 1, 39, [1, 0, 0, 0], 0, 0, 0, 0, [0.0, 0.0, -1.3]))
    fc.handle("companion", sp, 0.0)
    assert fc.sp.count == 0 and fc.sp.ignored == 1
    act = _decoded(mav.MAVLink_set_actuator_control_target_message(1000, 0, 1, 1, [0.5] * 8))
    fc.handle("companion", act, 0.0)
    assert fc.sp.count == 1 and np.allclose(fc.motor_cmd, 0.5)


def test_unknown_firmware_is_refused():
    with pytest.raises(ValueError, match="firmware"):
        _fake("px4-2.0")


def test_every_stream_has_an_encoder_and_every_command_a_handler():
    """A stream the FC offers is encoded, and the commands it answers are the ones its table names."""
    from pymavlink.dialects.v20 import common as mav

    from hil.fc import _COMMAND_HANDLERS, _STREAM_ENCODERS, STREAM_IDS

    assert set(STREAM_IDS) - {mav.MAVLINK_MSG_ID_HEARTBEAT} == set(_STREAM_ENCODERS)
    assert mav.MAV_CMD_COMPONENT_ARM_DISARM in _COMMAND_HANDLERS and mav.MAV_CMD_DO_SET_MODE in _COMMAND_HANDLERS
