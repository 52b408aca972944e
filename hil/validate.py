"""Regenerate ``docs/validation.md``: the paper's experiments in SITL, several
seeds each, a paper-vs-SITL table and the paper's figures.

    python -m hil.validate [--seeds 3] [--out docs]

Nothing here is tuned to the paper: it runs the scenarios as they are and
writes down what came out.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
from pathlib import Path

from .run import run

PAPER = {
    "paper-group1": ("A [0, 6]", 0.1, "Condition 1 fails: slipped, became unstable"),
    "paper-group2": ("A [0, 6]", 0.6, "aligned, mu below mu_lim/eta"),
    "paper-group3": ("B [7, 11]", 0.6, "Condition 1 fails: slipped, became unstable"),
    "paper-group4": ("B [7, 11]", 1.2, "aligned, mu below mu_lim/eta"),
    "paper-fref5": ("A, f_ref 5 N", 0.6, "worst contact (highest delta, d_CC)"),
    "paper-fref10": ("A, f_ref 10 N", 0.6, "delta between 5 N and 20 N"),
    "paper-fref20": ("A, f_ref 20 N", 0.6, "best contact (lowest delta, d_CC)"),
}


def _fmt(x, spec="{:.3g}"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return spec.format(x)


def _mean(xs):
    xs = [x for x in xs if x is not None]
    return statistics.fmean(xs) if xs else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--out", default="docs")
    ap.add_argument("--scenarios", nargs="*", default=list(PAPER))
    args = ap.parse_args(argv)
    out = Path(args.out)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="align-validate-"))
    results: dict[str, list[dict]] = {}
    for name in args.scenarios:
        for seed in range(1, args.seeds + 1):
            o = run(name, seed, work / f"{name}-{seed}")
            o["_dir"] = str(work / f"{name}-{seed}")
            results.setdefault(name, []).append(o)
            print(
                json.dumps(
                    {
                        k: o[k]
                        for k in (
                            "scenario",
                            "seed",
                            "aligned",
                            "slipped",
                            "slip_detected",
                            "aborted",
                            "abort_reason",
                            "crashed",
                            "mu_max",
                            "delta",
                            "dcc_final_m",
                            "realtime_factor",
                        )
                    }
                ),
                flush=True,
            )
    _figures(results, figs)
    _write(results, out / "validation.md", args.seeds)
    (out / "validation.json").write_text(
        json.dumps(
            {k: [{kk: vv for kk, vv in o.items() if kk != "_dir"} for o in v] for k, v in results.items()}, indent=1
        )
    )
    return 0


def _figures(results: dict, figs: Path) -> None:
    from align_agent.report import paper_figures

    paper_figures({n: [Path(o["_dir"]) for o in runs] for n, runs in results.items()}, figs)


def _count(runs: list[dict], key: str) -> str:
    return f"{sum(1 for o in runs if o[key])}/{len(runs)}"


def _reading(results: dict) -> list[str]:
    """Sentences computed from the runs: where SITL agrees with the paper and where not."""
    out = []
    d = {
        n: _mean([o["delta"] for o in results[n]])
        for n in ("paper-fref5", "paper-fref10", "paper-fref20")
        if n in results
    }
    if len(d) == 3:
        order = "falls" if d["paper-fref5"] > d["paper-fref10"] > d["paper-fref20"] else "does not fall monotonically"
        out.append(
            f"- delta per f_ref (5, 10, 20 N): {_fmt(d['paper-fref5'])}, {_fmt(d['paper-fref10'])}, "
            f"{_fmt(d['paper-fref20'])}: it {order} (the paper: falls 5 -> 10 -> 20 N)."
        )
        out.append(
            f"- aligned per f_ref: 5 N {_count(results['paper-fref5'], 'aligned')}, 10 N "
            f"{_count(results['paper-fref10'], 'aligned')}, 20 N {_count(results['paper-fref20'], 'aligned')}."
        )
    for name in ("paper-group1", "paper-group3"):
        if name in results:
            runs = results[name]
            out.append(
                f"- {name} (Condition 1 broken on purpose): aligned {_count(runs, 'aligned')}, feet slipped "
                f"{_count(runs, 'slipped')}, crashed {_count(runs, 'crashed')}, daemon noticed the slip "
                f"{_count(runs, 'slip_detected')}. The paper saw slip and instability."
            )
    for name, beta in (("paper-group2", 6.0), ("paper-group4", 11.0)):
        if name in results:
            from align_agent.conditions import mu_lim

            bound = mu_lim(math.radians(beta)) / 0.4
            mus = [o["mu_max"] for o in results[name] if o["mu_max"] is not None]
            below = sum(1 for m in mus if m < bound)
            out.append(
                f"- {name}: mu_max below mu_lim/eta = {bound:.2f} in {below}/{len(mus)} runs "
                f"(largest {_fmt(max(mus) if mus else None)}); the paper: always below."
            )
    return out


def _write(results: dict, path: Path, seeds: int) -> None:
    lines = [
        "# Validation: the paper's experiments in SITL",
        "",
        "Generated by `python -m hil.validate` from fresh lockstep runs "
        f"({seeds} seeds per scenario; `align-hil run --scenario NAME --seed N` reproduces one).",
        "Physics is not tuned to the paper; where the simulation disagrees, the table says so.",
        "",
        "| scenario | paper: range, mu_S, outcome | SITL: aligned | slipped (truth) | slip detected | aborted (reason)"
        " | crashed | mu_max | delta | d_CC final mm | t aligned s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, runs in results.items():
        rng, mu, expect = PAPER.get(name, ("", "", ""))
        reasons = sorted({o["abort_reason"] for o in runs if o["abort_reason"]})
        dcc_mm = [o["dcc_final_m"] * 1000 if o["dcc_final_m"] is not None else None for o in runs]
        lines.append(
            f"| {name} | {rng}, {mu}: {expect} | {_count(runs, 'aligned')} | {_count(runs, 'slipped')}"
            f" | {_count(runs, 'slip_detected')} | {_count(runs, 'aborted')} ({', '.join(reasons) or '-'})"
            f" | {_count(runs, 'crashed')} | {_fmt(_mean([o['mu_max'] for o in runs]))}"
            f" | {_fmt(_mean([o['delta'] for o in runs]))} | {_fmt(_mean(dcc_mm))}"
            f" | {_fmt(_mean([o['time_to_aligned_s'] for o in runs]))} |"
        )
    lines += ["", "## Reading", "", *_reading(results)]
    lines += [
        "",
        "Condition 2 near its boundary (margins 1.05 to 1.6 at tilts 2 to 8.5°, the daemon's law against the "
        "paper's x/y hold, before and after the fix of a stalled pivot) is in "
        "[margin_sweep.md](margin_sweep.md) (`python -m hil.margin_sweep`).",
    ]
    lines += [
        "",
        "Means over the seeds that produced a value. `slipped`: a touching foot slid 5 mm or more "
        "(ground truth, cumulative); `mu_max`: the largest tangential/normal ratio of the total contact force "
        "while its normal part exceeds 1 N; `delta`: ground truth over CONTACT and ALIGNED.",
        "",
        "Per run:",
        "",
        "| scenario | seed | surface tilt deg | aligned | slipped | slip max mm | abort | crashed "
        "| mu_max | delta | impact m/s | rt factor |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, runs in results.items():
        for o in runs:
            lines.append(
                f"| {name} | {o['seed']} | {_fmt(o['surface_tilt_deg'])} | {_fmt(o['aligned'])} | {_fmt(o['slipped'])}"
                f" | {_fmt(1000 * o['slip_max_m'])} | {o['abort_reason'] or '-'} | {_fmt(o['crashed'])}"
                f" | {_fmt(o['mu_max'])} | {_fmt(o['delta'])} | {_fmt(o['impact_speed_m_s'])}"
                f" | {_fmt(o['realtime_factor'])} |"
            )
    lines += [
        "",
        "![mu_lim](figures/mu_lim.png)",
        "",
        "![mu groups 2 and 4](figures/mu_groups_2_4.png)",
        "",
        "![delta and d_CC per f_ref](figures/delta_dcc_fref.png)",
        "",
    ]
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
