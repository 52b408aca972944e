"""The harness loop: physics, fake flight controller and foot MCU together.

Lockstep (default): after sending the state for time t, wait for the
companion's setpoint whose ``time_usec`` echoes t, then advance the physics
by one state period with it; runs as fast as the daemon answers and is
deterministic per seed.  Lockstep engages only while a companion streams
setpoints (one received within the last second of wall time); otherwise,
and in real-time mode, the loop is paced by the wall clock and applies the
latest setpoint whenever it arrives.

A disarmed vehicle stays where it is, as if on a stand; the harness has no
floor.
"""

from __future__ import annotations

import math
import select
import selectors
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from align_agent.px4 import px4_params, write_params
from align_agent.wire import PX4_OFFBOARD

from .fc import FC_OUTPUT, PX4_MAIN, FakeFlightController
from .feet_mcu import FootMcu, MemoryFootMcu
from .hold import HoldController
from .link_budget import LinkBudget
from .links import MemoryLink, PtyLink, UdpServerLink
from .links import mavlink2 as mav
from .params import default_params_dir, read_params
from .physics.body import quat_to_rot
from .physics.engines import make_plant
from .scenario import Scenario, write_daemon_config
from .sensors import PressureSensors, StateEstimate
from .sim_parts import DAEMON_STATES, CommandSteps, DaemonView, LatencyProbe, Pacing, Sensing, StatePeriod
from .truth import TruthLog, outcome_figures

_NAN9 = [math.nan] * 9
# The MAVLink instance a companion link is on: TELEM2 serial (MAV_1) or Ethernet (MAV_2).
RATE_PARAM = {"serial": "MAV_1_RATE", "udp": "MAV_2_RATE"}
LOCKSTEP_STALE_S = 1.0  # s: staleness limits written for the daemon in lockstep runs
SOCKET_POLL_TICKS = 10  # lockstep: ticks between two polls of the ground station's socket


@dataclass
class Endpoints:
    daemon_url: str
    gcs_url: str
    feet_pty: str
    daemon_config: str | None = None

    def as_dict(self) -> dict:
        return dict(self.__dict__)


_COMPANION_LINKS = {"pty": PtyLink, "memory": MemoryLink, "udp": UdpServerLink}


def _links(transport: str, sysid: int) -> dict:
    """The companion link on ``transport`` (any other name: UDP) and the ground station's (UDP)."""
    companion = _COMPANION_LINKS.get(transport, UdpServerLink)
    return {"companion": companion("companion", sysid, 1), "gcs": UdpServerLink("gcs", sysid, 1)}


