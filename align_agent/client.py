"""A small ground-station client for align-agent, for scripts and ``align-agent gcs``.

    from align_agent.client import GroundStation
    from align_agent.wire import S

    with GroundStation("udpout:127.0.0.1:14550") as gs:
        gs.arm(); gs.offboard(); gs.wait_state(S.FREE_FLIGHT)
        gs.enable(); gs.push(20.0, measure=True)
        m = gs.wait_measurement(timeout=30.0)
        print(m.measured, m.reason, m.force_mean_n)

One pymavlink connection to the vehicle's ground-station link.  Commands go to
the flight controller (component 1: arm, disarm, offboard) or to the daemon
(component 191: the ALIGN_* commands, DESIGN §5.2) as COMMAND_LONG, retried
with ``confirmation`` counting up until a COMMAND_ACK arrives; each returns a
:class:`CommandResult`.  Everything received is folded into the client's view
(the daemon's state from its HEARTBEAT, the vehicle's position from
LOCAL_POSITION_NED, the daemon's texts and measurements from STATUSTEXT) by
:meth:`GroundStation.pump`, which the ``wait_*`` methods call.  Times are
seconds of wall clock.
"""

from __future__ import annotations

import hashlib
import math
import os
import time
from dataclasses import dataclass

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

from .daemon.measure import parse_measurement_text  # noqa: E402
from .daemon.signing import keep_signing_clock, key_from_bytes  # noqa: E402
from .wire import COMPONENT, PX4_OFFBOARD, RESULT_NAMES, Cmd, S  # noqa: E402

M = mavutil.mavlink
FC = 1  # the flight controller's component id
ACCEPTED, TEMPORARILY_REJECTED, DENIED = M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_TEMPORARILY_REJECTED, M.MAV_RESULT_DENIED


def daemon_command(
    name: str, force: float = 0.0, ramp: float = 0.0, hold: float = 0.0, measure: bool = False, duration: float = 0.0
) -> tuple[int, list[float]]:
    """The ALIGN_* command id and parameters of a request to the daemon (component 191):
    ``enable``, ``disable``, ``push`` (``force`` N, ``ramp`` N/s, ``hold`` s, 0 = the
    daemon's defaults; ``measure`` with a window of ``duration`` s), ``release``, ``abort``.
    Every ground-station front end (this client, the MAVProxy module) builds them here."""
    table = {
        "enable": (Cmd.ENABLE, [1.0]),
        "disable": (Cmd.ENABLE, [0.0]),
        "push": (Cmd.PUSH, [force, ramp, hold, 1.0 if measure else 0.0, duration]),
        "release": (Cmd.RELEASE, []),
        "abort": (Cmd.ABORT, []),
    }
    if name not in table:
        raise ValueError(f"unknown daemon request {name!r} (one of {', '.join(table)})")
    cmd, params = table[name]
    return int(cmd), params


@dataclass
class CommandResult:
    """The answer to one command: ``result`` (MAV_RESULT, None: no answer) and the reasons
    the target sent as STATUSTEXT around its ACK."""

    name: str
    result: int | None
    reasons: list[str]

    @property
    def answered(self) -> bool:
        return self.result is not None

    @property
    def accepted(self) -> bool:
        return self.result == ACCEPTED

    @property
    def result_name(self) -> str:
        return "NO ANSWER" if self.result is None else RESULT_NAMES.get(self.result, str(self.result))


@dataclass
class Measurement:
    """A finished measurement as the daemon announced it (its full record is in
    ``measurements.jsonl`` on the vehicle): ``force_mean_n``/``force_std_n`` N, ``settle_s`` s."""

    index: int
    measured: bool
    reason: str | None = None
    force_mean_n: float | None = None
    force_std_n: float | None = None
    delta: float | None = None
    settle_s: float | None = None


def signing_key(arg: str) -> bytes:
    """A key file (32 bytes or 64 hex digits), else MAVProxy's passphrase convention
    (SHA-256 of the text, or of the file's text)."""
    if os.path.isfile(arg):
        with open(arg, "rb") as f:
            data = f.read()
        key = key_from_bytes(data)
        return key if key is not None else hashlib.sha256(data.decode(errors="replace").strip().encode()).digest()
    return hashlib.sha256(arg.encode()).digest()


def join_statustext(msgs) -> list[str]:
    """Texts of STATUSTEXT messages, chunked ones (MAVLink 2 ``id``) reassembled, duplicates dropped."""
    out: list[str] = []
    chunks: dict[int, dict[int, str]] = {}
    for m in msgs:
        text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
        mid = getattr(m, "id", 0)
        if mid:
            chunks.setdefault(mid, {})[getattr(m, "chunk_seq", 0)] = text
        elif text not in out:
            out.append(text)
    for parts in chunks.values():
        text = "".join(parts[k] for k in sorted(parts))
        if text not in out:
            out.append(text)
    return out


