"""What this machine allows any loop, before the daemon's own cost: the floor
under the real-time figures of ``bench_e2e.py``, ``soak.py`` and ``bench_cycle.py``.
Prints one JSON line.

``wake``: a loop that does nothing but sleep to the next slot of a fixed rate
(``select`` with a timeout, as the daemon waits) and records how late it woke.
``late_over_period_pct`` is the share of wake-ups more than one period late: a
loop answering a state per period would have found the next state already
queued, so it is the least share of states any loop here leaves unanswered at
that rate.  ``over_5ms`` counts wake-ups later than the 5 ms pause target.
With ``--c`` the same loop also runs as a small C program (``clock_nanosleep``,
compiled with the machine's ``cc``), once at normal priority and, as root, once
at SCHED_FIFO 80: what is left there is not Python's.

``work``: the same fixed piece of Python arithmetic, timed many times, at a few
lengths around the control cycle's (``bench_cycle.py`` median about 75 us).
Every run of it computes the same thing, so its spread is what the machine adds:
``hit_pct`` is the share of runs more than 40 us over the median, and
``p99_us`` what the cycle's p99 cannot go below at that length.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import select
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HIT_US = 40.0  # a run this much over the median was interrupted, not slow
WORK_STEPS = (250, 500, 1000, 1500)  # loop lengths: about 15, 30, 60 and 90 us here

_C_WAKE = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + t.tv_nsec * 1e-9; }
int main(int argc, char **argv) {
    double T = atof(argv[1]), P = atof(argv[2]), t0 = now(), nx = t0 + P, mx = 0.0;
    long n = 0, late = 0, o5 = 0;
    while (now() - t0 < T) {
        struct timespec ts = { (time_t)nx, (long)((nx - (time_t)nx) * 1e9) };
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        double l = now() - nx;
        n++; if (l > mx) mx = l; if (l > P) late++; if (l > 0.005) o5++;
        nx += P; double w = now(); if (w > nx) nx = w + P;  /* skip missed slots */
    }
    printf("{\"wakeups\": %ld, \"max_ms\": %.3f, \"late_over_period_pct\": %.4f, \"over_5ms\": %ld}\n",
           n, mx * 1e3, 100.0 * late / (n ? n : 1), o5);
    return 0;
}
"""


def wake_python(seconds: float, rate_hz: float) -> dict:
    """Lateness of a sleep-only loop at ``rate_hz`` (ms)."""
    period = 1.0 / rate_hz
    lates = []
    t0 = time.monotonic()
    nxt = t0 + period
    while True:
        now = time.monotonic()
        if now - t0 > seconds:
            break
        if nxt > now:
            select.select([], [], [], nxt - now)
        woke = time.monotonic()
        lates.append(woke - nxt)
        nxt += period
        if woke > nxt:  # slots that passed while away are skipped, as the harness does
            nxt = woke + period
    ms = np.array(lates) * 1e3
    return {
        "wakeups": len(ms),
        "p50_ms": round(float(np.percentile(ms, 50)), 3),
        "p99_ms": round(float(np.percentile(ms, 99)), 3),
        "p9999_ms": round(float(np.percentile(ms, 99.99)), 3),
        "max_ms": round(float(ms.max()), 3),
        "late_over_period_pct": round(100.0 * float((ms > period * 1e3).mean()), 4),
        "over_5ms": int((ms > 5.0).sum()),
    }


def wake_c(seconds: float, rate_hz: float, fifo: int | None) -> dict | str:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return "no C compiler"
    with tempfile.TemporaryDirectory() as d:
        src, exe = Path(d) / "wake.c", Path(d) / "wake"
        src.write_text(_C_WAKE)
        subprocess.run([cc, "-O2", "-o", str(exe), str(src)], check=True)
        prio = ["chrt", "-f", str(fifo)] if fifo else []
        r = subprocess.run([*prio, str(exe), str(seconds), str(1.0 / rate_hz)], capture_output=True, text=True)
        if r.returncode != 0:
            return r.stderr.strip() or f"exit {r.returncode}"
        return json.loads(r.stdout)


def _arith(n: int) -> float:
    s = 0.0
    for i in range(n):
        s += i * 0.5
    return s


def work(runs: int) -> list[dict]:
    """Spread of a fixed Python workload at a few lengths (us)."""
    out = []
    perf = time.perf_counter_ns
    gc.disable()
    try:
        for steps in WORK_STEPS:
            us = np.empty(runs)
            for k in range(runs):
                t0 = perf()
                _arith(steps)
                us[k] = perf() - t0
            us /= 1000.0
            p50 = float(np.percentile(us, 50))
            out.append(
                {
                    "p50_us": round(p50, 1),
                    "p99_us": round(float(np.percentile(us, 99)), 1),
                    "max_us": round(float(us.max()), 1),
                    "hit_pct": round(100.0 * float((us > p50 + HIT_US).mean()), 3),
                }
            )
    finally:
        gc.enable()
    return out


def start_probe(rate_hz: float, seconds: float, prefix: list[str] | None = None) -> subprocess.Popen:
    """The sleep-only loop as a process beside a benchmark run (``--probe`` of
    ``bench_e2e.py`` and ``soak.py``); ``prefix`` e.g. ``chrt -f 40``."""
    cmd = [sys.executable, __file__, "--only", "wake", "--rates", str(rate_hz), "--seconds", str(seconds)]
    return subprocess.Popen([*(prefix or []), *cmd], stdout=subprocess.PIPE, text=True)


def probe_result(proc: subprocess.Popen, timeout: float = 30.0) -> dict | None:
    """What :func:`start_probe`'s loop measured (None if it failed)."""
    try:
        out = proc.communicate(timeout=timeout)[0]
        return json.loads(out)["wake"][0]["python"]
    except (subprocess.TimeoutExpired, ValueError, KeyError, IndexError):
        proc.kill()
        return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=60.0, help="length of each wake-up run")
    ap.add_argument("--rates", type=float, nargs="*", default=[500.0, 1000.0])
    ap.add_argument("--runs", type=int, default=20000, help="timed runs per workload length")
    ap.add_argument("--c", action="store_true", help="also the C loop (normal priority; SCHED_FIFO 80 as root)")
    ap.add_argument("--only", choices=["wake", "work"], default=None)
    ap.add_argument("--json", action="store_true", help="JSON only (the default output is JSON too)")
    args = ap.parse_args(argv)
    out: dict = {"benchmark": "platform", "python": platform.python_version(), "cpus": os.cpu_count()}
    if args.only != "work":
        out["wake"] = []
        for rate in args.rates:
            row = {"rate_hz": rate, "seconds": args.seconds, "python": wake_python(args.seconds, rate)}
            if args.c:
                row["c"] = wake_c(args.seconds, rate, None)
                if os.geteuid() == 0 and shutil.which("chrt"):
                    row["c_fifo80"] = wake_c(args.seconds, rate, 80)
            out["wake"].append(row)
    if args.only != "wake":
        out["work"] = work(args.runs)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