class Harness:
    def __init__(
        self,
        scn: Scenario,
        transport: str = "udp",
        realtime: bool = False,
        out_dir: Path | None = None,
        lockstep_timeout: float = 0.25,
        autostart: bool = False,
    ):
        self.scn = scn
        cfg = scn.config
        seeds = np.random.SeedSequence(scn.seed).spawn(6)
        r_plant, r_est, r_feet = (np.random.default_rng(s) for s in seeds[:3])
        self.plant = make_plant(cfg, scn, r_plant)
        self.sensing = Sensing(
            StateEstimate(scn.noise, r_est),
            PressureSensors(cfg.feet.gain_n_per_count, scn.noise, r_feet),
            1.0 / scn.rates.feet_hz,
            seeds[3:],
        )
        self.period = StatePeriod(scn.rates)
        self.pacing = Pacing(realtime, lockstep_timeout)
        # The daemon times a measurement window on the state's clock, its instrument process
        # answers in wall time: a lockstep run with one must not outrun the wall clock.
        self.pacing.wall_paced = cfg.measure.trigger == "command"
        self.out_dir = Path(out_dir) if out_dir else None
        self.links = _links(transport, cfg.mavlink.system_id)
        self.feet = MemoryFootMcu() if transport == "memory" else FootMcu()
        self.params_file = self._params_file(scn, out_dir)
        self.fc, self.link_budget = self._flight_controller(transport)
        self.state_sent = False  # a state sample went to the companion this tick
        self.hold = HoldController(cfg)
        self.truth = TruthLog()
        # select(2), not epoll: epoll_wait counts its timeout in whole milliseconds and
        # Python rounds it up, so pacing a 1 ms period with it overslept by up to 1 ms and
        # the harness then caught up by skipping states (32 % at 1 kHz, 5 % at 500 Hz).
        self.sel = selectors.SelectSelector()
        for name, link in self.links.items():
            if link.fileno() is not None:  # a memory link is read every service instead
                self.sel.register(link.fileno(), selectors.EVENT_READ, name)
        if self.feet.master is not None:
            self.sel.register(self.feet.master, selectors.EVENT_READ, "feet")
        self.t = 0.0
        self.est = None
        self.ticks = 0
        self.t_ready: float | None = None  # sim time of the companion's first setpoint
        self.probe = LatencyProbe()  # measure_latency
        self.daemon = DaemonView()
        self.autostart = autostart
        self.steps = CommandSteps()
        # The core stack (hil.stack): one wake-up of the in-process daemon after each tick.
        self.companion_step = None
        self.feet_sent = False

    def _flight_controller(self, transport: str) -> tuple[FakeFlightController, LinkBudget]:
        """The fake FC with the scenario's parameters, velocity frame and firmware, and the
        companion link's byte budget (PX4's MAVLink instance on that link)."""
        scn, cfg = self.scn, self.scn.config
        params = read_params(self.params_file)
        for name, value in scn.fc.param_overrides:
            params[name].value = value
        vframe = mav.MAV_FRAME_LOCAL_NED if scn.fc.velocity_frame == "local" else mav.MAV_FRAME_BODY_FRD
        kind = scn.fc.link if scn.fc.link != "auto" else ("serial" if transport == "pty" else "udp")
        budget = LinkBudget(
            kind,
            int(params["SER_TEL2_BAUD"].value) if "SER_TEL2_BAUD" in params else 921600,
            int(params[RATE_PARAM[kind]].value) if RATE_PARAM[kind] in params else 0,
        )
        fc = FakeFlightController(
            params,
            self.links,
            len(cfg.vehicle.rotors),
            self.period.state_hz,
            cfg.mavlink.system_id,
            vframe,
            firmware=scn.fc.firmware,
            budgets={"companion": budget},
        )
        return fc, budget

    @property
    def cfg(self):
        return self.scn.config

    @property
    def unselected(self) -> list[str]:
        """Links without a descriptor to select on (the core stack's memory link): read every service."""
        return [name for name, link in self.links.items() if link.fileno() is None]

    @property
    def state_hz(self) -> float:
        return self.period.state_hz

    @property
    def dt_state(self) -> float:
        """s, one state period."""
        return self.period.dt_state

    # ---------------------------------------------------------------- set-up
    @staticmethod
    def _params_file(scn: Scenario, out_dir: Path | None) -> Path:
        """The file the fake serves: the scenario's, or for ``px4-1.15`` a file without the
        allocator's geometry replaced by ``align-agent px4-params`` output for the config (as
        an integrator would load it), written beside the run's other files."""
        path = default_params_dir() / scn.fc.params_file
        if scn.fc.firmware != "px4-1.15" or "CA_ROTOR_COUNT" in read_params(path):
            return path
        rows = px4_params(scn.config, "1.15")
        where = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix="align-hil-params-"))
        where.mkdir(parents=True, exist_ok=True)
        out = where / "px4-v1.15-generated.params"
        write_params(rows, out, "1.15", f"{len(scn.config.vehicle.rotors)}-rotor vehicle ({scn.name})")
        return out

    def endpoints(self) -> Endpoints:
        return Endpoints(self.links["companion"].url, self.links["gcs"].url, self.feet.port)

    def write_daemon_config(self, path: Path, log_dir: str | None = None, tlog: bool = True) -> Path:
        """The daemon's config for this run (``tlog`` false: ``logging.tlog`` off)."""
        ep = self.endpoints()
        links = {
            "fc": ep.daemon_url,
            "feet_port": ep.feet_pty,
            "feet_baud": self.cfg.links.feet_baud,
            "fc_output": FC_OUTPUT[self.scn.fc.firmware],
        }
        overrides = (self.scn.raw.get("config_overrides") or {}).get("links") or {}
        if self.link_budget.kind == "serial" and "fc_state" not in overrides:
            # What the README tells an integrator on a serial link: ODOMETRY at 500 Hz does not
            # fit 921600 baud (122 kB/s against PX4's 46 kB/s), the compact pair does.
            links["fc_state"] = "quaternion_position"
        extra = None
        if not self.pacing.realtime:
            # Lockstep: the daemon's staleness limits run on its wall clock, which in lockstep
            # measures how the two processes were scheduled, not the links (a loaded CI core
            # stalled a foot frame past 50 ms and aborted pushes with feet-stale).  Real-time
            # runs, where staleness means something (the fault tests), keep the configured ones.
            c = self.cfg
            links["fc_stale_after"] = max(c.links.fc_stale_after, LOCKSTEP_STALE_S)
            extra = {"feet": {"stale_after": max(c.feet.stale_after, LOCKSTEP_STALE_S)}}
        cmd = list(((self.scn.config_raw.get("measure") or {}).get("command")) or [])
        if cmd and cmd[0] == "python":
            # The scenario's instrument runs with the harness's interpreter (its venv), not a bare "python".
            extra = {**(extra or {}), "measure": {"command": [sys.executable, *cmd[1:]]}}
        if not tlog:
            extra = {**(extra or {}), "logging": {"tlog": False}}
        return write_daemon_config(self.scn, Path(path), links, log_dir, params_file=str(self.params_file), extra=extra)

    # ------------------------------------------------------------------ loop
    def service(self, timeout: float = 0.0, sockets: bool = True) -> None:
        """Handle whatever arrived on the links (waiting up to ``timeout`` s); with
        ``sockets`` false only the memory links (the core stack's companion)."""
        if sockets:
            for link in self.links.values():
                link.flush()
            for key, _ in self.sel.select(timeout):
                name = key.data
                if name == "feet":
                    self.feet.drain_input()
                    continue
                self._handle(name, self.links[name].recv())
        for name in self.unselected:
            self._handle(name, self.links[name].recv())
        self._note_setpoints()

    def _handle(self, link: str, msgs: list) -> None:
        for msg in msgs:
            self._observe(link, msg)
            self.fc.handle(link, msg, self.t)

    def _observe(self, link: str, msg) -> None:
        """What the companion says about itself (:class:`DaemonView`)."""
        if link == "companion":
            self.daemon.observe(msg, self.t)

    def _note_setpoints(self) -> None:
        if self.pacing.setpoints_seen(self.fc.sp.count) and self.t_ready is None:
            self._on_companion_ready()

    def _on_companion_ready(self) -> None:
        """The companion streams: from here on the run is deterministic per seed.

        How long the harness idled before depends on the wall clock, so every
        noise stream restarts from the seed now (the vehicle sat still, so
        nothing physical depended on them).
        """
        self.t_ready = self.t
        self.sensing.restart(self.plant, self.t)
        # The 1 Hz HEARTBEAT (armed, mode) from here on too: the companion learns of the
        # arming at the same sim time, run after run.
        self.fc.next_heartbeat = self.t
        self.fc._event(self.t, "companion streaming")

    def _autostart(self) -> None:
        """``--autostart``: arm 0.5 s and enter OFFBOARD 1 s after the companion streams."""
        if self.t_ready is None:
            return
        fc = self.fc
        if not fc.armed and self.t >= self.t_ready + 0.5 and not fc.events_has("armed"):
            fc.armed = True
            fc.hold_engage_requested = True
            fc._event(self.t, "armed")
        if fc.armed and not fc.offboard and self.t >= self.t_ready + 1.0 and not fc.events_has("mode main=6"):
            fc.main_mode, fc.sub_mode = PX4_OFFBOARD, 0
            fc._event(self.t, "mode main=6 sub=0")

    @property
    def lockstep(self) -> bool:
        return self.pacing.lockstep

    def tick(self, spaced: bool = False) -> None:
        """One state period: physics, feet frames, state streams, truth.

        ``spaced`` (real time): the companion's state is skipped when the previous one
        went out less than half a period ago (wall clock). A harness that fell behind
        then catches up without sending states back to back, which the daemon would
        see in one wake-up and control on the newer only. PX4's stream scheduler
        (``MavlinkStream::update``) is less strict: it keeps the average rate, so after
        a late send the next goes out on its own slot, at most once per pass of its
        main loop. Skips are counted (``states_skipped_late``)."""
        fc, plant = self.fc, self.plant
        if fc.hold_engage_requested:
            p, _, q, _ = plant.reference_pose()
            self.hold.engage(p, quat_to_rot(q))
            fc.hold_engage_requested = False
        armed = fc.armed
        if armed and not fc.offboard and self.est is not None:
            _, p, v, q, w = self.est
            self.hold.command(p, v, quat_to_rot(q), w)
        tk = self.period
        if not armed:
            plant.on_stand(tk.dt_state)
        else:
            applied = fc.control(self.est, tk.dt_state) if fc.offboard else self.hold.last
            plant.step(tk.dt_state / tk.n_phys, applied, True, tk.n_phys)
            self.steps.applied(plant.t, applied)
        if not armed:
            self.steps.idle()
        if fc.px4 is not None and not (armed and fc.offboard):
            fc.px4.reset()  # PX4 resets the rate integrator while disarmed; the hold flies its own
        self.t = plant.t
        sent_feet = False
        for t_sample, raw, status in self.sensing.feet_frames(self.t, plant):
            self.feet.send(int(round(t_sample * 1e6)), raw, status)
            sent_feet = True
        self.feet_sent = sent_feet and self.feet.unread() > 0  # the core stack's "feet port readable"
        if sent_feet and not spaced and self.companion_step is None and self.lockstep:
            self._feet_barrier()
        pose = plant.reference_pose()
        self.est = self.sensing.estimator.sample(self.t, *pose)
        fc.check_failsafe(self.t)
        # The companion's state first: the rest overlaps with its computation.
        send_state = self.pacing.may_send_state(spaced, tk.dt_state)
        if send_state:
            told = self.sensing.told(self.est)
            self.state_sent = fc.emit(self.t, told, ("companion",)) > 0
            self.links["companion"].flush()
            if getattr(self.links["companion"], "peer", True) is not None:
                self.probe.sent(int(round(self.t * 1e6)), self.pacing.last_state_wall)
        else:
            self.state_sent = False
        fc.emit(self.t, self.est, ("gcs",))
        fc.heartbeat(self.t)
        self._record(armed, pose)
        self.ticks += 1

    def _record(self, armed: bool, pose) -> None:
        """One row of ground truth (:data:`hil.truth.COLUMNS`); ``pose``: the plant's
        ``reference_pose()`` this tick."""
        pl = self.plant
        s = pl.state
        R = pl.R_W_B.tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
        tr = pl.last
        ax, ay, az = pl.a_B.tolist()
        axis = (r00 * ax + r01 * ay + r02 * az, r10 * ax + r11 * ay + r12 * az, r20 * ax + r21 * ay + r22 * az)
        beta, gap, cps, pen, dcc = _surface_figures(pl, R, axis) if pl.surface is not None else _NO_SURFACE
        p, v, _, w = pose
        fa = pl.foot_axis_forces()
        fcx, fcy, fcz = tr.contact_force_W.tolist()
        fax = -(fcx * axis[0] + fcy * axis[1] + fcz * axis[2])
        self.truth.add(
            [
                self.t,
                *p.tolist(),
                *v.tolist(),
                *s.q,
                *w.tolist(),
                *tr.feet_fn.tolist(),
                *fa.tolist(),
                fcx,
                fcy,
                fcz,
                fax,
                *tr.tau_d_W.tolist(),
                *tr.feet_sliding.tolist(),
                *tr.feet_slip_m.tolist(),
                beta,
                dcc,
                gap,
                *cps,
                pen,
                *tr.feet_fn_peak.tolist(),
                tr.fn_sum_peak,
                float(armed),
                float(self.fc.offboard),
                float(pl.crashed),
                float(self.daemon.state),
            ]
        )

    def _feet_barrier(self, timeout: float = 0.02) -> None:
        """Lockstep: let the daemon read this period's foot frames before the state goes out.
        Two fds (pty, UDP) race otherwise, and which one the daemon's wake-up saw first
        decided whether a cycle had the newest foot data: runs of the same seed differed."""
        end = time.monotonic() + timeout
        while self.feet.unread() > 0 and time.monotonic() < end:
            time.sleep(0)
        if self.feet.unread() > 0:
            self.pacing.feet_barrier_misses += 1

    def wait_for_setpoint(self) -> bool:
        """Lockstep: wait (servicing links) for the setpoint that echoes the last state."""
        want = int(round(self.t * 1e6))
        start = time.monotonic()
        deadline = start + self.pacing.timeout
        link = self.links["companion"]
        fast = isinstance(link, UdpServerLink)
        try:
            while True:
                # >= want - 999: the compact state pair carries milliseconds only.
                if self.fc.sp.time_usec >= want - 999:
                    return True
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                if fast:
                    # Wake-up latency dominates lockstep speed on this machine: spin on
                    # non-blocking receives for a short while before blocking in select.
                    msgs = link.recv_one()
                    if not msgs and time.monotonic() - start > self.pacing.spin_s:
                        ready, _, _ = select.select((link.sock,), (), (), min(left, 0.02))
                        msgs = link.recv_one() if ready else None
                        if msgs is None:
                            self.service(0.0)
                            continue
                    for msg in msgs:
                        self._observe("companion", msg)
                        self.fc.handle("companion", msg, self.t)
                    self._note_setpoints()
                else:
                    self.service(min(left, 0.05))
        finally:
            self.pacing.wait_wall += time.monotonic() - start

    def run(self, duration: float | None = None, stop=lambda: False, on_tick=None) -> None:
        """Run until ``duration`` s of sim time, or ``stop()`` returns true."""
        self.pacing.wall_start = time.monotonic()
        if self.companion_step is not None:
            self._run_in_process(duration, stop, on_tick)
            return
        wall_t0, sim_t0 = self.pacing.wall_start, self.t
        while not stop() and (duration is None or self.t < duration - 1e-9):
            lockstep = self.lockstep
            if not lockstep or self.ticks % SOCKET_POLL_TICKS == 0:
                self.service(0.0)  # ground station, feet input; lockstep polls the companion itself
            if self.autostart:
                self._autostart()
            self.tick(spaced=not lockstep)
            if on_tick is not None:
                on_tick(self)
            if lockstep and self.state_sent:  # a tick the link budget left without a state: nothing to answer
                self.pacing.ticks += 1
                if not self.wait_for_setpoint():
                    self.pacing.misses += 1
                while (lag := self.pacing.wall_lag(self.t)) > 0.0:
                    self.service(lag)
                wall_t0, sim_t0 = time.monotonic(), self.t  # re-anchor real-time pacing
            else:
                # Real-time pacing: service the links until the wall clock catches up.
                while True:
                    ahead = (self.t - sim_t0) - (time.monotonic() - wall_t0)
                    if ahead <= 0:
                        break
                    self.service(ahead)

    def _run_in_process(self, duration: float | None, stop, on_tick) -> None:
        """The core stack: each tick, one wake-up of the daemon on what the tick sent, then
        its answer; lockstep from the first tick, with no clock but the simulation's."""
        streaming = False
        while not stop() and (duration is None or self.t < duration - 1e-9):
            if self.autostart:
                self._autostart()
            self.tick()
            if on_tick is not None:
                on_tick(self)
            self.companion_step()
            # The ground station's socket as often as the full stack's lockstep polls it.
            self.service(0.0, sockets=self.ticks % SOCKET_POLL_TICKS == 0)
            while (lag := self.pacing.wall_lag(self.t)) > 0.0:
                self.service(lag)
            if not self.state_sent:
                continue
            answered = self.fc.sp.time_usec >= int(round(self.t * 1e6)) - 999
            if streaming:  # as the full stack counts: while the companion streams
                self.pacing.ticks += 1
                self.pacing.misses += not answered
            streaming = answered

    def measure_latency(self) -> None:
        """Record, for every state sent to the companion, the wall time until the setpoint that
        echoes its ``time_usec`` arrives (``probe``, :class:`LatencyProbe`)."""
        self.probe.start()
        self.fc.on_setpoint = self.probe.answered

    # ---------------------------------------------------------------- faults
    def toggle_companion_link(self) -> None:
        link = self.links["companion"]
        link.enabled = not link.enabled
        self.fc._event(self.t, "companion link " + ("restored" if link.enabled else "cut"))

    def toggle_feet(self) -> None:
        self.feet.unplugged = not self.feet.unplugged
        self.fc._event(self.t, "feet " + ("unplugged" if self.feet.unplugged else "plugged in"))

    # --------------------------------------------------------------- results
    def figures(self) -> dict:
        n_W = self.plant.surface.n_W if self.plant.surface is not None else None
        out = outcome_figures(self.truth, n_W, self.cfg.limits.slip_distance)
        wall = time.monotonic() - self.pacing.wall_start if self.pacing.wall_start else 0.0
        out.update(
            crashed=bool(self.plant.crashed),
            crash_reason=self.plant.crash_reason,
            sim_time_s=round(self.t, 6),
            wall_time_s=round(wall, 3),
            realtime_factor=round(self.t / wall, 2) if wall > 0 else None,
            lockstep_ticks=self.pacing.ticks,
            lockstep_misses=self.pacing.misses,
            feet_barrier_misses=self.pacing.feet_barrier_misses,
            lockstep_wait_s=round(self.pacing.wait_wall, 3),
            surface_tilt_deg=math.degrees(self.plant.surface_tilt_rad),
            attitude_bias_deg=self.sensing.estimator.bias_deg,
            fc_events=list(self.fc.events),
            setpoints_received=self.fc.sp.count,
            setpoints_ignored=self.fc.sp.ignored,
            link={
                "kind": self.link_budget.kind,
                "datarate_bytes_s": self.link_budget.datarate,
                "rate_mult": round(self.fc.rate_mult["companion"], 4),
                "state_hz": round(
                    max(
                        self.fc.stream_hz("companion", m)
                        for m in (mav.MAVLINK_MSG_ID_ODOMETRY, mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION)
                    ),
                    2,
                ),
            },
            fc_firmware=self.fc.firmware,
            setpoint_span_s=round(self.fc.sp.sim_t - self.fc.sp.first_t, 4) if self.fc.sp.count else 0.0,
            bad_frames={k: link.bad_frames for k, link in self.links.items()},
            tx_dropped_frames={k: getattr(link, "tx_dropped_frames", 0) for k, link in self.links.items()},
            tx_dropped_last={k: getattr(link, "tx_dropped_last", 0) for k, link in self.links.items()},
        )
        return out

    def save_truth(self, path: Path) -> Path:
        n_W = self.plant.surface.n_W if self.plant.surface is not None else np.full(3, np.nan)
        self.truth.save(
            path,
            {
                "scenario": self.scn.name,
                "seed": self.scn.seed,
                "surface_n_W": n_W,
                "state_hz": self.period.state_hz,
            },
        )
        return path

    def close(self) -> None:
        try:
            self.sel.close()
        except Exception:
            pass
        for link in self.links.values():
            link.close()
        self.feet.close()


