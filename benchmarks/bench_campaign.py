"""Campaign throughput: runs per hour of ``paper-hex-design`` with one worker
and with a LocalCluster of two, the scaling, and what one run costs (its
start-up, the lockstep loop of harness and daemon).  Prints one JSON line.

    python benchmarks/bench_campaign.py [--runs 6]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

from hil.campaign import load_spec, read_rows, run_campaign


def _one(spec, runs: int, workers: int) -> dict:
    out = Path(tempfile.mkdtemp(prefix=f"bench-campaign-{workers}-"))
    with open("/dev/null", "w") as sink:
        s = run_campaign(spec, out, runs=runs, workers=workers, progress_stream=sink)
    rows = list(read_rows(out / "results.jsonl").values())
    ok = [r for r in rows if r["status"] == "ok"]
    total = [r["run_wall_s"] for r in ok]
    loop = [r["wall_time_s"] for r in ok]
    return {
        "workers": workers,
        "runs": runs,
        "failed": runs - len(ok),
        "wall_s": s["wall_s"],
        "runs_per_hour": s["runs_per_hour"],
        "run_s_median": round(statistics.median(total), 2) if total else None,
        "loop_s_median": round(statistics.median(loop), 2) if loop else None,
        "startup_s_median": round(statistics.median(t - w for t, w in zip(total, loop)), 2) if total else None,
        "sim_s_median": round(statistics.median(r["sim_time_s"] for r in ok), 2) if ok else None,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=6)
    ap.add_argument("--spec", default="paper-hex-design")
    args = ap.parse_args(argv)
    spec = load_spec(args.spec)
    serial = _one(spec, args.runs, 1)
    local2 = _one(spec, args.runs, 2)
    scaling = local2["runs_per_hour"] / serial["runs_per_hour"] if serial["runs_per_hour"] else None
    print(
        json.dumps(
            {
                "benchmark": "campaign",
                "spec": args.spec,
                "serial": serial,
                "local_cluster_2": local2,
                "scaling_2_workers": round(scaling, 2) if scaling else None,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