@dataclass(frozen=True)
class StateChange:
    """A state-change STATUSTEXT, ``"OLD -> NEW[: why]"``."""

    old: str
    new: str
    why: str


def state_change(text: str) -> StateChange | None:
    """The state change ``text`` reports, or None if it is another STATUSTEXT.  The
    daemon sends one at every transition (the HEARTBEAT carries the state at 1 Hz)."""
    if " -> " not in text:
        return None
    old, rest = text.split(" -> ", 1)
    new, _, why = rest.partition(":")
    return StateChange(old.strip(), new.strip(), why.strip())


class StatustextJoiner:
    """Reassembles chunked STATUSTEXT (MAVLink 2 ``id``/``chunk_seq``) as messages arrive.

    A chunk shorter than 50 characters ends its text (the daemon sends an empty
    one after an exact multiple of 50), so a reason that trails its ACK is joined
    however the link spaces its chunks.
    """

    def __init__(self):
        self._chunks: dict[int, dict[int, str]] = {}

    def add(self, m) -> str | None:
        """The whole text once ``m`` completes it (at once for an unchunked one), else None."""
        text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
        mid = getattr(m, "id", 0)
        if not mid:
            return text
        parts = self._chunks.setdefault(mid, {})
        parts[m.chunk_seq] = text
        if len(text) == 50:
            return None  # more chunks follow
        del self._chunks[mid]
        return "".join(parts[k] for k in sorted(parts))


def send_command(conn, system: int, component: int, command: int, params, timeout: float, on_message=None):
    """COMMAND_LONG on ``conn`` with retries (``confirmation`` counting up) until its final
    ACK; returns ``(ack or None, the target's STATUSTEXTs around it)``.  ``on_message`` sees
    every other message read meanwhile."""
    texts: list = []
    deadline = time.monotonic() + timeout
    confirmation = 0

    def read(wait: float):
        m = conn.recv_match(blocking=True, timeout=wait)
        if m is None or m.get_type() == "BAD_DATA":
            return None
        if on_message is not None:
            on_message(m)
        if m.get_type() == "STATUSTEXT" and m.get_srcComponent() == component:
            texts.append(m)
        return m

    while time.monotonic() < deadline:
        conn.mav.command_long_send(system, component, command, confirmation, *params)
        retry_at = min(deadline, time.monotonic() + 1.0)
        while time.monotonic() < retry_at:
            m = read(0.1)
            if (
                m is not None
                and m.get_type() == "COMMAND_ACK"
                and m.command == command
                and m.get_srcComponent() == component
                and m.result != M.MAV_RESULT_IN_PROGRESS
            ):
                end = time.monotonic() + 0.3  # the reason follows its ACK
                while time.monotonic() < end:
                    read(0.05)
                return m, join_statustext(texts)
        confirmation = min(confirmation + 1, 255)
    return None, join_statustext(texts)


