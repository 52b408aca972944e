"""``align-agent design``: the paper's design guidelines (Conditions 1 and 2)."""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path

from .. import conditions as cond
from .. import vehicle
from ..allocation.envelope import config_envelope
from ..daemon.interlocks import com_lever
from ..load import load_config
from ..touchdown import touchdown_figures
from ._output import fmt, print_json
from ._parser import command


def add_parser(sub) -> None:
    p = command(
        sub,
        "design",
        run,
        help="design guidelines: mu_lim, minimum mu_S, force and d_r, conditions 1 and 2",
        description="Evaluate the paper's design conditions. Values come from --config "
        "(end_effector.d_r, contact.*, force.target) and are overridden by the flags.",
        config="config file or built-in name supplying defaults",
        config_required=False,
    )
    p.add_argument("--d-r", type=float, dest="d_r", help="foot-circle radius, m")
    p.add_argument("--beta-max-deg", type=float, help="largest |beta|, deg")
    p.add_argument("--mu-s", type=float, help="static friction coefficient")
    p.add_argument("--eta", type=float, help="safety factor of Condition 1, (0, 1]")
    p.add_argument("--tau-d-max", type=float, help="largest disturbance torque, N m")
    p.add_argument(
        "--lateral-force",
        type=float,
        dest="lateral_force",
        help="largest force across the EE axis at the CoM left unopposed in contact, N",
    )
    p.add_argument("--lever", type=float, help="the CoM's distance from the tip circle along the EE axis, m")
    p.add_argument("--force", type=float, help="push force |f_B|, N")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def evaluate(
    d_r=None, beta_max_deg=None, mu_s=None, eta=None, tau_d_max=None, force=None, lateral_force=None, lever=None
) -> dict:
    """All guideline figures computable from the given inputs (None where one is missing).

    Units: ``d_r`` and ``lever`` m, ``beta_max_deg`` deg, ``tau_d_max`` N m, ``force`` and
    ``lateral_force`` N.  Condition 2 is checked against ``tau_d_max`` plus
    ``lever * lateral_force`` (:func:`align_agent.conditions.disturbance_torque`; both
    default to 0, the paper's condition).
    """
    b = None if beta_max_deg is None else math.radians(beta_max_deg)
    tau_input = tau_d_max
    if tau_d_max is not None:
        tau_d_max = cond.disturbance_torque(tau_d_max, lever or 0.0, lateral_force or 0.0)

    def have(*xs):
        return all(x is not None for x in xs)

    out = {
        "mu_lim": cond.mu_lim(b) if have(b) else None,
        "min_mu_s": cond.min_mu_s(b, eta) if have(b, eta) else None,
        "min_force_n": cond.min_force(b, d_r, tau_d_max) if have(b, d_r, tau_d_max) else None,
        "min_d_r_m": cond.min_d_r(b, force, tau_d_max) if have(b, force, tau_d_max) else None,
        "condition1_ok": cond.condition1(b, mu_s, eta) if have(b, mu_s, eta) else None,
        "condition2_ok": cond.condition2(force, b, d_r, tau_d_max) if have(b, force, d_r, tau_d_max) else None,
        "max_beta_deg_friction": math.degrees(cond.max_beta_for_friction(mu_s, eta)) if have(mu_s, eta) else None,
        "max_beta_deg_force": None,
        "inputs": {
            "d_r_m": d_r,
            "beta_max_deg": beta_max_deg,
            "mu_s": mu_s,
            "eta": eta,
            "tau_d_max_nm": tau_input,
            "lateral_force_n": lateral_force,
            "lever_m": lever,
            "force_n": force,
        },
        "condition2_torque_nm": tau_d_max,
    }
    if have(force, d_r, tau_d_max):
        try:
            out["max_beta_deg_force"] = math.degrees(cond.max_beta_for_force(force, d_r, tau_d_max))
        except cond.DomainError:
            out["max_beta_deg_force"] = None  # no angle satisfies Condition 2
    return out


