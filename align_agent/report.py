"""Flight reports: a summary of each push and PNG plots from a log directory.

Reads the daemon's ``*.tlog`` (its DEBUG_FLOAT_ARRAY "align" rows, layout
``daemon.tlog.ALIGN_LAYOUT``) and ``pushes.jsonl``; where a SITL run left them
beside it, also the harness's ``truth.npz`` and ``outcome.json``.  Plotting
uses matplotlib's Agg backend (no display needed).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("MAVLINK20", "1")

from .daemon.tlog import ALIGN_LAYOUT  # noqa: E402
from .html_page import write_page

LAYOUT = ALIGN_LAYOUT[:16]  # the series the plots use


def find_logs(log_dir: Path) -> dict:
    """The files a report uses, searched in ``log_dir`` and one level below/above."""
    log_dir = Path(log_dir)
    cands = [log_dir, log_dir / "daemon", log_dir.parent]
    found: dict = {}
    for d in cands:
        if not d.is_dir():
            continue
        for name, pattern in (
            ("tlog", "*.tlog"),
            ("pushes", "pushes.jsonl"),
            ("truth", "truth.npz"),
            ("outcome", "outcome.json"),
            ("measurements", "measurements.jsonl"),
        ):
            if name not in found:
                hits = sorted(d.glob(pattern))
                if hits:
                    found[name] = hits[-1]
    return found


def read_align_rows(tlog: Path, layout: tuple[str, ...] = LAYOUT) -> dict[str, np.ndarray]:
    """The DEBUG_FLOAT_ARRAY "align" series of a tlog: {"t": s, name: values}, for the names
    in ``layout`` (a prefix of ``ALIGN_LAYOUT``; the whole of it for the wrench and thrusts)."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(tlog), dialect="common")
    t, rows = [], []
    while True:
        m = conn.recv_match(type="DEBUG_FLOAT_ARRAY")
        if m is None:
            break
        if m.name.rstrip("\x00") != "align":
            continue
        t.append(m.time_usec * 1e-6)
        rows.append(m.data[: len(layout)])
    conn.close()
    out = {"t": np.array(t)}
    data = np.array(rows) if rows else np.zeros((0, len(layout)))
    for i, k in enumerate(layout):
        out[k] = data[:, i]
    return out


def read_pushes(path: Path | None) -> list[dict]:
    """``pushes.jsonl``'s records; a line torn by a killed daemon is skipped, not raised."""
    if path is None or not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


def _shade_states(ax, t, state) -> None:
    colors = {4: "#fff3c4", 5: "#ffd9b3", 6: "#c9f2c9", 7: "#d6e6ff", 8: "#ffc9c9"}
    if not len(t):
        return
    k0 = 0
    for k in range(1, len(t) + 1):
        if k == len(t) or state[k] != state[k0]:
            c = colors.get(int(state[k0]))
            if c:
                ax.axvspan(t[k0], t[min(k, len(t) - 1)], color=c, lw=0)
            k0 = k


