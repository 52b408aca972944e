"""Regenerate ``docs/validation.md``: the paper's experiments in SITL, several
seeds each, a paper-vs-SITL table and the paper's figures.

    python -m hil.validate [--seeds 3] [--out docs]
    python -m hil.validate --modes [--seeds 3]   # both output modes, UDP and pty: one section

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
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .cli import plant_argument
from .run import run

PAPER = {
    "paper-group1": ("A [0, 6]", 0.1, "Condition 1 fails: slipped, became unstable"),
    "paper-group2": ("A [0, 6]", 0.6, "aligned, mu below mu_lim/eta"),
    "paper-group3": ("B [7, 11]", 0.6, "Condition 1 fails: slipped, became unstable"),
    "paper-group4": ("B [7, 11]", 1.2, "aligned, mu below mu_lim/eta"),
    "paper-fref5": ("A, f_ref 5 N", 0.6, "worst contact (highest delta, d_CC)"),
    "paper-fref10": ("A, f_ref 10 N", 0.6, "delta between 5 N and 20 N"),
    "paper-fref20": ("A, f_ref 20 N", 0.6, "best contact (lowest delta, d_CC)"),
    "paper-group2-azimuth": ("A [0, 6], yaw drawn", 0.6, "(group 2, the feet's azimuth random)"),
    "wall": ("wall [0, 4]", 0.8, "(not in the paper) front-mounted EE"),
    "incline-45": ("[0, 4]", 0.8, "(not in the paper) EE 45 deg between forward and up"),
    "paper-unsafe-c2": ("2 deg", 0.2, "(not in the paper) Condition 2 short by 17 %"),
    "paper-unsafe-c2-strong": ("2 deg", 0.2, "(not in the paper) Condition 2 broken harder: it tips"),
    "wall-saturation": ("wall 4", 0.7, "(not in the paper) 20 N, envelope off: saturation abort"),
    "paper-tip-off": ("8.2 deg", 0.87, "(not in the paper) 5.5 N on one foot turns off its feet: tilt-away abort"),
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
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", default="docs")
    ap.add_argument("--scenarios", nargs="*", default=list(PAPER))
    ap.add_argument("--jobs", type=int, default=2, help="runs at once (each is two processes: harness, daemon)")
    plant_argument(ap)
    ap.add_argument(
        "--both", action="store_true", help="fly the grid on both plants and write plants.md, the side-by-side table"
    )
    ap.add_argument(
        "--modes",
        action="store_true",
        help="fly the paper scenarios against both fakes (px4-1.13 actuator_controls, px4-1.15 attitude_thrust) "
        "over UDP and a pty serial link, and (re)write that section of validation.md",
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.modes:
        return _modes(args, out)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="align-validate-"))
    engines = ("python", "mujoco") if args.both else (args.plant or "python",)
    cells = [
        (name, seed, work / f"{engine}-{name}-{seed}", None, "udp", engine)
        for engine in engines
        for name in args.scenarios
        for seed in range(1, args.seeds + 1)
    ]
    by_plant: dict[str, dict[str, list[dict]]] = {e: {} for e in engines}
    with ProcessPoolExecutor(max_workers=args.jobs) as ex:
        for cell, o in zip(cells, ex.map(_run_one, cells)):
            by_plant[cell[5]].setdefault(cell[0], []).append(o)
            print(json.dumps({"plant": cell[5], **{k: o.get(k) for k in SUMMARY_KEYS}}), flush=True)
    for engine, results in by_plant.items():
        stem = "validation" if engine == "python" else f"validation-{engine}"
        if engine == "python":
            _figures(results, figs)
        _write(results, out / f"{stem}.md", args.seeds, engine)
        (out / f"{stem}.json").write_text(
            json.dumps(
                {k: [{kk: vv for kk, vv in o.items() if kk != "_dir"} for o in v] for k, v in results.items()},
                indent=1,
            )
        )
    if args.both:
        (out / "plants.md").write_text(side_by_side(by_plant["python"], by_plant["mujoco"], args.seeds))
    return 0


SUMMARY_KEYS = (
    "scenario",
    "seed",
    "aligned",
    "aligned_truth",
    "pivot_s",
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


def outcome_class(o: dict) -> str:
    """One class per run from ground truth: crashed, slipped, aligned, or how it ended."""
    if o.get("crashed"):
        return "crashed"
    if o.get("slipped"):
        return "slipped"
    end = o.get("abort_reason") or "released"
    return ("aligned, " if o.get("aligned_truth") else "not aligned, ") + end


def _exit_ok(o: dict) -> bool:
    """Every FREE_FLIGHT after an exit with no foot touching and 80 % of the backoff."""
    return all(e["feet_touching"] == 0 and e["gap_m"] >= 0.8 * o["backoff_m"] for e in o.get("exits") or [])


def side_by_side(py: dict, mj: dict, seeds: int) -> str:
    """``plants.md``: the grid on both plants, and every run whose outcome class differs."""
    lines = [
        "# The grid on both plants",
        "",
        f"Generated by `python -m hil.validate --both` ({seeds} seeds per scenario, the same draws on both plants:"
        " surface tilt, rotor spread, disturbance and sensor noise come from the seed, the rigid body and the"
        " contacts from the plant). Classes from ground truth.",
        "",
        "| scenario | aligned (truth) python / mujoco | aborted python / mujoco | crashed python / mujoco"
        " | exits clear python / mujoco | pivot s (mean) python / mujoco | delta (mean) python / mujoco |",
        "|---|---|---|---|---|---|---|",
    ]

    def mean(xs):
        xs = [x for x in xs if x is not None]
        return statistics.fmean(xs) if xs else None

    for name in py:
        a, b = py[name], mj.get(name, [])
        cols = []
        for f in (
            lambda rs: f"{sum(bool(o['aligned_truth']) for o in rs)}/{len(rs)}",
            lambda rs: f"{sum(bool(o['aborted']) for o in rs)}/{len(rs)}",
            lambda rs: f"{sum(bool(o['crashed']) for o in rs)}/{len(rs)}",
            lambda rs: f"{sum(_exit_ok(o) for o in rs)}/{len(rs)}",
            lambda rs: _fmt(mean([o.get("pivot_s") for o in rs])),
            lambda rs: _fmt(mean([o.get("delta") for o in rs])),
        ):
            cols.append(f"{f(a)} / {f(b)}")
        lines.append(f"| {name} | " + " | ".join(cols) + " |")
    lines += ["", "Runs whose outcome class differs between the plants:", ""]
    diffs = 0
    for name in py:
        for oa, ob in zip(py[name], mj.get(name, [])):
            ca, cb = outcome_class(oa), outcome_class(ob)
            if ca != cb:
                diffs += 1
                lines.append(f"- {name} seed {oa['seed']}: python {ca}, mujoco {cb}")
    if not diffs:
        lines.append("- none")
    total = sum(len(v) for v in py.values())
    lines += ["", f"{diffs} of {total} runs differ in class."]
    return "\n".join(lines) + "\n"


def _run_one(cell) -> dict:
    name, seed, d, fc, transport, *engine = cell  # (the output-modes cells carry no engine)
    engine = engine[0] if engine else None
    o = run(name, seed, d, fc=fc, transport=transport, plant=engine)
    o["_dir"] = str(d)
    return o


MODES = (("px4-1.13", "udp"), ("px4-1.15", "udp"), ("px4-1.13", "pty"), ("px4-1.15", "pty"))
MODE_SCENARIOS = (
    "paper-group1",
    "paper-group2",
    "paper-group3",
    "paper-group4",
    "paper-fref5",
    "paper-fref10",
    "paper-fref20",
    "paper-group2-azimuth",
)
MODES_BEGIN, MODES_END = "<!-- output modes: python -m hil.validate --modes -->", "<!-- end of output modes -->"


def _modes(args, out: Path) -> int:
    """Both output modes, both transports: a table per (scenario, fc, link) into validation.md."""
    work = Path(tempfile.mkdtemp(prefix="align-validate-modes-"))
    names = [n for n in args.scenarios if n in MODE_SCENARIOS] or list(MODE_SCENARIOS)
    cells = [
        (name, seed, work / f"{name}-{seed}-{fc}-{tr}", fc, tr)
        for name in names
        for fc, tr in MODES
        for seed in range(1, args.seeds + 1)
    ]
    results: dict[tuple, list[dict]] = {}
    with ProcessPoolExecutor(max_workers=args.jobs) as ex:
        for (name, _, _, fc, tr), o in zip(cells, ex.map(_run_one, cells)):
            results.setdefault((name, fc, tr), []).append(o)
            print(
                json.dumps({k: o.get(k) for k in ("scenario", "seed", "fc", "transport", "aligned_truth", "pivot_s")})
            )
    keep = ("seed", "fc", "transport", "aligned_truth", "pivot_s", "crashed", "abort_reason", "slipped", "delta")
    keep += ("force_aligned_mean_n", "force_aligned_rms_err_n", "target_force_n", "gap_at_free_flight_m", "link")
    (out / "validation_modes.json").write_text(
        json.dumps({"|".join(k): [{kk: o.get(kk) for kk in keep} for o in v] for k, v in results.items()}, indent=1)
    )
    section = _modes_section(results, args.seeds)
    path = out / "validation.md"
    text = path.read_text() if path.exists() else ""
    if MODES_BEGIN in text:
        head, rest = text.split(MODES_BEGIN, 1)
        tail = rest.split(MODES_END, 1)[1] if MODES_END in rest else ""
        text = head + section + tail
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    path.write_text(text)
    return 0


def _impact_error(o: dict) -> float | None:
    """% by which the daemon's impact speed misses the true one (None: no touchdown)."""
    v, vd = o.get("impact_speed_m_s"), o.get("impact_speed_daemon_m_s")
    if not v or vd is None:
        return None
    return 100.0 * abs(vd - v) / v


