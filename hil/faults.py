"""Fault injection for ``align-hil run --fault NAME[@T[:ARG]]``.

``T`` is in s after the companion first streams (the mission's clock); ``ARG``
depends on the fault (table :data:`KINDS`).  Each kind documents the
behaviour the daemon must show and the reason it must name; ``docs/reliability.md``
lists what the runs measured.

Faults act where a real one would: on the bytes of a link (drop, corrupt,
lose), on the foot MCU's output, on what the flight controller reports, on
the daemon process (signals; restart as systemd's ``Restart=on-failure`` with
``RestartSec=1s`` would), or on the ground-station side (floods, forgeries).
"""

from __future__ import annotations

import math
import signal
from dataclasses import dataclass

import numpy as np

from align_agent.client import state_change
from align_agent.daemon.reasons import AbortReason, EndReason
from align_agent.wire import COMPONENT as ONBOARD
from align_agent.wire import Cmd

from .gcs import ScriptedGcs


@dataclass(frozen=True)
class Kind:
    arg: str  # what ARG means ("" = none)
    default_arg: float | None
    lasts: float | None  # s the fault stays on (0: instant); None: ARG is the duration (none: to the end)
    reason: str  # what the run must report: a daemon reason, or "tolerated"
    expected: str  # the behaviour, for docs and ``--fault list``
    max_arg: float = math.inf  # ARG's upper bound (1 for fractions)


KINDS: dict[str, Kind] = {
    "fc-link-drop": Kind(
        "DUR, s the companion link is cut both ways",
        1.0,
        None,
        AbortReason.FC_STALE,
        "FAULT 'flight-controller state stale' after links.fc_stale_after; setpoints stop; "
        "the FC's offboard-loss failsafe holds after COM_OF_LOSS_T; IDLE once state returns",
    ),
    "fc-link-flap": Kind(
        "PERIOD, s of one off/on cycle (for 3 s)",
        0.3,
        3.0,
        AbortReason.FC_STALE,
        "FAULT on the first gap longer than links.fc_stale_after, kept (no streaming) while the FC "
        "stays in offboard; FC failsafe; IDLE, FAULT per later gap, IDLE when the link settles",
    ),
    "feet-unplug": Kind(
        "DUR, s unplugged (default: to the end)",
        None,
        None,
        AbortReason.FEET_STALE,
        "abort 'feet-stale' within feet.stale_after: back off to free flight, FREE_FLIGHT",
    ),
    "feet-garbage": Kind(
        "FRACTION of foot frames corrupted (for 3 s)",
        0.3,
        3.0,
        "tolerated",
        "bad frames counted and skipped, resynchronised; the push goes on while good frames "
        "arrive within feet.stale_after",
        max_arg=1.0,
    ),
    "mavlink-corrupt": Kind(
        "FRACTION of companion-link datagrams with one byte flipped, both ways (for 3 s)",
        0.05,
        3.0,
        "tolerated",
        "BAD_DATA counted and skipped; a lost state skips one cycle, a lost setpoint is held by the FC",
        max_arg=1.0,
    ),
    "mavlink-loss": Kind(
        "FRACTION of companion-link datagrams dropped, both ways (for 3 s)",
        0.2,
        3.0,
        "tolerated",
        "the push goes on; FAULT only if a gap exceeds links.fc_stale_after",
        max_arg=1.0,
    ),
    "state-nan": Kind(
        "DUR, s the FC reports NaN position and attitude",
        0.5,
        None,
        AbortReason.FC_STATE_INVALID,
        "non-finite samples rejected and counted, never controlled on; FAULT "
        "'flight-controller state invalid' after links.fc_stale_after; FC failsafe; IDLE",
    ),
    "sigterm": Kind(
        "",
        None,
        0.0,
        EndReason.SIGTERM,
        "RELEASING 'SIGTERM: releasing first', back off, FREE_FLIGHT, exit 0 (no restart); FC failsafe holds",
    ),
    "sigkill-restart": Kind(
        "DELAY, s before the restart (systemd RestartSec)",
        1.0,
        0.0,
        "daemon-killed",
        "FC failsafe holds; the restarted daemon logs the unclean stop, comes up IDLE (FC not in "
        "offboard) and, re-entered into OFFBOARD, holds where it is; the takeover steps the rotor "
        "commands by about 0.06 (the FC hold levels the vehicle and has its own integral; the "
        "daemon follows the vehicle with neither), under a third of the FC's own switch to failsafe",
    ),
    "cmd-flood": Kind(
        "RATE, commands/s for 2 s",
        2000.0,
        2.0,
        "tolerated",
        "every command answered or counted; log and STATUSTEXT rate-limited; the control loop keeps its rate",
    ),
    "forged-command": Kind(
        "",
        None,
        0.0,
        "tolerated",
        "(signing on) unsigned, wrongly signed, far-future-timestamped, replayed and unknown-system ABORTs "
        "ignored and counted; a genuine command right after is still answered",
    ),
    "no-surface": Kind(
        "",
        None,
        0.0,
        AbortReason.NO_CONTACT,
        "nothing to touch within approach.max_distance: abort 'no-contact', back to FREE_FLIGHT",
    ),
}