def hold_figure(cfg, min_force_n: float | None, entries: list | None = None) -> dict:
    """The empirical figure beside Condition 2 for ``cfg``: ``min_force_hold_n`` = the hold
    margin design campaigns of the same config and ``control.foot_balance`` measured
    (``hil.hold_margin``) times Condition 2's minimum force, with where it came from.
    Campaigns on several plants: the most demanding one's (a campaign that found no margin
    at all before any margin, else the largest), so the figure holds on every plant tried.
    ``entries``: the campaigns' entries (default: the packaged ``hold_margins.json``)."""
    out = {"min_force_hold_n": None, "hold_margin": None}
    if entries is None:
        try:
            entries = json.loads((resources.files("align_agent.config") / "builtin" / "hold_margins.json").read_text())
        except (OSError, ValueError):
            return out
    name = Path(cfg.source).stem
    matches = [e for e in entries if e.get("config") == name and e.get("foot_balance") == cfg.control.foot_balance]
    if not matches:
        return out
    e = max(matches, key=lambda e: math.inf if e.get("margin") is None else e["margin"])
    out["hold_margin"] = e
    if e.get("margin") is not None and min_force_n is not None:
        out["min_force_hold_n"] = e["margin"] * min_force_n
    return out


def run(args) -> int:
    vals = dict.fromkeys(("d_r", "beta_max_deg", "mu_s", "eta", "tau_d_max", "force", "lateral_force", "lever"))
    if args.config:
        cfg = load_config(args.config)
        vals.update(
            lateral_force=cfg.contact.lateral_force_max,
            lever=com_lever(cfg),
            d_r=cfg.end_effector.d_r,
            beta_max_deg=cfg.contact.beta_max_deg,
            mu_s=cfg.contact.mu_s,
            eta=cfg.contact.eta,
            tau_d_max=cfg.contact.tau_d_max,
            force=cfg.force.target,
        )
    for k in vals:
        if getattr(args, k) is not None:
            vals[k] = getattr(args, k)
    out = evaluate(**vals)
    if args.config:
        out.update(config_envelope(cfg))
        out.update(hold_figure(cfg, out["min_force_n"]))
        out.update(touchdown_figures(cfg, vehicle.build(cfg).mass))
    if args.json:
        print_json(out)
        return 0
    i = out["inputs"]
    print("Inputs: " + ", ".join(f"{k}={v}" for k, v in i.items() if v is not None))
    print(f"  mu_lim(|beta|max)                 {fmt(out['mu_lim'])}")
    print(f"  minimum mu_S (Condition 1)        {fmt(out['min_mu_s'])}")
    print(f"  Condition 2's disturbance         {fmt(out['condition2_torque_nm'], 'N m')}")
    print(f"  minimum force (Condition 2)       {fmt(out['min_force_n'], 'N')}")
    h = out.get("hold_margin")
    if h is not None:
        src = f"campaign {h['campaign']}, {h['runs']} runs on {h['plant']}, foot_balance {h['foot_balance']}"
        if h["margin"] is None:
            print(f"  minimum force to hold (empirical) none found ({src})")
        else:
            print(
                f"  minimum force to hold (empirical) {fmt(out['min_force_hold_n'], 'N')} "
                f"({h['margin']:.2f} x Condition 2's; {src})"
            )
    print(f"  minimum d_r (Condition 2)         {fmt(out['min_d_r_m'], 'm')}")
    print(f"  max |beta| for the friction       {fmt(out['max_beta_deg_friction'], 'deg')}")
    print(f"  max |beta| for the force          {fmt(out['max_beta_deg_force'], 'deg')}")
    print(f"  Condition 1 (friction) holds      {fmt(out['condition1_ok'])}")
    print(f"  Condition 2 (rotation) holds      {fmt(out['condition2_ok'])}")
    if "push_envelope_n" in out:
        print(
            f"  push envelope (margin {out['control_margin'] * 100:.0f} %)    {out['push_envelope_n']:.1f} N "
            f"(default push inside: {fmt(out['envelope_ok'])})"
        )
    if "touchdown_peak_n" in out:
        print(
            f"  touchdown peak at {out['approach_speed_m_s']} m/s   {out['touchdown_peak_n']:.1f} N "
            f"(feet.max_force_n {out['foot_max_force_n']} N: approach at most {out['max_approach_speed_m_s']:.3f} m/s)"
        )
    return 0