def _modes_section(results: dict, seeds: int) -> str:
    lines = [
        MODES_BEGIN,
        "## Output modes and links",
        "",
        f"Generated by `python -m hil.validate --modes` ({seeds} seeds per row, lockstep). `px4-1.13`: the "
        "daemon streams SET_ACTUATOR_CONTROL_TARGET to a pass-through fake; `px4-1.15`: SET_ATTITUDE_TARGET "
        "(attitude + thrust_body) flown through the fake's emulation of PX4's attitude P, rate PID and "
        "allocator at PX4's default MC_* gains (hil/px4_control.py). `udp`: an Ethernet link, no budget; "
        "`pty`: a serial link with PX4's stream budget at 921600 baud and the generated MAV_1_RATE "
        "(73,728 B/s), the daemon asking for the ATTITUDE_QUATERNION + LOCAL_POSITION_NED pair. "
        "Force: the ground-truth contact force along the normal over the aligned phase against the target.",
        "",
        "| scenario | fc | link | state Hz | aligned (truth) | pivot s | force mean N (target) | force RMS err N"
        " | slipped | aborted (reason) | crashed | delta | gap at FREE_FLIGHT mm (min) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (name, fc, tr), runs in results.items():
        reasons = sorted({o["abort_reason"] for o in runs if o["abort_reason"]})
        hz = _mean([(o.get("link") or {}).get("state_hz") for o in runs])
        gaps = [o.get("gap_at_free_flight_m") for o in runs if o.get("gap_at_free_flight_m") is not None]
        target = runs[0].get("target_force_n")
        lines.append(
            f"| {name} | {fc} | {tr} | {_fmt(hz, '{:.0f}')} | {_count(runs, 'aligned_truth')}"
            f" | {_fmt(_mean([o.get('pivot_s') for o in runs]))}"
            f" | {_fmt(_mean([o.get('force_aligned_mean_n') for o in runs]))} ({_fmt(target)})"
            f" | {_fmt(_mean([o.get('force_aligned_rms_err_n') for o in runs]))} | {_count(runs, 'slipped')}"
            f" | {_count(runs, 'aborted')} ({', '.join(reasons) or '-'}) | {_count(runs, 'crashed')}"
            f" | {_fmt(_mean([o['delta'] for o in runs]))} | {_fmt(1000 * min(gaps) if gaps else None)} |"
        )
    lines += ["", *_modes_reading(results), MODES_END]
    return "\n".join(lines)


def _modes_reading(results: dict) -> list[str]:
    """The side-by-side figures, computed: pivot time and force error per mode over all rows."""
    out = []
    for tr in ("udp", "pty"):
        rows = {fc: [o for (_, f, t), runs in results.items() if f == fc and t == tr for o in runs] for fc, _ in MODES}
        a, b = rows["px4-1.13"], rows["px4-1.15"]
        if not a or not b:
            continue
        piv = [_mean([o.get("pivot_s") for o in r]) for r in (a, b)]
        err = [_mean([o.get("force_aligned_rms_err_n") for o in r]) for r in (a, b)]
        al = [sum(1 for o in r if o["aligned_truth"]) for r in (a, b)]
        out.append(
            f"- {tr}: pivot {_fmt(piv[0])} s (actuator_controls) against {_fmt(piv[1])} s (attitude_thrust); "
            f"force RMS error {_fmt(err[0])} N against {_fmt(err[1])} N; aligned (truth) {al[0]}/{len(a)} "
            f"against {al[1]}/{len(b)}; crashed {sum(o['crashed'] for o in a)} and {sum(o['crashed'] for o in b)}."
        )
    return out


def _figures(results: dict, figs: Path) -> None:
    from align_agent.report import paper_figures

    paper_figures({n: [Path(o["_dir"]) for o in runs] for n, runs in results.items()}, figs)


def _count(runs: list[dict], key: str) -> str:
    return f"{sum(1 for o in runs if o[key])}/{len(runs)}"


def _reading(results: dict) -> list[str]:
    """Sentences computed from the runs: where SITL agrees with the paper and where not."""
    return [
        *_fref_lines(results),
        *_condition1_lines(results),
        *_mu_lines(results),
        *_slip_lines(results),
        *_touchdown_lines(results),
    ]


def _fref_lines(results: dict) -> list[str]:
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
            f"- aligned (ground truth) per f_ref: 5 N {_count(results['paper-fref5'], 'aligned_truth')}, 10 N "
            f"{_count(results['paper-fref10'], 'aligned_truth')}, 20 N "
            f"{_count(results['paper-fref20'], 'aligned_truth')}."
        )
    return out


