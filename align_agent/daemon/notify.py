"""systemd's notification protocol (sd_notify): READY=1 once the links are up,
WATCHDOG=1 from the control loop itself, STOPPING=1 on the way out.

Without ``NOTIFY_SOCKET`` (not started by systemd) every call is a no-op.
``WATCHDOG_USEC`` sets the ping period (half of it, as sd_watchdog_enabled
advises).  A stalled loop stops both the pings and the HEARTBEAT, so systemd
restarts the service while the flight controller's offboard-loss failsafe
flies the vehicle.
"""

from __future__ import annotations

import os
import socket


class Notifier:
    def __init__(self, env=None):
        env = os.environ if env is None else env
        addr = env.get("NOTIFY_SOCKET")
        self.sock = None
        self.addr = None
        if addr:
            if addr.startswith("@"):
                addr = "\0" + addr[1:]  # abstract namespace
            self.addr = addr
            self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        usec = env.get("WATCHDOG_USEC")
        self.period = int(usec) / 2e6 if usec and usec.isdigit() and int(usec) > 0 else None
        self._next = 0.0
        self.ready_sent = False
        self.errors = 0

    def send(self, text: str) -> None:
        if self.sock is None:
            return
        try:
            self.sock.sendto(text.encode(), self.addr)
        except OSError:
            self.errors += 1

    def ready(self, status: str = "") -> None:
        if not self.ready_sent:
            self.ready_sent = True
            self.send("READY=1" + (f"\nSTATUS={status}" if status else ""))

    def watchdog(self, now: float) -> None:
        if self.period is not None and now >= self._next:
            self._next = now + self.period
            self.send("WATCHDOG=1")

    def stopping(self) -> None:
        self.send("STOPPING=1")
