"""The measurement window of an inspection push (docs/inspection.md), as pure logic.

A PUSH with the measure flag arms a :class:`MeasureWindow`.  Once the machine is
ALIGNED, the contact is *settled* when, for ``measure.settle_time`` without a
break, the feet's force sum is within ``measure.force_tol`` of the target, the
paper's delta is at most ``measure.max_delta``, no touching foot's contact point
moves along the surface faster than ``measure.max_slip_speed`` and the body rate
is below ``measure.max_rate``.  Then the window opens (the trigger fires) and
stays open for ``measure.duration`` or until the instrument answers; the push is
held meanwhile.  Not settled within ``measure.settle_timeout`` of ALIGNED: the
measurement fails, ``not-settled: <the condition that failed last>`` (``contact``
when a foot lifted).  Leaving ALIGNED while the window is open fails it
(``contact-lost``), as does the push ending otherwise.

Time enters as the flight controller's state time; no clock, no I/O.  The
caller fires the trigger on ``opened`` and feeds the instrument's answer back
with :meth:`MeasureWindow.instrument_done`.  :class:`MeasureDriver` is that
caller in the daemon: it does its I/O through the callables it is given.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field

import numpy as np

from ..config.model import MeasureConfig
from ..geometry import rot_to_quat
from ..wire import SEV_INFO, SEV_WARNING
from .machine_io import RequestKind

# The STATUSTEXT that ends a measurement, written by the daemon and read by align_agent.client.
OK_TEXT = "measurement {index} ok: {force:.1f}+-{std:.2f} N, delta {delta}, settled {settle:.2f} s"
FAILED_TEXT = "measurement {index} failed: {reason}"
_OK = re.compile(r"measurement (\d+) ok: ([-\d.]+)\+-([\d.]+) N, delta ([-\d.]+|-), settled ([\d.]+) s")
_FAILED = re.compile(r"measurement (\d+) failed: (.*)")


def measurement_text(r: Result) -> str:
    """The STATUSTEXT for a finished measurement (:data:`OK_TEXT` / :data:`FAILED_TEXT`)."""
    if r.measured:
        delta = "-" if r.delta is None else f"{r.delta:.2f}"
        return OK_TEXT.format(index=r.index, force=r.force_mean_n, std=r.force_std_n, delta=delta, settle=r.settle_s)
    return FAILED_TEXT.format(index=r.index, reason=r.reason)


def parse_measurement_text(text: str) -> dict | None:
    """``{index, measured, reason, force_mean_n, force_std_n, delta, settle_s}`` from that text."""
    m = _OK.match(text)
    if m:
        i, f, sd, d, st = m.groups()
        return {
            "index": int(i),
            "measured": True,
            "reason": None,
            "force_mean_n": float(f),
            "force_std_n": float(sd),
            "delta": None if d == "-" else float(d),
            "settle_s": float(st),
        }
    m = _FAILED.match(text)
    if m:
        return {"index": int(m.group(1)), "measured": False, "reason": m.group(2)}
    return None


SETTLE_CHECKS = ("contact", "force", "delta", "slip", "rate")
MAX_DURATION_S = 600.0  # the longest window a PUSH may ask for


@dataclass
class Sample:
    """What one cycle says about the contact (units in the names)."""

    t: float  # s
    aligned: bool  # the machine is ALIGNED
    force_n: float  # N, the feet's sum
    delta: float  # the paper's delta over the last second (NaN: not enough data)
    slip_speed_m_s: float  # m/s, the fastest touching foot along the surface
    rate_rad_s: float  # rad/s, |w_B|
    feet_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    dcc_m: float = math.nan


@dataclass
class Result:
    """One measurement: the record written to ``measurements.jsonl`` (the caller adds pose etc.)."""

    index: int
    measured: bool
    reason: str | None
    target_force_n: float
    t_aligned: float | None = None
    settle_s: float | None = None  # s from ALIGNED to settled
    t_open: float | None = None
    window_s: float | None = None
    force_mean_n: float | None = None
    force_std_n: float | None = None
    delta: float | None = None
    dcc_m: float | None = None
    feet_mean_n: list[float] | None = None
    slip_speed_max_m_s: float | None = None
    instrument: dict | None = None
    extra: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if k != "extra"}
        d.update(self.extra)
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def _settle_failure(m: MeasureConfig, target: float, s: Sample) -> str | None:
    """The first settle check ``s`` fails (None: settled this cycle)."""
    if abs(s.force_n - target) > m.force_tol * target:
        return "force"
    if not (math.isfinite(s.delta) and s.delta <= m.max_delta):
        return "delta"
    if s.slip_speed_m_s > m.max_slip_speed:
        return "slip"
    if s.rate_rad_s > m.max_rate:
        return "rate"
    return None


class MeasureWindow:
    """States: ``idle`` -> ``armed`` (push accepted) -> ``settling`` (ALIGNED) -> ``open`` -> done."""

    def __init__(self, cfg: MeasureConfig):
        self.cfg = cfg
        self.duration = cfg.duration
        self.phase = "idle"
        self.count = 0
        self.result: Result | None = None
        self._last_fail = "force"
        self._t_settled: float | None = None
        self._forces: list[float] = []
        self._feet: list[tuple[float, float, float]] = []
        self._deltas: list[float] = []
        self._dccs: list[float] = []
        self._slip_max = 0.0
        self._answer: dict | None = None
        self._answer_failed: str | None = None

    @property
    def active(self) -> bool:
        return self.phase in ("armed", "settling", "open")

    def arm(self, target_force_n: float, duration_s: float = 0.0) -> None:
        """A PUSH with the measure flag was accepted; ``duration_s`` (0 or NaN: ``measure.duration``)."""
        ok = math.isfinite(duration_s) and 0.0 < duration_s <= MAX_DURATION_S
        self.duration = duration_s if ok else self.cfg.duration
        self.count += 1
        self.phase = "armed"
        self.result = Result(self.count, False, None, float(target_force_n))
        self._t_settled = None
        self._last_fail = "force"

    def instrument_done(self, answer: dict | None, failure: str | None = None) -> None:
        """The instrument answered (``answer``) or failed (``failure``, the reason)."""
        self._answer, self._answer_failed = answer, failure

    def cancel(self, reason: str) -> Result | None:
        """The push ended otherwise (released, aborted, FAULT): the measurement fails."""
        if not self.active:
            return None
        return self._finish(False, reason)

    def update(self, s: Sample) -> tuple[str | None, Result | None]:
        """One cycle: returns ``(event, result)`` with event ``opened`` (fire the trigger now),
        ``done`` (release the push: ``result`` has the record) or None."""
        m, r = self.cfg, self.result
        if self.phase == "armed":
            if s.aligned:
                self.phase = "settling"
                r.t_aligned = s.t
            else:
                return None, None
        if self.phase == "settling":
            # A foot lifting (ALIGNED -> CONTACT) is not settled: the settle time starts again.
            why = "contact" if not s.aligned else _settle_failure(m, r.target_force_n, s)
            if why is None:
                if self._t_settled is None:
                    self._t_settled = s.t
                if s.t - self._t_settled >= m.settle_time:
                    self.phase = "open"
                    r.t_open = s.t
                    r.settle_s = s.t - r.t_aligned
                    self._collect(s)
                    return "opened", None
            else:
                self._last_fail, self._t_settled = why, None
            if s.t - r.t_aligned > m.settle_timeout:
                return "done", self._finish(False, f"not-settled: {self._last_fail}")
            return None, None
        if self.phase == "open":
            if not s.aligned:
                return "done", self._finish(False, "contact-lost")
            self._collect(s)
            if self._answer_failed is not None:
                return "done", self._finish(False, self._answer_failed, s.t)
            waiting = m.trigger == "command" and self._answer is None
            if self._answer is not None or s.t - r.t_open >= self.duration:
                if waiting:
                    return "done", self._finish(False, "instrument-timeout", s.t)
                return "done", self._finish(True, None, s.t)
        return None, None

    def _collect(self, s: Sample) -> None:
        self._forces.append(s.force_n)
        self._feet.append(tuple(s.feet_n))
        if math.isfinite(s.delta):
            self._deltas.append(s.delta)
        if math.isfinite(s.dcc_m):
            self._dccs.append(s.dcc_m)
        self._slip_max = max(self._slip_max, s.slip_speed_m_s)

    def _finish(self, measured: bool, reason: str | None, t: float | None = None) -> Result:
        r = self.result
        r.measured, r.reason = measured, reason
        if r.t_open is not None and t is not None:
            r.window_s = t - r.t_open
        if self._forces:
            f = np.array(self._forces)
            r.force_mean_n, r.force_std_n = float(f.mean()), float(f.std())
            r.feet_mean_n = [float(x) for x in np.mean(np.array(self._feet), axis=0)]
            r.slip_speed_max_m_s = self._slip_max
        if self._deltas:
            r.delta = float(np.mean(self._deltas))
        if self._dccs:
            r.dcc_m = float(np.mean(self._dccs))
        r.instrument = self._answer
        self.phase = "idle"
        self._forces, self._feet, self._deltas, self._dccs = [], [], [], []
        self._slip_max, self._answer, self._answer_failed = 0.0, None, None
        return r


# --------------------------------------------------------------- the driver
@dataclass(frozen=True)
class MachineView:
    """What the driver needs of the machine after its step: its state's name, whether a
    push is on (APPROACH, CONTACT, ALIGNED), ALIGNED, the push's target (N) and, once the
    push has ended, why."""

    state_name: str
    pushing: bool
    aligned: bool
    f_target: float
    end_reason: str | None


SLIP_SPEED_TAU_S = 0.05  # s, the contact-point speed's low-pass for measure.max_slip_speed


class MeasureDriver:
    """The daemon's side of a measurement: the window beside the machine, fed one sample a
    cycle, its trigger fired and polled, its records written; when the window is done it
    asks for the release (:attr:`own_request`, which the daemon hands the machine as a
    ground-station request).

    Everything it says goes through ``say(severity, text)`` (log and STATUSTEXT),
    ``named_int(t, name, value)`` (telemetry) and ``submit(fn, *args)`` (the I/O worker),
    so that the loop owns no part of it.  ``path``: ``measurements.jsonl`` (None: not
    logged).
    """

    def __init__(self, cfg: MeasureConfig, trigger, say, named_int, submit, path=None):
        self.window = MeasureWindow(cfg)
        self.trigger = trigger
        self.say, self.named_int, self.submit = say, named_int, submit
        self.own_request = None  # the release a finished measurement asks for
        self.last: dict | None = None  # the last measurement's record
        self._slip_f, self._slip_t = 0.0, 0.0  # filtered contact-point speed (m/s) and its time
        self.file = None
        self.open_error: str | None = None
        if path is not None:
            try:
                self.file = open(path, "a", buffering=1)
            except OSError as e:
                self.open_error = str(e)

    def close(self) -> None:
        if self.file is not None:
            self.submit(self.file.close)

    def busy(self, request) -> bool:
        """Whether :meth:`step` has anything to do this cycle: a window armed or open, or a
        request the machine was handed (a PUSH may arm one; our release is seen)."""
        return request is not None or self.window.active

    def step(self, mach: MachineView, core, st, ind, feet_n, request, out, release_request) -> None:
        """One cycle after the machine's step: ``mach`` what the machine is now, ``core``
        the control core, ``st`` the state sample, ``ind`` its indicators, ``feet_n`` the
        foot forces (N), ``request`` what the machine was handed, ``out`` its output;
        ``release_request`` the request to hand the machine when the window is done."""
        if request is not None and request is self.own_request:
            self.own_request = None  # the machine has seen our release
        m = self.window
        accepted = out.ack is not None and out.ack[0] == 0
        if request is not None and request.kind == RequestKind.PUSH and request.measure and accepted and mach.pushing:
            m.arm(mach.f_target, request.measure_duration)
        if not m.active:
            return
        if not mach.pushing:
            self._done(m.cancel(f"push ended: {mach.end_reason or mach.state_name}"), core, st)
            return
        polled = self.trigger.poll()
        if polled is not None:
            m.instrument_done(*polled)
        event, result = m.update(self._sample(mach.aligned, core, st, ind, feet_n))
        if event == "opened":
            opened = {"index": m.count, "t_open": st.t, "target_force_n": m.result.target_force_n}
            self.trigger.fire(_with_pose(core, st, opened))
            self.named_int(st.t, b"measure", 1)
            self.say(SEV_INFO, f"measurement {m.count}: settled in {m.result.settle_s:.2f} s, window open")
        elif event == "done":
            self._done(result, core, st)
            self.own_request = release_request

    def _sample(self, aligned: bool, core, st, ind, feet_n) -> Sample:
        n_W = core.normal.n_W
        n_B = st.R_W_B.T @ n_W if n_W is not None else -core.a_B
        slip = 0.0
        if ind.n_contact:
            v = st.v_B + np.cross(st.w_B, core.r_feet_B)  # contact points, B
            v_t = v - np.outer(v @ n_B, n_B)
            speeds = np.linalg.norm(v_t, axis=1)[ind.touching]
            slip = float(speeds.max()) if speeds.size else 0.0
            # Low-passed (SLIP_SPEED_TAU_S): the velocity estimate's noise alone is ~5 mm/s a sample.
            a = min(1.0, max(0.0, st.t - self._slip_t) / SLIP_SPEED_TAU_S)
            slip = self._slip_f = self._slip_f + a * (slip - self._slip_f)
        else:
            self._slip_f = 0.0
        self._slip_t = st.t
        return Sample(
            t=st.t,
            aligned=aligned,
            force_n=ind.f_feet,
            delta=core.delta.delta(),
            slip_speed_m_s=slip,
            rate_rad_s=float(np.linalg.norm(st.w_B)),
            feet_n=tuple(float(x) for x in feet_n),
            dcc_m=ind.dcc,
        )

    def _done(self, result, core, st) -> None:
        if result is None:
            return
        self.trigger.close()
        self.named_int(st.t, b"measure", 0)
        rec = _with_pose(core, st, result.as_dict())
        self.last = rec
        if self.file is not None:
            self.submit(self.file.write, json.dumps(rec) + "\n")
        self.say(SEV_INFO if result.measured else SEV_WARNING, measurement_text(result))


def _with_pose(core, st, d: dict) -> dict:
    """``d`` with where the measurement was taken: position (m, W), attitude and normal (W)."""
    n_W = core.normal.n_W
    d.update(
        position_m=[float(x) for x in st.p_W],
        attitude_q=[float(x) for x in rot_to_quat(st.R_W_B)],
        normal_W=None if n_W is None else [float(x) for x in n_W],
    )
    return d
