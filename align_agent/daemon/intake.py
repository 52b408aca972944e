"""The daemon's intake from its MAVLink links: state samples, the flight controller's
mode and parameters, ground-station commands, and the state stream's health
(docs/architecture.md, "One control cycle").

Every state sample is timestamped twice: the flight controller's ``time_usec`` (what
the cycle controls on and echoes) and the monotonic time it arrived (what staleness is
measured on).  What cannot be used is counted and skipped.
"""

from __future__ import annotations

import math
import statistics
import time

from ..wire import SEV_WARNING
from .mavlink_io import FC_COMPONENT, M, StateDecoder, fc_mode

READ_MAX = 1000  # messages per link per wake-up: a flood cannot starve the loop
PERIOD_WINDOW = 64  # sample intervals averaged for the stream's real period
SLOW_STREAM = 0.9  # said once when the stream runs below this share of control.state_rate_hz
STREAM_REQUEST_S = 2.0  # s between requests for the configured state streams while they do not flow

# The state streams asked for per ``links.fc_state`` (message, on): in this order, so that the
# position of a pair arrives before the attitude that completes the sample; the other set is
# switched off (it would only take the link's budget).
STATE_STREAMS = {
    "odometry": (
        (M.MAVLINK_MSG_ID_ODOMETRY, True),
        (M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, False),
        (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, False),
    ),
    "quaternion_position": (
        (M.MAVLINK_MSG_ID_ODOMETRY, False),
        (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, True),
        (M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, True),
    ),
}

STATE_SOURCE = {"odometry": "ODOMETRY", "quaternion_position": "ATTITUDE_QUATERNION"}


class StateIntake:
    """Reads the links; keeps the newest state sample, the FC's armed/offboard mode and the
    counters of what was skipped.

    ``params`` takes PARAM_VALUEs (``on_value``), ``commands`` COMMAND_LONGs
    (``on_command``), ``tlog`` every message in; ``say(severity, text)`` reports.
    """

    def __init__(self, cfg, params, commands, tlog, say, clock=time.monotonic):
        self.clock = clock
        self.cfg = cfg
        self.params, self.commands, self.tlog, self.say = params, commands, tlog, say
        self.decoder = StateDecoder()
        self.armed = self.offboard = False
        self.state_last = -math.inf  # monotonic time of the last state sample
        self.last_state = None  # (time_usec, VehicleState)
        self.missed = 0  # samples superseded by a newer one in the same wake-up
        self.bad_mavlink = {"fc": 0, "gcs": 0}  # BAD_DATA (CRC, framing) per link, skipped
        self.state_rejected_last = -math.inf  # monotonic time of the last rejected state sample
        self.state_period_us = 1e6 / cfg.control.state_rate_hz  # until measured (observe_period)
        self._dts: list[int] = []
        self.state_lost = 0  # frames from the FC lost on the link, by MAVLink sequence number
        self._fc_seq: int | None = None
        self.state_source: str | None = None  # the message the last state sample came in
        self._slow_reported = False
        self.next_stream_request = 0.0

    def read(self, conn, latest, from_fc: bool):
        """Everything ``conn`` holds; returns the newest state sample so far (``latest`` or a
        newer ``(time_usec, VehicleState)``)."""
        for _ in range(READ_MAX):
            try:
                msg = conn.recv_msg()
            except Exception:  # robust parsing is on; this is a transport error
                break
            if msg is None:
                break
            typ = msg.get_type()
            if typ == "BAD_DATA":
                self.bad_mavlink["fc" if from_fc else "gcs"] += 1
                continue
            if self.tlog.enabled:
                self.tlog.write(bytes(msg.get_msgbuf()))
            if from_fc and msg.get_srcComponent() == FC_COMPONENT:
                s = self._from_fc(typ, msg)
                if s is not None:
                    if latest is not None:
                        self.missed += 1
                    latest = s
                    self.state_source = typ
                    continue
            if typ == "COMMAND_LONG":
                self.commands.on_command(conn, msg)
        return latest

    def _from_fc(self, typ: str, msg):
        seq = msg.get_seq()
        if self._fc_seq is not None:
            self.state_lost += (seq - self._fc_seq - 1) & 0xFF  # the FC's frames lost on the link
        self._fc_seq = seq
        if typ == "PARAM_VALUE":
            self.params.on_value(msg)
            return None
        if typ == "HEARTBEAT" and msg.autopilot != M.MAV_AUTOPILOT_INVALID:
            self.armed, self.offboard = fc_mode(msg)
            return None
        bad = self.decoder.bad
        s = self.decoder.decode(msg)
        if self.decoder.bad != bad:
            self.state_rejected_last = self.clock()
        return s

    def accept(self, time_usec: int, st, now: float) -> None:
        """The sample the cycle controls on, arrived at monotonic ``now``."""
        if self.last_state is not None:
            self.observe_period(time_usec - self.last_state[0])
        self.state_last = now
        self.last_state = (time_usec, st)

    def stale(self, now: float) -> bool:
        return self.last_state is not None and now - self.state_last > self.cfg.links.fc_stale_after

    def rejected_since_last(self) -> bool:
        """The last sample that came in was rejected (invalid), not missing."""
        return self.state_rejected_last > self.state_last

    def observe_period(self, dt_us: int) -> None:
        """The state stream's real period: the mean of the last 64 ordinary sample intervals
        (the FC's link budget may stream slower than ``control.state_rate_hz``).  Losses
        are the FC's frames missing by MAVLink sequence number, whatever the rate.  Said once
        when the rate is below 90 % of the configured one."""
        if 0 < dt_us < 1e6:
            self._dts.append(dt_us)
        if len(self._dts) < PERIOD_WINDOW:
            return
        dts = list(self._dts)  # whole microseconds: the sums below are exact
        self._dts.clear()
        med = statistics.median(dts)
        # the mean of the intervals short of a loss: a budget-thinned stream alternates ticks (2 and 4 ms)
        kept = [d for d in dts if d < 3.0 * med]
        self.state_period_us = sum(kept) / len(kept)
        hz = 1e6 / self.state_period_us
        want = self.cfg.control.state_rate_hz
        if hz < SLOW_STREAM * want and not self._slow_reported:
            self._slow_reported = True
            self.say(SEV_WARNING, f"state stream at {hz:.0f} Hz, configured {want:.0f} Hz (FC link budget?)")

    def request_streams(self, now: float, fc, sysid: int) -> None:
        """Ask for the configured state streams until they flow (and again if they stop, or
        the wrong message carries the state)."""
        wrong = self.state_source is not None and self.state_source != STATE_SOURCE[self.cfg.links.fc_state]
        if now < self.next_stream_request or not (now - self.state_last > 1.0 or wrong):
            return
        self.next_stream_request = now + STREAM_REQUEST_S
        period_us = 1e6 / self.cfg.control.state_rate_hz
        for msg_id, on in STATE_STREAMS[self.cfg.links.fc_state]:
            interval = period_us if on else -1
            fc.mav.command_long_send(
                sysid, FC_COMPONENT, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, interval, 0, 0, 0, 0, 0
            )


__all__ = ["STATE_SOURCE", "STATE_STREAMS", "StateIntake"]
