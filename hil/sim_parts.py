"""The harness loop's parts (``hil.sim.Harness`` composes them): what the companion says
about itself, the lockstep and real-time pacing counters, the latency probe and the record
of applied command steps."""

from __future__ import annotations

import math
import os
import time
from array import array
from collections import deque

import numpy as np

from align_agent.client import StatustextJoiner, state_change
from align_agent.wire import COMPONENT, S

# The daemon's state numbers, as its HEARTBEAT custom_mode carries them.
DAEMON_STATES = {s.name: int(s) for s in S}

LOCKSTEP_ENGAGED_S = 1.0  # s of wall time since the companion's last setpoint that keep lockstep on
NEVER_ANSWERED = 2000  # states waiting for their setpoint beyond which the oldest count as unanswered


class DaemonView:
    """What the companion says about itself on its link: its state (HEARTBEAT custom_mode,
    and at once from a state change's STATUSTEXT), its texts whole, its COMMAND_ACKs; each
    stamped with the simulation time ``t`` it arrived."""

    def __init__(self):
        self.state = -1
        self.texts: list[tuple[float, str]] = []
        self.acks: list[tuple[float, int, int]] = []
        self._joiner = StatustextJoiner()  # chunked STATUSTEXTs, whole

    def observe(self, msg, t: float) -> None:
        if msg.get_srcComponent() != COMPONENT:
            return
        typ = msg.get_type()
        if typ == "HEARTBEAT":
            self.state = msg.custom_mode
        elif typ == "STATUSTEXT":
            text = self._joiner.add(msg)
            if text is None:
                return
            self.texts.append((t, text))
            change = state_change(text)  # at once: the HEARTBEAT comes at 1 Hz
            if change is not None and change.new in DAEMON_STATES:
                self.state = DAEMON_STATES[change.new]
        elif typ == "COMMAND_ACK":
            self.acks.append((t, msg.command, msg.result))


class Pacing:
    """Lockstep or real time, and the counters of both. Lockstep engages only while the
    companion streams setpoints (one within :data:`LOCKSTEP_ENGAGED_S` of wall time) and never
    with ``realtime``. ``spin_s``: how long to busy-poll for a setpoint before blocking
    (``ALIGN_HIL_SPIN_S``; campaigns with several runs per machine set 0)."""

    def __init__(self, realtime: bool, timeout: float):
        self.realtime = realtime
        self.timeout = timeout  # s of wall time to wait for a setpoint
        self.spin_s = float(os.environ.get("ALIGN_HIL_SPIN_S", "0.002"))
        self.last_sp_wall = -math.inf
        self.sp_count_seen = 0
        self.ticks = 0  # lockstep ticks that waited for an answer
        self.misses = 0  # of them, unanswered within the timeout
        self.wait_wall = 0.0  # s spent waiting for the companion in lockstep
        self.feet_barrier_misses = 0  # lockstep ticks whose foot frames the daemon had not read in time
        self.states_skipped_late = 0  # real time: companion states not sent, the harness being late
        self.last_state_wall = -math.inf
        self.wall_start: float | None = None  # monotonic time the run loop started
        # Lockstep no faster than the wall clock (an instrument that is a process answers in
        # wall time); the (wall, sim) times it counts from.
        self.wall_paced = False
        self._anchor: tuple[float, float] | None = None

    @property
    def lockstep(self) -> bool:
        return not self.realtime and time.monotonic() - self.last_sp_wall < LOCKSTEP_ENGAGED_S

    def setpoints_seen(self, count: int) -> bool:
        """The flight controller's setpoint count now; True when it grew."""
        if count == self.sp_count_seen:
            return False
        self.sp_count_seen = count
        self.last_sp_wall = time.monotonic()
        return True

    def wall_lag(self, sim_t: float) -> float:
        """With ``wall_paced``: s by which sim time ``sim_t`` runs ahead of the wall clock
        since the first call (0 when it does not, or without ``wall_paced``)."""
        if not self.wall_paced:
            return 0.0
        now = time.monotonic()
        if self._anchor is None:
            self._anchor = (now, sim_t)
            return 0.0
        wall0, sim0 = self._anchor
        return max(0.0, (sim_t - sim0) - (now - wall0))

    def may_send_state(self, spaced: bool, dt_state: float) -> bool:
        """Real time (``spaced``): not within half a period of the previous state (counted)."""
        now = time.monotonic()
        if spaced and now - self.last_state_wall < 0.5 * dt_state:
            self.states_skipped_late += 1
            return False
        self.last_state_wall = now
        return True


