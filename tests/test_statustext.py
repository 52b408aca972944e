"""Chunked STATUSTEXT: the daemon's sender and the ground station's joiner, through real MAVLink bytes."""

import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from align_agent.client import StatustextJoiner  # noqa: E402
from align_agent.daemon.mavlink_io import send_statustext  # noqa: E402


class _Wire:
    """A pymavlink connection's ``mav`` writing to bytes, read back by a second parser."""

    def __init__(self):
        self.data = bytearray()
        self.mav = mavlink2.MAVLink(self, srcSystem=1, srcComponent=191)

    def write(self, b):
        self.data += b

    def messages(self):
        rx = mavlink2.MAVLink(None)
        return rx.parse_buffer(bytes(self.data)) or []


def test_chunks_are_joined_however_they_are_spaced_and_interleaved():
    denied = "PUSH denied: Condition 2 needs >= 19.4 N, asked 5.0 N"  # 53: two chunks
    exact = "x" * 100  # two full chunks and the empty one that ends them
    wire = _Wire()
    send_statustext(wire, 4, denied)
    send_statustext(wire, 6, exact)
    send_statustext(wire, 6, "CONTACT -> ALIGNED")
    msgs = wire.messages()
    assert len(msgs) == 2 + 3 + 1
    a, b = msgs[:2], msgs[2:5]
    order = [a[0], b[0], b[1], a[1], b[2], msgs[5]]  # a reason's chunks straddle another's
    j = StatustextJoiner()
    got = [j.add(m) for m in order]
    assert got == [None, None, None, denied, exact, "CONTACT -> ALIGNED"]


def test_a_state_change_text_is_read_into_old_new_and_why():
    from align_agent.client import StateChange, state_change

    assert state_change("CONTACT -> ABORTING: tilt 14.2 deg > 13.3") == StateChange(
        "CONTACT", "ABORTING", "tilt 14.2 deg > 13.3"
    )
    assert state_change("IDLE -> FREE_FLIGHT") == StateChange("IDLE", "FREE_FLIGHT", "")
    assert state_change("release rejected in IDLE") is None
