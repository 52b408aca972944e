"""Condition-2 margin sweep: ``python -m hil.margin_sweep [--out DIR] [--seeds N] [--jobs K]``.

A ceiling tilted ``TILTS_DEG`` with friction high enough for Condition 1
(``MU_S``), a disturbance torque of ``TAU_D_NM`` that always opposes alignment
(the worst case Condition 2 is written for), and a push force chosen for a
Condition-2 margin ``m = f sqrt(1 - 3 sin^2 beta) d_r / (2 |tau_d|)`` from
``MARGINS``, with beta the surface tilt.  Each cell is flown with both lateral
modes of ``control.contact_lateral`` (``follow``: the lateral reference
follows the vehicle while pivoting; ``hold``: the paper's law, the CoM's x_E/y_E
held; ``tip``: the tip-circle centre held where the pivot began)
and judged by ground truth (``aligned_truth``, ``pivot_s``, crash, exits).
Prints a Markdown table and writes ``margin_sweep.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml

from align_agent import conditions as cond

from .cli import plant_argument, stack_argument
from .run import run

TILTS_DEG = (2.0, 5.0, 8.5)
MARGINS = (1.05, 1.15, 1.3, 1.45, 1.6)
TAU_D_NM = 0.4
MU_S = 1.0
D_R_M = 0.0525  # paper-hex end_effector.d_r
LATERAL = ("follow", "hold", "tip")


def force_for(margin: float, tilt_deg: float) -> float:
    """Push force (N) with Condition-2 margin ``margin`` at |beta| = ``tilt_deg``."""
    return margin * cond.min_force(math.radians(tilt_deg), D_R_M, TAU_D_NM)


def scenario(tilt_deg: float, margin: float, lateral: str) -> dict:
    f = round(force_for(margin, tilt_deg), 2)
    return {
        "name": f"margin-{margin:g}-tilt-{tilt_deg:g}-{lateral}",
        "description": "Condition-2 margin sweep cell (hil.margin_sweep)",
        "config": "paper-hex",
        "config_overrides": {
            "contact": {"mu_s": MU_S, "beta_max_deg": tilt_deg, "tau_d_max": TAU_D_NM},
            "force": {"target": f},
            "control": {"contact_lateral": lateral},
            "interlocks": {"allow_unsafe": False},
        },
        "duration": 40.0,
        "surface": {"gap": 0.25, "tilt_deg": tilt_deg, "mu_s": MU_S, "mu_k": 0.8 * MU_S},
        "disturbance": {"torque_amplitude": TAU_D_NM, "bandwidth_hz": 0.5, "oppose_fraction": 1.0},
        "plant": {"mass_scale": 1.03, "inertia_scale": 1.10, "com_error": [0.004, -0.003, 0.006], "thrust_scale": 0.97},
        "noise": {"delay": 0.002, "attitude_bias_deg": 0.5},
        "mission": [
            {"at": 0.5, "do": "arm"},
            {"at": 1.0, "do": "offboard"},
            {"at": 3.0, "do": "enable"},
            {"at": 5.0, "do": "push", "force": f},
            {"do": "wait_state", "state": "ALIGNED", "timeout": 12.0},
            {"do": "hold", "duration": 2.0},
            {"do": "release"},
            {"do": "wait_state", "state": "FREE_FLIGHT", "timeout": 15.0},
        ],
    }


def _one(args) -> dict:
    tilt, margin, lateral, seed, out, engine, stack = args
    path = Path(out) / f"{margin:g}-{tilt:g}-{lateral}-{seed}.yaml"
    path.write_text(yaml.safe_dump(scenario(tilt, margin, lateral), sort_keys=False))
    o = run(str(path), seed, Path(out) / path.stem, plant=engine, stack=stack)
    keys = (
        "aligned",
        "aligned_truth",
        "pivot_s",
        "aborted",
        "abort_reason",
        "crashed",
        "gap_at_free_flight_m",
        "delta_aligned",
        "aligned_truth_share",
        "stack",
    )
    return {
        "tilt_deg": tilt,
        "margin": margin,
        "lateral": lateral,
        "seed": seed,
        "plant": o.get("plant"),
        **{k: o.get(k) for k in keys},
    }


def sweep(out: Path, seeds: int = 1, jobs: int = 2, plant: str | None = None, stack: str | None = None) -> list[dict]:
    """Every cell once per seed, on the ``plant`` engine (None: python) and ``stack`` (None: full)."""
    cells = [
        (t, m, lat, s, str(out), plant, stack)
        for t in TILTS_DEG
        for m in MARGINS
        for lat in LATERAL
        for s in range(1, seeds + 1)
    ]
    with ProcessPoolExecutor(max_workers=jobs) as ex:
        return list(ex.map(_one, cells))


def table(rows: list[dict]) -> str:
    lats = [lat for lat in LATERAL if any(r["lateral"] == lat for r in rows)]
    head = " | ".join(f"{lat}: aligned (truth) | {lat}: pivot s | {lat}: end" for lat in lats)
    lines = [f"| margin | tilt deg | force N | {head} |", "|---|---|---|" + "---|---|---|" * len(lats)]

    def cell(r):
        aligned, piv, end = _outcome(r)
        return f"{'yes' if aligned else 'no'} | {piv} | {end}"

    by = {(r["margin"], r["tilt_deg"], r["lateral"], r["seed"]): r for r in rows}
    for m in MARGINS:
        for t in TILTS_DEG:
            for s in sorted({r["seed"] for r in rows}):
                cells = [by.get((m, t, lat, s)) for lat in lats]
                if all(cells):
                    lines.append(f"| {m:g} | {t:g} | {force_for(m, t):.1f} | " + " | ".join(map(cell, cells)) + " |")
    lines.append("")
    for lat in lats:
        sel = [r for r in rows if r["lateral"] == lat]
        n, crashes = sum(bool(r["aligned_truth"]) for r in sel), sum(bool(r["crashed"]) for r in sel)
        piv = sorted(r["pivot_s"] for r in sel if r["aligned_truth"] and r["pivot_s"] is not None)
        dl = sorted(r["delta_aligned"] for r in sel if r["aligned_truth"] and r.get("delta_aligned") is not None)
        extra = f"; median pivot {piv[len(piv) // 2]:.2f} s" if piv else ""
        extra += f", median hold delta {dl[len(dl) // 2]:.3f}" if dl else ""
        lines.append(f"- `{lat}`: aligned (ground truth) in {n} of {len(sel)} cells, {crashes} crashes{extra}")
    return "\n".join(lines)


def _outcome(r: dict) -> tuple[bool, str, str]:
    """One cell's ground-truth verdict: aligned, pivot time, how it ended."""
    end = "crash" if r["crashed"] else (r["abort_reason"] or "released")
    piv = "-" if r["pivot_s"] is None else f"{r['pivot_s']:.2f}"
    return bool(r["aligned_truth"]), piv, end