class LatencyProbe:
    """For every state sent to the companion while on: the wall time until the setpoint that
    echoes its ``time_usec`` (``latency``, s) and the wall time of every send (``send_log``)."""

    def __init__(self):
        self.on = False
        self.latency: list[float] = []
        self.send_log = array("d")
        self.unanswered = 0
        self._sent: dict[int, float] = {}
        self._answered_at: dict[float, float] = {}

    def start(self) -> None:
        self.on = True
        self.latency = []
        self.send_log = array("d")
        self._answered_at = {}

    def sent(self, t_us: int, now: float) -> None:
        if self.on:
            self._sent[t_us] = now
            self.send_log.append(now)

    def answered(self, t_us: int) -> None:
        sent = self._sent.pop(t_us, None)
        if sent is not None:
            now = time.monotonic()
            self.latency.append(now - sent)
            self._answered_at[sent] = now
        if len(self._sent) > NEVER_ANSWERED:  # states never answered
            cutoff = sorted(self._sent)[: -NEVER_ANSWERED // 2]
            self.unanswered += len(cutoff)
            for k in cutoff:
                del self._sent[k]

    def unanswered_causes(self, t_end: float, state_hz: float) -> dict:
        """States sent while measuring and never answered, by cause.

        ``harness-burst``: the next state went out less than half a period after it, so
        the two reached the daemon in one wake-up and it controlled on the newer one (the
        harness fell behind its real-time schedule and caught up); ``daemon``: the next
        state came on schedule and this one still got no setpoint. States sent in the
        last 0.1 s (still in flight) are not counted.
        """
        half = 0.5 / state_hz
        sends = self.send_log
        out = {"sent": 0, "answered": 0, "harness-burst": 0, "daemon": 0}
        for k, t in enumerate(sends):
            if t_end - t <= 0.1:
                break
            out["sent"] += 1
            if t in self._answered_at:
                out["answered"] += 1
            elif k + 1 < len(sends) and sends[k + 1] - t < half:
                out["harness-burst"] += 1
            else:
                out["daemon"] += 1
        return out


class CommandSteps:
    """The largest per-tick change of any rotor command the plant applied, per tick
    (normalised units): a setpoint jump shows here. The last 400 s at 500 Hz."""

    def __init__(self):
        self.prev: np.ndarray | None = None
        self.steps: deque[tuple[float, float]] = deque(maxlen=200_000)

    def applied(self, t: float, command) -> None:
        if self.prev is not None:
            self.steps.append((t, float(np.abs(command - self.prev).max())))
        self.prev = np.array(command, dtype=float)

    def idle(self) -> None:
        """Disarmed: no command applied, the next one starts afresh."""
        self.prev = None

    def max_step(self, t0: float = -math.inf, t1: float = math.inf) -> float | None:
        """The largest per-tick change of an applied rotor command in [t0, t1] (sim s)."""
        steps = [d for t, d in self.steps if t0 <= t <= t1]
        return round(max(steps), 4) if steps else None


class Sensing:
    """What the vehicle's sensors tell: the state estimate the flight controller streams
    (``estimator``) and the foot load cells' frames (``pressure``, one every ``feet_period``
    s); ``companion_state`` (fault injection) maps the estimate to what the companion is
    told (None: the estimate itself)."""

    def __init__(self, estimator, pressure, feet_period: float, ready_seeds):
        self.estimator = estimator
        self.pressure = pressure
        self.feet_period = feet_period
        self.next_feet_t = 0.0
        self.ready_seeds = ready_seeds  # (plant, estimate, feet) streams from the companion's first setpoint
        self.companion_state = None

    def feet_frames(self, t: float, plant) -> list:
        """The frames due by sim time ``t`` (s): ``(t_sample, raw, status)``, sampled at the
        feet's rate from the plant's axial foot forces."""
        while self.next_feet_t <= t + 1e-12:
            self.pressure.sample(self.next_feet_t, plant.foot_axis_forces())
            self.next_feet_t += self.feet_period
        return self.pressure.due(t)

    def told(self, est):
        return est if self.companion_state is None else self.companion_state(est)

    def restart(self, plant, t: float) -> None:
        """Every noise stream from its seed again, from sim time ``t`` (the vehicle sat still)."""
        r_plant, r_est, r_feet = (np.random.default_rng(s) for s in self.ready_seeds)
        plant.loads.torque.rng = r_plant
        plant.loads.force.rng = r_plant
        plant.loads.torque.window_end = t
        self.estimator.rng_reset(r_est)
        self.pressure.rng_reset(r_feet)


class StatePeriod:
    """The state period and the physics steps in it (``rates`` of the scenario)."""

    def __init__(self, rates):
        self.state_hz = rates.state_hz
        self.dt_state = 1.0 / rates.state_hz  # s
        self.n_phys = max(1, int(round(rates.physics_hz / rates.state_hz)))


__all__ = ["DAEMON_STATES", "CommandSteps", "DaemonView", "LatencyProbe", "Pacing", "Sensing", "StatePeriod"]
