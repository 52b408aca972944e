"""``align-agent qgc-actions``: the QGroundControl custom-actions file for the daemon.

QGroundControl's Fly View lists the actions of a "MavlinkActions" file and sends each as a
COMMAND_LONG (confirmation 0, unset parameters 0.0) to ``compId``.  The commands and the
component come from :mod:`align_agent.wire`; the push forces from the config.
"""

from __future__ import annotations

import json
import sys

from ..load import load_config
from ..wire import COMPONENT, Cmd
from ._parser import command

QGC_FILE_TYPE = "MavlinkActions"
QGC_FILE_VERSION = 1


def add_parser(sub) -> None:
    p = command(
        sub,
        "qgc-actions",
        run,
        help="write a QGroundControl custom-actions file (Fly View) for the daemon's commands",
        description="Engage, Disengage, Push at force.target and at a second force within "
        "limits.max_force, Push and measure, Release and Abort, as QGroundControl MavlinkActions.",
        config="config file or built-in name (the push forces)",
    )
    p.add_argument("--out", default=None, help="file to write (default: standard output)")


def actions(cfg) -> dict:
    """The MavlinkActions document for ``cfg`` (forces in N from ``force.target`` and
    ``limits.max_force``)."""
    target = cfg.force.target
    firmer = min(cfg.limits.max_force, round(1.25 * target))

    def act(label, description, cmd, *params):
        a = {"label": label, "description": description, "mavCmd": int(cmd), "compId": int(COMPONENT)}
        a.update({f"param{i + 1}": float(v) for i, v in enumerate(params)})
        return a

    return {
        "version": QGC_FILE_VERSION,
        "fileType": QGC_FILE_TYPE,
        "actions": [
            act("Align: engage", "FREE_FLIGHT -> HANDOVER: foot tare, then ready for a push", Cmd.ENABLE, 1),
            act("Align: disengage", "HANDOVER -> FREE_FLIGHT (before a push)", Cmd.ENABLE, 0),
            act(f"Align: push {target:g} N", "Approach, pivot on the feet, hold aligned", Cmd.PUSH, target),
            act(f"Align: push {firmer:g} N", "The same, firmer (DENIED outside the interlocks)", Cmd.PUSH, firmer),
            act(
                "Align: push and measure",
                f"Push {target:g} N; once aligned and settled, one measurement, then release",
                Cmd.PUSH,
                target,
                0,
                0,
                1,
            ),
            act("Align: release", "Unload, back off the surface, free flight", Cmd.RELEASE),
            act("Align: ABORT", "Force to zero at once, back off, free flight", Cmd.ABORT),
        ],
    }


def run(args) -> int:
    text = json.dumps(actions(load_config(args.config)), indent=1) + "\n"
    if args.out is None:
        sys.stdout.write(text)
    else:
        with open(args.out, "w") as f:
            f.write(text)
    return 0
