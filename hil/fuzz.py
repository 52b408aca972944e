"""Fuzz inputs for the daemon's parsers, and the daemon itself as their target.

- :func:`mavlink_frame`: a MAVLink 2 frame of any message of the dialect with a
  valid CRC over an arbitrary payload (optionally with a signature block).
- :func:`random_mavlink_input` / :func:`random_foot_input`: one fuzz input
  (valid frames with random payloads, sane state with random values,
  truncations, line noise, signed frames).
- :class:`DaemonUnderFuzz`: a real :class:`~align_agent.daemon.loop.Daemon`
  in this process on a UDP loopback link; :meth:`feed` sends one input as a
  datagram and runs the daemon's own receive path and control cycle on it.

Used by ``tests/daemon/test_fuzz.py`` (hypothesis) and ``benchmarks/fuzz_long.py``
(10^6 inputs).
"""

from __future__ import annotations

import math
import socket
import struct
from pathlib import Path

import numpy as np
from pymavlink.generator.mavcrc import x25crc

from align_agent.wire import COMPONENT, Cmd

from .feet_mcu import _BODY as _FOOT_BODY
from .feet_mcu import crc16_ccitt_false, encode_frame
from .links import mavlink2

MSG_IDS = sorted(mavlink2.mavlink_map)
# What the daemon reads: weighted up so the interesting paths see most inputs.
DAEMON_IDS = [
    mavlink2.MAVLINK_MSG_ID_ODOMETRY,
    mavlink2.MAVLINK_MSG_ID_HEARTBEAT,
    mavlink2.MAVLINK_MSG_ID_COMMAND_LONG,
    mavlink2.MAVLINK_MSG_ID_PARAM_VALUE,
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
]


def _x25(data: bytes, extra: int) -> int:
    crc = x25crc(data)
    crc.accumulate([extra])
    return crc.crc


def payload_size(msgid: int) -> int:
    return mavlink2.mavlink_map[msgid].unpacker.size


def mavlink_frame(
    msgid: int, payload: bytes, seq: int = 0, sysid: int = 1, compid: int = 1, signature: bytes | None = None
) -> bytes:
    """A MAVLink 2 frame with a valid CRC; ``signature`` (13 bytes) sets the signed flag."""
    flags = 0x01 if signature is not None else 0
    head = struct.pack(
        "<BBBBBBBHB", 0xFD, len(payload), flags, 0, seq & 0xFF, sysid, compid, msgid & 0xFFFF, msgid >> 16
    )
    crc = _x25(head[1:] + payload, mavlink2.mavlink_map[msgid].crc_extra)
    return head + payload + struct.pack("<H", crc) + (signature or b"")


def _odometry(rng: np.random.Generator, t_us: int) -> bytes:
    """A sane state sample with random values (and, now and then, one non-finite field)."""
    vals = rng.normal(0.0, 2.0, 13)
    q = rng.normal(0.0, 1.0, 4)
    if rng.random() < 0.8:
        q /= np.linalg.norm(q)
    if rng.random() < 0.1:
        vals[int(rng.integers(13))] = rng.choice([math.nan, math.inf, -math.inf, 3e38, -1e6])
    mav = mavlink2.MAVLink(None, 1, 1)
    child = int(rng.choice([mavlink2.MAV_FRAME_BODY_FRD, mavlink2.MAV_FRAME_LOCAL_NED, 0, 99]))
    msg = mav.odometry_encode(
        t_us, 1, child, *vals[:3], q.tolist(), *vals[3:9], [math.nan] + [0.0] * 20, [math.nan] + [0.0] * 20, 0, 0, 0
    )
    return msg.pack(mav)


_FLOATS = (0.0, 1.0, -1.0, 0.5, 20.0, 1e9, -1e9, 3e38, math.nan, math.inf, -math.inf)


def _command(rng: np.random.Generator) -> bytes:
    """A COMMAND_LONG addressed to the daemon: an ALIGN_* or any id, odd parameters."""
    mav = mavlink2.MAVLink(None, int(rng.choice([255, 255, 77])), 190)
    cmd = int(rng.choice([*map(int, Cmd), int(rng.integers(65536))]))
    p = [float(rng.choice(_FLOATS)) if rng.random() < 0.5 else float(rng.normal(0, 10)) for _ in range(7)]
    return mav.command_long_encode(1, COMPONENT, cmd, int(rng.integers(256)), *p).pack(mav)


