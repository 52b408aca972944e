"""The tilt limit against the paper's design ranges, on each plant.

``python -m hil.tilt_ranges [--plant python mujoco] [--runs 50] [--workers 2] [--out docs]``
flies three campaigns per plant with the daemon's interlocks on:

- ``design-range-a``: the paper's range A (ceiling tilt 0-6 deg, mu_S 0.6);
- ``design-range-b``: range B (7-11 deg, mu_S 1.2);
- ``design-range-beyond``: 14-20 deg at mu_S 0.6, past where the feet slide
  (Condition 1 at eta 1, 15.3 deg).

Inside the ranges no push may abort for tilt; beyond them every push must still
end clear (FREE_FLIGHT, no foot touching, at least ``BACKOFF_FRACTION`` of the
backoff).  It writes ``tilt_ranges.md`` and ``tilt_ranges.json``, judged from each
run's ground-truth row alone.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

from align_agent.daemon.reasons import AbortReason

SPECS = ("design-range-a", "design-range-b", "design-range-beyond")
INSIDE = ("design-range-a", "design-range-b")  # no tilt abort allowed here


def clear_exit(row: dict, backoff_m: float, fraction: float) -> bool:
    """The run ended in FREE_FLIGHT, no foot touching, the tip at least ``fraction`` of
    ``backoff_m`` (m) from the surface."""
    gap = row.get("gap_at_free_flight_m")
    return (
        row.get("final_state") == "FREE_FLIGHT"
        and not row.get("feet_touching_at_free_flight")
        and gap is not None
        and gap >= fraction * backoff_m
    )


# Both tilt aborts count: the limit once the normal is known, and tilt-away before it.
TILT_ABORTS = (AbortReason.TILT, AbortReason.TILT_AWAY)


def summarise(rows: list[dict], backoff_m: float, fraction: float) -> dict:
    """Counts over one campaign's rows: runs, failed runs, aligned (ground truth), aborts by
    reason, tilt aborts, crashes, FAULT endings, clear exits, the largest tilt (deg) and the
    smallest exit gap (m)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    reasons = Counter(r.get("abort_reason") for r in ok if r.get("aborted"))
    gaps = [r["gap_at_free_flight_m"] for r in ok if r.get("gap_at_free_flight_m") is not None]
    tilts = [r["max_tilt_deg"] for r in ok if r.get("max_tilt_deg") is not None]
    return {
        "runs": len(rows),
        "failed": len(rows) - len(ok),
        "aligned_truth": sum(bool(r.get("aligned_truth")) for r in ok),
        "aborted": sum(reasons.values()),
        "abort_reasons": dict(sorted(reasons.items(), key=lambda kv: (-kv[1], str(kv[0])))),
        "tilt_aborts": sum(reasons.get(r, 0) for r in TILT_ABORTS),
        "crashed": sum(bool(r.get("crashed")) for r in ok),
        "fault_endings": sum(r.get("final_state") == "FAULT" for r in ok),
        "clear_exits": sum(clear_exit(r, backoff_m, fraction) for r in ok),
        "max_tilt_deg": max(tilts) if tilts else None,
        "min_exit_gap_m": min(gaps) if gaps else None,
    }


def verdict(spec: str, s: dict) -> bool:
    """Inside a design range: no tilt abort; everywhere: no crash, no failed run, every exit clear."""
    safe = s["failed"] == 0 and s["crashed"] == 0 and s["clear_exits"] == s["runs"]
    return safe and (s["tilt_aborts"] == 0 if spec in INSIDE else True)


def _reasons(d: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in d.items()) or "-"


def markdown(results: dict, runs: int, commit: str) -> str:
    lines = [
        "# The tilt limit against the paper's design ranges",
        "",
        f"`python -m hil.tilt_ranges --runs {runs}` at commit {commit}: three campaigns per plant,",
        "the daemon's interlocks on (hil/campaigns/design-range-*.yaml). The runtime tilt abort",
        "is Condition 1 at η = 1 with the configured μ_S, less `limits.tilt_margin_deg`",
        "(13.3° at μ_S 0.6, `limits.max_tilt_deg` 15° at 1.2); the design interlock keeps η.",
        "Before three feet have touched, `tilt-away` aborts a turn off the pivot's wedge;",
        "the tilt aborts counted are both. Inside a design range no push may abort for tilt;",
        "beyond it every push must end clear.",
        "",
        "| plant | campaign | runs | aligned (truth) | aborted (reasons) | tilt aborts | crashed | FAULT | "
        "clear exits | max tilt | min exit gap | as required |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for plant, per in results.items():
        for spec, s in per.items():
            tilt = "-" if s["max_tilt_deg"] is None else f"{s['max_tilt_deg']:.1f}°"
            gap = "-" if s["min_exit_gap_m"] is None else f"{s['min_exit_gap_m']:.3f} m"
            lines.append(
                f"| {plant} | `{spec}` | {s['runs']} | {s['aligned_truth']} | {s['aborted']} "
                f"({_reasons(s['abort_reasons'])}) | {s['tilt_aborts']} | {s['crashed']} | {s['fault_endings']} | "
                f"{s['clear_exits']}/{s['runs']} | {tilt} | {gap} | {'yes' if verdict(spec, s) else 'NO'} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    import subprocess

    from align_agent.daemon.state_machine import BACKOFF_FRACTION

    from .campaign import load_spec, read_rows, run_campaign
    from .scenario import load_scenario

    ap = argparse.ArgumentParser(prog="python -m hil.tilt_ranges", description=__doc__.split("\n\n")[0])
    ap.add_argument("--plant", nargs="+", choices=("python", "mujoco"), default=["python", "mujoco"])
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--work", default="tilt-ranges", help="campaign directories (resumed if present)")
    ap.add_argument("--out", default="docs")
    args = ap.parse_args(argv)
    results: dict = {}
    for plant in args.plant:
        results[plant] = {}
        for name in SPECS:
            spec = load_spec(name)
            d = Path(args.work) / f"{plant}-{name}"
            resume = (d / "campaign.json").exists()
            run_campaign(spec, d, runs=args.runs, workers=args.workers, resume=resume, plant=plant)
            rows = [r for i, r in sorted(read_rows(d / "results.jsonl").items()) if i < args.runs]
            backoff = load_scenario(spec.base, 1).config.sequence.backoff
            results[plant][name] = summarise(rows, backoff, BACKOFF_FRACTION)
            print(plant, name, json.dumps(results[plant][name]), flush=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "tilt_ranges.json").write_text(json.dumps(results, indent=1))
    (out / "tilt_ranges.md").write_text(markdown(results, args.runs, commit or "?"))
    return 0 if all(verdict(s, v) for per in results.values() for s, v in per.items()) else 1


if __name__ == "__main__":
    sys.exit(main())
