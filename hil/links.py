"""MAVLink transports of the fake flight controller: a UDP server (like PX4's
``udpin`` ports), a pseudo-terminal (like a TELEM UART), and in-process memory
(the ``core`` stack: the daemon's objects in the harness's process).

Each link owns its own pymavlink ``MAVLink`` object (sequence numbers,
parser); nothing is shared between links or threads (DESIGN §9).
"""

from __future__ import annotations

import os
import socket
import time
from collections import deque

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from align_agent import mavlink_ext  # noqa: E402,F401  (SET_ATTITUDE_TARGET with thrust_body)

from .pty_port import close_fds, open_pty  # noqa: E402


class _Link:
    def __init__(self, name: str, sysid: int, compid: int):
        self.name = name
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.bad_frames = 0
        self.rx_messages = 0
        self.tx_bytes = 0
        self.enabled = True  # fault injection: a disabled link drops both ways
        # Fault injection: bytes -> bytes or None (dropped), applied to every datagram or
        # read in both directions.
        self.mangle = None

    def _parse(self, data: bytes) -> list:
        out = []
        try:
            msgs = self.mav.parse_buffer(data) or []
        except Exception:  # a malformed frame must never take the vehicle down
            self.bad_frames += 1
            return out
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                self.bad_frames += 1
            else:
                out.append(m)
        self.rx_messages += len(out)
        return out

    @property
    def listening(self) -> bool:
        """Whether anything sent now reaches a receiver (a UDP link: a peer heard)."""
        return True

    def send(self, msg) -> None:
        self.write(msg.pack(self.mav))
        # One sequence per channel, as PX4 numbers its frames (a receiver counts gaps as loss).
        self.mav.seq = (self.mav.seq + 1) % 256

    def flush(self) -> None:
        """Write anything queued (a datagram link queues nothing)."""

    def forward(self, msg) -> None:
        """Send another link's message unchanged (its ids and signature kept)."""
        self.write(bytes(msg.get_msgbuf()))


class UdpServerLink(_Link):
    """Bound to ``host:port`` (0 = any free port); sends to every peer heard in the last
    ``PEER_TIMEOUT`` s (several ground stations at once, as PX4's UDP links do)."""

    PEER_TIMEOUT = 30.0

    def __init__(self, name: str, sysid: int, compid: int, host: str = "127.0.0.1", port: int = 0):
        super().__init__(name, sysid, compid)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.host, self.port = self.sock.getsockname()
        self.peer = None  # the last peer heard
        self.peers: dict = {}  # address -> monotonic time last heard
        self.url = f"udpout:{self.host}:{self.port}"  # what the other side opens

    def fileno(self) -> int:
        return self.sock.fileno()

    @property
    def listening(self) -> bool:
        return self.peer is not None and self.enabled

    def recv(self) -> list:
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                return out
            if not self.enabled:
                continue
            self._heard(addr)
            if self.mangle is not None and (data := self.mangle(data)) is None:
                continue
            out += self._parse(data)

    def recv_one(self) -> list:
        """One datagram's messages (the lockstep path: one syscall, no EAGAIN probe)."""
        try:
            data, addr = self.sock.recvfrom(65535)
        except OSError:
            return []
        if not self.enabled:
            return []
        self._heard(addr)
        if self.mangle is not None and (data := self.mangle(data)) is None:
            return []
        return self._parse(data)  # [] for a datagram of garbage: the caller just waits on

    def _heard(self, addr) -> None:
        if addr != self.peer:
            now = time.monotonic()
            self.peers = {a: t for a, t in self.peers.items() if now - t < self.PEER_TIMEOUT}
        self.peer = addr
        self.peers[addr] = time.monotonic()

    def write(self, data: bytes) -> None:
        if self.peer is None or not self.enabled:
            return
        if self.mangle is not None and (data := self.mangle(data)) is None:
            return
        for addr in self.peers if len(self.peers) > 1 else (self.peer,):
            try:
                self.sock.sendto(data, addr)
                self.tx_bytes += len(data)
            except OSError:
                pass

    def close(self) -> None:
        self.sock.close()


PTY_TX_BUFFER = 8192  # bytes queued for a pty at most (a flight controller's serial TX buffer)


class PtyLink(_Link):
    """The flight controller's end of a pty; the other side opens :attr:`url` (a path,baud)."""

    def __init__(self, name: str, sysid: int, compid: int, baud: int = 921600):
        super().__init__(name, sysid, compid)
        self.master, self._slave, self.path = open_pty()
        self.url = f"{self.path},{baud}"
        self._pending = bytearray()
        self.tx_dropped_frames = 0  # frames that did not fit the TX buffer (the reader was late)
        self.tx_dropped_last = 0  # of them, those after the last frame queued: no later sequence number shows them

    def fileno(self) -> int:
        return self.master

    def recv(self) -> list:
        out = []
        while True:
            try:
                data = os.read(self.master, 65536)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                return out
            if not data:
                return out
            if self.enabled and (self.mangle is None or (data := self.mangle(data)) is not None):
                out += self._parse(data)

    def write(self, data: bytes) -> None:
        """Queue one frame for the pty, as a UART driver's TX buffer: whole frames only
        (PX4 skips a message that does not fit its TX buffer rather than send part of it)."""
        if not self.enabled:
            return
        if self.mangle is not None and (data := self.mangle(data)) is None:
            return
        self.flush()
        if len(self._pending) + len(data) > PTY_TX_BUFFER:
            self.tx_dropped_frames += 1
            self.tx_dropped_last += 1
            return
        self.tx_dropped_last = 0
        self._pending += data
        self.flush()

    def flush(self) -> None:
        """Write what the pty takes now; the rest stays queued."""
        if not self._pending:
            return
        try:
            n = os.write(self.master, self._pending)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self._pending.clear()  # the other end is gone
            return
        self.tx_bytes += n
        del self._pending[:n]

    def close(self) -> None:
        close_fds(self.master, self._slave)


