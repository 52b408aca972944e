"""SET_ATTITUDE_TARGET with its MAVLink 2 extension ``thrust_body`` (float[3]).

The extension was added to common.xml by mavlink/mavlink PR #1600 (2021) and is
what PX4 >= 1.14 reads with ``ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET``.  The
common.xml bundled with pymavlink 2.4.50 (the newest release) predates it, so
its generated class neither packs nor unpacks the three extension floats: a
message built with it reaches PX4 with ``thrust_body = 0`` and a parser built
with it drops the field.  :func:`register` replaces the class in pymavlink's
``common`` map with one carrying the extension (wire layout: the base fields in
size order, then ``thrust_body``; the CRC extra, 49, does not cover extensions).
Both the daemon and the harness call it before they parse or send.
"""

from __future__ import annotations

import os
import struct

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common  # noqa: E402

MSG_ID = 82  # SET_ATTITUDE_TARGET
_Base = common.MAVLink_set_attitude_target_message


class SetAttitudeTargetMessage(_Base):
    """SET_ATTITUDE_TARGET as common.xml defines it today (with ``thrust_body``)."""

    fieldnames = [*_Base.fieldnames, "thrust_body"]
    ordered_fieldnames = [*_Base.ordered_fieldnames, "thrust_body"]
    fieldtypes = [*_Base.fieldtypes, "float"]
    native_format = bytearray(b"<IfffffBBBf")
    orders = [*_Base.orders, len(_Base.ordered_fieldnames)]
    lengths = [*_Base.lengths, 3]
    array_lengths = [*_Base.array_lengths, 3]
    unpacker = struct.Struct("<I4fffffBBB3f")

    def __init__(self, *fields, thrust_body=(0.0, 0.0, 0.0)):
        """The base message's nine fields in order, then ``thrust_body`` (or as a tenth field)."""
        if len(fields) == 10:
            fields, thrust_body = fields[:9], fields[9]
        super().__init__(*fields)
        self._fieldnames = SetAttitudeTargetMessage.fieldnames
        self.thrust_body = list(thrust_body)

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        tb = self.thrust_body
        payload = self.unpacker.pack(
            self.time_boot_ms,
            *self.q[:4],
            self.body_roll_rate,
            self.body_pitch_rate,
            self.body_yaw_rate,
            self.thrust,
            self.target_system,
            self.target_component,
            self.type_mask,
            tb[0],
            tb[1],
            tb[2],
        )
        return self._pack(mav, self.crc_extra, payload, force_mavlink1=force_mavlink1)


def register() -> None:
    """Make pymavlink's common dialect parse SET_ATTITUDE_TARGET with ``thrust_body``."""
    common.mavlink_map[MSG_ID] = SetAttitudeTargetMessage


def send_set_attitude_target(mav, time_boot_ms, target_system, target_component, type_mask, q, thrust_body) -> None:
    """Send one SET_ATTITUDE_TARGET (body rates 0, collective thrust 0) on ``mav`` (a
    pymavlink ``MAVLink`` object)."""
    mav.send(
        SetAttitudeTargetMessage(
            time_boot_ms, target_system, target_component, type_mask, q, 0.0, 0.0, 0.0, 0.0, thrust_body
        )
    )


register()