def mu_lim_figure(path: Path, eta: float = 0.4, cases=(0.1, 0.6, 1.2)) -> Path:
    """The paper's Fig. mu: mu_lim(|beta|) with ranges A, B and eta * mu_S of the friction cases."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .conditions import mu_lim

    b = np.linspace(0, 30, 301)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(b, [mu_lim(math.radians(x)) for x in b], "k", label=r"$\mu_{lim}(|\beta|)$")
    ax.axvspan(0, 6, color="#c9f2c9", alpha=0.6, label="range A [0, 6] deg")
    ax.axvspan(7, 11, color="#ffd9b3", alpha=0.6, label="range B [7, 11] deg")
    for mu in cases:
        ax.axhline(eta * mu, ls="--", lw=1, label=rf"$\eta\mu_S$ = {eta:g} x {mu:g}")
    ax.set_xlabel(r"$|\beta|$ [deg]")
    ax.set_ylabel(r"$\mu$")
    ax.set_ylim(0, 1.4)
    ax.legend(fontsize=7)
    _save(fig, [ax], path, plt)
    return path


def make_report(log_dir: Path, out_dir: Path) -> dict:
    """Write plots and ``summary.json`` / ``summary.md`` to ``out_dir``; returns the summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = find_logs(Path(log_dir))
    if "tlog" not in files and "pushes" not in files:
        raise FileNotFoundError(f"no .tlog or pushes.jsonl in {log_dir}")
    pushes = read_pushes(files.get("pushes"))
    outcome = json.loads(files["outcome"].read_text()) if "outcome" in files else None
    plots = []
    if "tlog" in files:
        plots += _force_feet_figure(read_align_rows(files["tlog"]), out_dir, plt)
    plots.append(mu_lim_figure(out_dir / "mu_lim.png").name)
    if "truth" in files:
        plots += _mu_dcc_figure(np.load(files["truth"]), bool(pushes or outcome), out_dir, plt)
    points = read_pushes(files.get("measurements"))  # one JSON object a line, like pushes
    if points:
        plots.append(_points_figure(points, out_dir / "points.png", plt))
    summary = {
        "log_dir": str(log_dir),
        "pushes": pushes,
        "measurements": points,
        "outcome": outcome,
        "plots": plots,
        "files": {k: str(v) for k, v in files.items()},
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    lines = ["# Flight report", "", f"Logs: `{log_dir}`", ""]
    lines += _pushes_table(pushes) + _outcome_lines(outcome)
    if points:
        lines += ["", *points_table(points)]
    lines += ["", *[f"![{p}]({p})" for p in plots]]
    md = "\n".join(lines) + "\n"
    (out_dir / "summary.md").write_text(md)
    write_page(out_dir, md, f"Flight report: {Path(log_dir).name}")
    return summary


def _force_feet_figure(s: dict, out_dir: Path, plt) -> list[str]:
    """Force tracking, the feet and the state over time, from the tlog (no rows: no figure)."""
    t = s["t"]
    if not len(t):
        return []
    t = t - t[0]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    ax = axes[0]
    _shade_states(ax, t, s["state"])
    ax.plot(t, s["f_ref"], "k", label="f_ref")
    ax.plot(t, s["f_est"], label="f_est (observer)", alpha=0.8)
    ax.plot(t, s["f_feet"], label="sum of feet", alpha=0.8)
    ax.set_ylabel("force along a [N]")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("force tracking (shaded: approach, contact, aligned, releasing, aborting)")
    ax = axes[1]
    for j in (1, 2, 3):
        ax.plot(t, s[f"feet{j}"], label=f"foot {j}")
    ax.set_ylabel("foot force [N]")
    ax.legend(fontsize=8, loc="upper left")
    ax = axes[2]
    ax.step(t, s["n_contact"], where="post", label="feet touching")
    ax.step(t, s["state"], where="post", label="state number")
    ax.set_yticks(range(10))
    ax.set_ylabel("n_contact / state")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=8, loc="upper left")
    return [_save(fig, axes, out_dir / "force_feet_state.png", plt)]


def _mu_dcc_figure(z, with_limit: bool, out_dir: Path, plt) -> list[str]:
    """The friction ratio and d_CC from the harness's ground truth (``truth.npz``)."""
    from .conditions import mu_lim

    cols = [str(c) for c in z["columns"]]
    d = z["data"]
    n_W = z["surface_n_W"]
    if not len(d) or not np.all(np.isfinite(n_W)):
        return []
    ix = {c: i for i, c in enumerate(cols)}
    fc = d[:, [ix["fcx"], ix["fcy"], ix["fcz"]]]
    fn = fc @ n_W
    ft = np.linalg.norm(fc - np.outer(fn, n_W), axis=1)
    ok = fn > 1.0
    tt = d[:, ix["t"]]
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    axes[0].plot(tt[ok], ft[ok] / fn[ok], ".", ms=2, label=r"$\mu$ = |f_t| / |f_n| (F/T ground truth)")
    if with_limit:
        axes[0].axhline(mu_lim(math.radians(6.0)) / 0.4, color="r", ls="--", label=r"$\mu_{lim}(6°)/\eta$")
    axes[0].set_ylabel(r"$\mu$")
    axes[0].legend(fontsize=8)
    axes[1].plot(tt, d[:, ix["dcc"]] * 1000, label="d_CC (ground truth)")
    axes[1].set_ylabel("d_CC [mm]")
    axes[1].set_xlabel("sim time [s]")
    return [_save(fig, axes, out_dir / "mu_dcc.png", plt)]


