"""Command shaping for the interaction state machine: the blends and force ramps of
each state, and the three phases of every exit (docs/architecture.md, "The
sequence").

:class:`Blends` holds the command's fades, :class:`ExitPlan` the geometry an exit
started from, and :func:`shape` turns the machine's state into the cycle's
:class:`~align_agent.control.core.Command` through one small shaper per state group
(:data:`SHAPERS`).  The transitions stay in :mod:`.state_machine`; this module only
moves the command towards what the current state asks for.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from ..control.core import Command
from ..control.state import MotionReference, VehicleState
from ..geometry import blend_rotation, euler_to_rot, yaw_of
from ..wire import S
from .machine_io import EXITS, FREE, Inputs, Output

if TYPE_CHECKING:
    from .state_machine import Machine

# An exit tilted this much beyond the free-flight attitude puts attitude before position: the
# lateral reference follows the vehicle while the retreat along -a goes on, and the attitude
# is restored as soon as no foot touches (holding such a tilt in free air costs lateral thrust
# the rotors may not have).
EXIT_ATTITUDE_FIRST_DEG = 8.0


class ExitPhase(Enum):
    """The phases of every exit, in order (:mod:`.state_machine`); ``Machine.enter_phase`` owns the moves."""

    NONE = ""  # not exiting
    UNLOAD = "unload"
    RETREAT = "retreat"
    RESTORE = "restore"


def level(R: np.ndarray) -> np.ndarray:
    """Roll and pitch removed: the yaw-only attitude with the same heading."""
    return euler_to_rot(0.0, 0.0, yaw_of(R))


def ramp(x: float, target: float, rate: float, dt: float) -> float:
    """``x`` moved towards ``target`` by at most ``rate * dt``."""
    step = rate * dt
    return min(target, x + step) if x < target else max(target, x - step)


@dataclass
class Blends:
    """The command's fades (each in [0, 1]) and force reference."""

    s_lin: float = 0.0  # EE-axis position handed to force control
    s_ang: float = 0.0  # roll/pitch about the EE axes released
    f_ref: float = 0.0  # N, the force reference
    s_bal: float = 0.0  # the foot balance faded in
    restore_s: float = 0.0  # exit: progress of the attitude back to the free-flight one
    tip_anchor: np.ndarray | None = None  # CONTACT, contact_lateral "tip": the tip held, W

    def reset(self) -> None:
        """Pose control, no force, no balance (FAULT, the FC taking over)."""
        self.s_lin = self.s_ang = self.f_ref = self.s_bal = 0.0


@dataclass
class ExitPlan:
    """Where an exit (RELEASING or ABORTING) started and the attitudes it holds."""

    phase: ExitPhase = ExitPhase.NONE
    t0: float = 0.0  # s, FC time the exit began
    p0: np.ndarray | None = None  # m, W: position at the start (None: no exit under way)
    tip0: np.ndarray | None = None  # m, W: the EE tip-circle centre at the start
    R_end: np.ndarray | None = None  # the attitude the exit ends with
    a_W: np.ndarray | None = None  # the EE axis the retreat runs along, W
    R_hold: np.ndarray | None = None  # the attitude held during the retreat

    @property
    def started(self) -> bool:
        return self.p0 is not None

    def begin(self, t: float, st: VehicleState, R_free: np.ndarray | None, a_B: np.ndarray, r_cc_B) -> None:
        """Record the exit's start.  It backs off along the EE axis the approach kept (the best
        proxy for the surface normal there is), not along a pivot's tilt of it."""
        self.t0 = t
        self.p0 = np.array(st.p_W)
        self.a_W = (R_free if R_free is not None else st.R_W_B) @ a_B
        self.tip0 = st.p_W + st.R_W_B @ r_cc_B
        self.R_end = R_free if R_free is not None else level(st.R_W_B)

    def backoff_point(self, backoff_m: float, r_cc_B) -> np.ndarray:
        """The position that puts the EE tip ``backoff_m`` back along the approach's EE axis
        from where it was when the exit began, at the attitude the exit ends with: the tip,
        not the CoM, since levelling a tilted vehicle swings its tip towards the surface."""
        tip = self.tip0 - backoff_m * self.a_W
        return tip - self.R_end @ r_cc_B

    def retreated(self, st: VehicleState, r_cc_B) -> float:
        """m the EE tip is back along the approach's EE axis from where it was when the exit
        started, with the vehicle at the attitude the exit ends with (0 outside an exit)."""
        if self.p0 is None:
            return 0.0
        return -float(self.a_W @ (st.p_W + self.R_end @ r_cc_B - self.tip0))

    def end(self) -> None:
        self.p0 = self.a_W = self.R_hold = self.tip0 = self.R_end = None
        self.phase = ExitPhase.NONE


