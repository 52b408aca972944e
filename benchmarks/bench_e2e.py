"""End-to-end latency with the real daemon: the harness in real time sends
ODOMETRY at 500 Hz and at 1 kHz over UDP loopback; latency is the wall time
from a state going out to the SET_ACTUATOR_CONTROL_TARGET that echoes its
``time_usec`` coming back.  DESIGN §7 targets: at 500 Hz p50 <= 0.5 ms,
p99 <= 2 ms, no missed cycle in 60 s; at 1 kHz sustained, <= 0.1 % missed.

"Unanswered": a state that no setpoint echoed, by cause (``unanswered``):
``harness-burst`` when the harness sent the next state less than half a
period later (it fell behind its real-time schedule and caught up, so both
reached the daemon in one wake-up and it controlled on the newer), and
``daemon`` otherwise.  ``missed_pct`` counts both; ``daemon_missed_pct`` the
daemon's alone.  Also the daemon's CPU, RSS, and from its ``daemon.json`` its
own answer-time and loop-pause histograms and garbage-collector pauses.
``--modes FC/TRANSPORT...`` runs each output mode (``px4-1.13`` actuator controls,
``px4-1.15`` attitude + thrust_body) over UDP or a pty serial link; over a pty the
fake keeps PX4's stream budget, so a run's ``link.state_hz`` is the rate the link
allows and the latency is measured on what was sent.  ``--probe`` runs
``bench_platform.py``'s sleep-only loop at the state rate beside each run: its
``late_over_period_pct`` is the share of states that any loop woken on this machine
under the same load would have found already followed by the next, the floor under
``daemon_missed_pct``.  Prints one JSON line.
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

import numpy as np
import yaml

sys.path.insert(0, os.path.dirname(__file__))

from bench_platform import probe_result, start_probe  # noqa: E402  (this directory)

from hil.scenario import builtin_dir, load_scenario, with_firmware  # noqa: E402
from hil.sim import Harness  # noqa: E402


def _proc_stats(pid: int) -> tuple[float, float]:
    """(CPU seconds, RSS MiB) of a process, from /proc."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    cpu = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    rss = 0.0
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss = int(line.split()[1]) / 1024
    return cpu, rss


def rate_scenario(work: Path, rate_hz: float, name: str) -> Path:
    """``paper-group2`` with ODOMETRY (and the daemon's control rate) at ``rate_hz``, no mission."""
    raw = yaml.safe_load((builtin_dir() / "paper-group2.yaml").read_text())
    raw["name"] = f"{name}-{int(rate_hz)}"
    raw["rates"] = {"physics_hz": max(1000.0, rate_hz), "state_hz": rate_hz, "feet_hz": 500.0}
    raw["config_overrides"] = dict(raw.get("config_overrides", {}), control={"state_rate_hz": rate_hz})
    raw["mission"] = []
    path = work / f"{raw['name']}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def run_rate(
    rate_hz: float,
    seconds: float,
    work: Path,
    fifo: int | None = None,
    fc: str = "px4-1.13",
    transport: str = "udp",
    probe: bool = False,
) -> dict:
    scn = with_firmware(load_scenario(str(rate_scenario(work, rate_hz, "e2e"))), fc)
    tag = f"{int(rate_hz)}-{fc}-{transport}"
    h = Harness(scn, transport=transport, realtime=True, autostart=True, out_dir=work / tag)
    logs = work / f"logs-{tag}"
    cfg = h.write_daemon_config(work / f"daemon-{tag}.yaml", log_dir=str(logs))
    # --fifo: the daemon at SCHED_FIFO, as systemd/align-agent.service runs it on the vehicle.
    prio = ["chrt", "-f", str(fifo)] if fifo else []
    d = subprocess.Popen(
        [*prio, sys.executable, "-m", "align_agent.cli", "run", "--config", str(cfg)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        h.run(duration=3.0)  # start-up, arm, offboard
        h.measure_latency()
        prober = None
        if probe:
            prober = start_probe(rate_hz, seconds, prio)
        cpu0, _ = _proc_stats(d.pid)
        t0 = time.monotonic()
        h.run(duration=h.t + seconds)
        t_end = time.monotonic()
        wall = t_end - t0
        cpu1, rss = _proc_stats(d.pid)
        link = h.figures()["link"]
        floor = None
        if prober is not None:
            floor = probe_result(prober)
    finally:
        d.terminate()
        d.wait(timeout=20)
        h.close()
    lat = np.array(h.probe.latency) * 1000.0
    causes = h.probe.unanswered_causes(t_end, h.state_hz)
    sent = causes["sent"]
    missed = causes["harness-burst"] + causes["daemon"]
    try:
        loop = json.loads((logs / "daemon.json").read_text())["loop"]
    except (OSError, KeyError, ValueError):
        loop = None

    def pct(q):
        return round(float(np.percentile(lat, q)), 3) if len(lat) else None

    return {
        "rate_hz": rate_hz,
        "fc": fc,
        "transport": transport,
        "link": link,
        "daemon_sched_fifo": fifo,
        "seconds": round(wall, 2),
        "states": int(sent),
        "p50_ms": pct(50),
        "p99_ms": pct(99),
        "p9999_ms": pct(99.99),
        "max_ms": round(float(lat.max()), 3) if len(lat) else None,
        "missed": int(missed),
        "missed_pct": round(100.0 * missed / max(sent, 1), 4),
        "daemon_missed_pct": round(100.0 * causes["daemon"] / max(sent, 1), 4),
        "unanswered": {k: causes[k] for k in ("harness-burst", "daemon")},
        "harness_skipped_late": h.pacing.states_skipped_late,  # not sent at all (the harness behind schedule)
        "probe": floor,  # the sleep-only loop beside the run (--probe)
        "daemon_cpu_pct": round(100.0 * (cpu1 - cpu0) / wall, 1),
        "daemon_rss_mb": round(rss, 1),
        "daemon_loop": None
        if loop is None
        else {
            "answer_p99_ms": loop["answer"]["p99_ms"],
            "answer_max_ms": loop["answer"]["max_ms"],
            "busy_max_ms": loop["busy"]["max_ms"],
            "pauses_over_5ms": loop["pauses_over_warn"],
            "slowest": loop["slowest"][:3],
            "gc": loop["gc"],
        },
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--minutes", type=float, default=None, help="run length per rate (overrides --seconds)")
    ap.add_argument("--fifo", type=int, default=None, help="run the daemon at SCHED_FIFO with this priority (root)")
    ap.add_argument("--rates", type=float, nargs="*", default=[500.0, 1000.0])
    ap.add_argument(
        "--modes",
        nargs="*",
        default=["px4-1.13/udp"],
        help="FC/TRANSPORT pairs: px4-1.13|px4-1.15 / udp|pty (default px4-1.13/udp)",
    )
    ap.add_argument("--probe", action="store_true", help="a sleep-only loop at the state rate beside each run")
    ap.add_argument("--json", action="store_true", help="JSON only (the default output is JSON too)")
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="bench-e2e-"))
    if args.minutes is not None:
        args.seconds = 60.0 * args.minutes
    out = {
        "benchmark": "e2e",
        "targets": {"500": "p50<=0.5ms p99<=2ms 0 missed", "1000": "<=0.1% missed"},
        "runs": [
            run_rate(r, args.seconds, work, args.fifo, *m.split("/", 1), probe=args.probe)
            for m in args.modes
            for r in args.rates
        ],
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
