"""The interaction state machine (DESIGN §5.4) as a pure step function.

``Machine.step(inputs)`` takes one timestamped sample of everything the
daemon knows and returns what the control law should do, whether to stream,
the answer to a ground-station request and the events to report.  It reads
no clock and does no I/O: control timing (ramps, blends, hold times) runs on
the flight controller's state time ``inputs.t``; link staleness, measured on
the monotonic clock by the caller, arrives as the ``fc_ok``/``feet_ok`` flags.

Exits.  Every way out of a push (RELEASING, ABORTING) runs the same three
phases, so that FREE_FLIGHT always starts clear of the surface:

1. ``unload``: the force ramps to zero (the push's ramp when releasing,
   ``sequence.abort_force_rate`` when aborting).  Releasing keeps the passive
   axes released while a foot touches; aborting re-engages attitude control
   at once (within ``sequence.release_axes_time``), holding the attitude the
   vehicle has, because a vehicle that tips must be caught, not blended back.
2. ``retreat``: attitude held as it is while a foot touches (restoring the
   pre-push attitude with the feet still on a tilted surface drags the tip
   sideways), position control along the EE axis restored over
   ``sequence.restore_time`` towards the pose that, at the free-flight
   attitude, puts the EE tip ``sequence.backoff`` back along -a from where
   the tip was when the exit started.
3. ``restore``: once no foot has touched for ``sequence.contact_lost_time``,
   the attitude turns back to the free-flight one (over
   ``sequence.restore_time`` when releasing, ``sequence.release_axes_time``
   when aborting) while the retreat goes on; FREE_FLIGHT, holding the
   backed-off pose, follows once the tip has also retreated at least
   ``RETREAT_FRACTION`` of the backoff along -a.

An exit tilted more than ``EXIT_ATTITUDE_FIRST_DEG`` beyond the free-flight
attitude restores the attitude as soon as no foot touches, without waiting for
``contact_lost_time``; like every move between phases it goes through
``Machine.enter_phase``, which passes through the retreat, so the retreat
target is set on every path into the restore phase.

A release that has not cleared the surface within ``sequence.release_timeout``
becomes an abort (``release-stuck``); an abort that has not cleared it within
the same time ends in FAULT (the flight controller's failsafe takes over).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..allocation.envelope import PushEnvelope
from ..config.model import Config
from ..control.balance import HoldQuality
from ..control.core import Command
from ..control.state import MotionReference, VehicleState
from ..geometry import axis_angle_to_rot, cross, euler_to_rot, rot_to_quat
from ..touchdown import ImpactRecord
from ..vehicle import build
from ..wire import (
    ACCEPTED,
    DENIED,
    FAILED,
    SEV_CRITICAL,
    SEV_ERROR,
    SEV_INFO,
    SEV_NOTICE,
    SEV_WARNING,
    TEMPORARILY_REJECTED,
    UNSUPPORTED,
    S,
)
from .interlocks import envelope_denial, push_denial, push_parameter, tilt_limit
from .machine_io import (
    FREE,
    PUSHING,
    Event,
    Inputs,
    Output,
    PushRecord,
    Request,
    RequestKind,
)
from .measure import MAX_DURATION_S as MAX_WINDOW_S
from .reasons import AbortReason, EndReason
from .shaping import EXIT_ATTITUDE_FIRST_DEG, Blends, ExitPhase, ExitPlan, level, shape

__all__ = [
    "ACCEPTED",
    "DENIED",
    "FAILED",
    "TEMPORARILY_REJECTED",
    "UNSUPPORTED",
    "BACKOFF_FRACTION",
    "EXIT_ATTITUDE_FIRST_DEG",
    "Event",
    "ExitPhase",
    "Inputs",
    "Machine",
    "Output",
    "PushRecord",
    "Request",
    "RequestKind",
    "S",
]


BACKOFF_FRACTION = 0.8  # of sequence.backoff: the tip's distance from the surface an exit must leave
# The machine measures the retreat along the approach's EE axis (the normal may be unknown),
# so it asks for more: with that axis up to 27 deg off the normal, 0.9 is still 0.8 along it.
RETREAT_FRACTION = 0.9
SETPOINT_MAX_M = 5.0  # the farthest a SETPOINT may be from the vehicle (inspection missions check it too)


@dataclass
class Timers:
    """FC-time stamps (s) the transitions measure from; None: not running."""

    aligned: float | None = None  # the last ALIGNED entry
    first_contact: float | None = None  # this push's first touch
    no_contact: float | None = None  # CONTACT: since when no foot touches (bounce)
    lost: float | None = None  # ALIGNED: since when no foot touches
    even: float | None = None  # CONTACT: since when every foot carries its share
    uneven: float | None = None  # ALIGNED: since when a foot is under half its share
    sat: float | None = None  # since when the allocator saturates
    last_touch: float = -math.inf  # the last sample with a foot touching


@dataclass(frozen=True)
class AbortLimits:
    """The abort triggers' limits, in radians (docs/architecture.md, "The sequence")."""

    tilt: float  # rad from the approach's EE axis
    tilt_source: str  # the config key or condition it came from
    tilt_away: float  # rad away from the surface
    release_rate: float  # rad/s about the released axes
    twist: float  # rad about the EE axis

    @classmethod
    def of(cls, cfg: Config) -> AbortLimits:
        tilt, source = tilt_limit(cfg)
        lim = cfg.limits
        return cls(
            tilt,
            source,
            math.radians(lim.max_tilt_away_deg),
            math.radians(lim.max_release_rate_deg_s),
            math.radians(lim.max_twist_deg),
        )