def _per_scenario(results: dict, names, line) -> list[str]:
    """``line(name, runs)`` for each of ``names`` that was flown."""
    return [line(name, results[name]) for name in names if name in results]


def _condition1_lines(results: dict) -> list[str]:
    return _per_scenario(
        results,
        ("paper-group1", "paper-group3"),
        lambda name, runs: (
            f"- {name} (Condition 1 broken on purpose): aligned (truth) {_count(runs, 'aligned_truth')}, "
            f"slipped 5 mm while pivoting or aligned {_count(runs, 'slipped')}, crashed "
            f"{_count(runs, 'crashed')}, daemon noticed the slip {_count(runs, 'slip_detected')}. "
            "The paper saw slip and instability."
        ),
    )


# The scenarios whose mu_max is read against mu_lim(beta)/eta, with their beta (deg).
MU_BETA_DEG = {"paper-group2": 6.0, "paper-group4": 11.0}


def _mu_line(name: str, runs: list[dict]) -> str:
    from align_agent.conditions import mu_lim

    bound = mu_lim(math.radians(MU_BETA_DEG[name])) / 0.4
    mus = [o["mu_max"] for o in runs if o["mu_max"] is not None]
    below = sum(1 for m in mus if m < bound)
    return (
        f"- {name}: mu_max below mu_lim/eta = {bound:.2f} in {below}/{len(mus)} runs "
        f"(largest {_fmt(max(mus) if mus else None)}); the paper: always below."
    )


