"""Setpoint rate that reaches the wire: MAVSDK offboard vs align-agent, on the same fake
flight controller (``align-hil serve --realtime``), side by side in one run.

For each requested rate (50, 250, 1000 Hz by default):

- **MAVSDK** (mavsdk-grpc, its bundled mavsdk_server): connect to the flight
  controller's ground-station link, ``offboard.set_actuator_control()`` once,
  ``offboard.start()``, then call ``set_actuator_control()`` at the rate for
  ``--seconds``, paced on the monotonic clock.
- **align-agent**: the daemon on the companion link with ODOMETRY at the rate
  (``control.state_rate_hz`` set to match); it answers every state sample.

The flight controller counts every SET_ACTUATOR_CONTROL_TARGET (group 0) it
receives; the wire rate is count / streaming window for MAVSDK, and
(count - 1) / (last - first) on the flight controller's clock for align-agent.  The
vehicle stays disarmed for MAVSDK (on the stand: its constant setpoint would
otherwise fly it) and is armed in offboard for align-agent (``--autostart``).
Prints one JSON object.

    python benchmarks/bench_vs_mavsdk.py [--seconds 10] [--rates 50 250 1000] [--json]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from bench_e2e import rate_scenario  # noqa: E402  (this directory is on sys.path)

MIN_STATE_HZ = 50.0  # control.state_rate_hz's lower bound


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _scenario(work: Path, rate_hz: float) -> Path:
    return rate_scenario(work, rate_hz, "vs-mavsdk")


class Serve:
    """``align-hil serve`` as a subprocess; :meth:`stop` returns its harness.json figures."""

    def __init__(self, scenario: Path, out: Path, *extra: str):
        self.out = out
        self.p = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hil.cli",
                "serve",
                "--scenario",
                str(scenario),
                "--realtime",
                "--out",
                str(out),
                *extra,
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        line = self.p.stdout.readline()
        if not line:
            raise RuntimeError(f"align-hil serve failed: {self.p.stderr.read()}")
        self.info = json.loads(line)

    def stop(self) -> dict:
        self.p.send_signal(signal.SIGINT)
        self.p.wait(timeout=30)
        return json.loads((self.out / "harness.json").read_text())


def _wire(fig: dict) -> dict:
    n, span = fig["setpoints_received"], fig["setpoint_span_s"]
    return {"setpoints": n, "span_s": span, "wire_hz": round((n - 1) / span, 1) if n > 1 and span > 0 else 0.0}


async def _mavsdk_stream(gcs_url: str, rate_hz: float, seconds: float) -> dict:
    import mavsdk_grpc
    from mavsdk_grpc.offboard import ActuatorControl, ActuatorControlGroup, OffboardError

    host, port = gcs_url.split(":")[1:]
    drone = mavsdk_grpc.System(port=_free_port())
    await drone.connect(system_address=f"udpout://{host}:{port}")
    async for state in drone.core.connection_state():
        if state.is_connected:
            break
    sp = ActuatorControl([ActuatorControlGroup([0.1] * 8)])
    await drone.offboard.set_actuator_control(sp)
    started = True
    try:
        await drone.offboard.start()
    except OffboardError:
        started = False
    calls = 0
    period = 1.0 / rate_hz
    t0 = time.monotonic()
    next_t = t0
    while time.monotonic() - t0 < seconds:
        await drone.offboard.set_actuator_control(sp)
        calls += 1
        next_t += period
        delay = next_t - time.monotonic()
        if delay > 0:
            await asyncio.sleep(delay)
    wall = time.monotonic() - t0
    drone._stop_mavsdk_server()
    return {"offboard_started": started, "calls": calls, "call_hz": round(calls / wall, 1), "stream_s": round(wall, 3)}


def run_mavsdk(work: Path, rate_hz: float, seconds: float) -> dict:
    s = Serve(_scenario(work, max(MIN_STATE_HZ, rate_hz)), work / f"mavsdk-{int(rate_hz)}")
    try:
        client = asyncio.run(asyncio.wait_for(_mavsdk_stream(s.info["gcs_url"], rate_hz, seconds), seconds + 60))
    finally:
        fig = s.stop()
    # Over the client's streaming window: with one setpoint in it, (n - 1) / span says nothing.
    wire = _wire(fig)
    wire["wire_hz"] = round(wire["setpoints"] / client["stream_s"], 2)
    return {**client, **wire}


def run_align_agent(work: Path, rate_hz: float, seconds: float) -> dict:
    if rate_hz < MIN_STATE_HZ:
        return {"state_hz": rate_hz, "wire_hz": None, "note": f"control.state_rate_hz must be >= {MIN_STATE_HZ:g}"}
    out = work / f"align-{int(rate_hz)}"
    s = Serve(_scenario(work, rate_hz), out, "--autostart")
    d = subprocess.Popen(
        [sys.executable, "-m", "align_agent.cli", "run", "--config", s.info["daemon_config"]],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(seconds + 1.5)  # start-up (the first setpoint starts the count), then the window
    finally:
        d.terminate()
        d.wait(timeout=20)
        fig = s.stop()
    return {"state_hz": rate_hz, **_wire(fig)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rates", type=float, nargs="*", default=[50.0, 250.0, 1000.0])
    ap.add_argument("--json", action="store_true", help="(default) print JSON")
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="bench-vs-mavsdk-"))
    rows = []
    for r in args.rates:
        m = run_mavsdk(work, r, args.seconds)
        a = run_align_agent(work, r, args.seconds)
        rows.append(
            {
                "requested_hz": r,
                "mavsdk": m,
                "align_agent": a,
                "mavsdk_fraction": round(m["wire_hz"] / r, 3),
                "align_agent_fraction": round(a["wire_hz"] / r, 3) if a["wire_hz"] is not None else None,
                "ratio_align_over_mavsdk": round(a["wire_hz"] / m["wire_hz"], 1)
                if m["wire_hz"] and a["wire_hz"]
                else None,
            }
        )
    print(json.dumps({"benchmark": "vs_mavsdk", "seconds": args.seconds, "runs": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
