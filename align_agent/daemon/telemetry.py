"""What the daemon tells the world: HEARTBEAT, STATUSTEXT, NAMED_VALUE_FLOAT, and the
per-cycle DEBUG_FLOAT_ARRAY "align" that goes to the tlog only (DESIGN §5.2, §5.5).

Every method is called from the control loop's thread (DESIGN §9: one MAVLink
object per thread); nothing here waits.
"""

from __future__ import annotations

import math

from ..wire import COMPONENT
from .mavlink_io import M, mavlink2, send_statustext

TELEMETRY_HZ = 20.0  # NAMED_VALUE_FLOAT rate
HEARTBEAT_HZ = 1.0
DEBUG_LEN = 58  # floats in DEBUG_FLOAT_ARRAY "align" (layout: tlog.ALIGN_LAYOUT)

_F32_MAX = 3.4028234663852886e38


def f32(x: float) -> float:
    """``x`` as float32 packing takes it: beyond its range, infinite (struct would raise)."""
    if -_F32_MAX <= x <= _F32_MAX or x != x:  # in range, or NaN
        return x
    return math.copysign(math.inf, x)


class Telemetry:
    def __init__(self, links: list, tlog, sysid: int):
        self.links = links
        self.tlog = tlog
        # Log-only messages (DEBUG_FLOAT_ARRAY "align") get their own MAVLink object.
        self.log_mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=COMPONENT)
        self.debug = [0.0] * DEBUG_LEN
        self.next_hb = 0.0
        self.next_values = 0.0

    def statustext(self, severity: int, text: str) -> None:
        for c in self.links:
            send_statustext(c, severity, text)

    def heartbeat(self, now: float, state: int) -> None:
        if now < self.next_hb:
            return
        self.next_hb = now + 1.0 / HEARTBEAT_HZ
        for c in self.links:
            c.mav.heartbeat_send(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, state, M.MAV_STATE_ACTIVE)

    def values_due(self, now: float) -> bool:
        """Whether NAMED_VALUE_FLOATs are due (``TELEMETRY_HZ``); the caller then builds them,
        so the values (δ is a mean over a second of samples) are computed only when sent."""
        if now < self.next_values:
            return False
        self.next_values = now + 1.0 / TELEMETRY_HZ
        return True

    def values(self, t: float, named: tuple) -> None:
        """NAMED_VALUE_FLOAT ``(name, value)`` pairs; ``t`` in s (FC time)."""
        t_ms = int(t * 1000) & 0xFFFFFFFF
        for c in self.links:
            for name, v in named:
                c.mav.named_value_float_send(t_ms, name, f32(float(v)))

    def named_int(self, t: float, name: bytes, value: int) -> None:
        """One NAMED_VALUE_INT on every link (``measure`` 1/0 around a measurement window)."""
        t_ms = int(t * 1000) & 0xFFFFFFFF
        for c in self.links:
            c.mav.named_value_int_send(t_ms, name, int(value))

    def debug_array(self, time_usec: int, head: tuple, feet_n, w_a=None, thrust=None) -> None:
        """One DEBUG_FLOAT_ARRAY "align": ``head`` (13 values), feet (3), then, when a
        command went out, the actuation wrench (6) and the rotor thrusts (up to 8)."""
        d = self.debug
        d[0:13] = head
        d[13:16] = feet_n
        if w_a is not None:
            d[16:22] = w_a
            th = thrust[:8]
            d[22 : 22 + len(th)] = th
        if not all(-_F32_MAX <= x <= _F32_MAX for x in (max(d), min(d))):  # rare: saturate (NaN is fine)
            d = [f32(x) for x in d]
        msg = self.log_mav.debug_float_array_encode(time_usec, b"align", 0, d)
        self.tlog.write(bytes(msg.pack(self.log_mav)))
