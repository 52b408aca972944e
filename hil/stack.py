"""Which companion a run flies against (``--stack``, scenario key ``companion.stack``).

- ``full``: the daemon as a process (``align-agent run``), MAVLink over UDP or a pty,
  the feet on a pty: the stack a vehicle flies.
- ``core``: the daemon's own :class:`~align_agent.daemon.loop.Daemon` built in the
  harness's process and woken once per state period on what the tick sent. MAVLink
  messages are handed over as objects with the wire's headers (:class:`~hil.links.MemoryLink`;
  packed too when the daemon keeps a tlog), and the foot frames still go, byte for byte,
  through the daemon's parser (from a buffer, :class:`~hil.feet_mcu.MemoryFootMcu`); the
  process boundary, the sockets, the pty, the MAVLink parsing and the scheduling between
  two processes are gone. The daemon's clock is the simulated time, so a run is the same run whatever the
  machine's load, and repeats exactly from its seed. Campaigns use it for speed
  (docs/campaign.md compares the two).

Faults need ``full``: they act on the process, the links and real time.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

STACKS = ("full", "core")


class InProcessDaemon:
    """The daemon of the ``core`` stack, with the part of ``hil.run.DaemonProcess``'s
    interface a lockstep run uses (``poll``, ``gone_for``, ``stop``, ``exit_codes``).

    Its log goes to ``stderr_path``, as the process's stderr would."""

    def __init__(self, harness, config_path: Path, log_dir: Path, stderr_path: Path):
        from align_agent.daemon.loop import FEET, Daemon
        from align_agent.load import load_config
        from align_agent.wire import COMPONENT

        link = harness.links["companion"]
        self.handler = logging.FileHandler(stderr_path)
        self.handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        self.logger = logging.getLogger("align_agent")
        self._level, self._propagate = self.logger.level, self.logger.propagate
        self.logger.addHandler(self.handler)
        self.logger.setLevel(logging.INFO)
        self.logger.propagate = False
        cfg = load_config(str(config_path))
        link.frames = cfg.logging.tlog  # frame bytes only for the daemon's tlog
        self.daemon = Daemon(
            cfg,
            str(log_dir),
            connect=lambda url, sysid: link.connection(sysid, COMPONENT),
            open_feet=harness.feet.open_port,
            clock=lambda: harness.t,
        )
        self.daemon.start()
        self._links = list(self.daemon.links)
        self._with_feet = [FEET, *self._links]
        self.harness = harness
        self.exit_codes: list[int] = []
        self.restarts = 0
        self.exited_at: float | None = None
        harness.companion_step = self.step

    def step(self) -> None:
        """One wake-up of the daemon (its own :meth:`~align_agent.daemon.loop.Daemon.wake`)."""
        if self.exited_at is not None:
            return
        # The foot port only when the tick wrote frames to it, as a select would report it.
        self.daemon.wake(self._with_feet if self.harness.feet_sent else self._links)
        if not self.daemon.running:
            self._close()

    def poll(self) -> None:
        pass

    def gone_for(self) -> float:
        return 0.0 if self.exited_at is None else time.monotonic() - self.exited_at

    def stop(self) -> None:
        if self.exited_at is None:
            self._close()

    def _close(self) -> None:
        self.daemon.close()
        self.exit_codes.append(0)
        self.exited_at = time.monotonic()
        self.logger.removeHandler(self.handler)
        self.logger.setLevel(self._level)
        self.logger.propagate = self._propagate
        self.handler.close()


__all__ = ["STACKS", "InProcessDaemon"]