DEFAULT_AT = 12.0  # s: the base mission is ALIGNED by then


class FaultSpecError(ValueError):
    pass


@dataclass(frozen=True)
class Fault:
    name: str
    at: float  # s after the companion first streamed
    arg: float | None

    @property
    def kind(self) -> Kind:
        return KINDS[self.name]

    @property
    def end(self) -> float:
        """s (mission clock) the fault is taken away; inf: never."""
        lasts = self.kind.lasts
        if lasts is None:
            return math.inf if self.arg is None else self.at + float(self.arg)
        return self.at + lasts


def parse_fault(text: str) -> Fault:
    """``NAME[@T[:ARG]]`` to a :class:`Fault`; raises :class:`FaultSpecError` saying what is wrong."""
    name, _, rest = text.strip().partition("@")
    if name not in KINDS:
        raise FaultSpecError(f"unknown fault {name!r} (known: {', '.join(KINDS)})")
    kind = KINDS[name]
    at_s, _, arg_s = rest.partition(":")
    try:
        at = float(at_s) if at_s else (0.0 if name == "no-surface" else DEFAULT_AT)
        arg = float(arg_s) if arg_s else kind.default_arg
    except ValueError:
        raise FaultSpecError(f"{text!r}: T and ARG must be numbers (NAME[@T[:ARG]])") from None
    if not math.isfinite(at) or at < 0:
        raise FaultSpecError(f"{text!r}: T must be >= 0 s")
    if arg_s and not kind.arg:
        raise FaultSpecError(f"{text!r}: {name} takes no ARG")
    if arg is not None:
        if not math.isfinite(arg) or arg <= 0:
            raise FaultSpecError(f"{text!r}: ARG ({kind.arg}) must be > 0")
        if arg > kind.max_arg:
            raise FaultSpecError(f"{text!r}: ARG ({kind.arg}) must be in (0, 1]")
    return Fault(name, at, arg)


