"""A fake NDT instrument for ``measure.trigger: command``: reads the measurement record
as JSON on stdin, answers after ``--delay`` s with a thickness reading as JSON, or fails
(exit 3, a reason on stderr) for the points ``--fail`` lists (by the record's index) or,
with ``--fail-rate``, for a fraction of them drawn from ``--seed`` and the index.

    python -m hil.fake_instrument --delay 0.3 --fail 3
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--delay", type=float, default=0.3, help="s before the answer")
    ap.add_argument("--fail", type=int, nargs="*", default=[], help="record indices that fail")
    ap.add_argument("--fail-rate", type=float, default=0.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rec = json.load(sys.stdin)
    index = int(rec.get("index", 0))
    time.sleep(args.delay)
    if index in args.fail or random.Random(args.seed * 1000 + index).random() < args.fail_rate:
        sys.stderr.write("probe not coupled (fake instrument)\n")
        return 3
    thickness = 4.0 + 0.1 * index  # mm, a made-up reading that identifies the point
    print(json.dumps({"thickness_mm": thickness, "index": index, "force_n": rec.get("target_force_n")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