class Machine:
    def __init__(self, cfg: Config, a_B: np.ndarray):
        self.cfg = cfg
        self.a_B = np.asarray(a_B, dtype=float)
        self.limits = AbortLimits.of(cfg)
        self.envelope = PushEnvelope(build(cfg), cfg.limits.control_margin)
        self.r_cc_B = np.array(self.envelope.model.ee.r_cc_B)  # the EE tip-circle centre, B
        self.state = S.BOOT
        self.t_enter = 0.0
        self.t_prev: float | None = None
        self.ref: MotionReference | None = None
        self.R_free: np.ndarray | None = None  # the free-flight attitude to return to after a push
        self.blend = Blends()
        self.timers = Timers()
        self.f_target = cfg.force.target
        self.ramp = cfg.force.ramp
        self.hold = 0.0
        self.reason = ""
        self.ever_aligned = False  # this push has been ALIGNED (re-alignments time from their CONTACT entry)
        self.quality = HoldQuality()
        self.p_approach: np.ndarray | None = None
        self.push: PushRecord | None = None
        self.impact = ImpactRecord(cfg.approach.impact_window)
        self.exiting = False
        self.tare_pending = False
        self.exit = ExitPlan()  # RELEASING / ABORTING

    # ------------------------------------------------------------ helpers
    def _go(self, out: Output, new: S, t: float, why: str = "", severity: int = SEV_INFO) -> None:
        if new == self.state:
            return
        old = self.state
        self.state, self.t_enter = new, t
        text = f"{old.name} -> {new.name}" + (f": {why}" if why else "")
        out.events.append(Event(severity, text))
        if new == S.FREE_FLIGHT:
            # The observer's bias averages all of free flight (observer.bias_time) up to the
            # end of the next HANDOVER's tare, not only the tare.
            out.bias = "start"

    def _hold_here(self, st: VehicleState) -> None:
        """Hold the current position; attitude level at the current yaw, or, after an
        interaction, the attitude the operator had before it (never a tilt the
        surface imposed)."""
        R = self.R_free if self.R_free is not None else level(st.R_W_B)
        self.ref = MotionReference(p_W=np.array(st.p_W), R_W_B=R)

    def _facing_surface(self, ref: MotionReference) -> MotionReference:
        """The reference turned by the smallest rotation that points a at a known surface."""
        n_W = np.asarray(self.cfg.contact.surface_normal, dtype=float)
        a_W = ref.R_W_B @ self.a_B
        axis = cross(a_W, -n_W)
        s, c = float(np.linalg.norm(axis)), float(a_W @ -n_W)
        if s < 1e-9:
            return ref
        return MotionReference(p_W=ref.p_W, R_W_B=axis_angle_to_rot(axis / s, math.atan2(s, c)) @ ref.R_W_B)

    def _backoff_point(self) -> np.ndarray:
        """Where an exit retreats to (:meth:`ExitPlan.backoff_point`, ``sequence.backoff``)."""
        return self.exit.backoff_point(self.cfg.sequence.backoff, self.r_cc_B)

    def retreated(self, st: VehicleState) -> float:
        """m the EE tip is back along the approach's EE axis since the exit began (:class:`ExitPlan`)."""
        return self.exit.retreated(st, self.r_cc_B)

    def _start_exit(self, out: Output, inp: Inputs, new: S, reason: str, text: str, severity: int) -> None:
        """Enter RELEASING or ABORTING.  An abort during a release keeps the release's start."""
        self.reason = reason
        if not self.exit.started:
            self.exit.begin(inp.t, inp.state, self.R_free, self.a_B, self.r_cc_B)
        if self.state == S.APPROACH:
            # The approach's speed limit held the push below f_ref: unload from what was applied,
            # or the exit would push the vehicle onto the surface at the full reference.
            self.blend.f_ref = min(self.blend.f_ref, max(0.0, inp.f_cmd))
        self.exit.phase = ExitPhase.UNLOAD
        self.exit.R_hold = np.array(inp.state.R_W_B)
        self.blend.restore_s = 0.0
        if new == S.ABORTING:
            # Attitude control is re-engaged at once, about the attitude the vehicle has now.
            self.ref = MotionReference(p_W=np.array(self.ref.p_W), R_W_B=self.exit.R_hold)
        tm = self.timers
        tm.sat = tm.lost = tm.no_contact = tm.even = tm.uneven = None
        self._go(out, new, inp.t, text, severity)

    def _start_abort(self, out: Output, inp: Inputs, reason: str) -> None:
        self._start_exit(out, inp, S.ABORTING, reason, reason, SEV_CRITICAL)

    def _start_release(self, out: Output, inp: Inputs, reason: str, text: str, severity: int = SEV_INFO) -> None:
        self._start_exit(out, inp, S.RELEASING, reason, text, severity)

    def _finish_push(self, out: Output, inp: Inputs, reason: str) -> None:
        p = self.push
        if p is not None:
            p.end_reason = reason
            p.t_end = inp.t
            if self.exit.started:
                p.retreat_m = self.retreated(inp.state)
                p.exit_s = inp.t - self.exit.t0
            if self.ever_aligned:
                for k, v in self.quality.figures().items():
                    setattr(p, k, v)
            out.push_record = p
            self.push = None

    def _end_interaction(self) -> None:
        self.exit.end()

    def _leave_handover(self, out: Output, inp: Inputs, why: str, severity: int = SEV_INFO) -> None:
        """HANDOVER back to FREE_FLIGHT, or through an abort if a foot touches."""
        if inp.ind.n_contact > 0:
            self._start_abort(out, inp, AbortReason.CONTACT_IN_HANDOVER)
            return
        # Zero force held the free-flight position: back to it, at the operator's attitude.
        self.ref = MotionReference(
            p_W=np.array(self.ref.p_W), R_W_B=self.R_free if self.R_free is not None else self.ref.R_W_B
        )
        self._go(out, S.FREE_FLIGHT, inp.t, why, severity)

    # --------------------------------------------------------------- step
    def step(self, inp: Inputs) -> Output:
        """One cycle: link health, SIGTERM and the FC's mode first, then the request, the
        state's transition, the abort triggers and the command shaping."""
        t = inp.t
        dt = 0.0 if self.t_prev is None else max(0.0, min(0.1, t - self.t_prev))
        self.t_prev = t
        if self.ref is None:
            self._hold_here(inp.state)
        out = Output(cmd=Command(self.ref))
        if inp.ind.n_contact > 0:
            self.timers.last_touch = t
        # Link health first: without state we cannot control at all.
        if not self._links_usable(out, inp):
            out.stream = False
            self._answer(out, inp)
            # Nothing to release without state (the FC's failsafe flies): SIGTERM exits now.
            out.exit = inp.sigterm
            return out
        self._on_sigterm_and_mode(out, inp)
        self._answer(out, inp)
        _TRANSITIONS[self.state](self, out, inp)
        self._abort_triggers(out, inp)
        shape(self, out, inp, dt)
        if self.push is not None and self.timers.first_contact is not None:
            self.impact.after(t, inp.ind.feet_n)
            self.push.impact_peak_n = self.impact.peak_n
        if self.ever_aligned and self.state in (S.CONTACT, S.ALIGNED):
            ind = inp.ind
            self.quality.add(dt, self.state == S.ALIGNED, ind.feet_n, ind.foot_min_share, ind.cop_mm)
        if self.exiting and self.state in FREE:
            out.exit = True
        return out

    def _links_usable(self, out: Output, inp: Inputs) -> bool:
        """False while the FC's state is stale or invalid (FAULT is entered) or FAULT has not
        yet been handed back (the FC not out of offboard); True once it is back (IDLE)."""
        if not inp.fc_ok:
            if self.state not in (S.BOOT, S.FAULT):
                why = inp.fc_why or AbortReason.FC_STALE
                self._finish_push(out, inp, why)
                self._end_interaction()
                invalid = why == AbortReason.FC_STATE_INVALID
                text = "flight-controller state invalid" if invalid else "flight-controller state stale"
                self._go(out, S.FAULT, inp.t, text, SEV_CRITICAL)
                self._reset_blends()
            return False
        if self.state == S.FAULT:
            # Recover only once the flight controller has taken over (not in offboard).
            if inp.offboard:
                return False
            self._hold_here(inp.state)
            self._go(out, S.IDLE, inp.t, "flight-controller state back")
        return True

    def _on_sigterm_and_mode(self, out: Output, inp: Inputs) -> None:
        """SIGTERM releases first; the FC out of armed offboard has taken over (IDLE)."""
        if inp.sigterm and not self.exiting:
            self.exiting = True
            if self.state in PUSHING:
                self._start_release(out, inp, EndReason.SIGTERM, "SIGTERM: releasing first", SEV_WARNING)
            elif self.state == S.HANDOVER:
                self._leave_handover(out, inp, "SIGTERM", SEV_WARNING)
        if self.state not in (S.BOOT, S.IDLE) and not (inp.armed and inp.offboard):
            self._finish_push(out, inp, "fc-mode")
            self._end_interaction()
            self._go(out, S.IDLE, inp.t, "flight controller not armed in offboard", SEV_WARNING)
            self._reset_blends()

    def _reset_blends(self) -> None:
        self.blend.reset()

    # ------------------------------------------------------ ground station
    def _answer(self, out: Output, inp: Inputs) -> None:
        r = inp.request
        if r is None:
            return
        try:
            kind = RequestKind(r.kind)
        except ValueError:
            out.ack = (UNSUPPORTED, f"unknown request {r.kind}")
            return
        st = self.state
        if st in (S.BOOT, S.FAULT) or (st == S.IDLE and kind != RequestKind.ABORT):
            out.ack = (TEMPORARILY_REJECTED, f"{kind.value} rejected in {st.name}")
            return
        out.ack = _HANDLERS[kind](self, out, inp, r)

    def _on_enable(self, out: Output, inp: Inputs, r: Request) -> tuple[int, str]:
        st = self.state
        if st == S.HANDOVER:
            return ACCEPTED, ""  # a retry
        if st != S.FREE_FLIGHT:
            return TEMPORARILY_REJECTED, f"ENABLE rejected in {st.name}"
        if not inp.params_ok:
            return DENIED, f"ENABLE denied: {inp.params_note or 'FC parameters differ'}"
        if self.exiting:
            return TEMPORARILY_REJECTED, "ENABLE rejected: shutting down"
        self.tare_pending = True
        out.tare = True
        if self.cfg.contact.surface_normal is not None:
            self.ref = self._facing_surface(self.ref)
        self.R_free = np.array(self.ref.R_W_B)
        # Tilt is measured from the EE axis the approach keeps, whatever way it points.
        out.tilt_axis_W = self.R_free @ self.a_B
        self._go(out, S.HANDOVER, inp.t, "interaction engaged")
        return ACCEPTED, ""

    def _on_disable(self, out: Output, inp: Inputs, r: Request) -> tuple[int, str]:
        st = self.state
        if st == S.HANDOVER:
            self._leave_handover(out, inp, "interaction disengaged")
            return ACCEPTED, ""
        if st == S.FREE_FLIGHT:
            return ACCEPTED, ""
        return TEMPORARILY_REJECTED, f"DISABLE rejected in {st.name}: use RELEASE"

    def _on_push(self, out: Output, inp: Inputs, r: Request) -> tuple[int, str]:
        st, cfg = self.state, self.cfg
        if st not in (S.HANDOVER, *PUSHING) or (st == S.HANDOVER and self.tare_pending):
            return TEMPORARILY_REJECTED, f"PUSH rejected in {st.name}"
        if not inp.feet_ok:
            return DENIED, "PUSH denied: foot data stale, faulty or untared"
        lim = cfg.limits
        force, why = push_parameter(r.force, cfg.force.target, "force", "N", lim.max_force, "limits.max_force")
        if why is None:
            why = push_denial(cfg, force)
        if why is None:
            why = envelope_denial(self.envelope, inp.state.R_W_B, force, lim.max_force)
        if why is None:
            ramp, why = push_parameter(r.ramp, cfg.force.ramp, "ramp", "N/s", cfg.force.max_ramp, "force.max_ramp")
        if why is None:
            hold, why = push_parameter(r.hold, 0.0, "hold", "s", cfg.sequence.max_hold, "sequence.max_hold")
        if why is None and r.measure:
            _, why = push_parameter(r.measure_duration, cfg.measure.duration, "window", "s", MAX_WINDOW_S, "its limit")
        if why is not None:
            return DENIED, why  # the reason goes out as STATUSTEXT with the ACK
        self.f_target, self.ramp, self.hold = force, ramp, hold
        if st == S.HANDOVER:
            self.p_approach = np.array(inp.state.p_W)
            self.timers.first_contact = None
            self.ever_aligned = False
            self.quality.reset()
            self.push = PushRecord(t_push=inp.t, target_force_n=force, ramp_n_s=ramp, hold_s=hold)
            out.new_push = True
            self._go(out, S.APPROACH, inp.t, f"push {force:.1f} N")
        return ACCEPTED, ""

    def _on_release(self, out: Output, inp: Inputs, r: Request) -> tuple[int, str]:
        st = self.state
        if st in PUSHING:
            self._start_release(out, inp, EndReason.RELEASE, "release")
        elif st == S.HANDOVER:
            self._leave_handover(out, inp, "release before push")
        return ACCEPTED, ""

    def _on_abort(self, out: Output, inp: Inputs, r: Request) -> tuple[int, str]:
        if self.state in (S.HANDOVER, *PUSHING, S.RELEASING):
            self._start_abort(out, inp, AbortReason.GCS_ABORT)
        return ACCEPTED, ""

    def _on_setpoint(self, out: Output, inp: Inputs, r: Request) -> tuple[int, str]:
        if self.state != S.FREE_FLIGHT:
            return TEMPORARILY_REJECTED, f"SETPOINT rejected in {self.state.name}: free flight only"
        if r.xyz is None or not all(math.isfinite(c) for c in r.xyz):
            return DENIED, "SETPOINT denied: x, y, z must be finite"
        p = np.array(r.xyz, dtype=float)
        if np.linalg.norm(p - inp.state.p_W) > SETPOINT_MAX_M:
            return DENIED, f"SETPOINT denied: more than {SETPOINT_MAX_M:g} m from the vehicle"
        R = self.ref.R_W_B
        if math.isfinite(r.yaw):
            R = euler_to_rot(0.0, 0.0, r.yaw)
        self.ref = MotionReference(p_W=p, R_W_B=R)
        return ACCEPTED, ""

    # ---------------------------------------------------------- transitions
    def _in_nothing(self, out: Output, inp: Inputs) -> None:
        pass

    def _in_boot(self, out: Output, inp: Inputs) -> None:
        if inp.feet_ok and inp.params_checked:
            self._hold_here(inp.state)
            self._go(out, S.IDLE, inp.t, "links up")

    def _in_idle(self, out: Output, inp: Inputs) -> None:
        self.R_free = None
        self._hold_here(inp.state)  # follow the vehicle: offboard starts without a jump
        if inp.armed and inp.offboard:
            self._go(out, S.FREE_FLIGHT, inp.t, "armed in offboard")

    def _in_handover(self, out: Output, inp: Inputs) -> None:
        if inp.ind.n_contact > 0 and not self.tare_pending:
            # Nothing should touch at zero force: the vehicle drifted onto the surface.
            self._start_abort(out, inp, AbortReason.CONTACT_IN_HANDOVER)
            return
        if inp.t - self.t_enter >= self.cfg.sequence.handover_timeout:
            self.tare_pending = False
            self._leave_handover(out, inp, "handover-timeout: no PUSH", SEV_NOTICE)
            return
        if not self.tare_pending:
            return
        if inp.tare_failed:
            self.tare_pending = False  # (back in FREE_FLIGHT the bias keeps learning)
            self._leave_handover(out, inp, f"tare implausible: {inp.tare_failed}", SEV_ERROR)
        elif inp.t - self.t_enter >= self.cfg.sequence.tare_time:
            self.tare_pending = False
            out.bias = "freeze"
            out.reset_contact = True

    def _in_approach(self, out: Output, inp: Inputs) -> None:
        t, ind = inp.t, inp.ind
        if ind.n_contact >= 1:
            p = self.push
            if p is not None and p.time_to_contact_s is None:
                p.time_to_contact_s = t - p.t_push
                p.impact_speed_m_s = self.impact.touched(t)
                self.timers.first_contact = t
                # The approach was speed-limited: ramp on from the force actually applied.
                self.blend.f_ref = min(self.blend.f_ref, max(0.0, inp.f_cmd))
            self.timers.no_contact = None
            self._go(out, S.CONTACT, t, f"{ind.n_contact} feet touching")
            return
        self.impact.approach(t, ind.v_axis)
        if self.p_approach is not None:
            travelled = float(self.a_B @ (inp.state.R_W_B.T @ (inp.state.p_W - self.p_approach)))
            if travelled > self.cfg.approach.max_distance:
                self._start_abort(out, inp, AbortReason.NO_CONTACT)

    def _in_contact(self, out: Output, inp: Inputs) -> None:
        t, ind, q = inp.t, inp.ind, self.cfg.sequence
        # The first alignment times from the first touch; a re-alignment from its own CONTACT entry.
        if self.ever_aligned:
            t0, timeout, reason = self.t_enter, q.realign_timeout, AbortReason.REALIGN_TIMEOUT
        else:
            t0 = self.timers.first_contact if self.timers.first_contact is not None else self.t_enter
            timeout, reason = q.align_timeout, AbortReason.ALIGN_TIMEOUT
        c = self.cfg.contact
        even = self.loads_even(ind, c.aligned_min_share, max(c.aligned_min_n, self.cfg.feet.contact_on_n))
        if even and self.timers.even is None:
            self.timers.even = t
        elif not even:
            self.timers.even = None
        if even and t - self.timers.even >= q.aligned_dwell:
            p = self.push
            if p is not None and p.time_to_aligned_s is None:
                p.time_to_aligned_s = t - p.t_push
            self.timers.aligned = t
            self.ever_aligned = True
            self.timers.even = self.timers.uneven = None
            self._go(out, S.ALIGNED, t, f"3 feet loaded, least {ind.foot_min_share:.2f} of f/3")
        elif t - t0 > timeout:
            self._start_abort(out, inp, reason)
        elif ind.n_contact == 0:
            # Bounced off: back to a speed-limited approach with the attitude held.
            if self.timers.no_contact is None:
                self.timers.no_contact = t
            elif t - self.timers.no_contact >= q.contact_lost_time:
                self.timers.no_contact = None
                self._go(out, S.APPROACH, t, "bounced off", SEV_NOTICE)
        else:
            self.timers.no_contact = None

    def loads_even(self, ind, share: float, min_n: float | None = None) -> bool:
        """Three feet touching, each carrying at least ``share`` of f/3 (NaN: no) and at least
        ``min_n`` N (default ``feet.contact_on_n``): at a light push a share alone is less
        than a touch."""
        if ind.n_contact != 3 or not ind.foot_min_share >= share:
            return False
        f1, f2, f3 = ind.feet_n
        return min(f1, f2, f3) >= (self.cfg.feet.contact_on_n if min_n is None else min_n)

    def _in_aligned(self, out: Output, inp: Inputs) -> None:
        t, ind = inp.t, inp.ind
        light = min(ind.feet_ahead_n) if ind.n_contact == 3 else math.inf
        if 0 < ind.n_contact < 3 or light < max(self.cfg.contact.aligned_exit_n, self.cfg.feet.contact_on_n):
            # A foot off the surface, or light (or soon to be, on its falling rate), is not aligned
            # however briefly: no dwell (that is for a low share on a loaded foot).  No foot is
            # contact-lost's.
            self.timers.uneven = self.timers.even = None
            why = f"{ind.n_contact} feet touching" if ind.n_contact < 3 else f"a foot heading to {light:.2f} N"
            self._go(out, S.CONTACT, t, why, SEV_NOTICE)
            return
        held = ind.n_contact == 0 or self.loads_even(ind, 0.5 * self.cfg.contact.aligned_min_share)
        if held:
            self.timers.uneven = None
        elif self.timers.uneven is None:
            self.timers.uneven = t
        if self.timers.uneven is not None and t - self.timers.uneven >= self.cfg.sequence.aligned_dwell:
            self.timers.uneven = self.timers.even = None
            self._go(out, S.CONTACT, t, f"a foot at {ind.foot_min_share:.2f} of f/3", SEV_NOTICE)
        elif self.hold > 0 and self.timers.aligned is not None and t - self.timers.aligned >= self.hold:
            self._start_release(out, inp, EndReason.HOLD_COMPLETE, "hold time elapsed")

    def tilt_beyond_free(self, R_W_B: np.ndarray) -> float:
        """Degrees the body's z axis is tilted beyond the free-flight attitude's."""
        free = self.R_free[2, 2] if self.R_free is not None else 1.0
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(R_W_B[2, 2])))))
        return tilt - math.degrees(math.acos(max(-1.0, min(1.0, float(free)))))

    def _feet_off(self, inp: Inputs) -> bool:
        """No foot has touched for ``contact_lost_time`` (with stale foot data: assumed,
        the retreat distance then decides alone)."""
        if not inp.feet_ok:
            return True
        return inp.ind.n_contact == 0 and inp.t - self.timers.last_touch >= self.cfg.sequence.contact_lost_time

    def _clear(self, inp: Inputs) -> bool:
        """Clear of the surface: the feet are off and the vehicle has retreated far enough."""
        return self.retreated(inp.state) >= RETREAT_FRACTION * self.cfg.sequence.backoff and self._feet_off(inp)

    def _in_exit(self, out: Output, inp: Inputs) -> None:
        t, q = inp.t, self.cfg.sequence
        clear = self._clear(inp)
        if self.exit.phase == ExitPhase.RESTORE and clear and self.blend.restore_s >= 1.0:
            self._finish_exit(out, inp)
            return
        if t - self.t_enter >= q.release_timeout:  # each of RELEASING and ABORTING is bounded
            if clear:
                self._finish_exit(out, inp)
            elif self.state == S.RELEASING:
                self._start_abort(out, inp, AbortReason.RELEASE_STUCK)  # the retreat keeps its origin
            else:
                self._finish_push(out, inp, self.reason)
                self._end_interaction()
                self._go(out, S.FAULT, t, f"abort-stuck ({self.reason}): cannot clear the surface", SEV_CRITICAL)
                self._reset_blends()
            return
        if self.exit.phase == ExitPhase.UNLOAD:
            engaged = self.state == S.RELEASING or self.blend.s_ang <= 0.0
            if self.blend.f_ref <= 0.0 and engaged:
                self.enter_phase(ExitPhase.RETREAT, inp)
        elif self.exit.phase == ExitPhase.RETREAT:
            # The attitude is restored as soon as the feet are off: holding a tilt the
            # surface imposed costs lateral thrust the vehicle may not have.
            if self._feet_off(inp):
                self.enter_phase(ExitPhase.RESTORE, inp)
        elif self.exit.phase == ExitPhase.RESTORE and not self._feet_off(inp):
            # Touched again: hold the attitude as it is until the feet are off.
            self.enter_phase(ExitPhase.RETREAT, inp)

    def enter_phase(self, phase: ExitPhase, inp: Inputs) -> None:
        """The one place an exit changes phase.

        Entering RETREAT sets the retreat target (``sequence.backoff`` back along -a) and
        the attitude to hold; RESTORE is entered only through RETREAT, so that restoring
        the attitude early (the attitude-first exit) never skips the retreat.
        """
        if phase == ExitPhase.RETREAT:
            if self.exit.phase == ExitPhase.UNLOAD and self.state == S.RELEASING:
                self.exit.R_hold = np.array(inp.state.R_W_B)  # a release holds the attitude the vehicle has
            elif self.exit.phase == ExitPhase.RESTORE:
                self.exit.R_hold = np.array(self.ref.R_W_B)  # touched again mid-restore: hold it there
            self.ref = MotionReference(p_W=self._backoff_point(), R_W_B=self.exit.R_hold)
        elif phase == ExitPhase.RESTORE:
            if self.exit.phase == ExitPhase.UNLOAD:
                self.enter_phase(ExitPhase.RETREAT, inp)
                self.exit.R_hold = np.array(self.ref.R_W_B)
            self.blend.restore_s = 0.0
        self.exit.phase = phase

    def _finish_exit(self, out: Output, inp: Inputs) -> None:
        why = "released" if self.state == S.RELEASING else f"abort complete ({self.reason})"
        sev = SEV_INFO if self.state == S.RELEASING else SEV_WARNING
        self._finish_push(out, inp, self.reason or EndReason.RELEASE)
        # Hold the backed-off pose with the free-flight attitude, not wherever the vehicle is.
        self.ref = MotionReference(p_W=self._backoff_point(), R_W_B=self.exit.R_end)
        self._end_interaction()
        self._go(out, S.FREE_FLIGHT, inp.t, why, sev)

    # --------------------------------------------------------- abort triggers
    def _abort_triggers(self, out: Output, inp: Inputs) -> None:
        st, lim = self.state, self.cfg.limits
        if st not in PUSHING and st != S.RELEASING:
            self.timers.sat = None
            return
        released = inp.ind.n_contact > 0 or self.blend.s_ang > 0.0
        reason = None
        for check in ABORT_TRIGGERS:  # the first that names a reason wins
            reason = check(self, inp, released)
            if reason:
                break
        # Saturation only names the abort when nothing above did; its timer runs regardless.
        if st in PUSHING and inp.saturated:
            if self.timers.sat is None:
                self.timers.sat = inp.t
            elif inp.t - self.timers.sat >= lim.saturation_time and not reason:
                reason = AbortReason.SATURATION
        else:
            self.timers.sat = None
        if reason:
            self._start_abort(out, inp, reason)
            if reason == AbortReason.SATURATION:
                # The rotors cannot give what is asked: the push goes at once, and the motion
                # reference starts from where the vehicle is, so that the position error the
                # saturation built up does not come back as a new demand.
                self.blend.f_ref = 0.0
                self.ref = MotionReference(p_W=np.array(inp.state.p_W), R_W_B=self.exit.R_hold)

    def _twist(self, R_W_B: np.ndarray) -> float:
        """rad of rotation about the EE axis since the free-flight attitude (0 before ENABLE)."""
        if self.R_free is None:
            return 0.0
        q = rot_to_quat(self.R_free.T @ R_W_B)
        along = float(q[1:] @ self.a_B)
        return abs(2.0 * math.atan2(along, float(q[0])))

    def _release_rate(self, st: VehicleState) -> float:
        """rad/s about the passive axes (the body rate with its part along a removed)."""
        w = st.w_B
        wa = float(w @ self.a_B)
        return math.sqrt(max(0.0, float(w @ w) - wa * wa))


