"""How long the control loop takes: a histogram of the answer time per state
(the state's arrival at the loop to its setpoint sent), one of the loop's
busy time per wake-up (a pause: the loop not waiting for input), and the
garbage collector's pauses, with what the slowest wake-ups were doing.

Fixed bins, no allocation per sample: cheap enough for every cycle at 1 kHz.
Kept in ``daemon.json`` and sent as NAMED_VALUE_FLOAT ``loop_p99`` and
``loop_max`` (ms), so ``align-agent gcs status`` shows them.
"""

from __future__ import annotations

import bisect
import gc
import time

# Upper bin edges, ms (the last bin is everything above 100 ms).
EDGES_MS = (0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0, 100.0)


class Histogram:
    """Counts per bin of :data:`EDGES_MS`, and the maximum."""

    def __init__(self):
        self.counts = [0] * (len(EDGES_MS) + 1)
        self.n = 0
        self.max_ms = 0.0

    def add(self, ms: float) -> None:
        self.counts[bisect.bisect_left(EDGES_MS, ms)] += 1
        self.n += 1
        if ms > self.max_ms:
            self.max_ms = ms

    def quantile(self, q: float) -> float | None:
        """Upper edge (ms) of the bin holding quantile ``q`` (the maximum for the last bin)."""
        if not self.n:
            return None
        k = q * self.n
        acc = 0
        for i, c in enumerate(self.counts):
            acc += c
            if acc >= k and c:
                return EDGES_MS[i] if i < len(EDGES_MS) else self.max_ms
        return self.max_ms

    def above(self, ms: float) -> int:
        """Samples above ``ms`` (a bin edge)."""
        i = bisect.bisect_right(EDGES_MS, ms)
        return sum(self.counts[i:])

    def as_dict(self) -> dict:
        return {
            "n": self.n,
            "p50_ms": self.quantile(0.5),
            "p99_ms": self.quantile(0.99),
            "p9999_ms": self.quantile(0.9999),
            "max_ms": round(self.max_ms, 3),
            "edges_ms": list(EDGES_MS),
            "counts": list(self.counts),
        }


class GcPauses:
    """The collector's pauses, per generation, through ``gc.callbacks``."""

    def __init__(self):
        self.count = [0, 0, 0]
        self.max_ms = [0.0, 0.0, 0.0]
        self.total_ms = 0.0
        self._t0 = 0.0
        self.last_ms = 0.0  # of the last collection (the loop reads and clears it)
        gc.callbacks.append(self._cb)

    def _cb(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._t0 = time.perf_counter()
            return
        ms = (time.perf_counter() - self._t0) * 1000.0
        g = info.get("generation", 0)
        self.count[g] += 1
        if ms > self.max_ms[g]:
            self.max_ms[g] = ms
        self.total_ms += ms
        self.last_ms += ms

    def reset(self) -> None:
        """Forget what was counted (the start-up collection before ``gc.freeze``)."""
        self.count = [0, 0, 0]
        self.max_ms = [0.0, 0.0, 0.0]
        self.total_ms = self.last_ms = 0.0

    def close(self) -> None:
        if self._cb in gc.callbacks:
            gc.callbacks.remove(self._cb)

    def as_dict(self) -> dict:
        return {
            "collections": list(self.count),
            "max_ms": [round(x, 3) for x in self.max_ms],
            "total_ms": round(self.total_ms, 3),
            "frozen_objects": gc.get_freeze_count(),
            "thresholds": list(gc.get_threshold()),
        }


class LoopTiming:
    """The loop's timing figures; ``warn_ms``: a wake-up busier than this is a pause
    worth a (rate-limited) STATUSTEXT."""

    def __init__(self, warn_ms: float = 5.0, warn_every_s: float = 10.0):
        self.answer = Histogram()
        self.busy = Histogram()
        self.gc = GcPauses()
        self.warn_ms = float(warn_ms)
        self.warn_every_s = float(warn_every_s)
        self._next_warn = 0.0
        self.pauses = 0  # wake-ups busier than warn_ms
        self.slowest: list[dict] = []  # the 10 busiest wake-ups and what they did
        self.window_max_ms = 0.0  # largest busy time since the last telemetry read
        self.t_wake = 0.0  # perf_counter at the current wake-up
        self.what: list[str] = []  # what the current wake-up did (named in a pause warning)

    def begin(self) -> None:
        """A wake-up starts now."""
        self.t_wake = time.perf_counter()
        self.what.clear()

    def answered(self) -> None:
        """The cycle's setpoint went out: the time since the wake-up began, in ``answer``."""
        self.answer.add((time.perf_counter() - self.t_wake) * 1000.0)

    def end(self) -> str | None:
        """The wake-up ends now: :meth:`wake_done` on what it did."""
        return self.wake_done(self.t_wake, time.perf_counter(), ", ".join(self.what) or "timers")

    def wake_done(self, t_wake: float, t_end: float, what: str) -> str | None:
        """One wake-up from ``t_wake`` to ``t_end`` (s, perf_counter); returns a warning text
        when it was a pause and one is due."""
        ms = (t_end - t_wake) * 1000.0
        self.busy.add(ms)
        if ms > self.window_max_ms:
            self.window_max_ms = ms
        gc_ms, self.gc.last_ms = self.gc.last_ms, 0.0
        if ms <= self.warn_ms:
            return None
        self.pauses += 1
        cause = f"{what}, gc {gc_ms:.1f} ms" if gc_ms else what
        rec = {"ms": round(ms, 2), "t": round(time.time(), 3), "during": cause}
        self.slowest.append(rec)
        self.slowest.sort(key=lambda r: -r["ms"])
        del self.slowest[10:]
        if t_end < self._next_warn:
            return None
        self._next_warn = t_end + self.warn_every_s
        return f"loop pause {ms:.1f} ms ({cause})"

    def window_max(self) -> float:
        """Largest busy time (ms) since the last call."""
        m, self.window_max_ms = self.window_max_ms, 0.0
        return m

    def as_dict(self) -> dict:
        return {
            "answer": self.answer.as_dict(),
            "busy": self.busy.as_dict(),
            "pauses_over_warn": self.pauses,
            "warn_ms": self.warn_ms,
            "slowest": self.slowest,
            "gc": self.gc.as_dict(),
        }
