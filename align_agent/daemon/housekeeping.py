"""The daemon's housekeeping: every job that runs on the monotonic clock at its own rate,
after each wake-up's cycle, never in its path (docs/architecture.md, "One control cycle").

Each job is a method named in :data:`JOBS`, run in that order; each keeps its own period.
"""

from __future__ import annotations

import json
import logging
import math
import time

from ..wire import SEV_ERROR, SEV_INFO, SEV_WARNING, S
from .health import RunMarker, SkipReport, write_replacing

log = logging.getLogger("align_agent")

STATUS_S = 5.0  # s between writes of daemon.json
SKIPS_S = 1.0  # s between reports of what bad input was skipped

JOBS = (
    "logs",  # tlog flush; a failed log write said once per new failure
    "status_file",  # daemon.json
    "watchdog",  # systemd's watchdog and READY, from the loop itself
    "params",  # the flight controller's parameters read and checked, then said
    "unclean",  # a previous run that did not stop cleanly, said once the FC streams
    "skips",  # bad input counted and skipped since the last report
    "heartbeat",
    "values",  # NAMED_VALUE_FLOATs
    "streams",  # the state streams asked for until they flow
    "feet_port",  # a lost foot-sensor port reopened
)


class Housekeeping:
    """The jobs of one daemon (``d``: :class:`~align_agent.daemon.loop.Daemon`, whose parts
    they read); :meth:`run` runs them all at monotonic time ``now``."""

    def __init__(self, d, log_dir):
        self.d = d
        self.jobs = tuple(getattr(self, name) for name in JOBS)
        self.log_errors_reported = 0
        self.params_reported = False
        self.next_status_write = 0.0
        self.skip_report = SkipReport()
        self.next_skip_report = 0.0
        self.marker = RunMarker(log_dir / "daemon.run")
        self.previous_unclean = self.marker.previous
        self.unclean_reported = self.previous_unclean is None
        self.marker.write("BOOT", time.time())

    def run(self, now: float) -> None:
        for job in self.jobs:
            job(now)

    # ------------------------------------------------------------------ jobs
    def logs(self, now: float) -> None:
        d = self.d
        d.tlog.maybe_flush(now)
        errors = d.tlog.errors + d.io.errors
        if errors != self.log_errors_reported:
            self.log_errors_reported = errors
            why = d.io.last_error if d.io.errors else d.tlog.last_error
            log.error("log write failed (%d so far): %s", errors, why)
            d.telemetry.statustext(SEV_ERROR, f"log write failed: {why}"[:100])

    def status_file(self, now: float) -> None:
        if now >= self.next_status_write:
            self.next_status_write = now + STATUS_S
            self.write_status()

    def write_status(self) -> None:
        """``daemon.json``, written on the IO thread (every 5 s and at exit)."""
        text = json.dumps(self.d.status())
        self.d.io.submit(write_replacing, self.d.log_dir / "daemon.json", text)

    def watchdog(self, now: float) -> None:
        d = self.d
        # From the loop itself: a stalled loop stops the pings (and the HEARTBEAT).
        d.notifier.watchdog(now)
        if not d.notifier.ready_sent and d.sm.state != S.BOOT:
            d.notifier.ready(f"links up, {d.sm.state.name}")

    def params(self, now: float) -> None:
        d = self.d
        for name in d.params.due(now):
            d.fc.mav.param_request_read_send(d.cfg.mavlink.system_id, d.fc_component, name.encode(), -1)
        if d.params.done and not self.params_reported:
            self.params_reported = True
            log.log(logging.INFO if d.params.ok else logging.WARNING, "%s", d.params.note)
            d.telemetry.statustext(SEV_INFO if d.params.ok else SEV_ERROR, d.params.note)

    def unclean(self, now: float) -> None:
        if not self.unclean_reported and self.d.intake.last_state is not None:
            self.unclean_reported = True
            self.d.telemetry.statustext(SEV_WARNING, self.unclean_text())

    def unclean_text(self) -> str:
        prev = self.previous_unclean or {}
        return f"restarted: previous run (pid {prev.get('pid', '?')}) did not stop cleanly, in {prev.get('state', '?')}"

    def skips(self, now: float) -> None:
        """Once a second at most: what bad input was counted and skipped since the last report."""
        if now < self.next_skip_report:
            return
        self.next_skip_report = now + SKIPS_S
        text = self.skip_report.delta(self.d.skip_counters())
        if text:
            log.warning("skipped in the last second: %s", text)
            self.d.telemetry.statustext(SEV_WARNING, f"skipped: {text}"[:150])

    def heartbeat(self, now: float) -> None:
        self.d.telemetry.heartbeat(now, int(self.d.sm.state))

    def values(self, now: float) -> None:
        d = self.d
        if d.intake.last_state is None or not d.telemetry.values_due(now):
            return
        ind = d.core.ind
        d.telemetry.values(
            ind.t,
            (
                (b"f_ref", d.sm.blend.f_ref),
                (b"f_est", ind.f_est),
                (b"n_contact", float(ind.n_contact)),
                (b"beta_deg", math.degrees(ind.beta)),
                (b"dcc_mm", ind.dcc * 1000.0),
                (b"delta", d.core.delta.delta()),
                (b"foot_share", ind.foot_min_share),
                (b"cop_mm", ind.cop_mm),
                (b"loop_p99", d.timing.answer.quantile(0.99) or 0.0),
                (b"loop_max", d.timing.window_max()),
            ),
        )

    def streams(self, now: float) -> None:
        self.d.intake.request_streams(now, self.d.fc, self.d.cfg.mavlink.system_id)

    def feet_port(self, now: float) -> None:
        self.d.feet_in.maybe_reopen(now)


__all__ = ["JOBS", "Housekeeping"]
