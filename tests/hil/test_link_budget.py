"""PX4's stream budget as the fake keeps it: the byte counts, the multiplier and what
it leaves of the state stream on a 921600-baud companion link."""

import pytest

from hil.link_budget import MAX_DATA_RATE, LinkBudget, frame_bytes
from hil.links import mavlink2 as mav

ODOM = mav.MAVLINK_MSG_ID_ODOMETRY
AQ = mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION
LPN = mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED
HB = mav.MAVLINK_MSG_ID_HEARTBEAT


def test_frame_sizes_are_full_payload_plus_mavlink2_overhead():
    assert (frame_bytes(ODOM), frame_bytes(AQ), frame_bytes(LPN), frame_bytes(HB)) == (245, 60, 40, 21)


def test_serial_default_is_half_the_line_rate_and_udp_is_unlimited():
    assert LinkBudget("serial", 921600).datarate == 46080.0
    assert LinkBudget("serial", 921600, 73728).datarate == 73728.0
    assert LinkBudget("udp").datarate == MAX_DATA_RATE


def test_odometry_at_500_hz_is_cut_to_188_hz_on_921600_baud():
    b = LinkBudget("serial", 921600)
    mult = b.rate_mult({ODOM: 0.002, HB: 1.0})
    assert mult == pytest.approx((46080 - 21) / (245 * 500), rel=1e-9)
    assert 500 * mult == pytest.approx(188.0, abs=0.1)


def test_the_compact_pair_fits_nearly_and_udp_not_at_all_limited():
    b = LinkBudget("serial", 921600)
    assert 500 * b.rate_mult({AQ: 0.002, LPN: 0.002, HB: 1.0}) == pytest.approx(460.2, abs=0.5)
    assert LinkBudget("udp").rate_mult({ODOM: 0.002, HB: 1.0}) == 1.0
    # heartbeat is never scaled; off streams take nothing
    rows = b.table({ODOM: 0.002, HB: 1.0, AQ: -1})
    assert {r["message"] for r in rows} == {"ODOMETRY", "HEARTBEAT"}
    assert next(r for r in rows if r["message"] == "HEARTBEAT")["achieved_hz"] == 1.0
