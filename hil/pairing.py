"""Two campaigns of the same draws held to each other (``docs/campaign.md``, "Two stacks"):
the outcome-class confusion, and per-key paired differences with bootstrap intervals.

    python -m hil.pairing FULL_DIR CORE_DIR [--json]

Both directories are ``align-hil campaign --out`` results of the same spec and seed
(``campaign.json`` digests must match); rows are paired by run index, and only runs
``ok`` in both are compared.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .campaign import CLASSES, read_rows

# Per-run figures compared: the pivot's duration, the friction it used (the slip's precursor),
# the exit gap, the largest tilt, delta, the share of ALIGNED time confirmed, the time flown.
KEYS = ("pivot_s", "mu_max", "gap_at_free_flight_m", "max_tilt_deg", "delta", "aligned_truth_share", "sim_time_s")
BOOTSTRAP = 2000


def _digest(d: Path) -> str | None:
    try:
        return json.loads((d / "campaign.json").read_text())["digest"]
    except (OSError, ValueError, KeyError):
        return None


def paired(a_dir: Path, b_dir: Path, seed: int = 0) -> dict:
    """Compare campaign ``b_dir`` against ``a_dir`` (the reference). Raises ValueError when
    they are not the same draws."""
    if _digest(a_dir) != _digest(b_dir):
        raise ValueError(f"{a_dir} and {b_dir} are not the same campaign (spec or seed differ)")
    a, b = read_rows(a_dir / "results.jsonl"), read_rows(b_dir / "results.jsonl")
    both = sorted(i for i in set(a) & set(b) if a[i]["status"] == "ok" and b[i]["status"] == "ok")
    confusion = {ca: {cb: 0 for cb in CLASSES} for ca in CLASSES}
    for i in both:
        confusion[a[i]["class"]][b[i]["class"]] += 1
    differ = [
        {
            "index": i,
            "a": a[i]["class"],
            "b": b[i]["class"],
            "a_reason": a[i].get("abort_reason"),
            "b_reason": b[i].get("abort_reason"),
            "predicted_safe": bool(a[i].get("condition1_ok") and a[i].get("condition2_ok")),
        }
        for i in both
        if a[i]["class"] != b[i]["class"]
    ]
    rng = np.random.default_rng(seed)
    keys = {}
    for k in KEYS:
        pairs = [(a[i].get(k), b[i].get(k)) for i in both]
        d = np.array([y - x for x, y in pairs if x is not None and y is not None], dtype=float)
        if not len(d):
            keys[k] = None
            continue
        means = rng.choice(d, size=(BOOTSTRAP, len(d)), replace=True).mean(axis=1)
        lo, hi = np.percentile(means, [2.5, 97.5])
        keys[k] = {
            "n": int(len(d)),
            "mean_b_minus_a": float(d.mean()),
            "ci95": [float(lo), float(hi)],
            "median_abs": float(np.median(np.abs(d))),
        }
    agree = len(both) - len(differ)
    return {
        "a": str(a_dir),
        "b": str(b_dir),
        "runs": len(both),
        "agree": agree,
        "agree_rate": agree / len(both) if both else None,
        "confusion": confusion,
        "differ": differ,
        "keys": keys,
    }


def markdown(p: dict, a_name: str = "full", b_name: str = "core") -> str:
    """The comparison as docs/campaign.md shows it."""
    used = [c for c in CLASSES if any(p["confusion"][c].values()) or any(r[c] for r in p["confusion"].values())]
    out = [
        f"{p['agree']} of {p['runs']} runs in the same class ({100 * (p['agree_rate'] or 0):.1f} %).",
        "",
        f"| {a_name} \\ {b_name} | " + " | ".join(used) + " |",
        "|---|" + "---|" * len(used),
    ]
    for ca in used:
        out.append(f"| {ca} | " + " | ".join(str(p["confusion"][ca][cb]) for cb in used) + " |")
    out += [
        "",
        f"| key | runs | mean {b_name} − {a_name} | 95 % bootstrap | median \\|difference\\| |",
        "|---|---|---|---|---|",
    ]
    for k, v in p["keys"].items():
        if v is not None:
            lo, hi = v["ci95"]
            out.append(
                f"| `{k}` | {v['n']} | {v['mean_b_minus_a']:+.4f} | [{lo:+.4f}, {hi:+.4f}] | {v['median_abs']:.4f} |"
            )
    if p["differ"]:
        out += ["", f"| run | predicted safe | {a_name} | {b_name} |", "|---|---|---|---|"]
        for r in p["differ"]:
            ra = r["a"] + (f" ({r['a_reason']})" if r["a_reason"] else "")
            rb = r["b"] + (f" ({r['b_reason']})" if r["b_reason"] else "")
            out.append(f"| {r['index']} | {'yes' if r['predicted_safe'] else 'no'} | {ra} | {rb} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", type=Path, help="the reference campaign (e.g. --stack full)")
    ap.add_argument("b", type=Path, help="the campaign held to it (e.g. --stack core)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    try:
        p = paired(args.a, args.b)
    except ValueError as e:
        print(f"hil.pairing: {e}", file=sys.stderr)
        return 2
    print(json.dumps(p) if args.json else markdown(p), end="" if not args.json else "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
