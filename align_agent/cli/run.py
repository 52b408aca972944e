"""``align-agent run``: the daemon."""

from __future__ import annotations

import logging
import sys

from ..load import load_config
from ._parser import command


def add_parser(sub) -> None:
    p = command(sub, "run", run, help="run the daemon")
    p.add_argument("--log-dir", help="overrides logging.dir")
    p.add_argument("--verbose", "-v", action="store_true", help="debug logging")


def run(args) -> int:
    cfg = load_config(args.config)  # exits 2 (naming the key) on a bad config
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    from ..daemon.loop import Daemon

    try:
        d = Daemon(cfg, args.log_dir)
    except OSError as e:
        logging.getLogger("align_agent").error("cannot start: %s", e)
        return 1
    return d.run()
