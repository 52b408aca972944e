"""``align-agent gcs``: a small ground station for the daemon and the flight controller.

arm / disarm / offboard go to the flight controller (component 1) as a
ground station sends them; enable / disable / push / release / abort /
setpoint go to the daemon (component 191); status listens; inspect flies a
mission file (:mod:`align_agent.inspection`).  Built on
:class:`align_agent.client.GroundStation`: each command is retried
(``confirmation`` counting up) until a COMMAND_ACK arrives.  Exit 0 when
accepted (inspect: every point measured), 1 when refused (a point not
measured), 2 for an invalid mission file, 3 when nothing answered.
"""

from __future__ import annotations

import math
import os
import sys
import time

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

from ..client import GroundStation, join_statustext, send_command, signing_key  # noqa: E402,F401  (re-exported)
from ..wire import COMPONENT, S  # noqa: E402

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
    s.add_argument("--measure", action="store_true", help="open a measurement window once the contact settles")
    s.add_argument("--duration", type=float, default=0.0, help="s of the window (0: measure.duration)")
    s = cs.add_parser("inspect", help="fly an inspection mission: a measurement at each point (docs/inspection.md)")
    s.add_argument("--mission", required=True, help="YAML mission file (points)")
    s.add_argument("--report", default=None, help="directory for points.json and points.md")
    s.add_argument("--stop-on-failure", action="store_true", help="stop at the first point that is not measured")
    s = cs.add_parser("setpoint")
    s.add_argument("x", type=float)
    s.add_argument("y", type=float)
    s.add_argument("z", type=float)
    s.add_argument("--yaw", type=float, default=math.nan, help="rad (default: keep)")
    s = cs.add_parser("status")
    s.add_argument("--watch", action="store_true", help="print every second until interrupted")
    p.set_defaults(func=run)


def run(args) -> int:
    name = args.gcs_command
    if name == "inspect":
        return _inspect(args)
    gs = GroundStation(args.connect, args.system, args.source_system, args.signing_key, args.timeout)
    if name == "status":
        return _status(gs.conn, args)
    calls = {
        "arm": gs.arm,
        "disarm": gs.disarm,
        "offboard": gs.offboard,
        "enable": gs.enable,
        "disable": gs.disable,
        "release": gs.release,
        "abort": gs.abort,
        # A PUSH during the start-up tare is TEMPORARILY_REJECTED: sent again until it is not.
        "push": lambda: gs.until_not_busy(
            lambda: gs.push(args.force, args.ramp, args.hold, args.measure, args.duration), timeout=args.timeout
        ),
        "setpoint": lambda: gs.setpoint(args.x, args.y, args.z, args.yaw),
    }
    r = calls[name]()
    if not r.answered:
        comp = 1 if name in ("arm", "disarm", "offboard") else COMPONENT
        print(f"{name}: no answer from system {args.system} component {comp} within {args.timeout:g} s")
        return 3
    reason = "; ".join(t for t in r.reasons if t)
    print(f"{name}: {r.result_name}" + (f" ({reason})" if reason and not r.accepted else ""))
    return 0 if r.accepted else 1


def _inspect(args) -> int:
    from ..config import ConfigError
    from ..inspection import load_mission, run_mission, write_report

    try:
        mission = load_mission(args.mission)
    except ConfigError as e:
        print(f"inspect: invalid mission {args.mission}: {e}", file=sys.stderr)
        return 2
    with GroundStation(args.connect, args.system, args.source_system, args.signing_key, args.timeout) as gs:
        results = run_mission(gs, mission, stop_on_failure=args.stop_on_failure, progress=print)
    if args.report:
        write_report(results, args.report)
    if any(r.get("link") == "no answer" for r in results):
        return 3
    return 0 if results and all(r["measured"] for r in results) else 1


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
