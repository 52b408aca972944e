"""The daemon: one single-threaded event loop (DESIGN §9 on the GIL), composed of parts
that own their state (docs/architecture.md, "One control cycle").

Each new flight-controller state sample runs one control cycle:
observer and contact indicators -> state machine -> hybrid law ->
allocation -> one setpoint echoing the sample's time (the output mode
``links.fc_output`` names, :mod:`.outputs`).  Foot frames are read before the state in the
same wake-up.  Housekeeping (:mod:`.housekeeping`: telemetry, heartbeats, parameter and
stream requests, status) runs on the monotonic clock at its own rates; nothing in the
cycle's path waits.

The parts: :class:`.ports.Ports` (links and selector), :class:`.intake.StateIntake`
(what comes in), :class:`~align_agent.control.core.ControlCore` and
:class:`.state_machine.Machine` (the cycle), the output mode, :class:`.measure.MeasureDriver`,
:class:`.pushlog.PushLog`, :class:`.housekeeping.Housekeeping`.  Every part reports through
:meth:`Daemon.say`.
"""

from __future__ import annotations

import gc
import logging
import signal
import time
from pathlib import Path

import numpy as np

from ..config.model import Config
from ..control.core import ControlCore
from ..wire import SEV_WARNING, TEMPORARILY_REJECTED, S
from .commands import CommandGate
from .feet_link import FeetInput, FeetPort
from .housekeeping import Housekeeping
from .instrument import make_trigger
from .intake import StateIntake
from .io_worker import IoWorker, log_off_thread
from .machine_io import INTERACTION, PUSHING, Inputs, Request, RequestKind
from .mavlink_io import COMPONENT, FC_COMPONENT, open_link
from .measure import MachineView, MeasureDriver
from .notify import Notifier
from .outputs import make_output
from .params_check import ParamCheck
from .ports import FEET, Ports
from .pushlog import PushLog
from .reasons import AbortReason
from .state_machine import Machine
from .telemetry import Telemetry
from .timing import LoopTiming
from .tlog import NullTlog, TlogWriter

log = logging.getLogger("align_agent")

# MAV_SEVERITY to logging levels: aborts and faults show as warnings and worse in the journal.
_LOG_LEVEL = {0: logging.CRITICAL, 1: logging.CRITICAL, 2: logging.CRITICAL, 3: logging.ERROR, 4: logging.WARNING}