@dataclass
class _Shaped:
    """What a shaper adds to the command beyond the blends."""

    approach_speed: float | None = None  # m/s along a (None: force control alone)
    attitude_first: bool = False  # the allocator puts torque before lateral force


def _free(m: Machine, inp: Inputs, dt: float) -> _Shaped:
    # Full pose control (a disengage blends back quickly).
    q, b = m.cfg.sequence, m.blend
    b.s_lin = ramp(b.s_lin, 0.0, 1.0 / q.restore_time, dt)
    b.s_ang = ramp(b.s_ang, 0.0, 1.0 / q.release_axes_time, dt)
    b.f_ref = 0.0
    return _Shaped()


def _handover(m: Machine, inp: Inputs, dt: float) -> _Shaped:
    # Full pose control until a PUSH: with z_E released at zero force nothing holds the
    # vehicle along a, and a model error walks it onto the surface or away.
    b = m.blend
    b.s_ang = b.f_ref = 0.0
    b.s_lin = ramp(b.s_lin, 0.0, 1.0 / m.cfg.sequence.handover_time, dt)
    return _Shaped()


def _approach(m: Machine, inp: Inputs, dt: float) -> _Shaped:
    # z_E handed over to force control while the force ramps from 0.
    b = m.blend
    b.s_lin = ramp(b.s_lin, 1.0, 1.0 / m.cfg.sequence.handover_time, dt)
    b.f_ref = ramp(b.f_ref, m.f_target, m.ramp, dt)
    return _Shaped(approach_speed=m.cfg.approach.speed)


def _lateral(m: Machine, inp: Inputs) -> None:
    """CONTACT's lateral reference (``control.contact_lateral``; docs/margin_sweep.md)."""
    lateral, b, st = m.cfg.control.contact_lateral, m.blend, inp.state
    if m.state != S.CONTACT:
        b.tip_anchor = None
    elif lateral == "follow":
        # Lateral stiffness would act about the touching foot with the lever |l_C|: the
        # reference follows the vehicle (damping only) until all feet touch.
        m.ref = MotionReference(p_W=np.array(st.p_W), R_W_B=m.ref.R_W_B)
    elif lateral == "tip":
        # The tip-circle centre held where CONTACT began: the CoM reference swings with the
        # attitude about it, as a pivot about the feet does.
        if b.tip_anchor is None:
            b.tip_anchor = st.p_W + st.R_W_B @ m.r_cc_B
        m.ref = MotionReference(p_W=b.tip_anchor - st.R_W_B @ m.r_cc_B, R_W_B=m.ref.R_W_B)


def _contact(m: Machine, inp: Inputs, dt: float) -> _Shaped:
    q, b = m.cfg.sequence, m.blend
    _lateral(m, inp)
    b.s_lin = ramp(b.s_lin, 1.0, 1.0 / q.handover_time, dt)
    if inp.ind.n_contact > 0:  # passive axes released only while a foot touches
        b.s_ang = ramp(b.s_ang, 1.0, 1.0 / q.release_axes_time, dt)
    t1 = m.timers.first_contact
    if t1 is not None and inp.t - t1 < m.cfg.approach.touchdown_dwell:
        return _Shaped(approach_speed=0.0)  # brake: the speed loop damps the axial speed, the force waits
    b.f_ref = ramp(b.f_ref, m.f_target, m.ramp, dt)
    return _Shaped()


