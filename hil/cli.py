"""``align-hil``: the software-in-the-loop harness as a command."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import tempfile
from pathlib import Path

from align_agent.cli import run_command

from .fc import FIRMWARES
from .physics.engines import ENGINES
from .scenario import builtin_names, load_scenario, with_firmware, with_plant
from .stack import STACKS


def _serve(args) -> int:
    from .sim import Harness

    scn = with_plant(with_firmware(load_scenario(args.scenario, args.seed), args.fc), args.plant)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix=f"align-hil-{scn.name}-"))
    out.mkdir(parents=True, exist_ok=True)
    h = Harness(scn, transport=args.transport, realtime=args.realtime, out_dir=out, autostart=args.autostart)
    stop = {"now": False}

    def _stop(*_):
        stop["now"] = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    # Fault switches for tests and demonstrations: SIGUSR1 cuts (and restores) the
    # companion link both ways, SIGUSR2 unplugs (and replugs) the foot sensors.
    signal.signal(signal.SIGUSR1, lambda *_: h.toggle_companion_link())
    signal.signal(signal.SIGUSR2, lambda *_: h.toggle_feet())
    cfg_path = h.write_daemon_config(out / "daemon.yaml", log_dir=str(out / "daemon-logs"))
    ep = h.endpoints()
    ep.daemon_config = str(cfg_path)
    info = {
        **ep.as_dict(),
        "out_dir": str(out),
        "scenario": scn.name,
        "seed": scn.seed,
        "transport": args.transport,
        "realtime": bool(args.realtime),
    }
    print(json.dumps(info), flush=True)
    try:
        h.run(duration=args.duration, stop=lambda: stop["now"])
    finally:
        h.save_truth(out / "truth.npz")
        figures = h.figures()
        (out / "harness.json").write_text(json.dumps(figures, indent=1, default=str))
        h.close()
    return 0


def _run(args) -> int:
    from .faults import KINDS, FaultSpecError, parse_fault
    from .run import progress_to_terminal, run

    if args.fault == ["list"]:
        for name, k in KINDS.items():
            print(f"{name:16s} ARG: {k.arg or '-'}\n{'':16s} reason: {k.reason}; {k.expected}")
        return 0
    if not args.scenario:
        print("align-hil run: --scenario is required", file=sys.stderr)
        return 2
    try:
        faults = [parse_fault(f) for f in args.fault]
    except FaultSpecError as e:
        print(f"align-hil run: --fault: {e}", file=sys.stderr)
        return 2
    if faults and args.stack == "core":
        print("align-hil run: --fault needs --stack full (faults act on the daemon process)", file=sys.stderr)
        return 2
    scn_name = args.scenario
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="align-hil-run-"))
    outcome = run(
        scn_name,
        args.seed,
        out,
        realtime=args.realtime,
        progress=progress_to_terminal(),
        faults=faults,
        fc=args.fc,
        transport=args.transport,
        plant=args.plant,
        stack=args.stack,
    )
    if args.json:
        skip = ("state_changes", "mission_log", "fc_events", "daemon_texts_after_fault", "daemon_acks_after_fault")
        print(json.dumps({k: v for k, v in outcome.items() if k not in skip}))
    else:
        print(json.dumps(outcome, indent=1))
    return 0


_CAMPAIGN_OPTIONS = ("runs", "seed", "workers", "scheduler", "resume", "plant", "stack", "batch")
"""The ``campaign`` flags that go to :func:`hil.campaign.run_campaign` under their own names."""


def _campaign(args) -> int:
    from .campaign import SchedulerUnreachableError, load_spec, run_campaign

    spec = load_spec(args.spec)
    out = Path(args.out) if args.out else Path(f"campaign-{spec.name}")
    try:
        summary = run_campaign(spec, out, **{k: getattr(args, k) for k in _CAMPAIGN_OPTIONS})
    except SchedulerUnreachableError as e:
        print(f"align-hil campaign: {e}", file=sys.stderr)
        return 2
    print(json.dumps({**summary, "out": str(out)}, default=str))
    return 0


def _list(args) -> int:
    for name in builtin_names():
        scn = load_scenario(name)
        print(f"{name:14s} {scn.description}")
    return 0


def plant_argument(s) -> None:
    """--plant, shared by run, serve, campaign and the validation and sweep modules."""
    _scenario_choice(
        s,
        "--plant",
        ENGINES,
        "physics engine: python (the harness's own) or mujoco (align-agent[mujoco]); default: the scenario's "
        "plant.engine",
    )


def stack_argument(s) -> None:
    """--stack, shared by run and campaign."""
    _scenario_choice(
        s,
        "--stack",
        STACKS,
        "full: the daemon as a process over MAVLink; core: its objects stepped in the harness's process "
        "(faster, no faults); default: the scenario's companion.stack",
    )


def _scenario_choice(s, flag: str, choices, help: str) -> None:
    """A flag overriding a scenario key (default None: the scenario's)."""
    s.add_argument(flag, choices=choices, default=None, help=help)


def _link_arguments(s) -> None:
    """--transport, --fc and --plant, shared by run and serve."""
    plant_argument(s)
    s.add_argument("--transport", choices=("udp", "pty"), default="udp", help="companion link transport")
    s.add_argument(
        "--fc",
        choices=FIRMWARES,
        default=None,
        help="fake flight controller: px4-1.13 (actuator controls) or px4-1.15 (attitude + thrust_body); "
        "default: the scenario's fc.firmware",
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="align-hil", description="Software-in-the-loop harness for align-agent.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    s = sub.add_parser("serve", help="run the harness as a standing vehicle; prints its endpoints as JSON")
    s.add_argument("--scenario", required=True, help="built-in scenario name or scenario file")
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--realtime", action="store_true", help="pace by the wall clock (default: lockstep)")
    _link_arguments(s)
    s.add_argument("--out", help="directory for the daemon config and the ground-truth log")
    s.add_argument("--duration", type=float, default=None, help="stop after this much sim time (s)")
    s.add_argument(
        "--autostart",
        action="store_true",
        help="arm and enter OFFBOARD by itself once the companion streams (0.5 s and 1 s later)",
    )
    s.set_defaults(func=_serve)
    s = sub.add_parser("run", help="one SITL run: harness + the daemon + a scripted mission; prints the outcome")
    s.add_argument("--scenario", help="built-in scenario name or scenario file")
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--out", help="directory for logs, ground truth and outcome.json")
    s.add_argument("--json", action="store_true", help="one compact JSON line")
    s.add_argument("--realtime", action="store_true", help="pace by the wall clock (default: lockstep)")
    _link_arguments(s)
    s.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="NAME[@T[:ARG]]",
        help="inject a fault T s after the daemon streams (repeatable; implies --realtime; 'list' lists them)",
    )
    stack_argument(s)
    s.set_defaults(func=_run)
    s = sub.add_parser("campaign", help="Monte-Carlo SITL runs on Dask, the paper's conditions against outcomes")
    s.add_argument("--spec", required=True, help="campaign spec file or built-in name (paper-hex-design)")
    s.add_argument("--runs", type=int, default=None, help="number of runs (default: the spec's)")
    s.add_argument("--seed", type=int, default=None, help="campaign seed (default: the spec's)")
    s.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: cores)")
    s.add_argument("--scheduler", default=None, help="an existing Dask scheduler, tcp://HOST:PORT")
    s.add_argument("--out", default=None, help="results directory (default: ./campaign-NAME)")
    s.add_argument("--resume", action="store_true", help="finish a campaign in --out, skipping finished runs")
    plant_argument(s)
    stack_argument(s)
    s.add_argument(
        "--batch", type=int, default=None, help="runs per Dask task with --stack core (default: 1; full: always 1)"
    )
    s.set_defaults(func=_campaign)
    s = sub.add_parser("list", help="built-in scenarios")
    s.set_defaults(func=_list)
    return p


def main(argv: list[str] | None = None) -> int:
    def invalid(args) -> str:
        return "invalid campaign" if args.command == "campaign" else "invalid scenario"

    return run_command("align-hil", build_parser(), argv, invalid)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
