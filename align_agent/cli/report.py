"""``align-agent report LOG_DIR --out DIR``: plots and a summary from a flight's logs."""

from __future__ import annotations

from pathlib import Path

from .cli_errors import UsageError


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="plots and a summary from a flight's logs")
    p.add_argument(
        "log_dir",
        help="the daemon's log directory, a SITL run's --out directory, or a directory of "
        "SITL runs (then the paper's figures across them)",
    )
    p.add_argument("--out", required=True, help="directory for the PNGs and summary.md/json")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..report import find_runs, make_report, paper_figures

    runs = find_runs(Path(args.log_dir))
    if runs:  # a directory of SITL runs: the paper's figures across them
        names = paper_figures(runs, Path(args.out))
        print(
            f"{sum(len(v) for v in runs.values())} run(s) of {', '.join(sorted(runs))}; "
            f"plots in {args.out}: {', '.join(names)}"
        )
        return 0
    try:
        summary = make_report(Path(args.log_dir), Path(args.out))
    except FileNotFoundError as e:
        raise UsageError(str(e)) from None
    print(f"{len(summary['pushes'])} push(es); plots in {args.out}: {', '.join(summary['plots'])}")
    return 0
