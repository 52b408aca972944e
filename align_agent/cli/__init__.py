"""``align-agent`` command line: one module per subcommand."""

from __future__ import annotations

import argparse
import sys

from ..conditions import DomainError
from ..config import ConfigError
from . import allocate, check, design, gcs, run

SUBCOMMANDS = {"design": design, "check": check, "allocate": allocate, "run": run, "gcs": gcs}


class UsageError(Exception):
    """Bad command-line input that argparse itself cannot see (exit 2)."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="align-agent",
        description="Passive-aligning push control for fully-actuated aerial vehicles.",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in SUBCOMMANDS.values():
        mod.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ConfigError as e:
        print(f"align-agent {args.command}: invalid config: {e}", file=sys.stderr)
        return 2
    except (DomainError, UsageError) as e:
        print(f"align-agent {args.command}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
