"""The interaction state machine (DESIGN §5.4) as a pure step function.

``Machine.step(inputs)`` takes one timestamped sample of everything the
daemon knows and returns what the control law should do, whether to stream,
the answer to a ground-station request and the events to report.  It reads
no clock and does no I/O: control timing (ramps, blends, hold times) runs on
the flight controller's state time ``inputs.t``; link staleness, measured on
the monotonic clock by the caller, arrives as the ``fc_ok``/``feet_ok`` flags.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from ..config.model import Config
from ..control.core import Command, Indicators
from ..control.state import MotionReference, VehicleState
from ..geometry import axis_angle_to_rot, cross, euler_to_rot, yaw_of
from .interlocks import push_denial


class S(IntEnum):
    BOOT = 0
    IDLE = 1
    FREE_FLIGHT = 2
    HANDOVER = 3
    APPROACH = 4
    CONTACT = 5
    ALIGNED = 6
    RELEASING = 7
    ABORTING = 8
    FAULT = 9


INTERACTION = (S.HANDOVER, S.APPROACH, S.CONTACT, S.ALIGNED, S.RELEASING, S.ABORTING)
TOUCHING = (S.APPROACH, S.CONTACT, S.ALIGNED)  # states in which feet may touch and force is applied

# COMMAND_ACK results (MAV_RESULT).
ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4
# STATUSTEXT severities (MAV_SEVERITY).
SEV_CRITICAL, SEV_ERROR, SEV_WARNING, SEV_NOTICE, SEV_INFO = 2, 3, 4, 5, 6


@dataclass
class Request:
    """A ground-station command: ``kind`` in enable, disable, push, release, abort, setpoint."""

    kind: str
    force: float = 0.0  # push: N (0 = config default)
    ramp: float = 0.0  # push: N/s (0 = default)
    hold: float = 0.0  # push: s after aligned (0 = until release)
    xyz: tuple[float, float, float] | None = None  # setpoint, NED m
    yaw: float = math.nan  # setpoint, rad (NaN keeps)


@dataclass
class Inputs:
    t: float  # s, flight-controller time of the state sample
    state: VehicleState
    ind: Indicators
    fc_ok: bool = True  # state samples arriving
    fc_why: str = ""  # when not fc_ok: "fc-stale" (nothing arrives) or "fc-state-invalid" (rejected samples)
    armed: bool = False
    offboard: bool = False
    feet_ok: bool = True  # foot data fresh, no sensor fault
    params_checked: bool = True  # the parameter check has finished (either way)
    params_ok: bool = True  # flight-controller parameters verified
    params_note: str = ""
    saturated: bool = False  # the last allocation was saturated
    request: Request | None = None
    sigterm: bool = False
    tare_failed: str = ""  # the tare asked for last cycle was implausible (why)
    f_cmd: float = 0.0  # N, the push force the law applied last cycle (speed-limited in APPROACH)


@dataclass
class Event:
    severity: int
    text: str


@dataclass
class Output:
    cmd: Command
    stream: bool = True
    ack: tuple[int, str] | None = None  # (MAV_RESULT, reason)
    events: list[Event] = field(default_factory=list)
    tare: bool = False  # start a foot tare now
    bias: str | None = None  # "start" / "freeze" the observer bias
    reset_contact: bool = False  # forget contact/slip history (after a tare)
    push_record: dict | None = None  # a finished push (for pushes.jsonl)
    exit: bool = False  # the daemon may exit now (after SIGTERM)


def _level(R: np.ndarray) -> np.ndarray:
    """Roll and pitch removed: the yaw-only attitude with the same heading."""
    return euler_to_rot(0.0, 0.0, yaw_of(R))


def _ramp(x: float, target: float, rate: float, dt: float) -> float:
    step = rate * dt
    return min(target, x + step) if x < target else max(target, x - step)


class Machine:
    def __init__(self, cfg: Config, a_B: np.ndarray):
        self.cfg = cfg
        self.a_B = np.asarray(a_B, dtype=float)
        self.state = S.BOOT
        self.t_enter = 0.0
        self.t_prev: float | None = None
        self.ref: MotionReference | None = None
        self.R_free: np.ndarray | None = None  # the free-flight attitude to return to after a push
        self.s_lin = 0.0
        self.s_ang = 0.0
        self.f_ref = 0.0
        self.f_target = cfg.force.target
        self.ramp = cfg.force.ramp
        self.hold = 0.0
        self.reason = ""
        self.t_aligned: float | None = None
        self.t_first_contact: float | None = None
        self.t_no_contact: float | None = None  # CONTACT: since when no foot touches (bounce)
        self.t_lost: float | None = None  # ALIGNED: since when no foot touches
        self.t_sat: float | None = None
        self.p_approach: np.ndarray | None = None
        self.push: dict | None = None
        self.exiting = False
        self.tare_pending = False

    # ------------------------------------------------------------ helpers
    def _go(self, out: Output, new: S, t: float, why: str = "", severity: int = SEV_INFO) -> None:
        if new == self.state:
            return
        old = self.state
        self.state, self.t_enter = new, t
        text = f"{old.name} -> {new.name}" + (f": {why}" if why else "")
        out.events.append(Event(severity, text))

    def _hold_here(self, st: VehicleState) -> None:
        """Hold the current position; attitude level at the current yaw, or, after an
        interaction, the attitude the operator had before it (never a tilt the
        surface imposed)."""
        R = self.R_free if self.R_free is not None else _level(st.R_W_B)
        self.ref = MotionReference(p_W=np.array(st.p_W), R_W_B=R)

    def _backed_off(self, st: VehicleState) -> MotionReference:
        p = st.p_W - self.cfg.sequence.backoff * (st.R_W_B @ self.a_B)
        R = self.R_free if self.R_free is not None else _level(st.R_W_B)
        return MotionReference(p_W=p, R_W_B=R)

    def _facing_surface(self, ref: MotionReference) -> MotionReference:
        """The reference turned by the smallest rotation that points a at a known surface."""
        n_W = np.asarray(self.cfg.contact.surface_normal, dtype=float)
        a_W = ref.R_W_B @ self.a_B
        axis = cross(a_W, -n_W)
        s, c = float(np.linalg.norm(axis)), float(a_W @ -n_W)
        if s < 1e-9:
            return ref
        return MotionReference(p_W=ref.p_W, R_W_B=axis_angle_to_rot(axis / s, math.atan2(s, c)) @ ref.R_W_B)

    def _start_abort(self, out: Output, inp: Inputs, reason: str) -> None:
        self.reason = reason
        self.ref = self._backed_off(inp.state)
        self._go(out, S.ABORTING, inp.t, reason, SEV_CRITICAL)

    def _finish_push(self, out: Output, t: float, reason: str) -> None:
        if self.push is not None:
            self.push["end_reason"] = reason
            self.push["t_end"] = t
            out.push_record = self.push
            self.push = None

    # --------------------------------------------------------------- step
    def step(self, inp: Inputs) -> Output:
        t = inp.t
        dt = 0.0 if self.t_prev is None else max(0.0, min(0.1, t - self.t_prev))
        self.t_prev = t
        if self.ref is None:
            self._hold_here(inp.state)
        out = Output(cmd=Command(self.ref))

        # Link health first: without state we cannot control at all.
        if not inp.fc_ok:
            if self.state not in (S.BOOT, S.FAULT):
                why = inp.fc_why or "fc-stale"
                self._finish_push(out, t, why)
                text = (
                    "flight-controller state invalid" if why == "fc-state-invalid" else "flight-controller state stale"
                )
                self._go(out, S.FAULT, t, text, SEV_CRITICAL)
            out.stream = False
            self._answer(out, inp)
            # Nothing to release without state (the FC's failsafe flies): SIGTERM exits now.
            out.exit = inp.sigterm
            return out
        if self.state == S.FAULT:
            # Recover only once the flight controller has taken over (not in offboard).
            if not inp.offboard:
                self._hold_here(inp.state)
                self._go(out, S.IDLE, t, "flight-controller state back")
            else:
                out.stream = False
                self._answer(out, inp)
                return out

        if inp.sigterm and not self.exiting:
            self.exiting = True
            if self.state in (S.APPROACH, S.CONTACT, S.ALIGNED):
                self.reason = "sigterm"
                self.ref = self._backed_off(inp.state)
                self._go(out, S.RELEASING, t, "SIGTERM: releasing first", SEV_WARNING)
            elif self.state == S.HANDOVER:
                self._hold_here(inp.state)
                self._go(out, S.FREE_FLIGHT, t, "SIGTERM", SEV_WARNING)

        # The flight controller left offboard or disarmed: it has taken over.
        if self.state not in (S.BOOT, S.IDLE) and not (inp.armed and inp.offboard):
            self._finish_push(out, t, "fc-mode")
            self._go(out, S.IDLE, t, "flight controller not armed in offboard", SEV_WARNING)
            self._reset_blends()

        self._answer(out, inp)
        self._transitions(out, inp, dt)
        self._abort_triggers(out, inp)
        self._shape(out, inp, dt)
        if self.exiting and self.state in (S.BOOT, S.IDLE, S.FREE_FLIGHT, S.FAULT):
            out.exit = True
        return out

    def _reset_blends(self) -> None:
        self.s_lin = self.s_ang = self.f_ref = 0.0

    # ------------------------------------------------------ ground station
    def _answer(self, out: Output, inp: Inputs) -> None:
        r = inp.request
        if r is None:
            return
        st = self.state
        k = r.kind
        if st in (S.BOOT, S.FAULT) or (st == S.IDLE and k != "abort"):
            out.ack = (TEMPORARILY_REJECTED, f"{k} rejected in {st.name}")
            return
        if k == "enable":
            if st == S.FREE_FLIGHT:
                if not inp.params_ok:
                    out.ack = (DENIED, f"ENABLE denied: {inp.params_note or 'FC parameters differ'}")
                    return
                if self.exiting:
                    out.ack = (TEMPORARILY_REJECTED, "ENABLE rejected: shutting down")
                    return
                self.tare_pending = True
                out.tare, out.bias = True, "start"
                if self.cfg.contact.surface_normal is not None:
                    self.ref = self._facing_surface(self.ref)
                self.R_free = np.array(self.ref.R_W_B)
                self._go(out, S.HANDOVER, inp.t, "interaction engaged")
                out.ack = (ACCEPTED, "")
            elif st == S.HANDOVER:
                out.ack = (ACCEPTED, "")  # a retry
            else:
                out.ack = (TEMPORARILY_REJECTED, f"ENABLE rejected in {st.name}")
        elif k == "disable":
            if st in (S.FREE_FLIGHT, S.HANDOVER):
                if st == S.HANDOVER:
                    self._hold_here(inp.state)
                    self._go(out, S.FREE_FLIGHT, inp.t, "interaction disengaged")
                out.ack = (ACCEPTED, "")
            else:
                out.ack = (TEMPORARILY_REJECTED, f"DISABLE rejected in {st.name}: use RELEASE")
        elif k == "push":
            if st not in (S.HANDOVER, S.APPROACH, S.CONTACT, S.ALIGNED) or (st == S.HANDOVER and self.tare_pending):
                out.ack = (TEMPORARILY_REJECTED, f"PUSH rejected in {st.name}")
                return
            force = r.force if r.force > 0 else self.cfg.force.target
            why = push_denial(self.cfg, force)
            if why:
                out.ack = (DENIED, why)  # the reason goes out as STATUSTEXT with the ACK
                return
            self.f_target = force
            self.ramp = r.ramp if r.ramp > 0 else self.cfg.force.ramp
            self.hold = max(0.0, r.hold)
            if st == S.HANDOVER:
                self.p_approach = np.array(inp.state.p_W)
                self.t_first_contact = None
                self.push = {
                    "t_push": inp.t,
                    "target_force_n": force,
                    "ramp_n_s": self.ramp,
                    "hold_s": self.hold,
                    "time_to_contact_s": None,
                    "time_to_aligned_s": None,
                    "impact_speed_m_s": None,
                    "delta": None,
                    "slips": 0,
                }
                self._go(out, S.APPROACH, inp.t, f"push {force:.1f} N")
            out.ack = (ACCEPTED, "")
        elif k == "release":
            if st in (S.APPROACH, S.CONTACT, S.ALIGNED):
                self.reason = "release"
                self.ref = self._backed_off(inp.state)
                self._go(out, S.RELEASING, inp.t, "release")
            elif st == S.HANDOVER:
                self._hold_here(inp.state)
                self._go(out, S.FREE_FLIGHT, inp.t, "release before push")
            out.ack = (ACCEPTED, "")
        elif k == "abort":
            if st in (S.HANDOVER, S.APPROACH, S.CONTACT, S.ALIGNED, S.RELEASING):
                self._finish_push(out, inp.t, "gcs-abort")
                self._start_abort(out, inp, "gcs-abort")
            out.ack = (ACCEPTED, "")
        elif k == "setpoint":
            if st != S.FREE_FLIGHT:
                out.ack = (TEMPORARILY_REJECTED, f"SETPOINT rejected in {st.name}: free flight only")
                return
            if r.xyz is None or not all(math.isfinite(c) for c in r.xyz):
                out.ack = (DENIED, "SETPOINT denied: x, y, z must be finite")
                return
            p = np.array(r.xyz, dtype=float)
            if np.linalg.norm(p - inp.state.p_W) > 5.0:
                out.ack = (DENIED, "SETPOINT denied: more than 5 m from the vehicle")
                return
            R = self.ref.R_W_B
            if math.isfinite(r.yaw):
                R = euler_to_rot(0.0, 0.0, r.yaw)
            self.ref = MotionReference(p_W=p, R_W_B=R)
            out.ack = (ACCEPTED, "")
        else:
            out.ack = (UNSUPPORTED, f"unknown request {k}")

    # ---------------------------------------------------------- transitions
    def _transitions(self, out: Output, inp: Inputs, dt: float) -> None:
        st, t, ind, q = self.state, inp.t, inp.ind, self.cfg.sequence
        if st == S.BOOT:
            if inp.feet_ok and inp.params_checked:
                self._hold_here(inp.state)
                self._go(out, S.IDLE, t, "links up")
        elif st == S.IDLE:
            self.R_free = None
            self._hold_here(inp.state)  # follow the vehicle: offboard starts without a jump
            if inp.armed and inp.offboard:
                self._go(out, S.FREE_FLIGHT, t, "armed in offboard")
        elif st == S.HANDOVER:
            if self.tare_pending:
                if inp.tare_failed:
                    self.tare_pending = False
                    out.bias = "freeze"
                    self._hold_here(inp.state)
                    self._go(out, S.FREE_FLIGHT, t, f"tare implausible: {inp.tare_failed}", SEV_ERROR)
                elif t - self.t_enter >= q.tare_time:
                    self.tare_pending = False
                    out.bias = "freeze"
                    out.reset_contact = True
        elif st == S.APPROACH:
            if ind.n_contact >= 1:
                if self.push is not None and self.push["time_to_contact_s"] is None:
                    self.push["time_to_contact_s"] = t - self.push["t_push"]
                    self.push["impact_speed_m_s"] = max(0.0, ind.v_axis)
                    self.t_first_contact = t
                    # The approach was speed-limited: ramp on from the force actually applied.
                    self.f_ref = min(self.f_ref, max(0.0, inp.f_cmd))
                self.t_no_contact = None
                self._go(out, S.CONTACT, t, f"{ind.n_contact} feet touching")
            elif self.p_approach is not None:
                travelled = float(self.a_B @ (inp.state.R_W_B.T @ (inp.state.p_W - self.p_approach)))
                if travelled > self.cfg.approach.max_distance:
                    self._finish_push(out, t, "no-contact")
                    self._start_abort(out, inp, "no-contact")
        elif st == S.CONTACT:
            if ind.n_contact == 3:
                if self.push is not None and self.push["time_to_aligned_s"] is None:
                    self.push["time_to_aligned_s"] = t - self.push["t_push"]
                self.t_aligned = t
                self._go(out, S.ALIGNED, t, "3 feet touching")
            elif t - (self.t_first_contact if self.t_first_contact is not None else self.t_enter) > q.align_timeout:
                self._finish_push(out, t, "align-timeout")
                self._start_abort(out, inp, "align-timeout")
            elif ind.n_contact == 0:
                # Bounced off: back to a speed-limited approach with the attitude held.
                if self.t_no_contact is None:
                    self.t_no_contact = t
                elif t - self.t_no_contact >= q.contact_lost_time:
                    self.t_no_contact = None
                    self._go(out, S.APPROACH, t, "bounced off", SEV_NOTICE)
            else:
                self.t_no_contact = None
        elif st == S.ALIGNED:
            if 0 < ind.n_contact < 3:
                self._go(out, S.CONTACT, t, f"{ind.n_contact} feet touching", SEV_NOTICE)
            elif self.hold > 0 and self.t_aligned is not None and t - self.t_aligned >= self.hold:
                self.reason = "hold-complete"
                self.ref = self._backed_off(inp.state)
                self._go(out, S.RELEASING, t, "hold time elapsed")
        elif st == S.RELEASING:
            if self.f_ref <= 0.0 and self.s_ang <= 0.0 and self.s_lin <= 0.0 and ind.n_contact == 0:
                self._finish_push(out, t, self.reason or "release")
                self._hold_here(inp.state)
                self._go(out, S.FREE_FLIGHT, t, "released")
        elif st == S.ABORTING and self.f_ref <= 0.0 and self.s_lin <= 0.0 and self.s_ang <= 0.0:
            self._finish_push(out, t, self.reason)
            self._hold_here(inp.state)
            self._go(out, S.FREE_FLIGHT, t, f"abort complete ({self.reason})", SEV_WARNING)

    def _abort_triggers(self, out: Output, inp: Inputs) -> None:
        st, ind, lim = self.state, inp.ind, self.cfg.limits
        if st not in TOUCHING:
            self.t_sat = None
            return
        reason = ""
        touching = ind.n_contact > 0
        if touching and not inp.feet_ok:
            reason = "feet-stale"
        elif st in (S.CONTACT, S.ALIGNED) and ind.slipped:
            reason = "slip"
            if self.push is not None:
                self.push["slips"] += 1
        elif touching and ind.tilt > math.radians(lim.max_tilt_deg):
            reason = "tilt"
        elif ind.f_est > lim.max_force:
            reason = "over-force"
        elif st == S.ALIGNED and ind.n_contact == 0:
            if self.t_lost is None:
                self.t_lost = inp.t
            elif inp.t - self.t_lost >= self.cfg.sequence.contact_lost_time:
                reason = "contact-lost"
        else:
            self.t_lost = None
        if inp.saturated:
            if self.t_sat is None:
                self.t_sat = inp.t
            elif inp.t - self.t_sat >= lim.saturation_time and not reason:
                reason = "saturation"
        else:
            self.t_sat = None
        if reason:
            self._finish_push(out, inp.t, reason)
            self._start_abort(out, inp, reason)

    # ----------------------------------------------------- command shaping
    def _shape(self, out: Output, inp: Inputs, dt: float) -> None:
        """Blends, force ramps and the approach limit for the current state."""
        st, q, cfg = self.state, self.cfg.sequence, self.cfg
        lin_rate = 1.0 / q.handover_time
        restore = 1.0 / q.restore_time
        approach_speed = None
        if st in (S.BOOT, S.IDLE, S.FREE_FLIGHT, S.FAULT):
            # Free flight: full pose control (a disengage blends back quickly).
            self.s_lin = _ramp(self.s_lin, 0.0, restore, dt)
            self.s_ang = _ramp(self.s_ang, 0.0, restore, dt)
            self.f_ref = 0.0
        elif st == S.HANDOVER:
            self.s_ang = 0.0
            self.f_ref = 0.0
            if not self.tare_pending:
                self.s_lin = _ramp(self.s_lin, 1.0, lin_rate, dt)
        elif st == S.APPROACH:
            self.s_lin = _ramp(self.s_lin, 1.0, lin_rate, dt)
            self.s_ang = _ramp(self.s_ang, 0.0, 1.0 / q.release_axes_time, dt)
            self.f_ref = _ramp(self.f_ref, self.f_target, self.ramp, dt)
            approach_speed = cfg.approach.speed
        elif st in (S.CONTACT, S.ALIGNED):
            if st == S.CONTACT:
                # While pivoting, lateral position stiffness would act about the touching
                # foot with the lever |l_C| and can stall the alignment: the lateral
                # reference follows the vehicle (damping only) until all feet touch.
                self.ref = MotionReference(p_W=np.array(inp.state.p_W), R_W_B=self.ref.R_W_B)
            self.s_lin = _ramp(self.s_lin, 1.0, lin_rate, dt)
            if inp.ind.n_contact > 0:  # passive axes released only while a foot touches
                self.s_ang = _ramp(self.s_ang, 1.0, 1.0 / q.release_axes_time, dt)
            self.f_ref = _ramp(self.f_ref, self.f_target, self.ramp, dt)
        elif st == S.RELEASING:
            self.f_ref = _ramp(self.f_ref, 0.0, self.ramp, dt)
            if self.f_ref <= 0.0:
                self.s_ang = _ramp(self.s_ang, 0.0, restore, dt)
                if self.s_ang <= 0.0:
                    self.s_lin = _ramp(self.s_lin, 0.0, restore, dt)
        elif st == S.ABORTING:
            self.f_ref = _ramp(self.f_ref, 0.0, q.abort_force_rate, dt)
            self.s_ang = _ramp(self.s_ang, 0.0, restore, dt)
            self.s_lin = _ramp(self.s_lin, 0.0, restore, dt)
        out.cmd = Command(self.ref, s_lin=self.s_lin, s_ang=self.s_ang, f_ref=self.f_ref, approach_speed=approach_speed)
        out.stream = st != S.FAULT