def _mu_lines(results: dict) -> list[str]:
    return _per_scenario(results, MU_BETA_DEG, _mu_line)


def _slip_lines(results: dict) -> list[str]:
    out = []
    by_phase = {p: [] for p in ("impact", "pivot", "aligned", "release")}
    for runs in results.values():
        for o in runs:
            for p, v in (o.get("slip_by_phase_m") or {}).items():
                if v is not None:
                    by_phase[p].append(v)
    if any(by_phase.values()):
        worst = {p: (1000 * max(v) if v else None) for p, v in by_phase.items()}
        out.append(
            "- where the feet slide, over every run: the largest slip in mm by phase was "
            + ", ".join(f"{p} {_fmt(w)}" for p, w in worst.items())
            + ". The paper's quantities (slipped, mu_max) count pivot and aligned only."
        )
    return out


def _touchdown_lines(results: dict) -> list[str]:
    out = []
    runs = [o for rs in results.values() for o in rs if o.get("impact_peak_n") is not None]
    if runs:
        worst = max(runs, key=lambda o: o["impact_peak_n"])
        errs = [e for e in (_impact_error(o) for o in runs) if e is not None]
        within = sum(1 for e in errs if e <= 20.0)
        out.append(
            f"- touchdown, over {len(runs)} runs that touched: the largest one-foot force within 0.3 s of the "
            f"first touch was {_fmt(worst['impact_peak_n'])} N ({worst['scenario']}, seed {worst['seed']}; "
            f"median {_fmt(statistics.median(o['impact_peak_n'] for o in runs))} N); the daemon's impact speed "
            f"was within 20 % of the true one in {within}/{len(errs)} "
            f"(largest miss {_fmt(max(errs) if errs else None)} %)."
        )
    return out