# Dispatch tables: one handler per request kind and per state.
_HANDLERS = {
    RequestKind.ENABLE: Machine._on_enable,
    RequestKind.DISABLE: Machine._on_disable,
    RequestKind.PUSH: Machine._on_push,
    RequestKind.RELEASE: Machine._on_release,
    RequestKind.ABORT: Machine._on_abort,
    RequestKind.SETPOINT: Machine._on_setpoint,
}

# ----------------------------------------------------------- abort triggers
# Each check sees the machine, the inputs and whether the released axes are free
# (a foot touches or they are still released), and names an abort or returns None.


def _feet_stale(m: Machine, inp: Inputs, released: bool) -> AbortReason | None:
    return AbortReason.FEET_STALE if not inp.feet_ok else None


def _foot_overload(m: Machine, inp: Inputs, released: bool) -> AbortReason | None:
    # Beyond the sensor's range the reading means nothing and the probe is at risk.
    return AbortReason.FOOT_OVERLOAD if float(np.max(inp.ind.feet_n)) > m.cfg.feet.max_force_n else None


def _slip(m: Machine, inp: Inputs, released: bool) -> AbortReason | None:
    if m.state not in (S.CONTACT, S.ALIGNED) or not inp.ind.slipped:
        return None
    if m.push is not None:
        m.push.slips += 1
    return AbortReason.SLIP


