"""``align-agent px4-params``: the flight controller's parameter file for the vehicle."""

from __future__ import annotations

import sys

from ..load import load_config
from ..px4 import VERSIONS, px4_params, write_params
from ._parser import command
from .cli_errors import UsageError


def add_parser(sub) -> None:
    p = command(
        sub,
        "px4-params",
        run,
        help="write a QGroundControl .params file for the vehicle (PX4 1.13 to 1.16)",
        description="PX4 >= 1.14: the control allocator's rotor geometry (CA_*) from the config, "
        "THR_MDL_FAC, the offboard-loss failsafe and the companion link. PX4 1.13: the per-motor "
        "offboard set (SYS_CTRL_ALLOC 0, with firmware_params/mixers/align-hex.main.mix).",
    )
    p.add_argument("--px4", default="1.15", choices=VERSIONS, help="PX4 version (default 1.15)")
    p.add_argument("--out", default=None, help="file to write (default: standard output)")


def run(args) -> int:
    cfg = load_config(args.config)
    try:
        rows = px4_params(cfg, args.px4)
    except ValueError as e:
        raise UsageError(str(e)) from None
    name = f"{len(cfg.vehicle.rotors)}-rotor fixed-tilt vehicle ({args.config})"
    text = write_params(rows, args.out, args.px4, name)
    if args.out is None:
        sys.stdout.write(text)
    return 0
