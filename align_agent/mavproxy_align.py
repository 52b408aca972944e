"""A MAVProxy module for align-agent: ``module load align_agent.mavproxy_align``.

Commands (at MAVProxy's prompt or in ``--cmd``)::

    align enable | disable | release | abort
    align push [FORCE_N] [--measure]
    align status

Each sends the daemon's COMMAND_LONG (built by :func:`align_agent.client.daemon_command`)
to component 191 of the target system and prints its COMMAND_ACK.  A PUSH answered
TEMPORARILY_REJECTED while the daemon is in HANDOVER (its start-up tare) is sent again
every 0.3 s for up to 5 s, so the operator need not wait for the tare.

The module follows the daemon's HEARTBEAT (state), its NAMED_VALUE_FLOATs (``f_est``,
``n_contact``, ``delta``, ``foot_share``) and its STATUSTEXTs (the last abort reason),
shows them on the console's status line, and prints them on ``align status``.
"""

from __future__ import annotations

import time

from MAVProxy.modules.lib import mp_module

from .client import daemon_command, state_change
from .wire import COMPONENT, RESULT_NAMES, TEMPORARILY_REJECTED, S

SHOWN = ("f_est", "n_contact", "delta", "foot_share")
USAGE = "usage: align enable|disable|release|abort|status|push [FORCE_N] [--measure]"
RETRY_S = 0.3  # a PUSH TEMPORARILY_REJECTED during the tare is sent again this often ...
RETRY_FOR_S = 5.0  # ... for this long


class AlignModule(mp_module.MPModule):
    def __init__(self, mpstate):
        super().__init__(mpstate, "align", "align-agent: the daemon's commands and state", public=True)
        self.state: S | int | None = None
        self.values: dict[str, float] = {}
        self.last_abort: str | None = None
        self.pending: dict[int, str] = {}  # command id -> request name, until its ACK
        self.sent: dict[int, tuple[list[float], float]] = {}  # command id -> (params, first sent)
        self.retry_at: dict[int, float] = {}  # command id -> when to send it again
        self.add_command(
            "align", self.cmd_align, "align-agent commands", ["<enable|disable|push|release|abort|status>"]
        )

    def cmd_align(self, args):
        if not args:
            print(USAGE)
            return
        name, rest = args[0], args[1:]
        if name == "status":
            print(self.status_text())
            if self.last_abort:
                print(f"align: last abort: {self.last_abort}")
            return
        kw = {}
        if name == "push":
            kw["measure"] = "--measure" in rest
            forces = [a for a in rest if a != "--measure"]
            try:
                kw["force"] = float(forces[0]) if forces else 0.0
            except ValueError:
                print(USAGE)
                return
        try:
            cmd, params = daemon_command(name, **kw)
        except ValueError as e:
            print(f"align: {e}")
            return
        p = [*params, *([0.0] * (7 - len(params)))]
        self.pending[cmd] = name
        self.sent[cmd] = (p, time.monotonic())
        self.master.mav.command_long_send(self.target_system, COMPONENT, cmd, 0, *p)

    def idle_task(self):
        now = time.monotonic()
        for cmd, at in list(self.retry_at.items()):
            if now >= at:
                del self.retry_at[cmd]
                self.master.mav.command_long_send(self.target_system, COMPONENT, cmd, 0, *self.sent[cmd][0])

    def status_text(self) -> str:
        state = self.state.name if isinstance(self.state, S) else "?"
        vals = " ".join(f"{k} {self.values[k]:.2f}" for k in SHOWN if k in self.values)
        return f"align: {state} {vals}".rstrip()

    def mavlink_packet(self, m):
        if m.get_srcComponent() != COMPONENT:
            return
        t = m.get_type()
        if t == "HEARTBEAT":
            try:
                self.state = S(m.custom_mode)
            except ValueError:
                self.state = m.custom_mode
            self.console.set_status("align", self.status_text(), row=4)
        elif t == "NAMED_VALUE_FLOAT":
            name = m.name if isinstance(m.name, str) else m.name.decode(errors="replace")
            name = name.rstrip("\x00")
            if name in SHOWN:
                self.values[name] = m.value
        elif t == "STATUSTEXT":
            text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
            change = state_change(text)
            if change is not None:  # newer than the last HEARTBEAT's state
                self.state = S.__members__.get(change.new, self.state)
            if "-> ABORTING: " in text:
                self.last_abort = text.split("-> ABORTING: ", 1)[1]
        elif t == "COMMAND_ACK" and m.command in self.pending:
            name = self.pending[m.command]
            first = self.sent.get(m.command, (None, 0.0))[1]
            tare = name == "push" and self.state == S.HANDOVER
            if m.result == TEMPORARILY_REJECTED and tare and time.monotonic() - first < RETRY_FOR_S:
                self.retry_at[m.command] = time.monotonic() + RETRY_S  # the tare: the daemon will take it
                return
            del self.pending[m.command]
            print(f"align {name}: {RESULT_NAMES.get(m.result, m.result)}")


def init(mpstate):
    return AlignModule(mpstate)
