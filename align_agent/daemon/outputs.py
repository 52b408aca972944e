"""What goes to the flight controller each cycle: one output mode per ``links.fc_output``
(docs/architecture.md, "Output modes"; docs/px4.md).

A mode is a class built from the config and the EE axis ``a_B`` whose ``send(fc, time_usec, st, cmd, res)`` encodes
one cycle's setpoint on the flight controller's link ``fc``: ``time_usec`` is the state
sample's time, echoed so the flight controller (and the harness's lockstep) can match it;
``st`` the state sample, ``cmd`` the machine's command, ``res`` the allocation result.
:data:`OUTPUTS` names them; ``config.model.FC_OUTPUTS`` lists the same names (a test holds
the two together).
"""

from __future__ import annotations

from ..control.attitude_thrust import TYPE_MASK as ATTITUDE_TARGET_MASK
from ..control.attitude_thrust import AttitudeThrustOutput
from ..mavlink_ext import send_set_attitude_target
from ..wire import FC_COMPONENT

ACTUATOR_GROUP_ROTORS = 0  # SET_ACTUATOR_CONTROL_TARGET group_mlx: per-rotor commands
ACTUATOR_GROUP_SERVOS = 1  # and the tilt servos


class ActuatorControls:
    """PX4 <= 1.13: per-rotor commands (group 0) and tilt servos (group 1), normalised."""

    def __init__(self, cfg, a_B):
        self.sysid = cfg.mavlink.system_id
        self.controls = [0.0] * 8

    def send(self, fc, time_usec: int, st, cmd, res) -> None:
        controls = self.controls
        n = res.command.shape[0]
        controls[:n] = res.command.tolist()
        fc.mav.set_actuator_control_target_send(time_usec, ACTUATOR_GROUP_ROTORS, self.sysid, FC_COMPONENT, controls)
        if res.servo is not None:
            servo = res.servo.tolist() + [0.0] * (8 - n)
            fc.mav.set_actuator_control_target_send(time_usec, ACTUATOR_GROUP_SERVOS, self.sysid, FC_COMPONENT, servo)


class AttitudeThrust:
    """PX4 >= 1.14: attitude + normalised 3-D thrust; ``time_boot_ms`` echoes the state's time."""

    def __init__(self, cfg, a_B):
        self.sysid = cfg.mavlink.system_id
        self.a_B = a_B
        self.out = AttitudeThrustOutput(cfg)

    def send(self, fc, time_usec: int, st, cmd, res) -> None:
        q, thrust = self.out.setpoint(st.R_W_B, cmd.ref.R_W_B, self.a_B, cmd.s_ang, res.achieved_wrench[:3])
        t_ms = (time_usec // 1000) & 0xFFFFFFFF
        send_set_attitude_target(fc.mav, t_ms, self.sysid, FC_COMPONENT, ATTITUDE_TARGET_MASK, q, thrust)


OUTPUTS = {"actuator_controls": ActuatorControls, "attitude_thrust": AttitudeThrust}


def make_output(cfg, a_B):
    """The output mode ``links.fc_output`` names, for the EE axis ``a_B`` (B, unit)."""
    return OUTPUTS[cfg.links.fc_output](cfg, a_B)


__all__ = ["OUTPUTS", "ActuatorControls", "AttitudeThrust", "make_output"]