def _tilt(m: Machine, inp: Inputs, released: bool) -> AbortReason | None:
    # Not once the feet are off and attitude control is back: restoring the free-flight
    # attitude during a release turns a away from the surface normal.
    return AbortReason.TILT if released and inp.ind.tilt > m.limits.tilt else None


def _tilt_away(m: Machine, inp: Inputs, released: bool) -> AbortReason | None:
    # The tilt from the approach axis cannot tell a pivot towards the surface from one away.
    return AbortReason.TILT_AWAY if released and inp.ind.tilt_away > m.limits.tilt_away else None


def _tilt_rate(m: Machine, inp: Inputs, released: bool) -> AbortReason | None:
    return AbortReason.TILT_RATE if released and m._release_rate(inp.state) > m.limits.release_rate else None


def _twist(m: Machine, inp: Inputs, released: bool) -> AbortReason | None:
    # The tilt indicator cannot see a rotation about the EE axis: a moves not at all.
    return AbortReason.TWIST if m._twist(inp.state.R_W_B) > m.limits.twist else None


def _over_force(m: Machine, inp: Inputs, released: bool) -> AbortReason | None:
    ind = inp.ind
    return AbortReason.OVER_FORCE if ind.observer_valid and ind.f_est > m.cfg.limits.max_force else None