def _save(fig, axes, path: Path, plt) -> str:
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def _pushes_table(pushes: list[dict]) -> list[str]:
    if not pushes:
        return []

    def f(x, fmt="{:.3g}"):
        return "-" if x is None else fmt.format(x)

    lines = [
        "| # | target N | to contact s | to aligned s | impact m/s | impact peak N | delta | slips | end |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for i, p in enumerate(pushes, 1):
        lines.append(
            f"| {i} | {f(p.get('target_force_n'))} | {f(p.get('time_to_contact_s'))} | "
            f"{f(p.get('time_to_aligned_s'))} | {f(p.get('impact_speed_m_s'))} | {f(p.get('impact_peak_n'))} | "
            f"{f(p.get('delta'))} | "
            f"{p.get('slips', 0)} | {p.get('end_reason')} |"
        )
    return lines


OUTCOME_KEYS = (
    "aligned_truth",
    "aligned",
    "pivot_s",
    "time_to_aligned_s",
    "slipped",
    "mu_max",
    "delta",
    "dcc_final_m",
    "impact_speed_m_s",
    "impact_peak_n",
    "impact_peak_sum_n",
    "max_penetration_m",
    "gap_at_free_flight_m",
    "feet_touching_at_free_flight",
    "crashed",
    "realtime_factor",
)
"""The SITL outcome's keys a flight report lists (``align-hil run``'s outcome.json)."""


def _outcome_lines(outcome: dict | None) -> list[str]:
    if not outcome:
        return []
    lines = ["", "SITL outcome: " + ", ".join(f"{k} = {outcome[k]}" for k in OUTCOME_KEYS if k in outcome)]
    phases = ("impact", "pivot", "aligned", "release")
    if outcome.get("slip_by_phase_m"):
        slip, mu = outcome["slip_by_phase_m"], outcome.get("mu_max_by_phase") or {}
        lines += [
            "",
            "| phase (ground truth) | slip mm | mu max |",
            "|---|---|---|",
            *[
                f"| {p} | {_text(None if slip.get(p) is None else 1000 * slip[p])} | {_text(mu.get(p))} |"
                for p in phases
            ],
        ]
    return lines


def points_table(points: list[dict]) -> list[str]:
    """Markdown rows, one per measurement record (``measurements.jsonl``)."""
    rows = [
        "| point | measured | reason | force N (mean ± std) | delta | d_CC mm | slip mm/s (max) | settle s"
        " | instrument |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in points:
        force = "-" if r.get("force_mean_n") is None else f"{r['force_mean_n']:.1f} ± {r.get('force_std_n') or 0:.2f}"
        dcc = None if r.get("dcc_m") is None else 1000 * r["dcc_m"]
        slip = None if r.get("slip_speed_max_m_s") is None else 1000 * r["slip_speed_max_m_s"]
        inst = json.dumps(r["instrument"]) if r.get("instrument") else "-"
        rows.append(
            f"| {r.get('index')} | {'yes' if r.get('measured') else 'no'} | {r.get('reason') or '-'} | {force}"
            f" | {_text(r.get('delta'))} | {_text(dcc)} | {_text(slip)} | {_text(r.get('settle_s'))} | {inst} |"
        )
    return rows


def _points_figure(points: list[dict], path: Path, plt) -> str:
    """The points on the surface (x, y in W), coloured by contact quality (delta), failed ones crossed."""
    fig, ax = plt.subplots(figsize=(5, 4.5))
    ok = [r for r in points if r.get("position_m") and r.get("measured")]
    bad = [r for r in points if r.get("position_m") and not r.get("measured")]
    if ok:
        sc = ax.scatter(
            [r["position_m"][1] for r in ok],
            [r["position_m"][0] for r in ok],
            c=[r.get("delta") if r.get("delta") is not None else np.nan for r in ok],
            cmap="viridis_r",
            s=120,
            edgecolors="k",
        )
        fig.colorbar(sc, ax=ax, label="delta (lower: more even feet)")
    for r in bad:
        ax.scatter(r["position_m"][1], r["position_m"][0], marker="x", s=120, c="red")
        ax.annotate(str(r.get("reason"))[:24], (r["position_m"][1], r["position_m"][0]), fontsize=7, color="red")
    for r in points:
        if r.get("position_m"):
            ax.annotate(f" {r.get('index')}", (r["position_m"][1], r["position_m"][0]), fontsize=9)
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_title("Measurement points (x: not measured)")
    ax.set_aspect("equal", adjustable="datalim")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def _truth(run_dir: Path):
    z = np.load(Path(run_dir) / "truth.npz")
    cols = [str(c) for c in z["columns"]]
    return z["data"], z["surface_n_W"], {c: i for i, c in enumerate(cols)}


def paper_figures(runs: dict[str, list[Path]], out_dir: Path) -> list[str]:
    """The paper's figures from SITL runs (``{scenario: [run dirs]}``): mu_lim(|beta|);
    measured mu over time against mu_lim/eta (groups 2 and 4); delta per f_ref;
    d_CC over time per f_ref.  Returns the PNG names written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = [mu_lim_figure(out_dir / "mu_lim.png").name]
    names += _mu_groups_figure(runs, out_dir, plt)
    names += _fref_figure(runs, out_dir, plt)
    md = "\n".join(
        [
            "# The paper's figures from SITL runs",
            "",
            "| scenario | runs |",
            "|---|---|",
            *[f"| {k} | {len(v)} |" for k, v in sorted(runs.items())],
            "",
            *[f"![{n}]({n})" for n in names],
        ]
    )
    (out_dir / "summary.md").write_text(md + "\n")
    write_page(out_dir, md, "The paper's figures from SITL runs")
    return names


def _mu_groups_figure(runs: dict[str, list[Path]], out_dir: Path, plt) -> list[str]:
    """Measured mu over time against mu_lim/eta, groups 2 and 4 (first run each)."""
    from .conditions import mu_lim

    groups = [(n, b) for n, b in (("paper-group2", 6.0), ("paper-group4", 11.0)) if runs.get(n)]
    if groups:
        fig, ax = plt.subplots(figsize=(8, 4))
        for name, beta in groups:
            d, n, ix = _truth(runs[name][0])
            fc = d[:, [ix["fcx"], ix["fcy"], ix["fcz"]]]
            fn = fc @ n
            ft = np.linalg.norm(fc - np.outer(fn, n), axis=1)
            ok = fn > 1.0
            line = ax.plot(d[ok, 0], ft[ok] / fn[ok], ".", ms=2, label=f"{name} (first run)")[0]
            ax.axhline(
                mu_lim(math.radians(beta)) / 0.4,
                color=line.get_color(),
                ls="--",
                label=rf"$\mu_{{lim}}({beta:g}°)/\eta$",
            )
        ax.set_xlabel("sim time [s]")
        ax.set_ylabel(r"$\mu$ = |f_t|/|f_n|")
        ax.legend(fontsize=8)
        return [_save(fig, [ax], out_dir / "mu_groups_2_4.png", plt)]
    return []


def _fref_figure(runs: dict[str, list[Path]], out_dir: Path, plt) -> list[str]:
    """delta per f_ref (mean over runs) and d_CC over time per f_ref (first run)."""
    frefs = [n for n in ("paper-fref5", "paper-fref10", "paper-fref20") if runs.get(n)]
    if frefs:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
        for k, name in enumerate(frefs):
            deltas = []
            for r in runs[name]:
                o = json.loads((Path(r) / "outcome.json").read_text())
                if o.get("delta") is not None:
                    deltas.append(o["delta"])
            a1.bar(k, np.mean(deltas) if deltas else 0.0, yerr=np.std(deltas) if deltas else 0.0, capsize=4)
            d, _, ix = _truth(runs[name][0])
            a2.plot(d[:, 0], d[:, ix["dcc"]] * 1000, label=name.replace("paper-fref", "f_ref ") + " N")
        a1.set_xticks(range(len(frefs)), [n.replace("paper-fref", "") + " N" for n in frefs])
        a1.set_ylabel(r"$\delta$ (mean over runs)")
        a2.set_xlabel("sim time [s]")
        a2.set_ylabel("d_CC [mm] (first run)")
        a2.legend(fontsize=8)
        return [_save(fig, (a1, a2), out_dir / "delta_dcc_fref.png", plt)]
    return []


def _text(x, fmt="{:.3g}") -> str:
    return "-" if x is None else fmt.format(x)


def find_runs(root: Path) -> dict[str, list[Path]]:
    """SITL run directories below ``root`` (each with outcome.json and truth.npz), by scenario."""
    runs: dict[str, list[Path]] = {}
    for o in sorted(Path(root).glob("*/outcome.json")):
        if (o.parent / "truth.npz").exists():
            runs.setdefault(json.loads(o.read_text())["scenario"], []).append(o.parent)
    return runs