def _brief(r: dict | None) -> str:
    if r is None:
        return "-"
    aligned, piv, end = _outcome(r)
    piv = piv if piv == "-" else f"{piv} s"
    return f"{'**aligned**' if aligned else 'not aligned'}, pivot {piv}, {end}"


def comparison(before: list[dict], after: list[dict]) -> str:
    """Markdown: each cell before and after, per lateral mode, and the counts."""
    key = lambda r: (r["margin"], r["tilt_deg"], r["lateral"], r["seed"])  # noqa: E731
    b, a = {key(r): r for r in before}, {key(r): r for r in after}
    lines = [
        "| margin | tilt deg | force N | follow, before | follow, after | hold, before | hold, after |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in MARGINS:
        for t in TILTS_DEG:
            for s in sorted({r["seed"] for r in after}):
                cells = [_brief(x.get((m, t, lat, s))) for lat in LATERAL for x in (b, a)]
                lines.append(f"| {m:g} | {t:g} | {force_for(m, t):.1f} | " + " | ".join(cells) + " |")
    lines.append("")
    for lat in LATERAL:
        for name, rows in (("before", before), ("after", after)):
            sel = [r for r in rows if r["lateral"] == lat]
            n = sum(bool(r["aligned_truth"]) for r in sel)
            crashes = sum(bool(r["crashed"]) for r in sel)
            lines.append(f"- `{lat}`, {name}: aligned (ground truth) in {n} of {len(sel)} cells, {crashes} crashes")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hil.margin_sweep", description=__doc__.splitlines()[0])
    p.add_argument("--out", help="directory for the runs (default: a temporary one)")
    p.add_argument("--seeds", type=int, default=1)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--before", help="a margin_sweep.json of an earlier daemon: print a before/after comparison")
    plant_argument(p)
    stack_argument(p)
    a = p.parse_args(argv)
    out = Path(a.out) if a.out else Path(tempfile.mkdtemp(prefix="margin-sweep-"))
    out.mkdir(parents=True, exist_ok=True)
    rows = sweep(out, a.seeds, a.jobs, a.plant, a.stack)
    (out / "margin_sweep.json").write_text(json.dumps(rows, indent=1))
    print(table(rows))
    if a.before:
        print()
        print(comparison(json.loads(Path(a.before).read_text()), rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
