"""``align-agent check``: validate a config and report the design conditions.

Exit 0 when the config is valid and both conditions hold, 1 when a condition,
the push envelope, the touchdown (``approach.speed`` against ``feet.max_force_n``,
``limits.max_force`` against one foot's range) or the face clearance (the tilt abort
against the tilt at which the EE face meets the surface) fails, 2 when the config is
invalid.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import conditions
from .. import vehicle as vehicle_mod
from ..allocation import make_allocator
from ..allocation.envelope import config_envelope
from ..daemon.interlocks import condition2_torque, tilt_limit
from ..geometry import GRAVITY_M_S2
from ..load import load_config
from ..touchdown import touchdown_figures
from ._output import fmt, print_json
from ._parser import command
from .design import evaluate

_FC_OUTPUT_TEXT = {
    "actuator_controls": "SET_ACTUATOR_CONTROL_TARGET per rotor, PX4 <= 1.13",
    "attitude_thrust": "SET_ATTITUDE_TARGET attitude + thrust_body, PX4 >= 1.14",
}


def add_parser(sub) -> None:
    p = command(sub, "check", run, help="validate a config and report the design conditions")
    p.add_argument(
        "--params",
        help="a flight controller's exported .params file to compare with "
        "firmware.params_file (as the daemon does over MAVLink at start-up)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")


def report(cfg) -> dict:
    c = cfg.contact
    guide = evaluate(
        d_r=cfg.end_effector.d_r,
        beta_max_deg=c.beta_max_deg,
        mu_s=c.mu_s,
        eta=c.eta,
        tau_d_max=condition2_torque(cfg),
        force=cfg.force.target,
    )
    model = vehicle_mod.build(cfg)
    alloc = make_allocator(model)
    hover = alloc.allocate(np.array([0.0, 0.0, -model.mass * GRAVITY_M_S2, 0.0, 0.0, 0.0]))
    envelope = config_envelope(cfg, model)
    touchdown = touchdown_figures(cfg, model.mass)
    tilt, tilt_source = tilt_limit(cfg)
    e = cfg.end_effector
    face = math.degrees(conditions.face_clearance(e.d_r, e.foot_radius, e.face_radius, e.foot_protrusion))
    face_ok = math.degrees(tilt) < face
    ok = bool(
        guide["condition1_ok"]
        and guide["condition2_ok"]
        and envelope["envelope_ok"]
        and touchdown["touchdown_ok"]
        and touchdown["foot_range_ok"]
        and face_ok
    )
    return {
        "ok": ok,
        "config": cfg.source,
        "condition1_ok": guide["condition1_ok"],
        "condition2_ok": guide["condition2_ok"],
        "mu_lim": guide["mu_lim"],
        "min_mu_s": guide["min_mu_s"],
        "mu_s": c.mu_s,
        "min_force_n": guide["min_force_n"],
        "tau_d_max_nm": c.tau_d_max,
        "lateral_force_max_n": c.lateral_force_max,
        "condition2_torque_nm": condition2_torque(cfg),
        "target_force_n": cfg.force.target,
        "max_force_n": cfg.limits.max_force,
        **envelope,
        **touchdown,
        "allow_unsafe": cfg.interlocks.allow_unsafe,
        "tilt_limit_deg": math.degrees(tilt),
        "tilt_limit_source": tilt_source,
        "face_clearance_deg": face,
        "face_ok": face_ok,
        "max_tilt_away_deg": cfg.limits.max_tilt_away_deg,
        "allocator": cfg.vehicle.allocator,
        "fc_output": cfg.links.fc_output,
        "hover_thrust_n": hover.thrust_n,
        "hover_command": hover.command,
        "rotors": [dataclasses.asdict(r) for r in cfg.vehicle.rotors],
    }


def _params(cfg, path: str) -> list[str]:
    from ..params import differences, read_params
    from .cli_errors import UsageError

    if not cfg.firmware.params_file:
        raise UsageError("--params needs firmware.params_file in the config (the expected values)")
    try:
        expected = read_params(cfg.firmware.params_file)
        actual = {k: p.value for k, p in read_params(path).items()}
    except (OSError, ValueError) as e:
        raise UsageError(f"cannot read parameters: {e}") from None
    return differences(expected, actual, cfg.firmware.tolerance)


def run(args) -> int:
    cfg = load_config(args.config)
    out = report(cfg)
    if args.params:
        diffs = _params(cfg, args.params)
        out["params_file"] = args.params
        out["params_differences"] = diffs
        out["ok"] = out["ok"] and not diffs
    if args.json:
        print_json(out)
    else:
        print(f"config {out['config']}: valid ({len(out['rotors'])} rotors, {out['allocator']} allocation)")
        print(f"  flight-controller output  {out['fc_output']} ({_FC_OUTPUT_TEXT[out['fc_output']]})")
        print(f"  hover thrust per rotor  {' '.join(f'{t:.2f}' for t in out['hover_thrust_n'])} N")
        print(
            f"  Condition 1 (friction): mu_lim = {fmt(out['mu_lim'])}, needs mu_S >= {fmt(out['min_mu_s'])}, "
            f"configured {out['mu_s']}: {fmt(out['condition1_ok'])}"
        )
        print(
            f"  Condition 2 (rotation): against {out['condition2_torque_nm']:.3f} N m "
            f"(tau_d_max {out['tau_d_max_nm']} N m + lateral {out['lateral_force_max_n']} N at the CoM), "
            f"needs force > {fmt(out['min_force_n'], 'N')}, "
            f"default push {out['target_force_n']} N: {fmt(out['condition2_ok'])}"
        )
        print(
            f"  push envelope (control margin {out['control_margin'] * 100:.0f} % of each rotor's range, level): "
            f"{out['push_envelope_n']:.1f} N, default push {out['target_force_n']} N: {fmt(out['envelope_ok'])}"
        )
        if not out["max_force_inside_envelope"]:
            print(
                f"  PUSH beyond {out['push_envelope_n']:.1f} N denied (limits.max_force {out['max_force_n']} N "
                "is the over-force abort)"
            )
        print(f"  tilt abort at {out['tilt_limit_deg']:.2f} deg, set by {out['tilt_limit_source']}")
        print(
            f"  EE face meets the surface at {out['face_clearance_deg']:.2f} deg about two feet "
            f"(end_effector.face_radius, foot_protrusion), above the tilt abort: {fmt(out['face_ok'])}; "
            f"before the normal is known, a turn {out['max_tilt_away_deg']:g} deg off the pivot's wedge aborts"
        )
        print(
            f"  touchdown: {out['approach_speed_m_s']} m/s on {out['contact_stiffness_n_m']:.3g} N/m peaks near "
            f"{out['touchdown_peak_n']:.1f} N; feet.max_force_n {out['foot_max_force_n']} N allows up to "
            f"{out['max_approach_speed_m_s']:.3f} m/s (margin {out['touchdown_margin']}): {fmt(out['touchdown_ok'])}"
        )
        if not out["foot_range_ok"]:
            print(
                f"  limits.max_force {out['max_force_n']} N exceeds feet.max_force_n {out['foot_max_force_n']} N "
                "(pivoting on one foot puts the whole push on it)"
            )
        if args.params:
            diffs = out["params_differences"]
            print(f"  FC parameters ({args.params}): " + ("match" if not diffs else "DIFFER: " + "; ".join(diffs)))
        if not out["ok"]:
            extra = " (interlocks.allow_unsafe is set)" if out["allow_unsafe"] else ""
            print(f"  a design condition, the push envelope, the touchdown or the face clearance fails{extra}")
    return 0 if out["ok"] else 1
