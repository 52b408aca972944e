"""``align-agent allocate``: one wrench through the configured allocator (bench check)."""

from __future__ import annotations

import numpy as np

from .. import vehicle as vehicle_mod
from ..allocation import make_allocator
from ..load import load_config
from ._output import print_json
from ._parser import command


def add_parser(sub) -> None:
    p = command(
        sub,
        "allocate",
        run,
        help="allocate one body wrench to rotor thrusts and commands",
        description="Allocate a body wrench [fx fy fz tx ty tz] (N, N m, FRD, about the CoM). "
        "Use on the bench to check rotor numbering and spin directions.",
    )
    p.add_argument("--wrench", type=float, nargs=6, required=True, metavar=("FX", "FY", "FZ", "TX", "TY", "TZ"))
    p.add_argument(
        "--up",
        type=float,
        nargs=3,
        default=None,
        metavar=("X", "Y", "Z"),
        help="unit vector against gravity in B (default 0 0 -1: level)",
    )
    p.add_argument("--json", action="store_true")


def run(args) -> int:
    cfg = load_config(args.config)
    alloc = make_allocator(vehicle_mod.build(cfg))
    w = np.array(args.wrench, dtype=float)
    up = None if args.up is None else np.array(args.up) / np.linalg.norm(args.up)
    res = alloc.allocate(w, up)
    out = {
        "wrench": w,
        "thrust_n": res.thrust_n,
        "command": res.command,
        "achieved_wrench": res.achieved_wrench,
        "saturated": res.saturated,
    }
    if res.tilt_rad is not None:
        out["tilt_deg"] = np.degrees(res.tilt_rad)
        out["servo"] = res.servo
    if args.json:
        print_json(out)
        return 0
    print(f"requested wrench  {_vec(w)}")
    print(f"achieved wrench   {_vec(res.achieved_wrench)}{'   (SATURATED)' if res.saturated else ''}")
    print(" rotor  thrust [N]  command" + ("  tilt [deg]" if res.tilt_rad is not None else ""))
    for i, (t, u) in enumerate(zip(res.thrust_n, res.command)):
        tilt = f"  {np.degrees(res.tilt_rad[i]):9.2f}" if res.tilt_rad is not None else ""
        spin = cfg.vehicle.rotors[i].spin
        print(f" {i:5d}  {t:10.3f}  {u:7.4f}{tilt}   spin {spin:+d}")
    return 0


def _vec(v) -> str:
    return "[" + " ".join(f"{x:8.3f}" for x in v) + "]"
