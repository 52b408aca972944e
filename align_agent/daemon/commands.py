"""The command gate: which ground-station commands reach the state machine.

A COMMAND_LONG to the daemon passes, in order: the target check, MAVLink 2
signature verification (when a key is configured), the system allow-list
(``mavlink.gcs_system_ids``), and the ALIGN_* decoding.  What passes becomes
the one pending request; the cycle hands it to the machine and the gate
answers it (COMMAND_ACK, and a STATUSTEXT with the reason).  Ignored commands
are counted, and their log lines and STATUSTEXTs go through a token bucket so
that a flood cannot become a log flood.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

from ..config.model import Config
from ..wire import ACCEPTED, COMPONENT, RESULT_NAMES, SEV_INFO, SEV_WARNING, TEMPORARILY_REJECTED, UNSUPPORTED
from .health import Throttle
from .machine_io import Request
from .mavlink_io import request_from_command, send_statustext
from .signing import SignatureCheck, load_key, signing_time

log = logging.getLogger("align_agent")


@dataclass
class Pending:
    """A command waiting for the machine's answer."""

    request: Request
    command: int
    conn: object  # the pymavlink connection it came on (the ACK goes back there)
    src_system: int
    src_component: int


class CommandGate:
    def __init__(self, cfg: Config, sysid: int, state_dir: Path, clock=time.monotonic):
        self.clock = clock
        self.sysid = sysid
        self.allowed = cfg.mavlink.gcs_system_ids
        self.signing: SignatureCheck | None = None
        self._streams = state_dir / "signing-streams.json"
        if cfg.mavlink.signing_key_file:
            self.signing = SignatureCheck(load_key(cfg.mavlink.signing_key_file))
            self.signing.restore(self._streams)
        self.pending: Pending | None = None
        self.ignored = 0  # commands dropped by signing or the allow-list
        # A flood of bad commands must not become a flood of log lines and STATUSTEXTs.
        self.log_limit = Throttle(rate=5.0, burst=10)

    @property
    def request(self) -> Request | None:
        return self.pending.request if self.pending is not None else None

    def on_command(self, conn, msg) -> None:
        """One COMMAND_LONG from ``conn``."""
        if msg.target_system != self.sysid or msg.target_component != COMPONENT:
            return
        src = msg.get_srcSystem()
        if self.signing is not None:
            why = self.signing.check(bytes(msg.get_msgbuf()), signing_time())
            if why:
                self._ignore(msg.command, src, why.replace("_", " "))
                return
        if src not in self.allowed:
            self._ignore(msg.command, src, "not in mavlink.gcs_system_ids")
            return
        c = msg.command
        req = request_from_command(msg)
        if req is None:
            conn.mav.command_ack_send(c, UNSUPPORTED, 0, 0, src, msg.get_srcComponent())
            return
        if self.pending is not None and self.pending.command == c:
            return  # a retry of the pending one: one answer will come
        if self.pending is not None:
            self.answer(TEMPORARILY_REJECTED, "busy: another command pending")
        self.pending = Pending(req, c, conn, src, msg.get_srcComponent())

    def _ignore(self, command: int, src: int, why: str) -> None:
        self.ignored += 1
        if self.log_limit.allow(self.clock()):
            log.warning("command %d from system %d ignored: %s", command, src, why)

    def answer(self, result: int, text: str) -> None:
        """COMMAND_ACK for the pending command (and the reason as STATUSTEXT); clears it."""
        p = self.pending
        if p is None:
            return
        self.pending = None
        p.conn.mav.command_ack_send(p.command, result, 0, 0, p.src_system, p.src_component)
        if text and (result == ACCEPTED or self.log_limit.allow(self.clock())):
            log.info(
                "command %d from %d: result %s: %s", p.command, p.src_system, RESULT_NAMES.get(result, result), text
            )
            send_statustext(p.conn, SEV_INFO if result == ACCEPTED else SEV_WARNING, text)

    def save(self) -> None:
        """Persist the signing stream table (timestamps survive a restart)."""
        if self.signing is not None:
            self.signing.save(self._streams)

    def counts(self) -> dict | None:
        return self.signing.counts if self.signing is not None else None