def _exit(m: Machine, inp: Inputs, dt: float) -> _Shaped:
    q, b, x = m.cfg.sequence, m.blend, m.exit
    aborting = m.state == S.ABORTING
    axes, restore = 1.0 / q.release_axes_time, 1.0 / q.restore_time
    shaped = _Shaped()
    if x.a_W is not None and m.R_free is not None and m.tilt_beyond_free(inp.state.R_W_B) > EXIT_ATTITUDE_FIRST_DEG:
        # Attitude first: the lateral reference follows the vehicle (the retreat's target
        # along -a stays), and the free-flight attitude comes back as soon as no foot touches.
        shaped.attitude_first = True
        if x.phase != ExitPhase.RESTORE and inp.ind.n_contact == 0:
            m.enter_phase(ExitPhase.RESTORE, inp)
        p = np.asarray(inp.state.p_W, dtype=float)
        along = float(x.a_W @ (m.ref.p_W - p))
        m.ref = MotionReference(p_W=p + along * x.a_W, R_W_B=m.ref.R_W_B)
    b.f_ref = ramp(b.f_ref, 0.0, q.abort_force_rate if aborting else m.ramp, dt)
    if aborting or x.phase != ExitPhase.UNLOAD:
        b.s_ang = ramp(b.s_ang, 0.0, axes, dt)
    if x.phase in (ExitPhase.RETREAT, ExitPhase.RESTORE):
        b.s_lin = ramp(b.s_lin, 0.0, restore, dt)
    if x.phase == ExitPhase.RESTORE and m.R_free is not None:
        # An abort turns back fast (within release_axes_time), a release gently.
        b.restore_s = min(1.0, b.restore_s + (axes if aborting else restore) * dt)
        m.ref = MotionReference(p_W=m.ref.p_W, R_W_B=blend_rotation(x.R_hold, m.R_free, b.restore_s))
    elif x.phase == ExitPhase.RESTORE:
        b.restore_s = 1.0
    return shaped


def _shaper_table():
    table = {s: _free for s in FREE}
    table.update({S.HANDOVER: _handover, S.APPROACH: _approach, S.CONTACT: _contact, S.ALIGNED: _contact})
    table.update({s: _exit for s in EXITS})
    return table


SHAPERS = _shaper_table()
"""One shaper per state: the order of the state table in README.md."""


def shape(m: Machine, out: Output, inp: Inputs, dt: float) -> None:
    """The cycle's command for the machine's state, into ``out.cmd``."""
    shaped = SHAPERS[m.state](m, inp, dt)
    b, cfg = m.blend, m.cfg
    axes = 1.0 / cfg.sequence.release_axes_time
    # Roll/pitch are never left released in free air: re-engaged within release_axes_time.
    if inp.ind.n_contact == 0:
        b.s_ang = ramp(b.s_ang, 0.0, axes, dt)
    # The foot balance fades in over release_axes_time while ALIGNED with three feet loaded,
    # and goes at once when a foot drops: it must never act while the vehicle pivots.
    if (
        m.state == S.ALIGNED
        and cfg.control.foot_balance == "on"
        and m.loads_even(inp.ind, 0.5 * cfg.contact.aligned_min_share)
    ):
        b.s_bal = ramp(b.s_bal, 1.0, axes, dt)
    else:
        b.s_bal = 0.0
    out.cmd = Command(
        m.ref,
        s_lin=b.s_lin,
        s_ang=b.s_ang,
        f_ref=b.f_ref,
        approach_speed=shaped.approach_speed,
        attitude_first=shaped.attitude_first,
        balance=b.s_bal,
    )
    out.stream = m.state != S.FAULT


__all__ = ["EXIT_ATTITUDE_FIRST_DEG", "SHAPERS", "Blends", "ExitPhase", "ExitPlan", "level", "ramp", "shape"]