class MemoryLink(_Link):
    """In-process: MAVLink exchanged with :meth:`connection`, the daemon's end of the link,
    in the same process (``--stack core``).

    The receiver gets the sender's message object, not a parse of its bytes: its fields
    keep the sender's double precision where the wire has float32. Each message carries
    the wire's header (sequence number, ids), and with ``frames`` (the default) its frame
    bytes too, packed as on any link (what the daemon's tlog records); a daemon without a
    tlog needs none. A link with a ``mangle`` (faults) or bytes written to it
    (:meth:`forward`, tests) carries bytes, parsed on arrival, in order with the objects."""

    def __init__(self, name: str, sysid: int, compid: int):
        super().__init__(name, sysid, compid)
        self.url = f"memory:{name}"
        self.to_companion: deque = deque()  # messages and byte strings, in order
        self.from_companion: deque = deque()
        self.frames = True

    def fileno(self) -> None:
        return None  # nothing to select on: the harness reads it every service

    def send(self, msg) -> None:
        if self.mangle is not None:
            super().send(msg)
            return
        n = _packed_size(msg, self.mav, self.frames)
        self.mav.seq = (self.mav.seq + 1) % 256
        if self.enabled:
            self.to_companion.append(_detached(msg))
            self.tx_bytes += n

    def recv(self) -> list:
        if not self.from_companion:
            return []
        items = list(self.from_companion)
        self.from_companion.clear()
        if not self.enabled:
            return []
        out = []
        for item in items:
            if not isinstance(item, bytes):
                out.append(item)
                self.rx_messages += 1
            elif self.mangle is None or (item := self.mangle(item)) is not None:
                out += self._parse(item)
        return out

    def write(self, data: bytes) -> None:
        if not self.enabled or (self.mangle is not None and (data := self.mangle(data)) is None):
            return
        self.to_companion.append(bytes(data))
        self.tx_bytes += len(data)

    def connection(self, sysid: int, compid: int) -> MemoryConnection:
        return MemoryConnection(self, sysid, compid)

    def close(self) -> None:
        self.to_companion.clear()
        self.from_companion.clear()


_ARRAY_FIELDS: dict[type, tuple[str, ...]] = {}


def _detached(msg):
    """``msg`` with its array fields copied: the receiver holds what was sent, even if the
    sender reuses the buffer it passed (as a frame would have carried it)."""
    names = _ARRAY_FIELDS.get(type(msg))
    if names is None:
        names = _ARRAY_FIELDS[type(msg)] = tuple(
            name for name, n in zip(msg.ordered_fieldnames, msg.array_lengths) if n
        )
    for name in names:
        v = getattr(msg, name)
        if isinstance(v, list):
            setattr(msg, name, list(v))
        elif hasattr(v, "tolist"):
            setattr(msg, name, v.tolist())
    return msg


def _packed_size(msg, mav, frames: bool, force_mavlink1: bool = False) -> int:
    """Give ``msg`` the header ``mav`` sends it with; with ``frames`` by packing it (the
    frame's bytes, for a tlog), else the header alone. Returns the bytes packed (0 without)."""
    if frames:
        return len(msg.pack(mav, force_mavlink1=force_mavlink1))
    msg._header = mavlink2.MAVLink_header(
        msg._header.msgId, seq=mav.seq, srcSystem=mav.srcSystem, srcComponent=mav.srcComponent
    )
    return 0


class _ObjectMAVLink(mavlink2.MAVLink):
    """The companion's encoder on a :class:`MemoryLink`: as ``MAVLink.send``, but the
    message itself goes to the link (packed only with the link's ``frames``), or its frame
    when the link has a ``mangle``."""

    def __init__(self, link: MemoryLink, **kw):
        super().__init__(link.from_companion, **kw)
        self.link = link

    def send(self, mavmsg, force_mavlink1: bool = False) -> None:
        if self.link.mangle is not None:
            buf = mavmsg.pack(self, force_mavlink1=force_mavlink1)
            n = len(buf)
            self.file.append(buf)  # mangled and parsed as it arrives
        else:
            n = _packed_size(mavmsg, self, self.link.frames, force_mavlink1)
            self.file.append(_detached(mavmsg))
        self.seq = (self.seq + 1) % 256
        self.total_packets_sent += 1
        self.total_bytes_sent += n
        if self.send_callback is not None:
            self.send_callback(mavmsg, *self.send_callback_args, **self.send_callback_kwargs)


class MemoryConnection:
    """The companion's end of a :class:`MemoryLink`, shaped as the daemon's pymavlink
    connection: ``mav`` (encode and send), ``recv_msg()`` (one message or None), no ``fd``."""

    fd = None

    def __init__(self, link: MemoryLink, sysid: int, compid: int):
        self.link = link
        self.mav = _ObjectMAVLink(link, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self._queue: deque = deque()

    def recv_msg(self):
        if not self._queue:
            incoming = self.link.to_companion
            if not incoming:
                return None
            while incoming:
                item = incoming.popleft()
                if isinstance(item, bytes):
                    self._queue.extend(self.mav.parse_buffer(item) or ())
                else:
                    self._queue.append(item)
            if not self._queue:
                return None
        return self._queue.popleft()

    def close(self) -> None:
        self._queue.clear()
