"""MAVLink edge of the daemon: connections, state decoding, and what it sends.

``MAVLINK20`` is set before pymavlink is imported (DESIGN §9).  One
connection object per link, used from the single control thread only.
"""

from __future__ import annotations

import itertools
import math
import os

os.environ["MAVLINK20"] = "1"

import numpy as np  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402,F401  (re-exported)

from .. import mavlink_ext  # noqa: E402,F401  (SET_ATTITUDE_TARGET with thrust_body)
from ..control.state import VehicleState  # noqa: E402
from ..geometry import quat_to_rot  # noqa: E402
from ..wire import COMPONENT, FC_COMPONENT, PX4_OFFBOARD, Cmd  # noqa: E402,F401  (re-exported)
from .machine_io import Request, RequestKind  # noqa: E402

M = mavutil.mavlink


def open_link(url: str, sysid: int):
    """A pymavlink connection for ``url`` as the daemon's component."""
    conn = mavutil.mavlink_connection(
        url, source_system=sysid, source_component=COMPONENT, dialect="common", autoreconnect=True
    )
    conn.mav.robust_parsing = True
    return conn


def link_fd(conn) -> int | None:
    """The descriptor to select on (None: a link without one, read on every wake-up)."""
    port = getattr(conn, "port", None)
    if port is not None and hasattr(port, "fileno"):
        return port.fileno()
    return getattr(conn, "fd", None)


# Plausibility of a state sample: beyond these it is corrupt, not flight (and finite
# float32 values near 3e38 would overflow everything computed from them).
MAX_POSITION = 1e5  # m from the local origin
MAX_SPEED = 1e3  # m/s per axis
MAX_RATE = 1e3  # rad/s per axis
QUAT_NORM_TOL = 0.1  # |‖q‖ - 1|


def _plausible(p, v, w, q) -> bool:
    if not all(math.isfinite(x) for x in (*p, *v, *w, *q)):
        return False
    if max(abs(x) for x in p) > MAX_POSITION or max(abs(x) for x in v) > MAX_SPEED:
        return False
    if max(abs(x) for x in w) > MAX_RATE:
        return False
    return abs(math.sqrt(sum(x * x for x in q)) - 1.0) <= QUAT_NORM_TOL


class StateDecoder:
    """ODOMETRY (either velocity frame) or the ATTITUDE_QUATERNION + LOCAL_POSITION_NED pair
    to ``(time_usec, VehicleState)``; rejects non-finite or implausible samples (counted)."""

    def __init__(self):
        self.bad = 0
        self._lpn = None

    def decode(self, msg):
        typ = msg.get_type()
        if typ == "ODOMETRY":
            if not _plausible(
                (msg.x, msg.y, msg.z), (msg.vx, msg.vy, msg.vz), (msg.rollspeed, msg.pitchspeed, msg.yawspeed), msg.q
            ):
                self.bad += 1
                return None
            try:
                R = quat_to_rot(msg.q)
            except ValueError:
                self.bad += 1
                return None
            v = np.array((msg.vx, msg.vy, msg.vz))
            if msg.child_frame_id == M.MAV_FRAME_BODY_FRD:
                v_B = v
            elif msg.child_frame_id in (M.MAV_FRAME_LOCAL_NED, 0):
                v_B = R.T @ v
            else:
                self.bad += 1
                return None
            st = VehicleState(
                msg.time_usec * 1e-6,
                np.array((msg.x, msg.y, msg.z)),
                v_B,
                R,
                np.array((msg.rollspeed, msg.pitchspeed, msg.yawspeed)),
            )
            return msg.time_usec, st
        if typ == "LOCAL_POSITION_NED":
            self._lpn = msg
            return None
        if typ == "ATTITUDE_QUATERNION":
            lpn = self._lpn
            if lpn is None:
                return None
            q = (msg.q1, msg.q2, msg.q3, msg.q4)
            if not _plausible(
                (lpn.x, lpn.y, lpn.z), (lpn.vx, lpn.vy, lpn.vz), (msg.rollspeed, msg.pitchspeed, msg.yawspeed), q
            ):
                self.bad += 1
                return None
            try:
                R = quat_to_rot(q)
            except ValueError:
                self.bad += 1
                return None
            t_usec = msg.time_boot_ms * 1000
            st = VehicleState.from_world_velocity(
                t_usec * 1e-6,
                (lpn.x, lpn.y, lpn.z),
                (lpn.vx, lpn.vy, lpn.vz),
                R,
                (msg.rollspeed, msg.pitchspeed, msg.yawspeed),
            )
            return t_usec, st
        return None


_REQUESTS = {
    Cmd.ENABLE: lambda m: Request(RequestKind.ENABLE if m.param1 >= 0.5 else RequestKind.DISABLE),
    # Parameters as sent: 0 and NaN mean "the default"; the machine denies the rest out of range.
    # p4 = 1: measure, p5 the window's duration in s (docs/inspection.md); 0 or NaN: a plain push.
    Cmd.PUSH: lambda m: Request(
        RequestKind.PUSH,
        force=m.param1,
        ramp=m.param2,
        hold=m.param3,
        measure=m.param4 >= 0.5,
        measure_duration=m.param5,
    ),
    Cmd.RELEASE: lambda m: Request(RequestKind.RELEASE),
    Cmd.ABORT: lambda m: Request(RequestKind.ABORT),
    Cmd.SETPOINT: lambda m: Request(RequestKind.SETPOINT, xyz=(m.param1, m.param2, m.param3), yaw=m.param4),
}


def request_from_command(msg):
    """An ALIGN_* COMMAND_LONG (DESIGN §5.2) as a state-machine Request; None for any other command."""
    make = _REQUESTS.get(msg.command)
    return None if make is None else make(msg)


def fc_mode(hb) -> tuple[bool, bool]:
    """(armed, offboard) from a PX4 HEARTBEAT."""
    armed = bool(hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    offboard = (
        bool(hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) and ((hb.custom_mode >> 16) & 0xFF) == PX4_OFFBOARD
    )
    return armed, offboard


_text_ids = itertools.count(1)


def send_statustext(conn, severity: int, text: str) -> None:
    """STATUSTEXT, chunked (MAVLink 2 ``id``/``chunk_seq``) when longer than 50 characters."""
    data = text.encode("utf-8", errors="replace")
    if len(data) <= 50:
        conn.mav.statustext_send(severity, data)
        return
    msg_id = next(_text_ids) % 65535 + 1
    chunks = [data[i : i + 50] for i in range(0, len(data), 50)]
    for k, c in enumerate(chunks):
        conn.mav.statustext_send(severity, c, msg_id, k)
    if len(chunks[-1]) == 50:  # a terminating empty chunk marks the end
        conn.mav.statustext_send(severity, b"", msg_id, len(chunks))
