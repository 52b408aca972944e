"""The scripted ground station of ``align-hil run``: the scenario's ``mission`` steps
(``hil.scenario.MissionStep``), executed in order on the simulation clock, times relative to
the moment the daemon starts streaming (hil/README.md lists the steps).

Its COMMAND_LONGs go into the fake flight controller's ground-station link, exactly as a
ground station's frames arrive, so the flight controller handles or forwards them as it would.
"""

from __future__ import annotations

import math

from align_agent.daemon.measure import parse_measurement_text
from align_agent.wire import COMPONENT, FC_COMPONENT, PX4_OFFBOARD, Cmd

from .gcs import ScriptedGcs
from .links import mavlink2 as mav
from .sim import DAEMON_STATES, Harness

STATE_NAMES = {v: k for k, v in DAEMON_STATES.items()}
# The scripted ground station's commands: (target component, command id).
CMD = {
    "arm": (FC_COMPONENT, mav.MAV_CMD_COMPONENT_ARM_DISARM),
    "offboard": (FC_COMPONENT, mav.MAV_CMD_DO_SET_MODE),
    "enable": (COMPONENT, Cmd.ENABLE),
    "disable": (COMPONENT, Cmd.ENABLE),
    "push": (COMPONENT, Cmd.PUSH),
    "release": (COMPONENT, Cmd.RELEASE),
    "abort": (COMPONENT, Cmd.ABORT),
    "setpoint": (COMPONENT, Cmd.SETPOINT),
}


class Mission:
    def __init__(self, steps, harness: Harness, key: bytes | None = None):
        """``steps``: :class:`hil.scenario.MissionStep` s."""
        self.steps = list(steps)
        self.h = harness
        self.i = 0
        self.t_step = None
        self.log: list[str] = []
        self.failures: list[str] = []
        self.gcs = ScriptedGcs(255, 190, key)
        self.t_done: float | None = None
        self.texts_at_step = 0

    @property
    def done(self) -> bool:
        return self.t_done is not None and self.h.t - self.t_done > 1.0

    def tick(self, h: Harness) -> None:
        if h.t_ready is None or self.t_done is not None:
            return
        rel = h.t - h.t_ready
        while self.i < len(self.steps):
            step = self.steps[self.i]
            if self.t_step is None:
                self.t_step = rel
            kind = step.do
            if step.at is not None and rel < step.at:
                return
            if kind in ("wait_state", "wait_measure"):
                if kind == "wait_state":
                    reached = h.daemon.state == DAEMON_STATES[step.state]
                    what = step.state
                    seen = f"reached {step.state}"
                else:  # the daemon's STATUSTEXT for the measurement this push asked for
                    texts = [x for _, x in h.daemon.texts[self.texts_at_step :] if parse_measurement_text(x)]
                    reached, what = bool(texts), "a measurement"
                    seen = texts[0] if texts else ""
                if reached:
                    self._next(f"{rel:8.3f} {seen}")
                    continue
                if rel - self.t_step > step.timeout:
                    self.failures.append(f"{what} not reached within {step.timeout} s")
                    self._next(f"{rel:8.3f} timeout waiting for {what}")
                    continue
                return
            if kind == "hold":
                if rel - self.t_step < step.duration:
                    return
                self._next(f"{rel:8.3f} held {step.duration} s")
                continue
            self._command(kind, step)
            self._next(f"{rel:8.3f} {kind}")
        self.t_done = h.t

    def _next(self, text: str) -> None:
        self.log.append(text)
        self.i += 1
        self.t_step = None
        self.texts_at_step = len(self.h.daemon.texts)

    def _command(self, kind: str, step) -> None:
        comp, cmd = CMD[kind]
        p = [0.0] * 7
        if kind == "arm":
            p[0] = 1.0
        elif kind == "offboard":
            p[0], p[1] = float(mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(PX4_OFFBOARD)
        elif kind == "enable":
            p[0] = 1.0
        elif kind == "push":
            p[0], p[1], p[2] = step.force, step.ramp, step.hold
            p[3], p[4] = (1.0 if step.measure else 0.0), step.measure_duration
        elif kind == "setpoint":
            p[0], p[1], p[2] = step.xyz
            p[3] = math.radians(step.yaw_deg) if step.yaw_deg is not None else math.nan
        self.gcs.command(self.h, comp, cmd, p)


__all__ = ["CMD", "STATE_NAMES", "Mission"]
