"""Wire constants of the daemon's MAVLink interfaces (DESIGN §5.2, §5.4), named once.

MAVLink's own enums come from pymavlink's dialect module (importing it does not
import ``mavutil``, so the ``MAVLINK20`` rule of DESIGN §9 is not touched); the
numbers that are this project's (command ids, state numbers) are defined here.
The daemon, the ground-station CLI and the harness's scripted ground station
all take them from this module.
"""

from __future__ import annotations

from enum import IntEnum

from pymavlink.dialects.v20 import common as _m

COMPONENT = _m.MAV_COMP_ID_ONBOARD_COMPUTER  # 191: the daemon's component id
FC_COMPONENT = _m.MAV_COMP_ID_AUTOPILOT1  # 1
PX4_OFFBOARD = 6  # PX4 custom main mode OFFBOARD


class Cmd(IntEnum):
    """The ALIGN_* commands (COMMAND_LONG to component 191), DESIGN §5.2."""

    ENABLE = _m.MAV_CMD_USER_1  # 31010, p1: 1 engage, 0 disengage
    PUSH = _m.MAV_CMD_USER_2  # 31011, p1 force N, p2 ramp N/s, p3 hold s (0 or NaN = default)
    RELEASE = _m.MAV_CMD_USER_3  # 31012
    ABORT = _m.MAV_CMD_USER_4  # 31013
    SETPOINT = _m.MAV_CMD_USER_5  # 31014, p1..p3 x y z NED m, p4 yaw rad (NaN keeps)


class S(IntEnum):
    """Daemon states, the HEARTBEAT ``custom_mode`` (DESIGN §5.4)."""

    BOOT = 0
    IDLE = 1
    FREE_FLIGHT = 2
    HANDOVER = 3
    APPROACH = 4
    CONTACT = 5
    ALIGNED = 6
    RELEASING = 7
    ABORTING = 8
    FAULT = 9


# COMMAND_ACK results (MAV_RESULT).
ACCEPTED = _m.MAV_RESULT_ACCEPTED
TEMPORARILY_REJECTED = _m.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = _m.MAV_RESULT_DENIED
UNSUPPORTED = _m.MAV_RESULT_UNSUPPORTED
FAILED = _m.MAV_RESULT_FAILED
IN_PROGRESS = _m.MAV_RESULT_IN_PROGRESS
RESULT_NAMES = {
    v: k.removeprefix("MAV_RESULT_")
    for k, v in vars(_m).items()
    if k.startswith("MAV_RESULT_") and k != "MAV_RESULT_ENUM_END"
}

# STATUSTEXT severities (MAV_SEVERITY).
SEV_CRITICAL = _m.MAV_SEVERITY_CRITICAL
SEV_ERROR = _m.MAV_SEVERITY_ERROR
SEV_WARNING = _m.MAV_SEVERITY_WARNING
SEV_NOTICE = _m.MAV_SEVERITY_NOTICE
SEV_INFO = _m.MAV_SEVERITY_INFO
