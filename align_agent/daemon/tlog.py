"""Flight logs in pymavlink's ``.tlog`` format: for each message an 8-byte
big-endian wall-clock timestamp (microseconds since the epoch) and the raw
MAVLink frame, as ``mavlogdump.py``, MAVExplorer and QGroundControl read it.

Writes are buffered in memory and flushed at least every 100 ms by the
caller's :meth:`TlogWriter.maybe_flush`, and synced to disk on state changes
(:meth:`sync`), so a crash loses at most the last 100 ms.  The caller's
thread only hands the buffer over: the write(2), the fsync, rotation and
pruning run on an :class:`~align_agent.daemon.io_worker.IoWorker` thread (on
an SD card or eMMC each can take tens of milliseconds, and state changes are
the moments the control loop must not stall).  A write error is counted and
reported, never raised into the control loop.  Files rotate at
``max_bytes`` (``flight-...-001.tlog`` and on).  As the signing spec asks,
signatures are stripped (the incompatibility flag cleared, the 13 bytes
dropped) and SETUP_SIGNING is never written.
"""

from __future__ import annotations

import os
import struct
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as _dialect  # noqa: E402
from pymavlink.generator.mavcrc import x25crc  # noqa: E402

from .io_worker import IoWorker

_TS = struct.Struct(">Q")
SETUP_SIGNING_ID = 256

# DEBUG_FLOAT_ARRAY "align" (one per control cycle, tlog only): the meaning of data[i].
ALIGN_LAYOUT = (
    "state",
    "f_ref",
    "f_est",
    "f_feet",
    "n_contact",
    "beta",
    "dcc",
    "tilt",
    "v_axis",
    "s_lin",
    "s_ang",
    "f_axis",
    "saturated",
    "feet1",
    "feet2",
    "feet3",
    "wa_fx",
    "wa_fy",
    "wa_fz",
    "wa_tx",
    "wa_ty",
    "wa_tz",
    "thrust1",
    "thrust2",
    "thrust3",
    "thrust4",
    "thrust5",
    "thrust6",
    "thrust7",
    "thrust8",
)


class NullTlog:
    """No tlog (``logging.tlog: false``): :class:`TlogWriter`'s interface, writing nothing."""

    enabled = False
    path = None
    messages = errors = synced = 0
    last_error = ""
    pruned: list[str] = []

    def write(self, raw: bytes, t_wall: float | None = None) -> None:
        pass

    def maybe_flush(self, now: float) -> None:
        pass

    def flush(self) -> None:
        pass

    def sync(self) -> None:
        pass

    def drain(self, timeout: float = 5.0) -> bool:
        return True

    def close(self) -> None:
        pass


class TlogWriter:
    enabled = True

    def __init__(
        self,
        path: str | Path,
        flush_period: float = 0.1,
        max_bytes: int = 256 << 20,
        keep_bytes: int | None = None,
        io: IoWorker | None = None,
    ):
        self.base = Path(path)
        self.keep_bytes = keep_bytes  # all tlogs in the directory, oldest deleted first
        self.pruned: list[str] = []
        self.path = self.base
        self.flush_period = float(flush_period)
        self.max_bytes = int(max_bytes)
        self.buf = bytearray()
        self.errors = 0
        self.last_error = ""
        self.messages = 0
        self.part = 0
        self._size = 0
        self._next_flush = 0.0
        self.f = None
        self.synced = 0  # fsyncs completed (on the worker)
        self._own_io = io is None
        self._io = io or IoWorker("tlog-io")
        self._open()

    def _prune(self) -> None:
        """Delete the oldest ``*.tlog`` beside this one until all fit in ``keep_bytes``."""
        if self.keep_bytes is None:
            return
        try:
            logs = sorted(self.path.parent.glob("*.tlog"), key=lambda p: p.stat().st_mtime)
            total = sum(p.stat().st_size for p in logs)
            for p in logs:
                if total <= self.keep_bytes or p == self.path:
                    break
                total -= p.stat().st_size
                p.unlink()
                self.pruned.append(p.name)
        except OSError as e:
            self._fail(e)

    def _open(self) -> None:
        try:
            # Unbuffered: each flush is one write(2), so a SIGKILL leaves whole records only.
            self.f = open(self.path, "ab", buffering=0)
            self._size = self.f.tell()
            self._prune()
        except OSError as e:
            self.f = None
            self._fail(e)

    def _fail(self, e: Exception) -> None:
        self.errors += 1
        self.last_error = str(e)

    def write(self, raw: bytes, t_wall: float | None = None) -> None:
        if self.f is None:
            return
        if len(raw) > 10 and raw[0] == 0xFD:  # MAVLink 2
            if raw[7] | (raw[8] << 8) | (raw[9] << 16) == SETUP_SIGNING_ID:
                return  # the key must never reach a log
            if raw[2] & 0x01:  # signed: strip the signature
                raw = _unsigned(raw)
                if raw is None:
                    return
        self.buf += _TS.pack(int((time.time() if t_wall is None else t_wall) * 1e6))
        self.buf += raw
        self.messages += 1

    def maybe_flush(self, now: float) -> None:
        if now >= self._next_flush:
            self._next_flush = now + self.flush_period
            self.flush()

    def flush(self) -> None:
        """Hand the buffer to the worker thread (returns at once)."""
        if self.f is None or not self.buf:
            return
        data = bytes(self.buf)
        self.buf.clear()
        self._io.submit(self._write, data)

    def _write(self, data: bytes) -> None:  # on the worker
        if self.f is None:
            return
        try:
            n = self.f.write(data)
            if n is not None and n < len(data):
                self.f.write(data[n:])  # a short write (signal, nearly full disk)
            self._size += len(data)
        except OSError as e:  # a full disk must never stop control
            self._fail(e)
        if self._size >= self.max_bytes:
            self.f.close()
            self.part += 1
            self.path = self.base.with_name(f"{self.base.stem}-{self.part:03d}{self.base.suffix}")
            self._open()

    def _fsync(self) -> None:  # on the worker
        if self.f is None:
            return
        try:
            os.fsync(self.f.fileno())
            self.synced += 1
        except OSError as e:
            self._fail(OSError(f"fsync: {e}"))

    def sync(self) -> None:
        """Flush and fsync on the worker thread (returns at once)."""
        self.flush()
        self._io.submit(self._fsync)

    def drain(self, timeout: float = 5.0) -> bool:
        """Wait until what was handed over is written (tests; the loop never waits)."""
        return self._io.drain(timeout)

    def close(self) -> None:
        self.sync()
        self.drain()
        if self._own_io:
            self._io.close()
        if self.f is not None:
            self.f.close()
            self.f = None


def _unsigned(raw: bytes) -> bytes | None:
    """The frame without its signature: flag cleared, CRC recomputed (it covers the flags)."""
    plen = raw[1]
    msgid = raw[7] | (raw[8] << 8) | (raw[9] << 16)
    cls = _dialect.mavlink_map.get(msgid)
    if cls is None:
        return None  # unknown message: cannot re-checksum it, so it is not logged
    head = bytes((raw[0], plen, raw[2] & 0xFE)) + bytes(raw[3 : 10 + plen])
    crc = x25crc(head[1:])
    crc.accumulate([cls.crc_extra])
    return head + struct.pack("<H", crc.crc)
