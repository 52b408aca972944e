"""SITL lockstep speed: the harness (physics at 1 kHz, ODOMETRY at 500 Hz, feet
frames at 500 Hz, fake flight controller) as its own process, driven by a
trivial hover controller in this process over UDP loopback.  DESIGN §7
target: >= 5x real time.  Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

from hil.hover_client import HoverClient  # noqa: E402
from hil.scenario import load_scenario  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="paper-group2")
    ap.add_argument("--sim-seconds", type=float, default=20.0)
    ap.add_argument("--json", action="store_true", help="JSON only (the default output is JSON too)")
    args = ap.parse_args(argv)
    out = Path(tempfile.mkdtemp(prefix="bench-hil-"))
    proc = subprocess.Popen(
        [sys.executable, "-m", "hil.cli", "serve", "--scenario", args.scenario, "--out", str(out)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        info = json.loads(proc.stdout.readline())
        scn = load_scenario(args.scenario)
        client = HoverClient(info["daemon_url"], scn.config, feet_port=info["feet_pty"])
        gcs = mavutil.mavlink_connection(info["gcs_url"], source_system=255, source_component=190)
        gcs.mav.heartbeat_send(6, 8, 0, 0, 0)
        client.run_for(1.0)
        gcs.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        client.run_for(0.2)
        gcs.mav.command_long_send(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0)
        client.run_for(0.5)
        t0, s0, n0 = time.monotonic(), client.last_time_usec, client.states
        while (client.last_time_usec - s0) / 1e6 < args.sim_seconds:
            client.poll(0.01)
            if time.monotonic() - t0 > 10 * args.sim_seconds:
                break
        wall = time.monotonic() - t0
        sim = (client.last_time_usec - s0) / 1e6
        states = client.states - n0
        client.close()
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    harness = json.loads((out / "harness.json").read_text())
    print(
        json.dumps(
            {
                "benchmark": "hil_lockstep",
                "scenario": args.scenario,
                "sim_s": round(sim, 3),
                "wall_s": round(wall, 3),
                "realtime_factor": round(sim / wall, 2) if wall > 0 else None,
                "states": states,
                "state_hz": 500,
                "physics_hz": 1000,
                "us_per_state": round(wall / max(states, 1) * 1e6, 1),
                "lockstep_misses": harness["lockstep_misses"],
                "harness_wait_for_client_s": harness["lockstep_wait_s"],
                "harness_wall_s": harness["wall_time_s"],
                "crashed": harness["crashed"],
                "target_realtime_factor": 5.0,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