class GroundStation:
    """The vehicle over one MAVLink link: commands, the daemon's state, its measurements.

    Parameters
    ----------
    url : str
        pymavlink connection string (``udpout:HOST:PORT``, ``/dev/ttyUSB0,57600``...).
    system : int
        The vehicle's system id.
    source_system : int
        This ground station's system id (the daemon accepts ``mavlink.gcs_system_ids``).
    key : str or None
        Signing key file or passphrase: commands are signed (DESIGN §5.2).
    timeout : float
        s a command is retried for before it counts as unanswered.
    """

    def __init__(self, url: str, system: int = 1, source_system: int = 255, key: str | None = None, timeout=3.0):
        self.system, self.timeout = system, timeout
        self.conn = mavutil.mavlink_connection(
            url, source_system=source_system, source_component=M.MAV_COMP_ID_MISSIONPLANNER, dialect="common"
        )
        if key:
            # Sign what we send; accept the vehicle's unsigned telemetry and answers.
            self.conn.setup_signing(signing_key(key), sign_outgoing=True, allow_unsigned_callback=lambda *a: True)
            keep_signing_clock(self.conn.mav)
        self.state: S | int | None = None  # the daemon's, from its HEARTBEAT
        self.fc_heartbeat = None
        self.position: tuple[float, float, float] | None = None  # m, NED, LOCAL_POSITION_NED
        self.values: dict[str, float] = {}  # the daemon's NAMED_VALUE_FLOATs
        self.texts: list[str] = []  # the daemon's STATUSTEXTs, in order
        self.measurements: list[Measurement] = []
        self._joiner = StatustextJoiner()
        self.conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def __enter__(self) -> GroundStation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.conn.close()

    # ----------------------------------------------------------- receiving
    def _fold(self, m) -> None:
        typ, comp = m.get_type(), m.get_srcComponent()
        if typ == "HEARTBEAT":
            if comp == COMPONENT:
                self.state = S(m.custom_mode) if m.custom_mode in S._value2member_map_ else m.custom_mode
            elif comp == FC:
                self.fc_heartbeat = m
        elif typ == "LOCAL_POSITION_NED" and comp == FC:
            self.position = (m.x, m.y, m.z)
        elif typ == "NAMED_VALUE_FLOAT" and comp == COMPONENT:
            self.values[m.name] = m.value
        elif typ == "STATUSTEXT" and comp == COMPONENT:
            text = self._joiner.add(m)
            if text is not None:
                self.texts.append(text)
                parsed = parse_measurement_text(text)
                if parsed is not None:
                    self.measurements.append(Measurement(**parsed))

    def pump(self, timeout: float = 0.05) -> None:
        """Read what arrived (waiting up to ``timeout`` s for the first message)."""
        m = self.conn.recv_match(blocking=True, timeout=timeout)
        while m is not None:
            if m.get_type() != "BAD_DATA":
                self._fold(m)
            m = self.conn.recv_match(blocking=False)

    def wait_state(self, *states: S, timeout: float = 10.0) -> S | int | None:
        """Until the daemon reports one of ``states`` (its HEARTBEAT, 2 Hz); the state, or None."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.pump(0.1)
            if self.state in states:
                return self.state
        return None

    def wait_measurement(self, timeout: float = 30.0, after: int | None = None) -> Measurement | None:
        """The next measurement the daemon announces (after the ``after``-th one seen so far)."""
        seen = len(self.measurements) if after is None else after
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.pump(0.1)
            if len(self.measurements) > seen:
                return self.measurements[seen]
        return None

    def wait_position(self, xyz, tolerance: float = 0.05, timeout: float = 15.0) -> bool:
        """Until LOCAL_POSITION_NED is within ``tolerance`` m of ``xyz`` (NED m)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.pump(0.1)
            if self.position is not None and math.dist(self.position, xyz) <= tolerance:
                return True
        return False

    # ------------------------------------------------------------ commands
    def command(self, name: str, component: int, command: int, params=()) -> CommandResult:
        """COMMAND_LONG with retries until its ACK (or ``timeout``)."""
        params = [float(p) for p in params] + [0.0] * (7 - len(params))
        ack, texts = send_command(self.conn, self.system, component, command, params, self.timeout, self._fold)
        return CommandResult(name, None if ack is None else ack.result, texts)

    def until_not_busy(self, send, timeout: float = 5.0) -> CommandResult:
        """``send()`` again while the answer is TEMPORARILY_REJECTED (e.g. the start-up tare)."""
        end = time.monotonic() + timeout
        while True:
            r = send()
            if r.result != TEMPORARILY_REJECTED or time.monotonic() > end:
                return r
            self.pump(0.2)

    def arm(self) -> CommandResult:
        return self.command("arm", FC, M.MAV_CMD_COMPONENT_ARM_DISARM, [1])

    def disarm(self) -> CommandResult:
        return self.command("disarm", FC, M.MAV_CMD_COMPONENT_ARM_DISARM, [0])

    def offboard(self) -> CommandResult:
        return self.command("offboard", FC, M.MAV_CMD_DO_SET_MODE, [M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_OFFBOARD])

    def _daemon(self, name: str, **kw) -> CommandResult:
        cmd, params = daemon_command(name, **kw)
        return self.command(name, COMPONENT, cmd, params)

    def enable(self) -> CommandResult:
        return self._daemon("enable")

    def disable(self) -> CommandResult:
        return self._daemon("disable")

    def push(
        self, force: float = 0.0, ramp: float = 0.0, hold: float = 0.0, measure: bool = False, duration: float = 0.0
    ) -> CommandResult:
        """PUSH: ``force`` N, ``ramp`` N/s, ``hold`` s (0 = the daemon's defaults); ``measure``
        opens a measurement window of ``duration`` s (0 = ``measure.duration``)."""
        return self._daemon("push", force=force, ramp=ramp, hold=hold, measure=measure, duration=duration)

    def release(self) -> CommandResult:
        return self._daemon("release")

    def abort(self) -> CommandResult:
        return self._daemon("abort")

    def setpoint(self, x: float, y: float, z: float, yaw: float = math.nan) -> CommandResult:
        """SETPOINT (free flight): NED m, ``yaw`` rad (NaN keeps the heading)."""
        return self.command("setpoint", COMPONENT, Cmd.SETPOINT, [x, y, z, yaw])
