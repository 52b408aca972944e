"""Fly an inspection mission with the Python client, as an integrator's script would.

Against the harness:

    align-hil serve --scenario inspection-ceiling > serve.json &
    J="import json,sys; print(json.load(open('serve.json'))[sys.argv[1]])"
    align-agent run --config "$(python -c "$J" daemon_config)" &
    python examples/inspect_ceiling.py --connect "$(python -c "$J" gcs_url)"

It arms and enters OFFBOARD if the daemon is IDLE, then flies
``inspection-ceiling.mission.yaml`` point by point and prints one line per point.
Exit 0 when every point was measured, 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from align_agent.client import GroundStation
from align_agent.inspection import load_mission, run_mission, write_report

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--connect", required=True, help="the vehicle's ground-station link (pymavlink URL)")
    ap.add_argument("--mission", default=str(HERE / "inspection-ceiling.mission.yaml"))
    ap.add_argument("--report", default=None, help="directory for points.json and points.md")
    args = ap.parse_args(argv)
    points = load_mission(args.mission)
    with GroundStation(args.connect) as gs:
        results = run_mission(gs, points, progress=print)
    if args.report:
        write_report(results, args.report)
    measured = sum(r["measured"] for r in results)
    print(f"{measured}/{len(points)} points measured")
    return 0 if measured == len(points) else 1


if __name__ == "__main__":
    sys.exit(main())