def _phase(o: dict, key: str, phase: str, scale: float = 1.0):
    v = (o.get(key) or {}).get(phase)
    return None if v is None else scale * v


def _max(xs):
    xs = [x for x in xs if x is not None]
    return max(xs) if xs else None


PLANT_TEXT = {
    "python": "Plant (hil/README.md): Hunt–Crossley feet at 1e5 N/m per foot, restitution 0.2 at 0.15 m/s, a "
    "bristle Coulomb friction that holds inside the cone",
    "mujoco": "Plant: MuJoCo's rigid body and soft-constraint contacts (docs/mujoco.md): 1e5 N/m per foot with "
    "the damping of restitution 0.2, an elliptic friction cone with one coefficient (mu_S), the frame's hull as "
    "collision geoms",
}


def _write(results: dict, path: Path, seeds: int, engine: str = "python") -> None:
    cmd = "python -m hil.validate" + ("" if engine == "python" else f" --plant {engine}")
    lines = [
        "# Validation: the paper's experiments in SITL" + ("" if engine == "python" else f", {engine} plant"),
        "",
        f"Generated by `{cmd}` from fresh lockstep runs "
        f"({seeds} seeds per scenario; `align-hil run --scenario NAME --seed N --plant {engine}` reproduces one).",
        "Physics is not tuned to the paper; where the simulation disagrees, the table says so.",
        "",
        PLANT_TEXT[engine] + "; Gauss–Markov attitude (0.5 deg, 5 s) and "
        "position (1 mm, 2 s) estimate errors, rotor thrust (±3 %) and axis (1 deg) spread, slower spin-down, "
        "foot sensor gain error, hysteresis, drift and 3-5 ms USB latency; ceiling effect in the paper-* "
        "scenarios.",
        "",
        "| scenario | paper: range, mu_S, outcome | aligned (truth) | daemon said aligned | pivot s"
        " | slipped (pivot+aligned) | slip mm: pivot / aligned / release (max) | mu: pivot / aligned / release (max)"
        " | aborted (reason) | crashed | delta | d_CC final mm | gap at FREE_FLIGHT mm (min)"
        " | impact peak N, one foot (max) | daemon's impact speed error % (max) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [_scenario_row(name, runs) for name, runs in results.items()]
    lines += ["", "## Reading", "", *_reading(results)]
    lines += _notes()
    lines += [_run_row(name, o) for name, runs in results.items() for o in runs]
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


def _scenario_row(name: str, runs: list[dict]) -> str:
    """One scenario's line of the table: counts, means and maxima over its seeds."""
    rng, mu, expect = PAPER.get(name, ("", "", ""))
    reasons = sorted({o["abort_reason"] for o in runs if o["abort_reason"]})
    dcc_mm = [o["dcc_final_m"] * 1000 if o["dcc_final_m"] is not None else None for o in runs]
    slips = " / ".join(
        _fmt(_max([_phase(o, "slip_by_phase_m", p, 1000.0) for o in runs])) for p in ("pivot", "aligned", "release")
    )
    mus = " / ".join(
        _fmt(_max([_phase(o, "mu_max_by_phase", p) for o in runs])) for p in ("pivot", "aligned", "release")
    )
    gaps = [o.get("gap_at_free_flight_m") for o in runs]
    gap_min = _max([-g for g in gaps if g is not None])
    return (
        f"| {name} | {rng}, {mu}: {expect} | {_count(runs, 'aligned_truth')} | {_count(runs, 'aligned')}"
        f" | {_fmt(_mean([o.get('pivot_s') for o in runs]))} | {_count(runs, 'slipped')} | {slips} | {mus}"
        f" | {_count(runs, 'aborted')} ({', '.join(reasons) or '-'}) | {_count(runs, 'crashed')}"
        f" | {_fmt(_mean([o['delta'] for o in runs]))} | {_fmt(_mean(dcc_mm))}"
        f" | {_fmt(None if gap_min is None else -1000 * gap_min)}"
        f" | {_fmt(_max([o.get('impact_peak_n') for o in runs]))}"
        f" | {_fmt(_max([_impact_error(o) for o in runs]))} |"
    )


def _notes() -> list[str]:
    """What the table's columns mean, and the head of the per-run table."""
    return [
        "",
        "Condition 2 near its boundary (margins 1.05 to 1.6 at tilts 2 to 8.5°, the daemon's law against the "
        "paper's x/y hold, before and after the fix of a stalled pivot) is in "
        "[margin_sweep.md](margin_sweep.md) (`python -m hil.margin_sweep`), flown on the round-1 plant and "
        "again on this one and on MuJoCo with three lateral laws (under its constant opposing torque none aligns "
        "here). The Monte-Carlo campaign of [campaign.md](campaign.md) tests both conditions on this plant.",
        "",
        "Means over the seeds that produced a value, maxima where the column says so. Phases come from ground "
        "truth: `impact` (0.1 s after each touchdown), `pivot` (first touch to three feet loaded, 0.5 N), "
        "`aligned` (then until the release starts), `release` (until the daemon reports the push over). "
        "`aligned (truth)`: three feet loaded for 1 s without a break. `slipped`: a touching foot's contact "
        "point moved 5 mm or more along the surface while pivoting or aligned; `mu`: the largest "
        "tangential/normal ratio of the total contact force while its normal part exceeds 1 N; `delta`: "
        "ground truth over CONTACT and ALIGNED; `gap at FREE_FLIGHT`: the tip-circle centre's distance from "
        "the surface when the daemon reported FREE_FLIGHT after a release or abort.",
        "",
        "Per run:",
        "",
        "| scenario | seed | surface tilt deg | aligned (truth) | pivot s | slipped | slip mm pivot / aligned"
        " / release | abort | crashed | mu_max | delta | impact m/s (daemon) | impact peak N (daemon)"
        " | penetration mm | rt factor |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]


def _run_row(name: str, o: dict) -> str:
    """One run's line of the per-run table."""
    slips = " / ".join(_fmt(_phase(o, "slip_by_phase_m", p, 1000.0)) for p in ("pivot", "aligned", "release"))
    pen = o.get("max_penetration_m")
    return (
        f"| {name} | {o['seed']} | {_fmt(o['surface_tilt_deg'])} | {_fmt(o['aligned_truth'])}"
        f" | {_fmt(o.get('pivot_s'))} | {_fmt(o['slipped'])} | {slips} | {o['abort_reason'] or '-'}"
        f" | {_fmt(o['crashed'])} | {_fmt(o['mu_max'])} | {_fmt(o['delta'])} | {_fmt(o['impact_speed_m_s'])}"
        f" ({_fmt(o.get('impact_speed_daemon_m_s'))}) | {_fmt(o.get('impact_peak_n'))}"
        f" ({_fmt(o.get('impact_peak_daemon_n'))})"
        f" | {_fmt(None if pen is None else 1000 * pen)} | {_fmt(o['realtime_factor'])} |"
    )


if __name__ == "__main__":
    sys.exit(main())