_NO_SURFACE = (math.nan, math.nan, _NAN9, 0.0, math.nan)


def _surface_figures(pl, R: list, axis: tuple) -> tuple:
    """Ground truth against the plant's surface, from its state, ``R`` (rows) and the EE axis
    in W: the tilt ``beta`` (rad), the tip circle's ``gap`` (m), each foot's contact point on
    the plane (9 values, m), the deepest penetration (m) and ``dcc`` over the touching feet
    (m; NaN with none).  Python floats: a handful of 3-vectors, cheaper than numpy calls."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    nx, ny, nz = pl.surface.n_W.tolist()
    Px, Py, Pz = pl.surface.P_W.tolist()
    px, py, pz = pl.state.p_W.tolist()
    beta = math.acos(max(-1.0, min(1.0, -(axis[0] * nx + axis[1] * ny + axis[2] * nz))))
    h0 = (px - Px) * nx + (py - Py) * ny + (pz - Pz) * nz  # the CoM above the surface
    n_B = (r00 * nx + r10 * ny + r20 * nz, r01 * nx + r11 * ny + r21 * nz, r02 * nx + r12 * ny + r22 * nz)
    cx, cy, cz = pl.cc_B.tolist()
    gap = h0 + cx * n_B[0] + cy * n_B[1] + cz * n_B[2]  # tip-circle centre above the surface
    # Each foot's contact point on the plane and its penetration (geometry, not the force model).
    r = pl.feet.r
    cps, pen = [], 0.0
    for fx, fy, fz in pl.feet.c_B.tolist():
        pen = max(pen, r - (h0 + fx * n_B[0] + fy * n_B[1] + fz * n_B[2]))
        cps += (
            px + r00 * fx + r01 * fy + r02 * fz - r * nx,
            py + r10 * fx + r11 * fy + r12 * fz - r * ny,
            pz + r20 * fx + r21 * fy + r22 * fz - r * nz,
        )
    rows = [
        abs((cx - fx) * n_B[0] + (cy - fy) * n_B[1] + (cz - fz) * n_B[2])
        for (fx, fy, fz), fn in zip(pl.feet_B.tolist(), pl.last.feet_fn.tolist())
        if fn > 0
    ]
    return beta, gap, cps, pen, (sum(rows) / len(rows) if rows else math.nan)


def mode_name(fc: FakeFlightController) -> str:
    for k, v in PX4_MAIN.items():
        if v == fc.main_mode:
            return k
    return str(fc.main_mode)


__all__ = ["DAEMON_STATES", "Endpoints", "Harness", "mode_name"]
