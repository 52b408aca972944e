"""The fake PX4-style flight controller: what the daemon and a ground station talk to.

- HEARTBEAT (1 Hz) from component 1 as a PX4 autopilot (autopilot 12),
  armed bit in ``base_mode``, PX4 custom mode (main mode << 16 | sub mode << 24;
  OFFBOARD = main mode 6).
- COMMAND_LONG: ARM_DISARM, DO_SET_MODE, SET_MESSAGE_INTERVAL,
  REQUEST_MESSAGE, REQUEST_AUTOPILOT_CAPABILITIES; ACK at once; unknown
  commands addressed to it: UNSUPPORTED.
- Streams per link with their own intervals: ODOMETRY (and the compact
  ATTITUDE_QUATERNION + LOCAL_POSITION_NED pair), ATTITUDE,
  GLOBAL_POSITION_INT, SYS_STATUS, EXTENDED_SYS_STATE...
- Parameter protocol over the values of a ``firmware_params/`` file; INT32
  values are byte-wise encoded in the float field, as PX4 does.
- ``firmware`` ``px4-1.13``: SET_ACTUATOR_CONTROL_TARGET group 0 is a
  pass-through mixer: controls[i] is rotor i's normalised command, used while
  armed in OFFBOARD; group 1 (tilt servos) is ignored, as the plant has
  fixed-tilt rotors only.  SET_ATTITUDE_TARGET is not handled.
- ``firmware`` ``px4-1.15``: no SET_ACTUATOR_CONTROL_TARGET handler (PX4 removed
  it in 1.14: counted, otherwise ignored); SET_ATTITUDE_TARGET with attitude and
  ``thrust_body`` (type_mask bit 32) is flown through PX4's attitude P, rate PID
  and allocator (:mod:`hil.px4_control`) from the served parameters' CA_* and MC_*
  values.  A SET_ATTITUDE_TARGET without thrust_body does not refresh offboard.
- Offboard-loss failsafe: in OFFBOARD with no setpoint for COM_OF_LOSS_T s,
  switch to AUTO LOITER with the harness's own hold controller.
- Forwarding between the ground-station and companion links, as PX4 does
  with MAV_x_FORWARD: everything not addressed to the autopilot itself.

Clock: every timestamp (``time_usec``, ``time_boot_ms``) is simulation time.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from align_agent.wire import FC_COMPONENT, PX4_OFFBOARD

from .links import mavlink2 as mav
from .params import INT32, Param
from .physics.body import as_floats, quat_to_rot
from .px4_control import Px4Multicopter

PX4_MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "ACRO": 5, "OFFBOARD": PX4_OFFBOARD, "STABILIZED": 7}
PX4_AUTO_LOITER = 3
FIRMWARES = ("px4-1.13", "px4-1.15")
# What the companion must stream to each (the daemon's links.fc_output).
FC_OUTPUT = {"px4-1.13": "actuator_controls", "px4-1.15": "attitude_thrust"}
# AUTOPILOT_VERSION.flight_sw_version per firmware (major << 24 | minor << 16 | patch << 8 | type)
_SW_VERSION = {"px4-1.13": (1 << 24) | (13 << 16) | (3 << 8) | 255, "px4-1.15": (1 << 24) | (15 << 16) | (4 << 8) | 255}
THRUST_BODY_SET = 32  # ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET
ATTITUDE_IGNORE = 128
NAN21 = [math.nan] + [0.0] * 20

STREAM_IDS = {
    mav.MAVLINK_MSG_ID_ODOMETRY: "ODOMETRY",
    mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: "ATTITUDE_QUATERNION",
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: "LOCAL_POSITION_NED",
    mav.MAVLINK_MSG_ID_ATTITUDE: "ATTITUDE",
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: "GLOBAL_POSITION_INT",
    mav.MAVLINK_MSG_ID_SYS_STATUS: "SYS_STATUS",
    mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: "EXTENDED_SYS_STATE",
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: "BATTERY_STATUS",
    mav.MAVLINK_MSG_ID_HEARTBEAT: "HEARTBEAT",
}


# The messages that carry a state sample to the companion (ATTITUDE_QUATERNION pairs with
# the last LOCAL_POSITION_NED).
STATE_IDS = frozenset({mav.MAVLINK_MSG_ID_ODOMETRY, mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION})


def encode_param(p: Param) -> float:
    if p.type == INT32:
        return struct.unpack("<f", struct.pack("<i", int(round(p.value))))[0]
    return float(p.value)


def decode_param(value: float, ptype: int) -> float:
    if ptype == INT32:
        return float(struct.unpack("<i", struct.pack("<f", value))[0])
    return float(value)


class Stream:
    """A message stream on one link: interval (s, 0 = off) and next due time."""

    def __init__(self, interval: float):
        self.interval = interval
        self.next = 0.0


@dataclass
class SetpointStream:
    """The offboard setpoints the flight controller has taken (or had no handler for)."""

    count: int = 0
    time_usec: int = -1  # time_usec of the last one
    sim_t: float = -math.inf  # s, sim time the last one arrived
    first_t: float = -math.inf  # s, sim time the first one arrived
    ignored: int = 0  # setpoints this firmware has no handler for

    def accepted(self, time_usec: int, t: float) -> None:
        if self.count == 0:
            self.first_t = t
        self.time_usec, self.sim_t = time_usec, t
        self.count += 1


class FakeFlightController:
    def __init__(
        self,
        params: dict[str, Param],
        links: dict,
        n_motors: int,
        state_hz: float,
        sysid: int = 1,
        velocity_frame: int = mav.MAV_FRAME_BODY_FRD,
        firmware: str = "px4-1.13",
        budgets: dict | None = None,
    ):
        if firmware not in FIRMWARES:
            raise ValueError(f"firmware must be one of {', '.join(FIRMWARES)}, got {firmware!r}")
        self.firmware = firmware
        self.params = dict(params)
        self.param_names = sorted(self.params)
        self.links = links  # {"companion": link, "gcs": link}
        self.sysid = sysid
        self.armed = False
        self.main_mode = PX4_MAIN["POSCTL"]
        self.sub_mode = 0
        self.motor_cmd = np.zeros(n_motors)
        self.velocity_frame = velocity_frame
        self.sp = SetpointStream()
        self.hold_engage_requested = False
        self.events: list[str] = []  # human-readable log of what happened
        self.streams = {
            "companion": {mav.MAVLINK_MSG_ID_ODOMETRY: Stream(1.0 / state_hz)},
            "gcs": {
                mav.MAVLINK_MSG_ID_ODOMETRY: Stream(1.0 / 30),
                mav.MAVLINK_MSG_ID_ATTITUDE: Stream(1.0 / 30),
                mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: Stream(1.0 / 30),
                mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: Stream(1.0 / 30),
                mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: Stream(1.0 / 10),
                mav.MAVLINK_MSG_ID_SYS_STATUS: Stream(1.0),
                mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: Stream(1.0),
                mav.MAVLINK_MSG_ID_BATTERY_STATUS: Stream(1.0),
            },
        }
        # PX4's per-instance byte budget ({link: LinkBudget}; a link without one is not limited)
        self.budgets = dict(budgets or {})
        self.rate_mult = {name: 1.0 for name in self.streams}
        for name in self.streams:
            self._rebudget(name)
        self.next_heartbeat = 0.0
        self.pending_once: list[tuple[str, int]] = []  # REQUEST_MESSAGE answers due
        self.on_setpoint = None  # callback(time_usec) for latency measurement
        self.triggers: list[tuple[float, str, int]] = []  # (t, output, value): camera/relay commands
        # px4-1.15: the attitude setpoint and the chain below it
        self.px4 = Px4Multicopter({k: p.value for k, p in self.params.items()}) if firmware == "px4-1.15" else None
        self.q_sp = (1.0, 0.0, 0.0, 0.0)
        self.thrust_body = np.zeros(3)

    # ------------------------------------------------------------------ state
    @property
    def offboard(self) -> bool:
        return self.main_mode == PX4_MAIN["OFFBOARD"]

    @property
    def custom_mode(self) -> int:
        return (self.main_mode << 16) | (self.sub_mode << 24)

    def param(self, name: str, default: float = 0.0) -> float:
        p = self.params.get(name)
        return p.value if p is not None else default

    def setpoints_fresh(self, t: float) -> bool:
        return t - self.sp.sim_t < 0.5

    def _event(self, t: float, text: str) -> None:
        self.events.append(f"{t:9.3f} {text}")

    def events_has(self, text: str) -> bool:
        return any(e.endswith(text) for e in self.events)

    # --------------------------------------------------------------- incoming
    def handle(self, link_name: str, msg, t: float) -> None:
        typ = msg.get_type()
        other = "gcs" if link_name == "companion" else "companion"
        to_me = self._addressed_to_me(msg)
        if typ in ("SET_ACTUATOR_CONTROL_TARGET", "SET_ATTITUDE_TARGET"):
            if msg.target_system in (0, self.sysid):
                handler = self._SETPOINT_HANDLERS[self.firmware].get(typ)
                if handler is None:
                    self.sp.ignored += 1
                else:
                    handler(self, msg, t)
            return
        if typ == "COMMAND_LONG" and msg.target_system in (0, self.sysid):
            if msg.target_component == FC_COMPONENT or (msg.target_component == 0 and self._knows(msg.command)):
                self._command(link_name, msg, t)
        elif typ == "PARAM_REQUEST_LIST" and to_me:
            self._param_list(link_name)
        elif typ == "PARAM_REQUEST_READ" and to_me:
            self._param_read(link_name, msg)
        elif typ == "PARAM_SET" and to_me:
            self._param_set(link_name, msg, t)
        if not (to_me and getattr(msg, "target_component", 0) == FC_COMPONENT):
            self.links[other].forward(msg)

    def _addressed_to_me(self, msg) -> bool:
        ts = getattr(msg, "target_system", None)
        tc = getattr(msg, "target_component", None)
        return ts in (0, self.sysid) and tc in (0, FC_COMPONENT)

    def _accepted(self, time_usec: int, t: float) -> None:
        self.sp.accepted(time_usec, t)
        if self.on_setpoint is not None:
            self.on_setpoint(time_usec)

    def _attitude_target(self, msg, t: float) -> None:
        """PX4 >= 1.14's handler: attitude + thrust_body; no thrust, no offboard refresh."""
        if msg.type_mask & ATTITUDE_IGNORE or not msg.type_mask & THRUST_BODY_SET:
            self.sp.ignored += 1
            return
        q = np.array(msg.q, dtype=float)
        tb = np.array(msg.thrust_body, dtype=float)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(tb))) or np.linalg.norm(q) < 0.5:
            self._event(t, "attitude setpoint with non-finite values ignored")
            return
        self.q_sp = tuple(q / np.linalg.norm(q))
        self.thrust_body = tb
        self._accepted(int(msg.time_boot_ms) * 1000, t)

    def control(self, est, dt: float) -> np.ndarray:
        """The motor commands to apply this state period while in OFFBOARD: the last per-rotor
        setpoint (px4-1.13), or PX4's chain flying the attitude setpoint on ``est`` (px4-1.15)."""
        if self.px4 is None:
            return self.motor_cmd
        if est is None:
            return self.motor_cmd
        _, _, _, q, w = est
        self.motor_cmd = self.px4.step(q, w, self.q_sp, self.thrust_body, dt)
        return self.motor_cmd

    def _setpoint(self, msg, t: float) -> None:
        n = self.motor_cmd.shape[0]
        values = [float(c) for c in msg.controls[:n]]
        if not all(map(math.isfinite, values)):
            self._event(t, "setpoint with non-finite controls ignored")
            return
        controls = np.array(values)
        if msg.group_mlx == 0:
            self.motor_cmd = controls
            self._accepted(msg.time_usec, t)

    _SETPOINT_HANDLERS = {
        "px4-1.13": {"SET_ACTUATOR_CONTROL_TARGET": _setpoint},
        "px4-1.15": {"SET_ATTITUDE_TARGET": _attitude_target},
    }

    @staticmethod
    def _knows(cmd: int) -> bool:
        return cmd in (
            mav.MAV_CMD_COMPONENT_ARM_DISARM,
            mav.MAV_CMD_DO_SET_MODE,
            mav.MAV_CMD_SET_MESSAGE_INTERVAL,
            mav.MAV_CMD_REQUEST_MESSAGE,
            mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
            mav.MAV_CMD_DO_DIGICAM_CONTROL,
            mav.MAV_CMD_DO_SET_RELAY,
        )

    def _ack(self, link_name, msg, result) -> None:
        link = self.links[link_name]
        link.send(link.mav.command_ack_encode(msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _command(self, link_name: str, msg, t: float) -> None:
        handler = _COMMAND_HANDLERS.get(msg.command)
        if handler is None:
            self._ack(link_name, msg, mav.MAV_RESULT_UNSUPPORTED)
            return
        result = handler(self, link_name, msg, t)
        if result is not None:
            self._ack(link_name, msg, result)

    # Command handlers: each returns the ACK's result (None: it answered itself).
    def _cmd_arm(self, link_name: str, msg, t: float) -> int | None:
        want = msg.param1 > 0.5
        if want and self.offboard and not self.setpoints_fresh(t):
            self._ack(link_name, msg, mav.MAV_RESULT_DENIED)  # the ACK before the text, as PX4
            self.statustext("Arming denied: no offboard setpoints", mav.MAV_SEVERITY_CRITICAL)
            return None
        if want != self.armed:
            self.armed = want
            self._event(t, "armed" if want else "disarmed")
            self.hold_engage_requested = want
        return mav.MAV_RESULT_ACCEPTED

    def _cmd_set_mode(self, link_name: str, msg, t: float) -> int | None:
        main, sub = int(round(msg.param2)), int(round(msg.param3))
        if not (int(msg.param1) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) or main not in PX4_MAIN.values():
            return mav.MAV_RESULT_DENIED
        if main == PX4_MAIN["OFFBOARD"] and not self.setpoints_fresh(t):
            self._ack(link_name, msg, mav.MAV_RESULT_DENIED)
            self.statustext("Switching to Offboard is currently not available", mav.MAV_SEVERITY_CRITICAL)
            return None
        if main != self.main_mode or sub != self.sub_mode:
            leaving_offboard = self.offboard and main != PX4_MAIN["OFFBOARD"]
            self.main_mode, self.sub_mode = main, sub
            self._event(t, f"mode main={main} sub={sub}")
            if leaving_offboard or main != PX4_MAIN["OFFBOARD"]:
                self.hold_engage_requested = True
        return mav.MAV_RESULT_ACCEPTED

    def _cmd_message_interval(self, link_name: str, msg, t: float) -> int:
        mid, us = int(msg.param1), msg.param2
        if mid not in STREAM_IDS:
            return mav.MAV_RESULT_UNSUPPORTED
        streams = self.streams[link_name]
        if us < 0:
            streams.pop(mid, None)
        elif us == 0:
            streams.setdefault(mid, Stream(1.0 / 30))
        else:
            streams[mid] = Stream(us * 1e-6)
        self._rebudget(link_name, t)
        return mav.MAV_RESULT_ACCEPTED

    def _cmd_request_message(self, link_name: str, msg, t: float) -> int | None:
        caps = msg.command == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
        mid = mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION if caps else int(msg.param1)
        if mid == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self._ack(link_name, msg, mav.MAV_RESULT_ACCEPTED)  # the ACK before the answer
            self._autopilot_version(link_name)
            return None
        if mid not in STREAM_IDS:
            return mav.MAV_RESULT_UNSUPPORTED
        self.pending_once.append((link_name, mid))
        return mav.MAV_RESULT_ACCEPTED

    def _cmd_digicam(self, link_name: str, msg, t: float) -> int:
        # An instrument wired to the camera trigger output: a measurement trigger.
        self.triggers.append((t, "digicam", int(round(msg.param5))))
        self._event(t, "trigger: digicam")
        return mav.MAV_RESULT_ACCEPTED

    def _cmd_relay(self, link_name: str, msg, t: float) -> int:
        self.triggers.append((t, f"relay {int(msg.param1)}", int(round(msg.param2))))
        self._event(t, f"trigger: relay {int(msg.param1)} {'on' if msg.param2 >= 0.5 else 'off'}")
        return mav.MAV_RESULT_ACCEPTED

    def _rebudget(self, link_name: str, t: float = 0.0) -> None:
        """PX4's rate multiplier for ``link_name`` after its streams changed."""
        budget = self.budgets.get(link_name)
        if budget is None:
            return
        intervals = {mid: st.interval for mid, st in self.streams[link_name].items()}
        intervals[mav.MAVLINK_MSG_ID_HEARTBEAT] = 1.0
        mult = budget.rate_mult(intervals)
        if mult != self.rate_mult[link_name]:
            self._event(t, f"{link_name} streams x{mult:.3f} (link budget)")
        self.rate_mult[link_name] = mult

    def stream_hz(self, link_name: str, mid: int) -> float:
        """The rate (Hz) ``mid`` is actually sent at on ``link_name`` (0: off)."""
        st = self.streams[link_name].get(mid)
        if st is None or st.interval <= 0:
            return 0.0
        return self.rate_mult[link_name] / st.interval

    def _autopilot_version(self, link_name: str) -> None:
        link = self.links[link_name]
        caps = (
            mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
            | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        )
        version = _SW_VERSION[self.firmware]
        link.send(link.mav.autopilot_version_encode(caps, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 1))

    # -------------------------------------------------------------- parameters
    def _param_value(self, link_name: str, name: str) -> None:
        link = self.links[link_name]
        p = self.params[name]
        idx = self.param_names.index(name)
        link.send(link.mav.param_value_encode(name.encode(), encode_param(p), p.type, len(self.param_names), idx))

    def _param_list(self, link_name: str) -> None:
        for name in self.param_names:
            self._param_value(link_name, name)

    def _param_read(self, link_name: str, msg) -> None:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
        name = name.rstrip("\x00")
        if msg.param_index >= 0 and not name:
            if msg.param_index < len(self.param_names):
                self._param_value(link_name, self.param_names[msg.param_index])
            return
        if name in self.params:
            self._param_value(link_name, name)

    def _param_set(self, link_name: str, msg, t: float) -> None:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
        name = name.rstrip("\x00")
        if name not in self.params:
            return  # PX4 ignores unknown names (no PARAM_VALUE)
        p = self.params[name]
        p.value = decode_param(msg.param_value, p.type)
        self._event(t, f"param {name} = {p.value:g}")
        self._param_value(link_name, name)

    # ----------------------------------------------------------------- outgoing
    def statustext(self, text: str, severity: int = mav.MAV_SEVERITY_INFO) -> None:
        for link in self.links.values():
            link.send(link.mav.statustext_encode(severity, text[:50].encode()))

    def check_failsafe(self, t: float) -> None:
        if self.armed and self.offboard and t - self.sp.sim_t > self.param("COM_OF_LOSS_T", 1.0):
            self.main_mode, self.sub_mode = PX4_MAIN["AUTO"], PX4_AUTO_LOITER
            self.hold_engage_requested = True
            self._event(t, "failsafe: offboard lost, holding")
            self.statustext("Failsafe enabled: no offboard", mav.MAV_SEVERITY_CRITICAL)

    def heartbeat(self, t: float) -> None:
        if t < self.next_heartbeat:
            return
        self.next_heartbeat = t + 1.0
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        state = mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY
        for link in self.links.values():
            link.send(
                link.mav.heartbeat_encode(mav.MAV_TYPE_HEXAROTOR, mav.MAV_AUTOPILOT_PX4, base, self.custom_mode, state)
            )

    def emit(self, t: float, est, links=("companion", "gcs")) -> int:
        """Send every stream of ``links`` that is due at sim time ``t`` (s); ``est`` = (t, p, v, R, w).
        Intervals are stretched by the link's budget (:mod:`hil.link_budget`).  Returns how
        many state samples (ODOMETRY or ATTITUDE_QUATERNION) went to the companion."""
        if self.pending_once:
            for link_name, mid in self.pending_once:
                self._send_one(link_name, mid, t, est)
            self.pending_once.clear()
        states = 0
        for link_name in links:
            if not self.links[link_name].listening:
                continue  # nobody to send to: due streams go out once when someone is heard
            streams = self.streams[link_name]
            mult = self.rate_mult[link_name]
            for mid, st in streams.items():
                if st.interval > 0 and t + 1e-9 >= st.next:
                    interval = st.interval / mult
                    st.next = max(st.next + interval, t) if st.next > 0 else t + interval
                    self._send_one(link_name, mid, t, est)
                    if link_name == "companion" and mid in STATE_IDS:
                        states += 1
        return states

    def _send_one(self, link_name: str, mid: int, t: float, est) -> None:
        if mid == mav.MAVLINK_MSG_ID_HEARTBEAT:
            self.next_heartbeat = 0.0
            self.heartbeat(t)
            return
        encode = _STREAM_ENCODERS.get(mid)
        link = self.links[link_name]
        msg = encode(self, link.mav, t, *est[1:]) if encode is not None else None
        if msg is not None:
            link.send(msg)


# Stream encoders: (fc, mav, t s, p_W m, v_W m/s, q, w_B rad/s) -> a message, or None (not sent).
def _odometry(fc, m, t, p, v, q, w):
    vel = quat_to_rot(q).T @ v if fc.velocity_frame == mav.MAV_FRAME_BODY_FRD else v
    # Python floats: on the core stack the daemon gets the message's values as given.
    (x, y, z), (vx, vy, vz), (wx, wy, wz) = as_floats(p), as_floats(vel), as_floats(w)
    return m.odometry_encode(
        int(round(t * 1e6)),
        mav.MAV_FRAME_LOCAL_NED,
        fc.velocity_frame,
        x,
        y,
        z,
        q,
        vx,
        vy,
        vz,
        wx,
        wy,
        wz,
        NAN21,
        NAN21,
        0,
        mav.MAV_ESTIMATOR_TYPE_VISION,
        100,
    )


def _attitude_quaternion(fc, m, t, p, v, q, w):
    return m.attitude_quaternion_encode(_ms(t), *q, *as_floats(w), [0.0] * 4)


def _local_position(fc, m, t, p, v, q, w):
    return m.local_position_ned_encode(_ms(t), *as_floats(p), *as_floats(v))


def _attitude(fc, m, t, p, v, q, w):
    R = quat_to_rot(q)
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    yaw = math.atan2(R[1, 0], R[0, 0])
    return m.attitude_encode(_ms(t), roll, pitch, yaw, w[0], w[1], w[2])


GPS_ORIGIN_DEG = (47.3977, 8.5456)  # the fixed local origin of GLOBAL_POSITION_INT
EARTH_RADIUS_M = 6378137.0


def _global_position(fc, m, t, p, v, q, w):
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v))):
        return None  # integer fields: an invalid estimate is not sent (PX4 does not either)
    lat0, lon0 = GPS_ORIGIN_DEG
    lat = lat0 + math.degrees(p[0] / EARTH_RADIUS_M)
    lon = lon0 + math.degrees(p[1] / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
    alt_mm = int(-p[2] * 1000)
    R = quat_to_rot(q)
    yaw = math.atan2(R[1, 0], R[0, 0])
    return m.global_position_int_encode(
        _ms(t),
        int(lat * 1e7),
        int(lon * 1e7),
        488000 + alt_mm,
        alt_mm,
        int(v[0] * 100),
        int(v[1] * 100),
        int(v[2] * 100),
        int(math.degrees(yaw) % 360 * 100),
    )


def _sys_status(fc, m, t, p, v, q, w):
    return m.sys_status_encode(0, 0, 0, 200, 24000, 1500, 90, 0, 0, 0, 0, 0, 0)


def _extended_sys_state(fc, m, t, p, v, q, w):
    landed = mav.MAV_LANDED_STATE_IN_AIR if fc.armed else mav.MAV_LANDED_STATE_ON_GROUND
    return m.extended_sys_state_encode(0, landed)


def _battery(fc, m, t, p, v, q, w):
    return m.battery_status_encode(0, 0, 0, 2500, [4000] * 6 + [65535] * 4, 1500, -1, -1, 90)


def _ms(t: float) -> int:
    return int(round(t * 1e3))


_STREAM_ENCODERS = {
    mav.MAVLINK_MSG_ID_ODOMETRY: _odometry,
    mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: _attitude_quaternion,
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: _local_position,
    mav.MAVLINK_MSG_ID_ATTITUDE: _attitude,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: _global_position,
    mav.MAVLINK_MSG_ID_SYS_STATUS: _sys_status,
    mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: _extended_sys_state,
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: _battery,
}
"""The streamed messages and how each is encoded from the estimate (HEARTBEAT is its own)."""


_COMMAND_HANDLERS = {
    mav.MAV_CMD_COMPONENT_ARM_DISARM: FakeFlightController._cmd_arm,
    mav.MAV_CMD_DO_SET_MODE: FakeFlightController._cmd_set_mode,
    mav.MAV_CMD_SET_MESSAGE_INTERVAL: FakeFlightController._cmd_message_interval,
    mav.MAV_CMD_REQUEST_MESSAGE: FakeFlightController._cmd_request_message,
    mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: FakeFlightController._cmd_request_message,
    mav.MAV_CMD_DO_DIGICAM_CONTROL: FakeFlightController._cmd_digicam,
    mav.MAV_CMD_DO_SET_RELAY: FakeFlightController._cmd_relay,
}
"""COMMAND_LONG ids the fake flight controller answers; any other is UNSUPPORTED."""
