"""The daemon: one single-threaded event loop (DESIGN §9 on the GIL).

Each new flight-controller state sample runs one control cycle:
observer and contact indicators -> state machine -> hybrid law ->
allocation -> one setpoint echoing the sample's time (SET_ACTUATOR_CONTROL_TARGET
or SET_ATTITUDE_TARGET, ``links.fc_output``).  Foot frames are read before the state in the same wake-up.
Telemetry, heartbeats and staleness checks run on the monotonic clock at
their own rates; nothing in the cycle's path waits.
"""

from __future__ import annotations

import gc
import json
import logging
import math
import selectors
import signal
import time
from pathlib import Path

import numpy as np

from ..config.model import Config
from ..control.attitude_thrust import TYPE_MASK as ATTITUDE_TARGET_MASK
from ..control.attitude_thrust import AttitudeThrustOutput
from ..control.core import ControlCore
from ..mavlink_ext import send_set_attitude_target
from ..wire import SEV_ERROR, SEV_INFO, SEV_WARNING, TEMPORARILY_REJECTED, S
from .commands import CommandGate
from .feet_link import FeetInput
from .health import RunMarker, SkipReport, write_replacing
from .instrument import make_trigger
from .io_worker import IoWorker, log_off_thread
from .machine_io import INTERACTION, PUSHING, Inputs, Request, RequestKind
from .mavlink_io import COMPONENT, FC_COMPONENT, M, StateDecoder, fc_mode, link_fd, open_link
from .measure import MachineView, MeasureDriver
from .notify import Notifier
from .params_check import ParamCheck
from .reasons import AbortReason
from .state_machine import Machine
from .telemetry import Telemetry
from .timing import LoopTiming
from .tlog import TlogWriter

log = logging.getLogger("align_agent")
FEET = "feet"  # the foot sensors' port among a wake-up's sources


