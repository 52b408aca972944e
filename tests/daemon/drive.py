"""A test driver for the pure state machine: samples on the flight-controller clock."""

import dataclasses

import numpy as np

from align_agent.control.core import Indicators
from align_agent.control.state import VehicleState
from align_agent.daemon.state_machine import ACCEPTED, Inputs, Machine, Request, S
from align_agent.geometry import blend_rotation

DT = 0.002
FOLLOW_TAU = 0.1  # s
ATTITUDE_TAU = 0.05  # s


class Drive:
    """Feeds the machine samples on the flight-controller clock (no real clock anywhere)."""

    def __init__(self, cfg, follow=True, **cfg_patch):
        if cfg_patch:
            cfg = dataclasses.replace(cfg, **cfg_patch)
        self.follow = follow  # the vehicle tracks the reference position (first order, FOLLOW_TAU)
        self.follow_attitude = False  # and its attitude (first order, ATTITUDE_TAU)
        self.cfg = cfg
        self.m = Machine(cfg, np.array([0.0, 0.0, -1.0]))
        self.t = 0.0
        self.p = np.array([0.0, 0.0, -2.0])
        self.R = np.eye(3)
        self.w = np.zeros(3)  # rad/s, body rates
        self.ind = Indicators()
        self.base = dict(armed=True, offboard=True, feet_ok=True, fc_ok=True)
        self.outs = []
        self.times = []  # s, the sample time of each output in outs
        self.entered = []  # s, the machine's t_enter after each output

    def step(self, request=None, **kw):
        st = VehicleState(self.t, self.p.copy(), np.zeros(3), self.R, self.w)
        self.ind.t = self.t
        inp = Inputs(t=self.t, state=st, ind=self.ind, request=request, **{**self.base, **kw})
        out = self.m.step(inp)
        self.outs.append(out)
        self.times.append(self.t)
        self.entered.append(self.m.t_enter)
        if self.follow and out.stream:
            self.p = self.p + (out.cmd.ref.p_W - self.p) * (DT / FOLLOW_TAU)
        if self.follow_attitude and out.stream:
            self.R = blend_rotation(self.R, out.cmd.ref.R_W_B, DT / ATTITUDE_TAU)
        self.t += DT
        return out

    def run(self, seconds, **kw):
        out = None
        for _ in range(int(round(seconds / DT))):
            out = self.step(**kw)
        return out

    def contact(self, n, loads=None, **kw):
        """``n`` feet touching, carrying ``loads`` (N, three; default 6 N on each touching foot)."""
        self.ind.n_contact = n
        if loads is None:
            loads = [6.0 if j < n else 0.0 for j in range(3)]
        self.loads(loads)
        for k, v in kw.items():
            setattr(self.ind, k, v)

    def loads(self, loads, ahead=None):
        """The feet's loads (N), the share figure the core derives from them, and the loads
        ahead on their falling rates (N; default: steady, the loads themselves)."""
        f = np.array(loads, dtype=float)
        self.ind.feet_n = f
        self.ind.feet_ahead_n = tuple(float(x) for x in (f if ahead is None else ahead))
        self.ind.f_feet = float(f.sum())
        self.ind.foot_min_share = float(f.min() * 3.0 / f.sum()) if f.sum() >= 1.0 else float("nan")

    @property
    def state(self):
        return self.m.state

    def events(self):
        return [e.text for o in self.outs for e in o.events]

    def entries_timed(self) -> bool:
        """Every transition so far set the machine's entry time to its own sample's time."""
        return all(e == t for t, e, o in zip(self.times, self.entered, self.outs) if o.events)

    def transcript(self):
        """``(t, severity, text)`` of every event so far."""
        return [(t, e.severity, e.text) for t, o in zip(self.times, self.outs) for e in o.events]

    def to_free_flight(self):
        self.step(armed=False, offboard=False)
        assert self.state == S.IDLE
        self.step()
        assert self.state == S.FREE_FLIGHT

    def to_handover(self):
        self.to_free_flight()
        out = self.step(Request("enable"))
        assert out.ack == (ACCEPTED, "") and self.state == S.HANDOVER and out.tare
        out = self.run(self.cfg.sequence.tare_time + self.cfg.sequence.handover_time + 0.05)
        assert self.m.blend.s_lin == 0.0  # z_E held by position control until a PUSH

    def to_approach(self, force=0.0):
        self.to_handover()
        out = self.step(Request("push", force=force))
        assert out.ack[0] == ACCEPTED, out.ack
        assert self.state == S.APPROACH

    def to_contact(self, n=1, force=20.0):
        """A push of ``force`` N whose first ``n`` feet (1 or 2) have just touched: CONTACT."""
        self.to_approach(force)
        self.run(0.3)
        self.contact(n, v_axis=0.1)
        self.run(0.05)
        assert self.state == S.CONTACT

    def to_aligned(self):
        self.to_approach()
        self.run(0.3)
        self.contact(1, v_axis=0.12)
        self.step()
        assert self.state == S.CONTACT
        self.run(0.3)
        self.contact(3)
        self.run(self.cfg.sequence.aligned_dwell + DT)
        assert self.state == S.ALIGNED
