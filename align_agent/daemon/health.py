"""Input-health bookkeeping of the daemon: rate limits for what a flood of bad
input would otherwise multiply (log lines, STATUSTEXTs), a once-a-second
summary of what was skipped, and the marker that tells a restarted daemon
its predecessor did not stop cleanly.

Pure apart from :class:`RunMarker` (one small file): clocks are passed in.
"""

from __future__ import annotations

import json
import os
from pathlib import Path


class Throttle:
    """At most ``burst`` events, refilled at ``rate`` per second (a token bucket);
    the rest are counted in :attr:`suppressed`."""

    def __init__(self, rate: float = 5.0, burst: int = 10):
        if rate <= 0 or burst < 1:
            raise ValueError("rate must be > 0 and burst >= 1")
        self.rate = float(rate)
        self.burst = int(burst)
        self.tokens = float(burst)
        self.t_last: float | None = None
        self.suppressed = 0

    def allow(self, now: float) -> bool:
        """``now`` in s (monotonic)."""
        if self.t_last is not None:
            self.tokens = min(self.burst, self.tokens + (now - self.t_last) * self.rate)
        self.t_last = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        self.suppressed += 1
        return False


class SkipReport:
    """What grew since the last report: ``{name: count}`` in, ``"name +n, ..."`` out."""

    def __init__(self):
        self.last: dict[str, int] = {}

    def delta(self, counters: dict[str, int]) -> str:
        parts = []
        for name, n in counters.items():
            d = n - self.last.get(name, 0)
            if d > 0:
                parts.append(f"{name} +{d}")
        self.last = dict(counters)
        return ", ".join(parts)


def write_replacing(path: Path, text: str) -> None:
    """Write ``text`` beside ``path`` and rename it over: a reader sees the old file or the new."""
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


class RunMarker:
    """``daemon.run`` in the log directory while the daemon runs: its pid and state.

    Present at start-up means the previous run ended without a clean stop
    (SIGKILL, watchdog, power): :attr:`previous` holds what it last wrote.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self.previous: dict | None = None
        try:
            self.previous = json.loads(self.path.read_text())
        except FileNotFoundError:
            pass
        except (OSError, ValueError):
            self.previous = {"state": "unknown"}

    def write(self, state: str, t_wall: float) -> None:
        try:
            write_replacing(self.path, json.dumps({"pid": os.getpid(), "state": state, "t": round(t_wall, 3)}))
        except OSError:
            pass  # a marker is a courtesy to the next run, never a reason to stop

    def clear(self) -> None:
        try:
            self.path.unlink()
        except OSError:
            pass
