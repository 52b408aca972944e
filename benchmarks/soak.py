"""Soak (not in CI): repeated push cycles in real time for ``--minutes`` (30 by default)
with the real daemon; every ``--every`` s a sample of the daemon's RSS and CPU, the
missed-cycle rate and latency over the interval, the largest loop pause (the
daemon's busiest wake-up, from its daemon.json histogram, written every 5 s) in
the interval, and the size of its log directory.

A cycle: enable, push (20 N), wait ALIGNED, hold 3 s, release, wait FREE_FLIGHT.
After a failsafe (the FC holding, the daemon IDLE for 2 s) it re-enters OFFBOARD,
as an operator would, and counts it.
Prints one JSON object: the samples, and RSS growth, missed rate and log growth
over the run.

    python benchmarks/soak.py [--minutes 30] [--every 30] [--scenario fault-push] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from bench_e2e import _proc_stats as _proc  # noqa: E402  (this directory is on sys.path)
from bench_platform import probe_result, start_probe  # noqa: E402

from hil.run import Mission  # noqa: E402
from hil.scenario import load_scenario, parse_mission  # noqa: E402
from hil.sim import DAEMON_STATES, Harness  # noqa: E402
from hil.truth import TruthLog  # noqa: E402


def _dir_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def _mission(cycles: int) -> list[dict]:
    steps = [{"at": 0.5, "do": "arm"}, {"at": 1.0, "do": "offboard"}, {"do": "hold", "duration": 1.0}]
    for _ in range(cycles):
        steps += [
            {"do": "enable"},
            {"do": "hold", "duration": 1.5},  # tare and handover
            {"do": "push"},
            {"do": "wait_state", "state": "ALIGNED", "timeout": 15.0},
            {"do": "hold", "duration": 3.0},
            {"do": "release"},
            {"do": "wait_state", "state": "FREE_FLIGHT", "timeout": 15.0},
        ]
    return steps


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--every", type=float, default=30.0, help="s between samples")
    ap.add_argument("--scenario", default="fault-push")
    ap.add_argument("--probe", action="store_true", help="a sleep-only loop at the state rate beside the run")
    ap.add_argument("--json", action="store_true", help="(default) print JSON")
    args = ap.parse_args(argv)
    seconds = args.minutes * 60.0
    work = Path(tempfile.mkdtemp(prefix="soak-"))
    scn = load_scenario(args.scenario)
    scn = dataclasses.replace(scn, duration=seconds + 10.0)
    h = Harness(scn, realtime=True, out_dir=work)
    h.truth = TruthLog(max_rows=1 << 17)  # the newest ~4 min only: a soak must not grow itself
    log_dir = work / "daemon"
    cfg = h.write_daemon_config(work / "daemon.yaml", log_dir=str(log_dir))
    d = subprocess.Popen(
        [sys.executable, "-m", "align_agent.cli", "run", "--config", str(cfg), "--log-dir", str(log_dir)],
        stdout=open(work / "daemon.stderr", "w"),
        stderr=subprocess.STDOUT,
    )
    mission = Mission(parse_mission(_mission(int(seconds / 4) + 10)), h)  # more cycles than fit (one takes about 7.7 s)
    h.measure_latency()
    samples = []
    mark = {"wall": time.monotonic(), "ticks": 0, "sp": 0, "cpu": 0.0, "aligned": 0, "busy": None, "busy_max": 0.0}
    mark["skipped"] = 0

    def interval_pause() -> float | None:
        """Largest loop busy time (ms) since the last sample: exact when it set a new
        maximum, else the upper edge of the highest histogram bin that grew."""
        try:
            busy = json.loads((log_dir / "daemon.json").read_text())["loop"]["busy"]
        except (OSError, KeyError, ValueError):
            return None
        prev, mark["busy"] = mark["busy"], busy
        if prev is None:
            mark["busy_max"] = busy["max_ms"]
            return busy["max_ms"]
        if busy["max_ms"] > mark["busy_max"]:
            mark["busy_max"] = busy["max_ms"]
            return busy["max_ms"]
        grew = [i for i, (a, b) in enumerate(zip(busy["counts"], prev["counts"])) if a > b]
        if not grew:
            return None
        i = grew[-1]
        edges = busy["edges_ms"]
        return edges[i] if i < len(edges) else busy["max_ms"]

    t_start = time.monotonic()
    # The floor beside it: what a loop doing nothing but wake at the state rate sees.
    prober = start_probe(scn.rates.state_hz, seconds) if args.probe else None

    def sample(hh) -> None:
        now = time.monotonic()
        cpu, rss = _proc(d.pid)
        lat = np.array(hh.probe.latency) * 1e3
        hh.probe.latency.clear()
        # States sent: a real-time harness that fell behind skips a state rather than
        # bursting (Harness.tick), and a state never sent cannot be missed by the daemon.
        skipped = hh.pacing.states_skipped_late - mark["skipped"]
        states = hh.ticks - mark["ticks"] - skipped
        answered = hh.fc.sp.count - mark["sp"]
        aligned = sum(1 for line in mission.log if line.endswith("reached ALIGNED"))
        samples.append(
            {
                "t_min": round((now - t_start) / 60.0, 2),
                "rss_mb": round(rss, 1),
                "cpu_pct": round(100.0 * (cpu - mark["cpu"]) / (now - mark["wall"]), 1),
                "states": states,
                "missed_pct": round(100.0 * max(0, states - answered) / max(states, 1), 3),
                "harness_skipped": skipped,
                "p50_ms": round(float(np.percentile(lat, 50)), 3) if len(lat) else None,
                "p99_ms": round(float(np.percentile(lat, 99)), 3) if len(lat) else None,
                "loop_pause_max_ms": interval_pause(),
                "log_mb": round(_dir_bytes(log_dir) / 2**20, 1),
                "pushes_aligned": aligned - mark["aligned"],
            }
        )
        mark.update(
            wall=now, ticks=hh.ticks, sp=hh.fc.sp.count, cpu=cpu, aligned=aligned, skipped=hh.pacing.states_skipped_late
        )

    next_sample = [time.monotonic() + args.every]

    recoveries = []
    idle_since = [None]

    def supervise(hh) -> None:
        """As an operator would: after a failsafe (FC holding, daemon IDLE) re-enter OFFBOARD."""
        if hh.daemon.state == DAEMON_STATES["IDLE"] and hh.fc.armed and not hh.fc.offboard:
            idle_since[0] = idle_since[0] if idle_since[0] is not None else hh.t
            if hh.t - idle_since[0] > 2.0:
                mission.gcs.command(hh, 1, 176, (1.0, 6.0))
                recoveries.append(round((time.monotonic() - t_start) / 60.0, 2))
                idle_since[0] = None
        else:
            idle_since[0] = None

    def on_tick(hh) -> None:
        supervise(hh)
        mission.tick(hh)
        if time.monotonic() >= next_sample[0]:
            next_sample[0] += args.every
            sample(hh)

    try:
        h.run(
            duration=seconds, stop=lambda: d.poll() is not None or time.monotonic() - t_start > seconds, on_tick=on_tick
        )
    finally:
        d.terminate()
        d.wait(timeout=30)
        h.close()
    status = json.loads((log_dir / "daemon.json").read_text()) if (log_dir / "daemon.json").exists() else {}
    # Growth after the first sample (start-up allocations excluded).
    rss = [s["rss_mb"] for s in samples]
    steady = samples[1:] if len(samples) > 2 else samples
    out = {
        "benchmark": "soak",
        "minutes": round((time.monotonic() - t_start) / 60.0, 2),
        "pushes_aligned": sum(s["pushes_aligned"] for s in samples),
        "mission_failures": len(mission.failures),
        "faults": [text for _, text in h.daemon.texts if "-> FAULT" in text or "-> ABORTING" in text][:20],
        "fc_failsafes": sum("failsafe" in e for e in h.fc.events),
        "offboard_reentered_at_min": recoveries[:20],
        "rss_first_mb": rss[0] if rss else None,
        "rss_last_mb": rss[-1] if rss else None,
        "rss_max_mb": max(rss) if rss else None,
        "rss_growth_mb_per_h": round(
            (steady[-1]["rss_mb"] - steady[0]["rss_mb"]) / max(1e-9, (steady[-1]["t_min"] - steady[0]["t_min"]) / 60.0),
            2,
        )
        if len(steady) > 1
        else None,
        "missed_pct_overall": round(
            100.0
            * sum(s["states"] * s["missed_pct"] / 100.0 for s in samples)
            / max(1, sum(s["states"] for s in samples)),
            4,
        ),
        "loop_pause_max_ms": max((s["loop_pause_max_ms"] or 0.0 for s in samples), default=None),
        "probe": probe_result(prober, timeout=seconds) if prober is not None else None,
        "log_mb_final": samples[-1]["log_mb"] if samples else None,
        "log_mb_per_h": round(samples[-1]["log_mb"] / (samples[-1]["t_min"] / 60.0), 1) if samples else None,
        "daemon_status": status,
        "samples": samples,
    }
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
