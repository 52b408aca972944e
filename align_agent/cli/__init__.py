"""``align-agent`` command line: one module per subcommand."""

from __future__ import annotations

import argparse
import os
import sys

from ..conditions import DomainError
from ..config import ConfigError
from . import allocate, check, design, gcs, px4_params, qgc_actions, report, run
from .cli_errors import UsageError

SUBCOMMANDS = {
    "design": design,
    "check": check,
    "allocate": allocate,
    "px4-params": px4_params,
    "qgc-actions": qgc_actions,
    "run": run,
    "gcs": gcs,
    "report": report,
}
PLUGIN_GROUP = "align_agent.commands"
"""Entry points adding subcommands from other packages (the harness's ``demo``): each names
a module with ``add_parser(sub)``, as the modules above have."""


def _plugins() -> list:
    from importlib.metadata import entry_points

    mods = []
    for ep in sorted(entry_points(group=PLUGIN_GROUP), key=lambda e: e.name):
        try:
            mods.append(ep.load())
        except ImportError:  # a plugin whose package is not installed: its command is absent
            continue
    return mods


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="align-agent",
        description="Passive-aligning push control for fully-actuated aerial vehicles.",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in (*SUBCOMMANDS.values(), *_plugins()):
        mod.add_parser(sub)
    return p


def run_command(prog: str, parser, argv: list[str] | None, invalid=lambda args: "invalid config") -> int:
    """Parse ``argv`` with ``parser`` and run the chosen command (``args.func``).

    Exit codes: the command's own; 2 for bad input (a :class:`ConfigError`, reported as
    ``invalid(args)`` with its key path, a usage or domain error); 130 on Ctrl-C; 0 on a
    closed pipe; 1 for an internal error, in one line (``ALIGN_AGENT_TRACEBACK=1`` raises it).
    """
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ConfigError as e:
        print(f"{prog} {args.command}: {invalid(args)}: {e}", file=sys.stderr)
        return 2
    except (DomainError, UsageError) as e:
        print(f"{prog} {args.command}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0
    except Exception as e:  # an internal error: one clear line; the traceback on request
        if os.environ.get("ALIGN_AGENT_TRACEBACK"):
            raise
        print(
            f"{prog} {args.command}: internal error: {type(e).__name__}: {e} "
            "(set ALIGN_AGENT_TRACEBACK=1 for the traceback)",
            file=sys.stderr,
        )
        return 1


def main(argv: list[str] | None = None) -> int:
    return run_command("align-agent", build_parser(), argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
