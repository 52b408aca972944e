"""``align-agent gcs``: a small ground station for the daemon and the flight controller.

arm / disarm / offboard go to the flight controller (component 1) as a
ground station sends them; enable / disable / push / release / abort /
setpoint go to the daemon (component 191); status listens.  Each command is
retried (``confirmation`` counting up) until a COMMAND_ACK arrives.
Exit 0 when accepted, 1 when refused, 3 when nothing answered.
"""

from __future__ import annotations

import math
import os
import time

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

from ..daemon.signing import keep_signing_clock, key_from_bytes  # noqa: E402
from ..wire import COMPONENT, RESULT_NAMES, Cmd, S  # noqa: E402

M = mavutil.mavlink


def add_parser(sub) -> None:
    p = sub.add_parser("gcs", help="send a command to the flight controller or the daemon")
    p.add_argument("--connect", required=True, help="pymavlink URL (e.g. udpout:127.0.0.1:14550)")
    p.add_argument("--system", type=int, default=1, help="vehicle system id")
    p.add_argument("--source-system", type=int, default=255)
    p.add_argument("--signing-key", help="32-byte key file, or a passphrase (MAVProxy: sha256 of it)")
    p.add_argument("--timeout", type=float, default=3.0, help="s to wait for an answer")
    cs = p.add_subparsers(dest="gcs_command", required=True, metavar="COMMAND")
    for name in ("arm", "disarm", "offboard", "enable", "disable", "release", "abort"):
        cs.add_parser(name)
    s = cs.add_parser("push")
    s.add_argument("--force", type=float, default=0.0, help="N (0: the daemon's default)")
    s.add_argument("--ramp", type=float, default=0.0, help="N/s (0: default)")
    s.add_argument("--hold", type=float, default=0.0, help="s after aligned (0: until release)")
    s = cs.add_parser("setpoint")
    s.add_argument("x", type=float)
    s.add_argument("y", type=float)
    s.add_argument("z", type=float)
    s.add_argument("--yaw", type=float, default=math.nan, help="rad (default: keep)")
    s = cs.add_parser("status")
    s.add_argument("--watch", action="store_true", help="print every second until interrupted")
    p.set_defaults(func=run)


def signing_key(arg: str) -> bytes:
    """A key file (32 bytes or 64 hex digits), else MAVProxy's passphrase convention
    (SHA-256 of the text, or of the file's text)."""
    import hashlib

    if os.path.isfile(arg):
        with open(arg, "rb") as f:
            data = f.read()
        key = key_from_bytes(data)
        return key if key is not None else hashlib.sha256(data.decode(errors="replace").strip().encode()).digest()
    return hashlib.sha256(arg.encode()).digest()


def connect(args):
    conn = mavutil.mavlink_connection(
        args.connect, source_system=args.source_system, source_component=M.MAV_COMP_ID_MISSIONPLANNER, dialect="common"
    )
    if args.signing_key:
        # Sign what we send; accept the vehicle's unsigned telemetry and answers.
        conn.setup_signing(signing_key(args.signing_key), sign_outgoing=True, allow_unsigned_callback=lambda *a: True)
        keep_signing_clock(conn.mav)
    conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    return conn


def send_command(conn, system: int, component: int, command: int, params, timeout: float):
    """COMMAND_LONG with retries; returns (ack or None, reasons seen in STATUSTEXT)."""
    texts: list[str] = []
    deadline = time.monotonic() + timeout
    confirmation = 0
    while time.monotonic() < deadline:
        conn.mav.command_long_send(system, component, command, confirmation, *params)
        retry_at = min(deadline, time.monotonic() + 1.0)
        while time.monotonic() < retry_at:
            m = conn.recv_match(type=["COMMAND_ACK", "STATUSTEXT", "HEARTBEAT"], blocking=True, timeout=0.1)
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT" and m.get_srcComponent() == component:
                texts.append(m)
            elif (
                m.get_type() == "COMMAND_ACK"
                and m.command == command
                and m.get_srcComponent() == component
                and m.result != M.MAV_RESULT_IN_PROGRESS
            ):
                end = time.monotonic() + 0.3  # the reason follows its ACK
                while time.monotonic() < end:
                    t = conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.05)
                    if t is not None and t.get_srcComponent() == component:
                        texts.append(t)
                return m, join_statustext(texts)
        confirmation = min(confirmation + 1, 255)
    return None, join_statustext(texts)