def _contact_lost(m: Machine, inp: Inputs, released: bool) -> AbortReason | None:
    if not (m.state == S.ALIGNED and inp.ind.n_contact == 0):
        m.timers.lost = None
        return None
    if m.timers.lost is None:
        m.timers.lost = inp.t
        return None
    return AbortReason.CONTACT_LOST if inp.t - m.timers.lost >= m.cfg.sequence.contact_lost_time else None


ABORT_TRIGGERS = (_feet_stale, _foot_overload, _slip, _tilt, _tilt_away, _tilt_rate, _twist, _over_force, _contact_lost)
"""The abort checks of a push or release, in priority order: the first that names a
reason aborts (``saturation``, timed on its own, only when none did).  A stale or
overloaded foot comes first, since every later check reads the feet or needs them."""

_TRANSITIONS = {
    S.BOOT: Machine._in_boot,
    S.IDLE: Machine._in_idle,
    S.FREE_FLIGHT: Machine._in_nothing,
    S.HANDOVER: Machine._in_handover,
    S.APPROACH: Machine._in_approach,
    S.CONTACT: Machine._in_contact,
    S.ALIGNED: Machine._in_aligned,
    S.RELEASING: Machine._in_exit,
    S.ABORTING: Machine._in_exit,
    S.FAULT: Machine._in_nothing,
}
