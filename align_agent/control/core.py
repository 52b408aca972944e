"""One control cycle, without I/O: sense (observer + contact indicators), then act
(hybrid law + allocation).  The daemon's state machine sits between the two and
decides the :class:`Command`; the benchmark drives the same object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..allocation import AllocationResult, make_allocator
from ..allocation.envelope import wrench_reach
from ..config.model import Config
from ..vehicle import VehicleModel, build
from .balance import FootBalance, load_figures
from .contact import (
    DeltaWindow,
    FootContactDetector,
    SlipMonitor,
    SurfaceNormal,
    TiltAway,
    beta_from_axis,
    dcc_of,
)
from .dynamics import bias_wrench
from .law import HybridController
from .observer import MomentumObserver, ee_force_on_surface
from .state import MotionReference, VehicleState


def level_axis(R_W_B: np.ndarray, a_B) -> tuple[float, float, float]:
    """``a_B`` in W at the attitude with roll and pitch removed (same heading)."""
    r0, r1 = R_W_B[0, 0], R_W_B[1, 0]
    h = math.hypot(r0, r1)
    c, s = (r0 / h, r1 / h) if h > 1e-12 else (1.0, 0.0)
    a0, a1, a2 = a_B
    return (c * a0 - s * a1, s * a0 + c * a1, a2)


@dataclass
class Command:
    """What the control law should do this cycle (chosen by the state machine).

    ``s_lin``/``s_ang``: selection blend in [0, 1]; ``f_ref``: N along a;
    ``approach_speed``: m/s speed limit while no foot touches (None = off);
    ``attitude_first``: when the allocation saturates, roll/pitch torques come
    before the force along the EE axis (an exit that must turn back level).
    ``balance``: in [0, 1], the fade of the foot-balancing torque (0 = off, the
    paper's passive law; :mod:`align_agent.control.balance`).
    """

    ref: MotionReference
    s_lin: float = 0.0
    s_ang: float = 0.0
    f_ref: float = 0.0
    approach_speed: float | None = None
    attitude_first: bool = False
    balance: float = 0.0


@dataclass
class Indicators:
    """What the sensors say this cycle."""

    t: float = 0.0  # s, state timestamp
    feet_n: np.ndarray = field(default_factory=lambda: np.zeros(3))  # N per foot
    # N per foot, each carried contact.aligned_exit_lead s ahead on its falling rate
    feet_ahead_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    touching: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=bool))
    n_contact: int = 0
    f_est: float = 0.0  # N, EE force on the surface along a (observer)
    f_feet: float = 0.0  # N, sum of the feet
    beta: float = math.nan  # rad, EE axis vs the surface normal (NaN: normal unknown)
    dcc: float = math.nan  # m
    tilt: float = 0.0  # rad, EE axis vs the normal (while unknown: vs the EE axis the approach keeps)
    tilt_away: float = 0.0  # rad, EE axis turned outside where a pivot on the feet goes (normal unknown)
    slipped: bool = False
    observer_valid: bool = False
    v_axis: float = 0.0  # m/s, CoM velocity along a (towards the surface)
    foot_min_share: float = math.nan  # least-loaded foot / (f_feet / 3) (NaN: under 1 N in all)
    cop_mm: float = math.nan  # mm, the feet's centre of pressure from the tip-circle centre


class ControlCore:
    """The control core's contract: once per state sample, ``sense`` then ``act``.

    1. ``sense(state, feet_n, feet_rate)``: ``state`` is a :class:`VehicleState` (s, m,
       m/s in B, R_W_B, rad/s in B), ``feet_n`` the three foot forces (N) and
       ``feet_rate`` their rates (N/s; None: unknown, taken as steady).  It advances the
       momentum observer with the wrench applied since the previous sample and returns
       :class:`Indicators` (``f_est`` N along a, ``n_contact``, ``beta``/``tilt``/``tilt_away``/``dcc``
       in rad and m, slip, ``observer_valid``, ``foot_min_share``, ``cop_mm`` and
       ``feet_ahead_n``, N, each foot's load ``contact.aligned_exit_lead`` s ahead).
    2. The caller (the state machine) chooses a :class:`Command` from them.
    3. ``act(state, cmd)`` with the *same* sample: hybrid law (plus the foot-balancing
       torque, N m, faded by ``cmd.balance``), then allocation.  It
       returns the :class:`AllocationResult` (thrusts N, normalised commands, tilts)
       and remembers the achieved wrench for the next ``sense``.

    Calling ``act`` without ``sense`` for that sample is allowed (the bias terms are
    then recomputed) but the observer will not have seen the sample.  Between pushes
    the daemon calls ``new_push`` (surface forgotten) and sets ``tilt_axis_W`` (the EE
    axis in W that tilt is measured from while the surface normal is unknown).  No
    clock, no I/O: time enters as ``state.t``.
    """

    def __init__(self, cfg: Config, model: VehicleModel | None = None):
        self.cfg = cfg
        self.model = m = model or build(cfg)
        ee = m.ee
        self.a_B = np.array(ee.a_B)
        self.r_cc_B = np.array(ee.r_cc_B)
        self.r_feet_B = np.array(ee.r_feet_B)
        oc = cfg.control.observer
        self.observer = MomentumObserver(m.mass, m.J, oc.gain, oc.max_gap, bias_time=oc.bias_time)
        fc = cfg.feet
        self.feet = FootContactDetector(fc.contact_on_n, fc.contact_off_n, fc.contact_samples)
        self.normal = SurfaceNormal(cfg.contact.surface_normal)
        self.slip = SlipMonitor(cfg.limits.slip_distance, cfg.limits.slip_window)
        self.away = TiltAway(self.a_B, self.r_cc_B, self.r_feet_B)
        self.delta = DeltaWindow(size=int(cfg.control.state_rate_hz))  # the last second
        cc = cfg.control
        self.balance = FootBalance(
            self.a_B,
            cfg.end_effector.d_r,
            cc.foot_balance_max,
            cc.foot_balance_kp,
            cc.foot_balance_ti,
            cc.foot_balance_kd,
        )
        self.cop_B = (0.0, 0.0, 0.0)  # m, B: the centre of pressure's offset from the tip-circle centre
        self._feet_rows = tuple(tuple(float(v) for v in row) for row in self.r_feet_B)  # read every cycle
        self._cc = tuple(float(v) for v in self.r_cc_B)
        self.law = HybridController(
            m.mass, m.J, ee.R_B_E, cfg.control.motion, cfg.force, cfg.limits.max_force, wrench_reach(m)
        )
        self.allocator = make_allocator(m)
        self.applied = np.zeros(6)  # achieved wrench of the last command
        self.last: AllocationResult | None = None
        self._t_prev: float | None = None
        self.ind = Indicators()
        self.h = np.zeros(6)
        # EE axis in W that tilt is measured from while the surface normal is unknown
        # (``tilt_axis_W``, set at ENABLE to the axis the approach keeps; None: the axis at
        # level attitude), kept as floats: it is read every cycle and set once a push.
        self._tilt_ref: tuple[float, float, float] | None = None
        self._a = tuple(self.a_B.tolist())

    @property
    def tilt_axis_W(self) -> np.ndarray | None:
        return None if self._tilt_ref is None else np.array(self._tilt_ref)

    @tilt_axis_W.setter
    def tilt_axis_W(self, axis_W) -> None:
        self._tilt_ref = None if axis_W is None else tuple(float(c) for c in axis_W)

    def new_push(self) -> None:
        """A push starts: the surface may be another one (normal, slip, delta forgotten)."""
        self.normal.forget()
        self.slip.reset()
        self.away.reset()
        self.delta.reset()
        self.balance.reset()

    def sense(self, state: VehicleState, feet_n: np.ndarray, feet_rate=None) -> Indicators:
        """Observer and contact indicators for a new state sample, foot forces (N) and
        their rates (N/s)."""
        m = self.model
        self.h = bias_wrench(m.mass, m.J, state.v_B, state.w_B, state.R_W_B)  # shared with act()
        w_e = self.observer.update(state, self.applied, self.h)
        ind = self.ind
        ind.t = state.t
        ind.feet_n = feet_n
        touching = self.feet.update(feet_n)
        ind.touching = touching
        n = ind.n_contact = int(np.count_nonzero(touching))
        ind.f_est = ee_force_on_surface(w_e, self.a_B)
        f1, f2, f3 = feet_n.tolist()
        ind.f_feet = f1 + f2 + f3
        if feet_rate is None:
            ind.feet_ahead_n = (f1, f2, f3)
        else:
            # Only a falling load is carried ahead: the exit must not wait for the feet's latency.
            r1, r2, r3 = feet_rate
            lead = self.cfg.contact.aligned_exit_lead
            ind.feet_ahead_n = (f1 + lead * min(0.0, r1), f2 + lead * min(0.0, r2), f3 + lead * min(0.0, r3))
        share, c = load_figures((f1, f2, f3), self._feet_rows, self._cc, self._a)
        self.cop_B = c
        ind.foot_min_share = share
        ind.cop_mm = 1000.0 * math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) if share == share else math.nan
        ind.observer_valid = self.observer.valid
        R = state.R_W_B
        self.normal.observe(R, self.a_B, n)
        n_W = self.normal.n_W
        axis_W = R @ self.a_B
        ind.v_axis = float(self.a_B @ state.v_B)
        if n_W is not None:
            ind.beta = beta_from_axis(axis_W, n_W)
            ind.tilt = ind.beta
            ind.tilt_away = 0.0
            ind.dcc = dcc_of(R, self.r_cc_B, self.r_feet_B, n_W, touching) if n else math.nan
            proxy = n_W
        else:
            ind.beta = ind.dcc = math.nan
            x, y, z = axis_W.tolist()
            rx, ry, rz = self._tilt_ref if self._tilt_ref is not None else level_axis(R, self._a)
            ind.tilt = math.acos(max(-1.0, min(1.0, x * rx + y * ry + z * rz)))
            ind.tilt_away = self.away.update(R, touching)
            proxy = -axis_W
        if n:
            ind.slipped = self.slip.update(state.p_W, R, state.w_B, self.r_feet_B, touching, proxy, state.t)
            self.delta.push(feet_n, ind.f_feet)
        else:
            self.slip.reset()
            ind.slipped = False
        return ind

    def act(self, state: VehicleState, cmd: Command) -> AllocationResult:
        """Actuation wrench for ``cmd`` and its allocation; remembers what was applied."""
        dt = 0.0 if self._t_prev is None else max(0.0, state.t - self._t_prev)
        self._t_prev = state.t
        w_a = self.law.update(
            state,
            cmd.ref,
            dt,
            s_lin=cmd.s_lin,
            s_ang=cmd.s_ang,
            f_ref=cmd.f_ref,
            f_est=self.ind.f_est,
            in_contact=self.ind.n_contact > 0,
            approach_speed=cmd.approach_speed,
            approach_gain=self.cfg.approach.speed_gain,
            h=self.h if self.ind.t == state.t else None,
            f_ff=0.0 if self.observer.learning_bias else -float(self.a_B @ self.observer.bias[:3]),
            f_valid=self.ind.observer_valid,
        )
        if cmd.s_ang > 0.0 and not self.observer.learning_bias:
            # The released axes get no attitude feedback, so a model error there (CoM offset,
            # rotor mismatch: the torque part of the free-flight bias) would turn the vehicle
            # about its touching foot: it is cancelled, as f_ff cancels the force part.
            b = self.observer.bias[3:]
            b_perp = b - float(b @ self.a_B) * self.a_B
            w_a[3:] -= cmd.s_ang * b_perp
        tau = self.balance.update(self.ind.f_feet, self.cop_B, dt, cmd.balance > 0.0, state.w_B)
        if cmd.balance > 0.0:
            w_a[3:] += cmd.balance * tau
        up_B = -state.R_W_B[2, :]
        self.allocator.attitude_first = cmd.attitude_first
        res = self.allocator.allocate(w_a, up_B)
        self.applied = res.achieved_wrench
        self.last = res
        self.w_a = w_a
        return res
