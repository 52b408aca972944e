"""The daemon as a child process of a full-stack run (``hil.stack`` has the core stack's)."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path


class DaemonProcess:
    """The daemon as a child process, restarted after a SIGKILL as systemd's
    ``Restart=on-failure`` would (after ``delay`` s of wall time)."""

    def __init__(self, argv: list[str], stderr_path: Path):
        self.argv = argv
        self.err = open(stderr_path, "a")
        self.proc: subprocess.Popen | None = None
        self.exit_codes: list[int] = []
        self.restarts = 0
        self.restart_at: float | None = None
        self.exited_at: float | None = None  # monotonic, once it exited for good

    def start(self) -> None:
        self.proc = subprocess.Popen(self.argv, stdout=self.err, stderr=subprocess.STDOUT)
        self.exited_at = None

    @property
    def restarted(self) -> bool:
        return self.restarts > 0 and self.restart_at is None

    def signal(self, signum: int) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signum)

    def kill_and_restart(self, delay: float) -> None:
        self.signal(signal.SIGKILL)
        self.proc.wait()
        self.exit_codes.append(self.proc.returncode)
        self.restart_at = time.monotonic() + delay

    def poll(self) -> None:
        if self.restart_at is not None:
            if time.monotonic() >= self.restart_at:
                self.restart_at = None
                self.restarts += 1
                self.start()
            return
        if self.exited_at is None and self.proc.poll() is not None:
            self.exit_codes.append(self.proc.returncode)
            self.exited_at = time.monotonic()

    def gone_for(self) -> float:
        """s since it exited for good (0 while it runs or a restart is pending)."""
        return 0.0 if self.exited_at is None else time.monotonic() - self.exited_at

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self.exit_codes.append(self.proc.returncode)
        self.err.close()


__all__ = ["DaemonProcess"]