class Daemon:
    """The daemon process's loop (:meth:`run`), or one wake-up at a time (:meth:`wake`, as
    the harness's core stack drives it, ``hil/stack.py``).

    ``connect(url, sysid)`` opens a MAVLink link (:class:`.ports.Ports`); ``open_feet(port,
    baud)`` the foot sensors' port (:class:`.feet_link.FeetPort`); ``clock()`` is the
    monotonic time in s that staleness, timeouts and housekeeping are judged on (the
    harness's core stack passes its simulated time, so a run in lockstep sees the clock
    a vehicle would).
    """

    fc_component = FC_COMPONENT

    def __init__(
        self, cfg: Config, log_dir: str | None = None, connect=open_link, open_feet=FeetPort, clock=time.monotonic
    ):
        self.cfg = cfg
        self.clock = clock
        sysid = cfg.mavlink.system_id
        self.core = ControlCore(cfg)
        self.sm = Machine(cfg, self.core.a_B)
        self.log_dir = Path(log_dir or cfg.logging.dir)
        self.io = IoWorker()  # every file the loop writes is written on this thread
        self.pushes = PushLog(self.log_dir, self.io.submit)
        self.tlog = (
            TlogWriter(
                self.log_dir / time.strftime("flight-%Y%m%d-%H%M%S.tlog"),
                keep_bytes=int(cfg.logging.max_total_mb * 2**20),
                io=self.io,
            )
            if cfg.logging.tlog
            else NullTlog()
        )
        if self.tlog.pruned:
            log.info("old tlogs deleted (logging.max_total_mb): %s", ", ".join(self.tlog.pruned))
        if not self.tlog.enabled:
            log.warning("no tlog: logging.tlog is false (this flight leaves no MAVLink log)")
        # Every message out goes to the tlog too.
        self.ports = Ports(cfg, self._log_out if self.tlog.enabled else None, connect)
        self.telemetry = Telemetry(self.ports.links, self.tlog, sysid)
        self.commands = CommandGate(cfg, sysid, self.log_dir, clock)
        self.params = ParamCheck(cfg)
        self.intake = StateIntake(cfg, self.params, self.commands, self.tlog, self.say, clock)
        self.feet_in = FeetInput(cfg, self.ports.register_feet, self.ports.unregister, log, open_feet)
        self.output = make_output(cfg, self.core.a_B)
        self.notifier = Notifier()
        self.timing = LoopTiming(cfg.logging.pause_warn_ms)
        self.measuring = MeasureDriver(
            cfg.measure,
            make_trigger(cfg.measure, self._fc_command),
            self.say,
            self.telemetry.named_int,
            self.io.submit,
            self.log_dir / "measurements.jsonl",
        )
        if self.measuring.open_error is not None:
            log.error("measurements not logged: %s", self.measuring.open_error)
        self._release = Request(RequestKind.RELEASE)  # the one a finished measurement asks for
        self.house = Housekeeping(self, self.log_dir)
        self.sigterm = False
        self.running = True
        self.tare_failed = ""
        self.cycles = 0
        self._log_listener = None

    @property
    def fc(self):
        """The flight controller's link."""
        return self.ports.fc

    @property
    def links(self) -> list:
        return self.ports.links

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
        self.start()
        while self.running:
            self.poll(0.01)
        self.close()
        return 0

    def start(self) -> None:
        """Say that it is up (and whether the previous run ended uncleanly): before the first wake-up."""
        cfg = self.cfg
        log.info("align-agent up: system %d component %d, fc %s", cfg.mavlink.system_id, COMPONENT, cfg.links.fc)
        if self.house.previous_unclean is not None:
            log.warning("%s", self.house.unclean_text())

    def close(self) -> None:
        """Save, flush and close everything the daemon opened (the end of :meth:`run`)."""
        self.notifier.stopping()
        self.commands.save()
        self.pushes.close()
        self.measuring.close()
        self.tlog.close()
        self.house.write_status()
        self.io.close()
        self.house.marker.clear()
        log.info("align-agent stopped after %d cycles (%d state samples skipped)", self.cycles, self.intake.missed)
        if self._log_listener is not None:
            self._log_listener.stop()
        if self.feet_in.port is not None:
            self.feet_in.port.close()
        self.ports.close()

    def poll(self, timeout: float) -> None:
        """One wake-up of the loop: whatever arrived within ``timeout`` s, then housekeeping."""
        self.wake(self.ports.ready(timeout))

    def wake(self, sources) -> None:
        """One wake-up on ``sources`` (:data:`.ports.FEET` and the links with data)."""
        self.timing.begin()
        self._handle(sources)
        self.house.run(self.clock())
        warn = self.timing.end()
        if warn is not None:
            self.say(SEV_WARNING, warn)

    def _handle(self, sources) -> None:
        latest = None
        # Feet first: a state sample in the same wake-up must see this foot data.
        if FEET in sources and self.feet_in.port is not None:
            self._read_feet()
        for src in sources:
            if src is not FEET:
                latest = self.intake.read(src, latest, src is self.ports.fc)
        if latest is not None:
            self._cycle(*latest)
        elif self.intake.stale(self.clock()):
            self._step_without_state()
        elif self.commands.pending is not None and self.intake.last_state is None:
            self.commands.answer(TEMPORARILY_REJECTED, "rejected: no flight-controller state yet")

    def _log_out(self, msg, *args) -> None:
        self.tlog.write(bytes(msg.get_msgbuf()))

    def _on_signal(self, signum, frame) -> None:
        self.sigterm = True
        if self.sm.state not in INTERACTION:
            self.running = False

    def _read_feet(self) -> None:
        failure = self.feet_in.read(self.clock())
        if not failure:
            return
        if self.feet_in.calib.calibrated:
            self.tare_failed = failure  # the machine decides (HANDOVER back to FREE_FLIGHT)
            return
        # Never calibrated (the start-up tare): without offsets nothing can fly an
        # interaction, so try again rather than wait in BOOT for ever.
        if self.commands.log_limit.allow(self.clock()):
            log.warning("start-up tare implausible (%s); taring again", failure)
        self.feet_in.calib.start_tare()

    # --------------------------------------------------------------- cycle
    def _cycle(self, time_usec: int, st) -> None:
        """Sense, decide, act: one state sample's cycle (docs/architecture.md)."""
        now = self.clock()
        self.intake.accept(time_usec, st, now)
        core = self.core
        feet_n = np.array(self.feet_in.forces())
        ind = core.sense(st, feet_n, self.feet_in.rates())
        inp = Inputs(
            t=st.t,
            state=st,
            ind=ind,
            fc_ok=True,
            armed=self.intake.armed,
            offboard=self.intake.offboard,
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
            self.output.send(self.ports.fc, time_usec, st, out.cmd, res)
            self.timing.answered()
        self.timing.what.append("cycle")
        self.cycles += 1
        self._after_step(out)
        if self.tlog.enabled:
            self._debug_array(time_usec, out, feet_n)

    def _machine_view(self) -> MachineView:
        sm = self.sm
        end = sm.push.end_reason if sm.push is not None else None
        return MachineView(sm.state.name, sm.state in PUSHING, sm.state == S.ALIGNED, sm.f_target, end)

    def _fc_command(self, command: int, params) -> None:
        self.ports.fc.mav.command_long_send(self.cfg.mavlink.system_id, FC_COMPONENT, command, 0, *params)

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
        time_usec, st = self.intake.last_state
        inp = Inputs(
            t=st.t,
            state=st,
            ind=self.core.ind,
            fc_ok=False,
            fc_why=AbortReason.FC_STATE_INVALID if self.intake.rejected_since_last() else AbortReason.FC_STALE,
            armed=self.intake.armed,
            offboard=self.intake.offboard,
            feet_ok=self.feet_in.ok(self.clock()),
            request=self.commands.request,
            sigterm=self.sigterm,
        )
        self._after_step(self.sm.step(inp))

    def _after_step(self, out) -> None:
        """What the machine's output asks of the other parts."""
        if out.ack is not None:
            self.commands.answer(*out.ack)
        for ev in out.events:
            self.say(ev.severity, ev.text)
        if out.events:
            self.timing.what.append("state change")
            self.tlog.sync()  # state changes reach the disk
            self.io.submit(self.house.marker.write, self.sm.state.name, time.time())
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
            self.pushes.write(out.push_record, self.core.delta.delta(), self.measuring.last)
        if out.exit:
            self.running = False

    # ------------------------------------------------------------ reports
    def say(self, severity: int, text: str) -> None:
        """Log and STATUSTEXT at once (MAV_SEVERITY ``severity``): how every part reports."""
        log.log(_LOG_LEVEL.get(severity, logging.INFO), "%s", text)
        self.telemetry.statustext(severity, text)

    def skip_counters(self) -> dict:
        feet, i = self.feet_in.parser, self.intake
        return {
            "bad MAVLink frames (fc)": i.bad_mavlink["fc"],
            "bad MAVLink frames (gcs)": i.bad_mavlink["gcs"],
            "invalid state samples": i.decoder.bad,
            "FC frames lost": i.state_lost,
            "ignored commands": self.commands.ignored,
            "bad foot frames": feet.bad_crc + feet.bad_version,
            "foot bytes skipped": feet.skipped_bytes,
            "messages not logged": self.commands.log_limit.suppressed,
        }

    def status(self) -> dict:
        i = self.intake
        return {
            "state": self.sm.state.name,
            "cycles": self.cycles,
            "missed": i.missed,
            "feet": self.feet_in.parser.counters(),
            "bad_state": i.decoder.bad,
            "state_lost": i.state_lost,  # FC frames lost on the link (MAVLink sequence gaps)
            "state_rate_hz": round(1e6 / i.state_period_us, 1),
            "bad_commands": self.commands.ignored,
            "bad_mavlink": dict(i.bad_mavlink),
            "messages_not_logged": self.commands.log_limit.suppressed,
            "previous_unclean": self.house.previous_unclean,
            "tlog": str(self.tlog.path) if self.tlog.enabled else None,
            "tlog_messages": self.tlog.messages,
            "tlog_errors": self.tlog.errors,
            "io_errors": self.io.errors,
            "signing": self.commands.counts(),
            "loop": self.timing.as_dict(),
        }


__all__ = ["FEET", "Daemon", "S"]