def random_mavlink_input(rng: np.random.Generator, t_us: int = 0) -> bytes:
    """One datagram's worth of fuzz for the daemon's MAVLink input."""
    r = rng.random()
    if r < 0.25:
        return _odometry(rng, t_us)
    if r < 0.3:
        return _command(rng)
    if r < 0.32:  # the flight controller armed in OFFBOARD, or not: lets the machine move on
        mav = mavlink2.MAVLink(None, 1, 1)
        base = 0x01 | (0x80 if rng.random() < 0.8 else 0)
        return mav.heartbeat_encode(2, 12, base, 6 << 16 if rng.random() < 0.8 else 3 << 16, 4).pack(mav)
    msgid = int(rng.choice(DAEMON_IDS)) if r < 0.6 else int(rng.choice(MSG_IDS))
    n = int(rng.integers(0, payload_size(msgid) + 1))  # MAVLink 2 truncates trailing zeros
    payload = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
    comp = int(rng.choice([1, 1, 191, 190, int(rng.integers(256))]))
    sig = rng.integers(0, 256, 13, dtype=np.uint8).tobytes() if rng.random() < 0.1 else None
    frame = mavlink_frame(msgid, payload, int(rng.integers(256)), int(rng.choice([1, 255, 77])), comp, sig)
    r = rng.random()
    if r < 0.1:
        return frame[: int(rng.integers(1, len(frame)))]  # truncated
    if r < 0.2:
        return rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes()  # line noise
    if r < 0.25:
        return frame + frame  # two in one datagram
    return frame


def random_foot_input(rng: np.random.Generator, seq: int = 0) -> bytes:
    """Random bytes, valid frames with random payloads, truncations and bit flips."""
    r = rng.random()
    if r < 0.2:
        return rng.integers(0, 256, int(rng.integers(1, 100)), dtype=np.uint8).tobytes()
    raw = rng.integers(-(2**31), 2**31, 3).tolist()
    frame = encode_frame(seq, int(rng.integers(2**32)), raw, int(rng.integers(256)))
    if r < 0.4:
        return frame[: int(rng.integers(1, len(frame)))]
    if r < 0.55:
        b = bytearray(frame)
        b[int(rng.integers(len(b)))] ^= 1 << int(rng.integers(8))
        return bytes(b)
    if r < 0.6:  # another protocol version, with a valid CRC
        body = _FOOT_BODY.pack(int(rng.integers(2, 256)), seq & 0xFFFF, 0, *raw, 0)
        return frame[:2] + body + struct.pack("<H", crc16_ccitt_false(body))
    return frame


class DaemonUnderFuzz:
    """A real daemon on ``udpin:127.0.0.1:PORT``; :meth:`feed` delivers one datagram to it."""

    def __init__(self, log_dir: Path, config: str = "paper-hex"):
        import yaml

        from align_agent.config import builtin_path
        from align_agent.daemon.loop import Daemon
        from align_agent.load import load_mapping

        from .feet_mcu import FootMcu

        self.feet = FootMcu()
        raw = yaml.safe_load(builtin_path(config).read_text())
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
        probe.close()
        raw["links"].update(fc=f"udpin:127.0.0.1:{port}", gcs=None, feet_port=self.feet.port)
        self.daemon = Daemon(load_mapping(raw), str(log_dir))
        self.tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.tx.setblocking(False)
        self.addr = ("127.0.0.1", port)
        self.states_seen: set[str] = set()

    @property
    def cycles(self) -> int:
        return self.daemon.cycles

    def _poll(self) -> None:
        """One wake-up of the daemon's own loop (:meth:`Daemon.poll`), without waiting."""
        self.daemon.poll(0.0)
        self.states_seen.add(self.daemon.sm.state.name)

    def feed(self, data: bytes) -> None:
        """Send ``data`` as one datagram and run one wake-up of the daemon's loop on it."""
        self.tx.sendto(data, self.addr)
        self._poll()
        self._drain()

    def feed_feet(self, data: bytes) -> None:
        """Write ``data`` on the foot sensors' serial line and run one wake-up on it."""
        self.feet.write(data)
        self._poll()

    def _drain(self) -> None:
        try:
            while self.tx.recv(65535):  # the daemon's answers
                pass
        except OSError:
            pass

    def close(self) -> dict:
        d = self.daemon
        d.tlog.close()
        status = d.status()
        d.fc.close()
        if d.feet_in.port is not None:
            d.feet_in.port.close()
        self.feet.close()
        self.tx.close()
        return status


__all__ = [
    "DaemonUnderFuzz",
    "mavlink_frame",
    "payload_size",
    "random_foot_input",
    "random_mavlink_input",
]