class Injector:
    """Applies the faults to a running :class:`~hil.sim.Harness` and a daemon process.

    ``daemon`` offers ``signal(signum)`` and ``kill_and_restart(delay)``;
    ``key`` is the signing key the genuine ground station uses (forged-command).
    """

    def __init__(self, faults: list[Fault], daemon, seed: int, key: bytes | None = None, genuine=None):
        self.faults = sorted(faults, key=lambda f: f.at)
        self.daemon = daemon
        self.rng = np.random.default_rng(seed + 7919)
        self.key = key
        self.genuine = genuine  # the mission's ScriptedGcs (replays its frames)
        self.started: dict[int, float] = {}
        self.ended: dict[int, float] = {}
        self.notes: list[str] = []
        self.restart_t: float | None = None
        self.recovery_sent = False
        self.recovery_t: float | None = None
        self._flood_due = 0.0
        self._flood_gcs = None
        self._flap_on: dict[int, float] = {}

    # --------------------------------------------------------------- ticks
    def tick(self, h) -> None:
        if h.t_ready is None:
            return
        rel = h.t - h.t_ready
        for i, f in enumerate(self.faults):
            if i not in self.started and rel >= f.at:
                self.started[i] = rel
                self._start(h, f, i)
            elif i in self.started and i not in self.ended:
                if rel >= f.end:
                    self.ended[i] = rel
                    self._stop(h, f)
                else:
                    self._during(h, f, i, rel)
        self._recover(h, rel)

    def _note(self, h, text: str) -> None:
        self.notes.append(f"{h.t - h.t_ready:8.3f} {text}")
        h.fc._event(h.t, f"fault: {text}")

    def _start(self, h, f: Fault, i: int) -> None:
        n = f.name
        self._note(h, f"{n} on" + (f" ({f.arg:g})" if f.arg is not None else ""))
        comp = h.links["companion"]
        if n in ("fc-link-drop", "fc-link-flap"):
            comp.enabled = False
            self._flap_on[i] = h.t
        elif n == "feet-unplug":
            h.feet.unplugged = True
        elif n == "feet-garbage":
            h.feet.mangle = self._garbage(float(f.arg))
        elif n == "mavlink-corrupt":
            comp.mangle = self._corrupt(float(f.arg))
        elif n == "mavlink-loss":
            frac = float(f.arg)
            comp.mangle = lambda data: None if self.rng.random() < frac else data
        elif n == "state-nan":
            h.sensing.companion_state = _nan_state
        elif n == "sigterm":
            self.daemon.signal(signal.SIGTERM)
        elif n == "sigkill-restart":
            self.daemon.kill_and_restart(float(f.arg))
            self.restart_t = h.t
        elif n == "cmd-flood":
            self._flood_due = 0.0
            self._flood_gcs = (ScriptedGcs(255, 190), ScriptedGcs(77, 190))
        elif n == "forged-command":
            self._forge(h)

    def _during(self, h, f: Fault, i: int, rel: float) -> None:
        if f.name == "fc-link-flap":
            half = float(f.arg) / 2.0
            comp = h.links["companion"]
            if h.t - self._flap_on[i] >= half:
                comp.enabled = not comp.enabled
                self._flap_on[i] = h.t
        elif f.name == "cmd-flood":
            self._flood_due += float(f.arg) * h.dt_state
            ok, stranger = self._flood_gcs
            while self._flood_due >= 1.0:
                self._flood_due -= 1.0
                k = int(self.rng.integers(3))
                if k == 0:
                    ok.command(h, ONBOARD, 31099)  # unknown command: ACK UNSUPPORTED
                elif k == 1:
                    ok.command(h, ONBOARD, Cmd.ENABLE, (1.0,))  # a retried ENABLE
                else:
                    stranger.command(h, ONBOARD, Cmd.ABORT)  # not a ground station of ours

    def _stop(self, h, f: Fault) -> None:
        n = f.name
        self._note(h, f"{n} off")
        comp = h.links["companion"]
        if n in ("fc-link-drop", "fc-link-flap"):
            comp.enabled = True
        elif n == "feet-unplug":
            h.feet.unplugged = False
        elif n == "feet-garbage":
            h.feet.mangle = None
        elif n in ("mavlink-corrupt", "mavlink-loss"):
            comp.mangle = None
        elif n == "state-nan":
            h.sensing.companion_state = None

    def _recover(self, h, rel: float) -> None:
        """After a restart, the operator re-enters OFFBOARD once the daemon reports IDLE (2 s later)."""
        if self.restart_t is None or self.recovery_sent or not self.daemon.restarted:
            return
        idle_since = next((t for t, text in h.daemon.texts if t > self.restart_t and _entered(text, "IDLE")), None)
        if idle_since is not None and h.t >= idle_since + 2.0:
            self.recovery_sent = True
            self.recovery_t = h.t
            self._note(h, "operator re-enters OFFBOARD")
            self.genuine.command(h, 1, 176, (1.0, 6.0))

    # ------------------------------------------------------------- helpers
    def _garbage(self, fraction: float):
        def mangle(frame: bytes) -> bytes:
            if self.rng.random() >= fraction:
                return frame
            b = bytearray(frame)
            if self.rng.random() < 0.5:
                b[int(self.rng.integers(len(b)))] ^= 1 << int(self.rng.integers(8))
                return bytes(b)
            junk = self.rng.integers(0, 256, int(self.rng.integers(1, 31)), dtype=np.uint8).tobytes()
            return junk + bytes(b)  # line noise before the frame

        return mangle

    def _corrupt(self, fraction: float):
        def mangle(data: bytes) -> bytes:
            if self.rng.random() >= fraction:
                return data
            b = bytearray(data)
            b[int(self.rng.integers(len(b)))] ^= 1 << int(self.rng.integers(8))
            return bytes(b)

        return mangle

    def _forge(self, h) -> None:
        from align_agent.daemon.signing import signing_time

        wrong = bytes(range(32))
        ScriptedGcs(255, 190).command(h, ONBOARD, Cmd.ABORT)  # unsigned
        ScriptedGcs(255, 190, wrong).command(h, ONBOARD, Cmd.ABORT)  # wrong key
        far = signing_time() + 100_000 * 86400 * 365  # a year ahead
        ScriptedGcs(255, 190, wrong, timestamp=far).command(h, ONBOARD, Cmd.ABORT)
        ScriptedGcs(77, 190, self.key).command(h, ONBOARD, Cmd.ABORT)  # right key, not our system
        mine = [frame for comp, frame in self.genuine.sent if comp == ONBOARD] if self.genuine else []
        if mine:
            self.genuine.send_frame(h, mine[0])  # a replay of a genuine command to the daemon
        # A genuine command right after, on the genuine stream: it must still be answered.
        if self.genuine is not None:
            self.genuine.command(h, ONBOARD, Cmd.ENABLE, (1.0,))
        self._note(
            h, "forged ABORTs sent: unsigned, wrong key, far-future, unknown system, replay; then a genuine ENABLE"
        )

    def report(self, h) -> list[dict]:
        out = []
        for i, f in enumerate(self.faults):
            out.append(
                {
                    "name": f.name,
                    "at_s": f.at,
                    "arg": f.arg,
                    "injected_at_s": _r(self.started.get(i)),
                    "ended_at_s": _r(self.ended.get(i)),
                    "expected_reason": f.kind.reason,
                    "expected": f.kind.expected,
                }
            )
        return out


def _entered(text: str, state: str) -> bool:
    """``text`` is the daemon's STATUSTEXT of a change into ``state``."""
    change = state_change(text)
    return change is not None and change.new == state


def _r(x):
    return None if x is None else round(x, 3)


def _nan_state(est):
    t, p, v, q, w = est
    nan3 = np.full(3, np.nan)
    return t, nan3, v, np.full(4, np.nan), w


__all__ = ["DEFAULT_AT", "KINDS", "Fault", "FaultSpecError", "Injector", "parse_fault"]