class Daemon:
    """The daemon process's loop (:meth:`run`), or one wake-up at a time (:meth:`wake`, driven
    by the harness's in-process stack, docs/architecture.md).

    ``connect(url, sysid)`` opens a MAVLink link (:func:`open_link`); any object with
    pymavlink's ``mav`` and ``recv_msg()`` serves, and one without a file descriptor
    (``fd`` None) is read on every wake-up rather than selected.
    """

    def __init__(self, cfg: Config, log_dir: str | None = None, connect=open_link):
        self.cfg = cfg
        self.core = ControlCore(cfg)
        self.sm = Machine(cfg, self.core.a_B)
        self.sysid = cfg.mavlink.system_id
        self.log_dir = Path(log_dir or cfg.logging.dir)
        self.io = IoWorker()  # every file the loop writes is written on this thread
        try:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            self.pushes = open(self.log_dir / "pushes.jsonl", "a", buffering=1)
        except OSError as e:  # no logs is reported (and counted by the tlog), never a reason not to fly
            log.error("logging disabled: %s", e)
            self.pushes = None
        self.tlog = TlogWriter(
            self.log_dir / time.strftime("flight-%Y%m%d-%H%M%S.tlog"),
            keep_bytes=int(cfg.logging.max_total_mb * 2**20),
            io=self.io,
        )
        if self.tlog.pruned:
            log.info("old tlogs deleted (logging.max_total_mb): %s", ", ".join(self.tlog.pruned))
        self.fc = connect(cfg.links.fc, self.sysid)
        self.gcs = connect(cfg.links.gcs, self.sysid) if cfg.links.gcs else None
        self.links = [c for c in (self.fc, self.gcs) if c is not None]
        for c in self.links:  # every message out goes to the tlog too
            c.mav.set_send_callback(self._log_out)
        self.telemetry = Telemetry(self.links, self.tlog, self.sysid)
        self.commands = CommandGate(cfg, self.sysid, self.log_dir)
        self.decoder = StateDecoder()
        self.sel = selectors.DefaultSelector()
        self.unselected = []  # links without a file descriptor: read on every wake-up
        for c in self.links:
            fd = link_fd(c)
            if fd is None:
                self.unselected.append(c)
            else:
                self.sel.register(fd, selectors.EVENT_READ, c)
        self.feet_in = FeetInput(
            cfg,
            lambda fd: self.sel.register(fd, selectors.EVENT_READ, FEET),
            self.sel.unregister,
            log,
        )
        self.armed = self.offboard = False
        self.state_last = -math.inf  # monotonic time of the last state sample
        self.last_state = None
        self.sigterm = False
        self.running = True
        self.tare_failed = ""
        self.cycles = 0
        self.missed = 0
        self.next_interval_req = 0.0
        self.out = None
        self.controls = [0.0] * 8
        # What goes to the flight controller each cycle (links.fc_output), by name.
        self.attitude_out = AttitudeThrustOutput(cfg) if cfg.links.fc_output == "attitude_thrust" else None
        self._send = {
            "actuator_controls": self._send_actuator_controls,
            "attitude_thrust": self._send_attitude_thrust,
        }[cfg.links.fc_output]
        self.params = ParamCheck(cfg)
        self.notifier = Notifier()
        self.tlog_errors_reported = 0
        self.params_reported = False
        self.bad_mavlink = {"fc": 0, "gcs": 0}  # BAD_DATA (CRC, framing) per link, skipped
        self.state_rejected_last = -math.inf  # monotonic time of the last rejected state sample
        self.state_period_us = 1e6 / cfg.control.state_rate_hz  # until measured (_observe_period)
        self._dts: list[int] = []
        self.state_lost = 0  # frames from the FC lost on the link, by MAVLink sequence number
        self._fc_seq: int | None = None
        self.state_source: str | None = None  # the message the last state sample came in
        self._slow_state_reported = False
        self.skips = SkipReport()
        self.next_skip_report = 0.0
        self.timing = LoopTiming(cfg.logging.pause_warn_ms)
        self.measuring = MeasureDriver(
            cfg.measure,
            make_trigger(cfg.measure, self._fc_command),
            self._say,
            self.telemetry.named_int,
            self.io.submit,
            self.log_dir / "measurements.jsonl",
        )
        self._release = Request(RequestKind.RELEASE)  # the one a finished measurement asks for
        if self.measuring.open_error is not None:
            log.error("measurements not logged: %s", self.measuring.open_error)
        self._t_wake = 0.0  # perf_counter at the current wake-up
        self._what: list[str] = []  # what the current wake-up did (named in a pause warning)
        self.marker = RunMarker(self.log_dir / "daemon.run")
        self.previous_unclean = self.marker.previous
        self.unclean_reported = self.previous_unclean is None
        self.marker.write("BOOT", time.time())
        self.next_status_write = 0.0
        self._log_listener = None

    # -------------------------------------------------------------- set-up
    # ---------------------------------------------------------------- run
    def run(self) -> int:
        signal.signal(signal.SIGTERM, self._on_signal)
        signal.signal(signal.SIGINT, self._on_signal)
        self._log_listener = log_off_thread()  # handlers write from a listener thread
        # Everything built so far lives as long as the daemon: out of the collector's
        # sight, so a full collection only walks what the loop allocates.
        gc.collect()
        gc.freeze()
        self.timing.gc.reset()  # that collection was start-up, not the loop
        log.info("align-agent up: system %d component %d, fc %s", self.sysid, COMPONENT, self.cfg.links.fc)
        if self.previous_unclean is not None:
            log.warning("%s", self._unclean_text())
        while self.running:
            self.poll(0.01)
        self.close()
        return 0

    def close(self) -> None:
        """Save, flush and close everything the daemon opened (the end of :meth:`run`)."""
        self.notifier.stopping()
        self.commands.save()
        if self.pushes is not None:
            self.io.submit(self.pushes.close)  # after the records queued before it
        self.measuring.close()
        self.tlog.close()
        self._write_status()
        self.io.close()
        self.marker.clear()
        log.info("align-agent stopped after %d cycles (%d state samples skipped)", self.cycles, self.missed)
        if self._log_listener is not None:
            self._log_listener.stop()
        if self.feet_in.port is not None:
            self.feet_in.port.close()
        for c in self.links:
            c.close()
        self.sel.close()

    def _write_status(self) -> None:
        """``daemon.json``, written on the IO thread (every 5 s and at exit)."""
        text = json.dumps(self.status())
        self.io.submit(write_replacing, self.log_dir / "daemon.json", text)

    def poll(self, timeout: float) -> None:
        """One wake-up of the loop: whatever arrived within ``timeout`` s, then timers."""
        self.wake([key.data for key, _ in self.sel.select(timeout)] + self.unselected)

    def wake(self, sources) -> None:
        """One wake-up on ``sources`` (``"feet"`` and the links with data), then timers."""
        self._t_wake = time.perf_counter()
        what = self._what
        what.clear()
        self._handle(sources)
        self._timers(time.monotonic())
        warn = self.timing.wake_done(self._t_wake, time.perf_counter(), ", ".join(what) or "timers")
        if warn is not None:
            log.warning("%s", warn)
            self._statustext(SEV_WARNING, warn)

    def _handle(self, sources) -> None:
        latest = None
        # Feet first: a state sample in the same wake-up must see this foot data.
        if FEET in sources and self.feet_in.port is not None:
            self._read_feet()
        for src in sources:
            if src is not FEET:
                latest = self._read_mavlink(src, latest)
        if latest is not None:
            self._cycle(*latest)
        elif self.last_state is not None and time.monotonic() - self.state_last > self.cfg.links.fc_stale_after:
            self._step_without_state()
        elif self.commands.pending is not None and self.last_state is None:
            self.commands.answer(TEMPORARILY_REJECTED, "rejected: no flight-controller state yet")

    def _unclean_text(self) -> str:
        prev = self.previous_unclean or {}
        return f"restarted: previous run (pid {prev.get('pid', '?')}) did not stop cleanly, in {prev.get('state', '?')}"

    def _log_out(self, msg, *args) -> None:
        self.tlog.write(bytes(msg.get_msgbuf()))

    def _on_signal(self, signum, frame) -> None:
        self.sigterm = True
        if self.sm.state not in INTERACTION:
            self.running = False

    # -------------------------------------------------------------- inputs
    def _read_feet(self) -> None:
        failure = self.feet_in.read(time.monotonic())
        if not failure:
            return
        if self.feet_in.calib.calibrated:
            self.tare_failed = failure  # the machine decides (HANDOVER back to FREE_FLIGHT)
            return
        # Never calibrated (the start-up tare): without offsets nothing can fly an
        # interaction, so try again rather than wait in BOOT for ever.
        if self.commands.log_limit.allow(time.monotonic()):
            log.warning("start-up tare implausible (%s); taring again", failure)
        self.feet_in.calib.start_tare()

    def _read_mavlink(self, conn, latest):
        for _ in range(1000):  # bounded: a flood cannot starve the loop
            try:
                msg = conn.recv_msg()
            except Exception:  # robust parsing is on; this is a transport error
                break
            if msg is None:
                break
            typ = msg.get_type()
            if typ == "BAD_DATA":
                self.bad_mavlink["fc" if conn is self.fc else "gcs"] += 1
                continue
            self.tlog.write(bytes(msg.get_msgbuf()))
            if conn is self.fc and msg.get_srcComponent() == FC_COMPONENT:
                seq = msg.get_seq()
                if self._fc_seq is not None:
                    self.state_lost += (seq - self._fc_seq - 1) & 0xFF  # the FC's frames lost on the link
                self._fc_seq = seq
                if typ == "PARAM_VALUE":
                    self.params.on_value(msg)
                    continue
                if typ == "HEARTBEAT" and msg.autopilot != M.MAV_AUTOPILOT_INVALID:
                    self.armed, self.offboard = fc_mode(msg)
                    continue
                bad = self.decoder.bad
                s = self.decoder.decode(msg)
                if self.decoder.bad != bad:
                    self.state_rejected_last = time.monotonic()
                if s is not None:
                    if latest is not None:
                        self.missed += 1
                    latest = s
                    self.state_source = typ
                    continue
            if typ == "COMMAND_LONG":
                self.commands.on_command(conn, msg)
        return latest

    # --------------------------------------------------------------- cycle
    def _cycle(self, time_usec: int, st) -> None:
        now = time.monotonic()
        if self.last_state is not None:
            self._observe_period(time_usec - self.last_state[0])
        self.state_last = now
        self.last_state = (time_usec, st)
        core = self.core
        feet_n = np.array(self.feet_in.forces())
        ind = core.sense(st, feet_n)
        inp = Inputs(
            t=st.t,
            state=st,
            ind=ind,
            fc_ok=True,
            armed=self.armed,
            offboard=self.offboard,
            feet_ok=self.feet_in.ok(now),
            saturated=bool(core.last is not None and core.last.saturated),
            request=self.commands.request or self.measuring.own_request,
            sigterm=self.sigterm,
            tare_failed=self.tare_failed,
            f_cmd=core.law.last_f_axis,
            params_checked=self.params.done,
            params_ok=self.params.ok,
            params_note=self.params.note,
        )
        self.tare_failed = ""
        request = inp.request
        out = self.sm.step(inp)
        if self.measuring.busy(request):
            self.measuring.step(self._machine_view(), core, st, ind, feet_n, request, out, self._release)
        if out.stream:
            res = core.act(st, out.cmd)
            self._send(time_usec, st, out.cmd, res)
            self.timing.answer.add((time.perf_counter() - self._t_wake) * 1000.0)
        self._what.append("cycle")
        self.cycles += 1
        self._after_step(out)
        self._debug_array(time_usec, out, feet_n)

    def _machine_view(self) -> MachineView:
        sm = self.sm
        end = sm.push.end_reason if sm.push is not None else None
        return MachineView(sm.state.name, sm.state in PUSHING, sm.state == S.ALIGNED, sm.f_target, end)

    def _fc_command(self, command: int, params) -> None:
        self.fc.mav.command_long_send(self.sysid, FC_COMPONENT, command, 0, *params)

    def _observe_period(self, dt_us: int) -> None:
        """The state stream's real period: the mean of the last 64 ordinary sample intervals
        (the FC's link budget may stream slower than ``control.state_rate_hz``).  Losses
        are the FC's frames missing by MAVLink sequence number, whatever the rate.  Said once
        when the rate is below 90 % of the configured one."""
        if 0 < dt_us < 1e6:
            self._dts.append(dt_us)
        if len(self._dts) < 64:
            return
        dts = np.array(self._dts, dtype=float)
        self._dts.clear()
        med = float(np.median(dts))
        # the mean of the intervals short of a loss: a budget-thinned stream alternates ticks (2 and 4 ms)
        self.state_period_us = float(dts[dts < 3.0 * med].mean())
        hz = 1e6 / self.state_period_us
        want = self.cfg.control.state_rate_hz
        if hz < 0.9 * want and not self._slow_state_reported:
            self._slow_state_reported = True
            text = f"state stream at {hz:.0f} Hz, configured {want:.0f} Hz (FC link budget?)"
            log.warning("%s", text)
            self._statustext(SEV_WARNING, text)

    def _send_actuator_controls(self, time_usec: int, st, cmd, res) -> None:
        """PX4 <= 1.13: per-rotor commands (group 0) and tilt servos (group 1)."""
        controls = self.controls
        n = res.command.shape[0]
        controls[:n] = res.command.tolist()
        self.fc.mav.set_actuator_control_target_send(time_usec, 0, self.sysid, FC_COMPONENT, controls)
        if res.servo is not None:
            servo = res.servo.tolist() + [0.0] * (8 - n)
            self.fc.mav.set_actuator_control_target_send(time_usec, 1, self.sysid, FC_COMPONENT, servo)

    def _send_attitude_thrust(self, time_usec: int, st, cmd, res) -> None:
        """PX4 >= 1.14: attitude + normalised 3-D thrust; ``time_boot_ms`` echoes the state's time."""
        q, thrust = self.attitude_out.setpoint(
            st.R_W_B, cmd.ref.R_W_B, self.core.a_B, cmd.s_ang, res.achieved_wrench[:3]
        )
        send_set_attitude_target(
            self.fc.mav, (time_usec // 1000) & 0xFFFFFFFF, self.sysid, FC_COMPONENT, ATTITUDE_TARGET_MASK, q, thrust
        )

    def _debug_array(self, time_usec: int, out, feet_n) -> None:
        """Controller internals, one DEBUG_FLOAT_ARRAY "align" per cycle, in the tlog only
        (at 500 Hz it would not fit the flight-controller link). Layout: tlog.ALIGN_LAYOUT."""
        ind, core = self.core.ind, self.core
        sat = float(bool(core.last is not None and core.last.saturated))
        head = (
            float(self.sm.state),
            out.cmd.f_ref,
            ind.f_est,
            ind.f_feet,
            float(ind.n_contact),
            ind.beta,
            ind.dcc,
            ind.tilt,
            ind.v_axis,
            out.cmd.s_lin,
            out.cmd.s_ang,
            core.law.last_f_axis,
            sat,
        )
        sent = out.stream and core.last is not None
        self.telemetry.debug_array(
            time_usec,
            head,
            feet_n.tolist(),
            core.w_a.tolist() if sent else None,
            core.last.thrust_n.tolist() if sent else None,
        )

    def _step_without_state(self) -> None:
        """No fresh state: let the machine see the stale link (FAULT, stop streaming)."""
        time_usec, st = self.last_state
        inp = Inputs(
            t=st.t,
            state=st,
            ind=self.core.ind,
            fc_ok=False,
            fc_why=AbortReason.FC_STATE_INVALID if self.state_rejected_last > self.state_last else AbortReason.FC_STALE,
            armed=self.armed,
            offboard=self.offboard,
            feet_ok=self.feet_in.ok(time.monotonic()),
            request=self.commands.request,
            sigterm=self.sigterm,
        )
        self._after_step(self.sm.step(inp))

    def _after_step(self, out) -> None:
        self.out = out
        if out.ack is not None:
            self.commands.answer(*out.ack)
        for ev in out.events:
            log.log(_LOG_LEVEL.get(ev.severity, logging.INFO), "%s", ev.text)
            self.telemetry.statustext(ev.severity, ev.text)
        if out.events:
            self._what.append("state change")
            self.tlog.sync()  # state changes reach the disk
            self.io.submit(self.marker.write, self.sm.state.name, time.time())
        if out.tare:
            self.feet_in.calib.start_tare()
        if out.bias == "start":
            self.core.observer.start_bias()
        elif out.bias == "freeze":
            self.core.observer.freeze_bias()
        if out.reset_contact:
            self.core.feet.reset()
            self.core.slip.reset()
            self.core.delta.reset()
        if out.new_push:
            self.core.new_push()
        if out.tilt_axis_W is not None:
            self.core.tilt_axis_W = out.tilt_axis_W
        if out.push_record is not None:
            rec = out.push_record.as_dict()
            rec["delta"] = _num(self.core.delta.delta())
            lm = self.measuring.last
            if lm is not None and lm.get("t_aligned") is not None and lm["t_aligned"] >= rec["t_push"]:
                rec["measurement"] = {k: lm.get(k) for k in ("index", "measured", "reason", "force_mean_n", "settle_s")}
            if self.pushes is not None:
                self.io.submit(self.pushes.write, json.dumps(rec) + "\n")
        if out.exit:
            self.running = False

    # --------------------------------------------------------------- timers
    def _timers(self, now: float) -> None:
        self.tlog.maybe_flush(now)
        errors = self.tlog.errors + self.io.errors
        if errors != self.tlog_errors_reported:
            self.tlog_errors_reported = errors
            why = self.io.last_error if self.io.errors else self.tlog.last_error
            log.error("log write failed (%d so far): %s", errors, why)
            self._statustext(SEV_ERROR, f"log write failed: {why}"[:100])
        if now >= self.next_status_write:
            self.next_status_write = now + 5.0
            self._write_status()
        # From the loop itself: a stalled loop stops the pings (and the HEARTBEAT below).
        self.notifier.watchdog(now)
        if not self.notifier.ready_sent and self.sm.state != S.BOOT:
            self.notifier.ready(f"links up, {self.sm.state.name}")
        for name in self.params.due(now):
            self.fc.mav.param_request_read_send(self.sysid, FC_COMPONENT, name.encode(), -1)
        if not self.unclean_reported and self.last_state is not None:
            self.unclean_reported = True
            self._statustext(SEV_WARNING, self._unclean_text())
        if now >= self.next_skip_report:
            self.next_skip_report = now + 1.0
            self._report_skips()
        if self.params.done and not self.params_reported:
            self.params_reported = True
            log.log(logging.INFO if self.params.ok else logging.WARNING, "%s", self.params.note)
            self._statustext(SEV_INFO if self.params.ok else SEV_ERROR, self.params.note)
        self.telemetry.heartbeat(now, int(self.sm.state))
        if self.last_state is not None and self.telemetry.values_due(now):
            ind = self.core.ind
            self.telemetry.values(
                ind.t,
                (
                    (b"f_ref", self.sm.f_ref),
                    (b"f_est", ind.f_est),
                    (b"n_contact", float(ind.n_contact)),
                    (b"beta_deg", math.degrees(ind.beta)),
                    (b"dcc_mm", ind.dcc * 1000.0),
                    (b"delta", self.core.delta.delta()),
                    (b"foot_share", ind.foot_min_share),
                    (b"cop_mm", ind.cop_mm),
                    (b"loop_p99", self.timing.answer.quantile(0.99) or 0.0),
                    (b"loop_max", self.timing.window_max()),
                ),
            )
        wrong = self.state_source is not None and self.state_source != STATE_SOURCE[self.cfg.links.fc_state]
        if now >= self.next_interval_req and (now - self.state_last > 1.0 or wrong):
            # Ask for the configured state streams until they flow (and again if they stop).
            self.next_interval_req = now + 2.0
            period_us = 1e6 / self.cfg.control.state_rate_hz
            for msg_id, on in STATE_STREAMS[self.cfg.links.fc_state]:
                self.fc.mav.command_long_send(
                    self.sysid,
                    FC_COMPONENT,
                    M.MAV_CMD_SET_MESSAGE_INTERVAL,
                    0,
                    msg_id,
                    period_us if on else -1,
                    0,
                    0,
                    0,
                    0,
                    0,
                )
        self.feet_in.maybe_reopen(now)

    def _skip_counters(self) -> dict:
        feet = self.feet_in.parser
        return {
            "bad MAVLink frames (fc)": self.bad_mavlink["fc"],
            "bad MAVLink frames (gcs)": self.bad_mavlink["gcs"],
            "invalid state samples": self.decoder.bad,
            "FC frames lost": self.state_lost,
            "ignored commands": self.commands.ignored,
            "bad foot frames": feet.bad_crc + feet.bad_version,
            "foot bytes skipped": feet.skipped_bytes,
            "messages not logged": self.commands.log_limit.suppressed,
        }

    def _report_skips(self) -> None:
        """Once a second at most: what bad input was counted and skipped since the last report."""
        text = self.skips.delta(self._skip_counters())
        if text:
            log.warning("skipped in the last second: %s", text)
            self._statustext(SEV_WARNING, f"skipped: {text}"[:150])

    def _statustext(self, severity: int, text: str) -> None:
        self.telemetry.statustext(severity, text)

    def _say(self, severity: int, text: str) -> None:
        """Log and STATUSTEXT at once (MAV_SEVERITY ``severity``)."""
        log.log(_LOG_LEVEL.get(severity, logging.INFO), "%s", text)
        self.telemetry.statustext(severity, text)

    def status(self) -> dict:
        return {
            "state": self.sm.state.name,
            "cycles": self.cycles,
            "missed": self.missed,
            "feet": self.feet_in.parser.counters(),
            "bad_state": self.decoder.bad,
            "state_lost": self.state_lost,  # FC frames lost on the link (MAVLink sequence gaps)
            "state_rate_hz": round(1e6 / self.state_period_us, 1),
            "bad_commands": self.commands.ignored,
            "bad_mavlink": dict(self.bad_mavlink),
            "messages_not_logged": self.commands.log_limit.suppressed,
            "previous_unclean": self.previous_unclean,
            "tlog": str(self.tlog.path),
            "tlog_messages": self.tlog.messages,
            "tlog_errors": self.tlog.errors,
            "io_errors": self.io.errors,
            "signing": self.commands.counts(),
            "loop": self.timing.as_dict(),
        }


# The state streams asked for per ``links.fc_state`` (message, on): in this order, so that the
# position of a pair arrives before the attitude that completes the sample; the other set is
# switched off (it would only take the link's budget).
STATE_STREAMS = {
    "odometry": (
        (M.MAVLINK_MSG_ID_ODOMETRY, True),
        (M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, False),
        (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, False),
    ),
    "quaternion_position": (
        (M.MAVLINK_MSG_ID_ODOMETRY, False),
        (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, True),
        (M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, True),
    ),
}

STATE_SOURCE = {"odometry": "ODOMETRY", "quaternion_position": "ATTITUDE_QUATERNION"}

# MAV_SEVERITY to logging levels: aborts and faults show as warnings and worse in the journal.
_LOG_LEVEL = {0: logging.CRITICAL, 1: logging.CRITICAL, 2: logging.CRITICAL, 3: logging.ERROR, 4: logging.WARNING}


def _num(x: float):
    return x if math.isfinite(x) else None


__all__ = ["Daemon", "S"]
