"""PX4's MAVLink stream budget for one instance (``Mavlink::update_rate_mult``).

PX4 sends each stream at its interval divided by the instance's rate multiplier

    rate_mult = min(1, (datarate - const_rate) / rate)

where ``rate`` is the bytes/s the scalable streams would take at their set
intervals and ``const_rate`` that of streams PX4 never scales (HEARTBEAT).  A
stream's size is PX4's ``get_size()``: the full MAVLink 2 frame (12 bytes of
header and CRC plus the whole payload, extensions included).  ``datarate`` is
``MAV_n_RATE`` bytes/s, or when that is 0 on a serial port baud/20 (half the
8N1 line rate); a network instance with ``MAV_n_RATE`` 0 is limited only by
PX4's ``MAX_DATA_RATE``.  Without flow control rates only go down.
"""

from __future__ import annotations

from dataclasses import dataclass

from .links import mavlink2 as mav

MAVLINK2_OVERHEAD = 12  # bytes: MAVLink 2 header (10) + CRC (2), unsigned
MAX_DATA_RATE = 10_000_000  # B/s, PX4's ceiling for any instance
CONST_RATE_STREAMS = frozenset({mav.MAVLINK_MSG_ID_HEARTBEAT})
LINK_KINDS = ("udp", "serial")


def frame_bytes(msg_id: int) -> int:
    """Bytes PX4 budgets for one message of ``msg_id`` (full payload + 12)."""
    return mav.mavlink_map[msg_id].unpacker.size + MAVLINK2_OVERHEAD


@dataclass(frozen=True)
class LinkBudget:
    """One MAVLink instance's byte budget: ``kind`` ``udp`` | ``serial``, ``baud`` (bit/s),
    ``mav_rate`` (``MAV_n_RATE``, B/s, 0 = PX4's default)."""

    kind: str
    baud: int = 921600
    mav_rate: int = 0

    @property
    def datarate(self) -> float:
        """B/s PX4 allows this instance."""
        if self.mav_rate > 0:
            return float(min(self.mav_rate, MAX_DATA_RATE))
        return self.baud / 20.0 if self.kind == "serial" else float(MAX_DATA_RATE)

    def rate_mult(self, intervals: dict[int, float]) -> float:
        """PX4's multiplier for streams ``{msg_id: interval s}`` (<= 0: off)."""
        const = rate = 0.0
        for mid, interval in intervals.items():
            if interval <= 0.0:
                continue
            bps = frame_bytes(mid) / interval
            if mid in CONST_RATE_STREAMS:
                const += bps
            else:
                rate += bps
        if rate <= 0.0:
            return 1.0
        return max(1e-3, min(1.0, (self.datarate - const) / rate))

    def table(self, intervals: dict[int, float]) -> list[dict]:
        """Per stream: requested and achieved rate (Hz) and bytes/s, for documentation."""
        mult = self.rate_mult(intervals)
        rows = []
        for mid, interval in intervals.items():
            if interval <= 0.0:
                continue
            k = 1.0 if mid in CONST_RATE_STREAMS else mult
            rows.append(
                {
                    "message": mav.mavlink_map[mid].msgname,
                    "bytes": frame_bytes(mid),
                    "requested_hz": 1.0 / interval,
                    "achieved_hz": k / interval,
                    "bytes_per_s": frame_bytes(mid) * k / interval,
                }
            )
        return rows
