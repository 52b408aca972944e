"""``align-agent demo``: the paper's group-2 push in SITL (lockstep), with plots.

The harness adds this command to ``align-agent`` as a plugin (the
``align_agent.commands`` entry point in pyproject.toml): ``align_agent`` itself
never imports ``hil``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from align_agent.report import make_report

from .run import progress_to_terminal
from .run import run as sitl_run


def add_parser(sub) -> None:
    p = sub.add_parser("demo", help="a SITL push of the paper's platform, with plots (./align-demo/)")
    p.add_argument("--out", default="align-demo", help="output directory (default ./align-demo)")
    p.add_argument("--scenario", default="paper-group2")
    p.add_argument("--seed", type=int, default=1)
    p.set_defaults(func=run)


def run(args) -> int:

    out = Path(args.out).resolve()
    print(f"SITL push: scenario {args.scenario}, seed {args.seed} (harness + daemon + scripted ground station)")
    o = sitl_run(args.scenario, args.seed, out / "run", progress=progress_to_terminal())
    summary = make_report(out / "run", out)
    print(f"  aligned: {o['aligned']}" + (f" after {o['time_to_aligned_s']:.2f} s" if o["aligned"] else ""))
    print(
        f"  impact {o['impact_speed_m_s']:.3f} m/s, peak {o['impact_peak_n']:.1f} N on one foot, "
        f"max mu {o['mu_max']:.2f}, delta {o['delta']:.2f}, "
        f"final d_CC {1000 * (o['dcc_final_m'] or float('nan')):.2f} mm"
        if o["impact_speed_m_s"] is not None and o["mu_max"] is not None and o["delta"] is not None
        else "  (no contact)"
    )
    print(f"  slipped: {o['slipped']}, aborted: {o['aborted']} {o['abort_reason'] or ''}, crashed: {o['crashed']}")
    print(f"  {o['sim_time_s']:.1f} s simulated in {o['wall_time_s']:.1f} s ({o['realtime_factor']}x real time)")
    print(f"outcome: {out / 'run' / 'outcome.json'}")
    print(f"report:  {out / 'summary.md'} (as a page: {out / 'index.html'})")
    for p in summary["plots"]:
        print(f"plot:    {out / p}")
    sys.stdout.flush()
    return 0 if not o["crashed"] else 1
