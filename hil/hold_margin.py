"""The empirical hold margin of design campaigns, for ``align-agent design``.

``python -m hil.hold_margin DIR [DIR ...] [--out FILE]`` reads finished campaigns (each
``DIR`` a campaign's ``--out``: ``campaign.json`` and ``results.jsonl``) and writes one
entry per campaign: the smallest Condition-2 margin (``f_ref / f_min``) above which at
least 90 % of the runs with Condition 1 holding kept three feet loaded by ground truth
(:func:`hil.campaign.hold_margin`), with the campaign's name, its runs, its plant, its
base config and its ``control.foot_balance``.  The default ``--out`` is the file
``align-agent design`` reads (``align_agent/config/builtin/hold_margins.json``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .campaign import classify, hold_margin, read_rows
from .scenario import load_scenario

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "align_agent" / "config" / "builtin" / "hold_margins.json"


def entry(campaign_dir: Path) -> dict:
    """One campaign's hold-margin entry."""
    meta = json.loads((campaign_dir / "campaign.json").read_text())
    spec = meta["spec"]
    rows = list(read_rows(campaign_dir / "results.jsonl").values())
    for r in rows:
        r["class"] = classify(r)
    overrides = json.loads(spec.get("config_overrides") or "{}")
    base = load_scenario(spec["base"])
    balance = (overrides.get("control") or {}).get("foot_balance") or base.config.control.foot_balance
    h = hold_margin(rows)
    return {
        "campaign": spec["name"],
        "runs": len(rows),
        "plant": meta.get("plant") or base.plant.engine,
        "config": Path(base.config.source).stem,
        "foot_balance": balance,
        "margin": None if h is None else round(h["margin"], 3),
        "runs_above": None if h is None else h["runs"],
        "held_above": None if h is None else h["held"],
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m hil.hold_margin", description=__doc__.split("\n\n")[0])
    p.add_argument("dirs", nargs="+", type=Path, help="finished campaign directories (--out of align-hil campaign)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the JSON file to write")
    args = p.parse_args(argv)
    entries = [entry(d) for d in args.dirs]
    args.out.write_text(json.dumps(entries, indent=1) + "\n")
    json.dump(entries, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
