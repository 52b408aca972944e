"""What crosses the state machine's boundary (docs/architecture.md, "One control cycle").

The daemon's edges (the MAVLink command gate, the measurement driver, the loop)
build :class:`Inputs` and :class:`Request` and read :class:`Output` and
:class:`PushRecord`; they import this module, not the machine.  The state groups
name which states push, which are interactions and which are free.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from enum import StrEnum

import numpy as np

from ..control.core import Command, Indicators
from ..control.state import VehicleState
from ..wire import S

INTERACTION = (S.HANDOVER, S.APPROACH, S.CONTACT, S.ALIGNED, S.RELEASING, S.ABORTING)
PUSHING = (S.APPROACH, S.CONTACT, S.ALIGNED)  # force applied, feet may touch
EXITS = (S.RELEASING, S.ABORTING)
FREE = (S.BOOT, S.IDLE, S.FREE_FLIGHT, S.FAULT)


class RequestKind(StrEnum):
    ENABLE = "enable"
    DISABLE = "disable"
    PUSH = "push"
    RELEASE = "release"
    ABORT = "abort"
    SETPOINT = "setpoint"


@dataclass
class Request:
    """A ground-station command of kind ``kind``.

    Push parameters follow MAVLink's convention: 0 or NaN = the config default.
    """

    kind: RequestKind
    force: float = 0.0  # push: N
    ramp: float = 0.0  # push: N/s
    hold: float = 0.0  # push: s after aligned (default: until release)
    xyz: tuple[float, float, float] | None = None  # setpoint, NED m
    yaw: float = math.nan  # setpoint, rad (NaN keeps)
    measure: bool = False  # push: open a measurement window once the contact settles
    measure_duration: float = 0.0  # push: s the window stays open (0 or NaN: measure.duration)


@dataclass
class Inputs:
    t: float  # s, flight-controller time of the state sample
    state: VehicleState
    ind: Indicators
    fc_ok: bool = True  # state samples arriving
    fc_why: str = ""  # when not fc_ok: "fc-stale" (nothing arrives) or "fc-state-invalid" (rejected samples)
    armed: bool = False
    offboard: bool = False
    feet_ok: bool = True  # foot data fresh, tared, no sensor fault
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
class PushRecord:
    """One push, one line of ``pushes.jsonl`` (times in s of flight-controller time)."""

    t_push: float
    target_force_n: float
    ramp_n_s: float
    hold_s: float
    time_to_contact_s: float | None = None
    time_to_aligned_s: float | None = None
    impact_speed_m_s: float | None = None  # largest approach speed in approach.impact_window before contact
    impact_peak_n: float | None = None  # N, largest foot reading in the IMPACT_PEAK_S after it
    slips: int = 0
    end_reason: str | None = None  # release, hold-complete, or the abort / fault reason
    t_end: float | None = None  # when the push ended (the exit finished, or FAULT / IDLE)
    retreat_m: float | None = None  # m retreated along -a when the exit ended
    exit_s: float | None = None  # s from the start of the exit to its end
    # The hold, from the first ALIGNED to the start of the exit (None: never ALIGNED):
    aligned_share: float | None = None  # share of that time the daemon said ALIGNED
    foot_min_share_p5: float | None = None  # 5th percentile of the least-loaded foot / (f/3)
    cop_mm_p95: float | None = None  # mm, 95th percentile of the centre of pressure's offset
    delta_mean: float | None = None  # the paper's delta over that time

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class Output:
    cmd: Command
    stream: bool = True
    ack: tuple[int, str] | None = None  # (MAV_RESULT, reason)
    events: list[Event] = field(default_factory=list)
    tare: bool = False  # start a foot tare now
    bias: str | None = None  # "start" / "freeze" the observer bias
    reset_contact: bool = False  # forget contact/slip history (after a tare)
    new_push: bool = False  # a push starts: forget the learned surface normal, slip and delta
    tilt_axis_W: np.ndarray | None = None  # EE axis in W to measure tilt from while the normal is unknown
    push_record: PushRecord | None = None  # a finished push (for pushes.jsonl)
    exit: bool = False  # the daemon may exit now (after SIGTERM)
