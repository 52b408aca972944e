"""Control-cycle compute time: observer + contact indicators + hybrid law +
allocation + packing SET_ACTUATOR_CONTROL_TARGET (DESIGN §7 target: p99 <= 200 us,
median <= 100 us).  Prints one JSON line.

Inputs are realistic: a hover-to-push sequence with noisy state and foot
forces, the selection switching on part-way, and 10 % of cycles saturated
(bursts of 100 cycles, as a gust or a far setpoint would give; the first
cycle of each burst solves from cold).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import sys
import time

os.environ.setdefault("MAVLINK20", "1")

import numpy as np  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from align_agent.control import MotionReference, VehicleState  # noqa: E402
from align_agent.control.core import Command, ControlCore  # noqa: E402
from align_agent.geometry import euler_to_rot  # noqa: E402
from align_agent.load import load_config  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cycles", type=int, default=20000)
    ap.add_argument("--config", default="paper-hex")
    ap.add_argument("--json", action="store_true", help="JSON only (the default output is JSON too)")
    args = ap.parse_args(argv)

    cfg = load_config(args.config)
    core = ControlCore(cfg)
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=191)
    rng = np.random.default_rng(0)
    n = args.cycles
    dt = 1.0 / cfg.control.state_rate_hz
    # Pre-generate inputs so the timing covers the cycle only.
    R0 = euler_to_rot(0.03, -0.04, 0.2)
    states = []
    for k in range(n):
        R = R0 @ euler_to_rot(*rng.normal(0, 0.002, 3))
        states.append(VehicleState(k * dt, rng.normal(0, 0.01, 3), rng.normal(0, 0.02, 3), R, rng.normal(0, 0.02, 3)))
    feet = np.abs(rng.normal(0, 0.05, (n, 3)))
    feet[n // 2 :] += np.array([6.0, 7.0, 5.0])  # contact in the second half
    ref = MotionReference.hold(states[0])
    cmds = [Command(ref), Command(ref, 1.0, 0.0, 10.0, 0.15), Command(ref, 1.0, 1.0, 20.0)]
    saturate = (np.arange(n) % 1000) >= 900

    samples = np.empty(n)
    sat_count = 0
    controls = [0.0] * 16
    gc.disable()
    perf = time.perf_counter_ns
    for k in range(n):
        s = states[k]
        cmd = cmds[0] if k < n // 4 else (cmds[1] if k < n // 2 else cmds[2])
        if saturate[k]:
            cmd = Command(ref, cmd.s_lin, cmd.s_ang, 39.0, None)  # with a far setpoint below
            cmd.ref = MotionReference(p_W=ref.p_W + np.array([3.0, 0.0, 0.0]), R_W_B=ref.R_W_B)
        t0 = perf()
        core.sense(s, feet[k])
        res = core.act(s, cmd)
        controls[: res.command.shape[0]] = res.command.tolist()
        mav.set_actuator_control_target_encode(int(s.t * 1e6), 0, 1, 1, controls).pack(mav)
        samples[k] = perf() - t0
        sat_count += res.saturated
    gc.enable()
    us = samples / 1000.0
    out = {
        "benchmark": "cycle",
        "cycles": n,
        "p50_us": round(float(np.percentile(us, 50)), 1),
        "p90_us": round(float(np.percentile(us, 90)), 1),
        "p99_us": round(float(np.percentile(us, 99)), 1),
        "max_us": round(float(us.max()), 1),
        "mean_us": round(float(us.mean()), 1),
        "saturated_cycles": int(sat_count),
        "p99_us_saturated": round(float(np.percentile(us[saturate], 99)), 1) if saturate.any() else None,
        "p99_us_unsaturated": round(float(np.percentile(us[~saturate], 99)), 1),
        "target_p50_us": 100,
        "target_p99_us": 200,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