def join_statustext(msgs) -> list[str]:
    """Texts of STATUSTEXT messages, chunked ones (MAVLink 2 ``id``) reassembled, duplicates dropped."""
    out: list[str] = []
    chunks: dict[int, dict[int, str]] = {}
    for m in msgs:
        text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
        mid = getattr(m, "id", 0)
        if mid:
            chunks.setdefault(mid, {})[getattr(m, "chunk_seq", 0)] = text
        elif text not in out:
            out.append(text)
    for parts in chunks.values():
        text = "".join(parts[k] for k in sorted(parts))
        if text not in out:
            out.append(text)
    return out


def run(args) -> int:
    conn = connect(args)
    name = args.gcs_command
    if name == "status":
        return _status(conn, args)
    fc, d = 1, COMPONENT
    table = {
        "arm": (fc, M.MAV_CMD_COMPONENT_ARM_DISARM, [1]),
        "disarm": (fc, M.MAV_CMD_COMPONENT_ARM_DISARM, [0]),
        "offboard": (fc, M.MAV_CMD_DO_SET_MODE, [M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0]),
        "enable": (d, Cmd.ENABLE, [1]),
        "disable": (d, Cmd.ENABLE, [0]),
        "release": (d, Cmd.RELEASE, []),
        "abort": (d, Cmd.ABORT, []),
    }
    if name == "push":
        comp, cmd, params = d, Cmd.PUSH, [args.force, args.ramp, args.hold]
    elif name == "setpoint":
        comp, cmd, params = d, Cmd.SETPOINT, [args.x, args.y, args.z, args.yaw]
    else:
        comp, cmd, params = table[name]
    params = [float(p) for p in params] + [0.0] * (7 - len(params))
    ack, texts = send_command(conn, args.system, comp, cmd, params, args.timeout)
    if ack is None:
        print(f"{name}: no answer from system {args.system} component {comp} within {args.timeout:g} s")
        return 3
    result = RESULT_NAMES.get(ack.result, str(ack.result))
    reason = "; ".join(t for t in texts if t)
    print(f"{name}: {result}" + (f" ({reason})" if reason and ack.result != 0 else ""))
    return 0 if ack.result == M.MAV_RESULT_ACCEPTED else 1


def _status(conn, args) -> int:
    while True:
        state, fc_hb, values = None, None, {}
        end = time.monotonic() + max(1.2, min(args.timeout, 3.0))
        while time.monotonic() < end and (state is None or fc_hb is None or len(values) < 6):
            m = conn.recv_match(type=["HEARTBEAT", "NAMED_VALUE_FLOAT"], blocking=True, timeout=0.1)
            if m is None:
                continue
            if m.get_type() == "HEARTBEAT":
                if m.get_srcComponent() == COMPONENT:
                    state = m.custom_mode
                elif m.get_srcComponent() == 1:
                    fc_hb = m
            elif m.get_srcComponent() == COMPONENT:
                values[m.name] = m.value
        if state is None:
            print("status: no heartbeat from the daemon (component 191)")
            return 3
        name = S(state).name if state in S._value2member_map_ else str(state)
        parts = [f"state {name}"]
        if fc_hb is not None:
            armed = bool(fc_hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            parts.append(f"fc {'armed' if armed else 'disarmed'} main-mode {(fc_hb.custom_mode >> 16) & 0xFF}")
        parts += [f"{k} {v:.3g}" for k, v in sorted(values.items())]
        print(", ".join(parts), flush=True)
        if not args.watch:
            return 0
