"""Campaign throughput on both companion stacks, measured in one run of this script:
runs per hour of ``paper-hex-design`` on a LocalCluster, wall time per simulated
second, and where one run's time goes. Prints one JSON line.

    python benchmarks/bench_campaign.py [--runs 48] [--workers 2] [--batches 1,4]

``stacks``: one campaign per stack (``full``: each run two processes over MAVLink;
``core``: the daemon's objects in the worker's process, :mod:`hil.stack`), the same
draws, and the core one once per ``--batches`` entry (runs per Dask task).
``split``: one core run of the spec's first draw (on the harness's own plant, without
logs, as a campaign flies it), timed in process: the plant's steps, the daemon's
wake-ups, and the harness's own share (sensors, fake flight controller, links, ground
truth) - the full stack does the same work plus the transport, the MAVLink parsing, the
tlog and the two processes' turns, ``full_over_core`` times as much CPU.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

from hil.campaign import draw_params, load_spec, read_rows, run_campaign, write_scenario


def _campaign(spec, runs: int, workers: int, stack: str, batch: int) -> dict:
    out = Path(tempfile.mkdtemp(prefix=f"bench-campaign-{stack}-{batch}-"))
    with open("/dev/null", "w") as sink:
        s = run_campaign(spec, out, runs=runs, workers=workers, progress_stream=sink, stack=stack, batch=batch)
    rows = list(read_rows(out / "results.jsonl").values())
    ok = [r for r in rows if r["status"] == "ok"]
    sim = sum(r["sim_time_s"] for r in ok)
    return {
        "stack": stack,
        "batch": batch,
        "workers": workers,
        "runs": runs,
        "failed": runs - len(ok),
        "wall_s": s["wall_s"],
        "runs_per_hour": s["runs_per_hour"],
        "wall_per_sim_s": round(s["wall_s"] * workers / sim, 3) if sim else None,
        "run_s_median": round(statistics.median(r["run_wall_s"] for r in ok), 2) if ok else None,
        "sim_s_median": round(statistics.median(r["sim_time_s"] for r in ok), 2) if ok else None,
        "classes": {c: sum(r.get("class") == c for r in rows) for c in sorted({r.get("class") for r in rows})},
    }


class _Timer:
    """Wall time spent inside one method, summed (re-entry not expected)."""

    def __init__(self, cls, name: str):
        self.total = 0.0
        f = getattr(cls, name)

        def timed(*a, **k):
            t0 = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                self.total += time.perf_counter() - t0

        self.cls, self.name, self.f = cls, name, f
        setattr(cls, name, timed)

    def restore(self) -> None:
        setattr(self.cls, self.name, self.f)


def _cpu() -> float:
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _split(spec) -> dict:
    from align_agent.daemon.loop import Daemon
    from hil.physics.plant import Plant
    from hil.run import run

    work = Path(tempfile.mkdtemp(prefix="bench-campaign-split-"))
    scn = write_scenario(spec, 0, draw_params(spec, 0), work)
    timers = {"plant": _Timer(Plant, "step"), "daemon": _Timer(Daemon, "wake")}
    try:
        c0, t0 = _cpu(), time.perf_counter()
        o = run(str(scn), spec.seed * 100_000, work / "core", stack="core", keep_logs=False)  # as a campaign's
        core_cpu, core_wall = _cpu() - c0, time.perf_counter() - t0
    finally:
        for t in timers.values():
            t.restore()
    c0 = _cpu()
    run(str(scn), spec.seed * 100_000, work / "full", stack="full")
    full_cpu = _cpu() - c0
    loop = o["wall_time_s"]
    ticks = o["sim_time_s"] * 500.0
    part = {k: t.total for k, t in timers.items()}
    part["harness"] = loop - sum(part.values())
    return {
        "sim_s": o["sim_time_s"],
        "core_run_wall_s": round(core_wall, 2),
        "core_loop_wall_s": loop,
        "us_per_state": {k: round(v / ticks * 1e6, 1) for k, v in part.items()},
        "share": {k: round(v / loop, 3) for k, v in part.items()},
        "core_cpu_s": round(core_cpu, 2),
        "full_cpu_s": round(full_cpu, 2),
        "full_over_core": round(full_cpu / core_cpu, 2) if core_cpu else None,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=48)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--spec", default="paper-hex-design")
    ap.add_argument("--batches", default="1,4", help="runs per task for the core stack, comma-separated")
    ap.add_argument("--no-split", action="store_true", help="skip the one-run split")
    args = ap.parse_args(argv)
    spec = load_spec(args.spec)
    stacks = [_campaign(spec, args.runs, args.workers, "full", 1)]
    for b in (int(x) for x in args.batches.split(",")):
        stacks.append(_campaign(spec, args.runs, args.workers, "core", b))
    full = stacks[0]["runs_per_hour"]
    best = max(stacks[1:], key=lambda s: s["runs_per_hour"] or 0)
    out = {
        "benchmark": "campaign",
        "spec": args.spec,
        "stacks": stacks,
        "core_best_batch": best["batch"],
        "core_over_full": round(best["runs_per_hour"] / full, 2) if full and best["runs_per_hour"] else None,
        "split": None if args.no_split else _split(spec),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
