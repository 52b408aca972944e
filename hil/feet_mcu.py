"""The foot MCU: DESIGN §5.3 frames on a pseudo-terminal.

Frame (24 bytes, little-endian): sync A5 5A, version 1, seq u16, t_us u32,
raw[3] i32, status u8, CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over
bytes 2..21.  This encoder is written independently of the daemon's parser.
"""

from __future__ import annotations

import binascii
import fcntl
import os
import struct
import termios

from .pty_port import close_fds, open_pty

SYNC = b"\xa5\x5a"
VERSION = 1
_BODY = struct.Struct("<BHIiiiB")


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xor-out): the
    standard library's ``crc_hqx`` from 0xFFFF (another implementation than the daemon's)."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode_frame(seq: int, t_us: int, raw: list[int], status: int = 0) -> bytes:
    body = _BODY.pack(VERSION, seq & 0xFFFF, t_us & 0xFFFFFFFF, raw[0], raw[1], raw[2], status & 0xFF)
    return SYNC + body + struct.pack("<H", crc16_ccitt_false(body))


class FootMcu:
    """Owns a pty pair; the daemon opens :attr:`port` like a USB serial adapter."""

    def __init__(self):
        self.master, self._slave, self.port = open_pty()  # the slave stays open: the pty survives reconnects
        self._start()

    def _start(self) -> None:
        self.seq = 0
        self.unplugged = False
        self.bytes_dropped = 0
        self.mangle = None  # fault injection: frame bytes -> the bytes that go out

    def send(self, t_us: int, raw: list[int], status: int = 0) -> None:
        if self.unplugged:
            return
        frame = encode_frame(self.seq, t_us, raw, status)
        self.write(frame if self.mangle is None else self.mangle(frame))
        self.seq = (self.seq + 1) & 0xFFFF

    def write(self, data: bytes) -> None:
        try:
            os.write(self.master, data)
        except BlockingIOError:
            self.bytes_dropped += len(data)  # reader not keeping up: a real UART drops too
        except OSError:
            self.bytes_dropped += len(data)

    def unread(self) -> int:
        """Bytes written that the daemon has not read yet (the slave's input queue)."""
        try:
            return struct.unpack("i", fcntl.ioctl(self._slave, termios.FIONREAD, b"\0\0\0\0"))[0]
        except OSError:
            return 0

    def drain_input(self) -> None:
        try:
            while os.read(self.master, 4096):
                pass
        except (BlockingIOError, OSError):
            pass

    def close(self) -> None:
        close_fds(self.master, self._slave)


class MemoryFootMcu(FootMcu):
    """The foot MCU of the ``core`` stack (:mod:`hil.stack`): the same frames, bytes for
    bytes, into a buffer the in-process daemon reads through :meth:`open_port` (its
    :class:`~align_agent.daemon.feet_link.FeetInput` parses them as it parses a serial
    port's). Without a pty the feet have no descriptor to select on; the harness tells
    the daemon when a tick wrote frames."""

    PORT = "memory:feet"

    def __init__(self):
        self.master = None
        self.port = self.PORT
        self.buffer = bytearray()
        self._start()

    def write(self, data: bytes) -> None:
        self.buffer += data

    def unread(self) -> int:
        return len(self.buffer)

    def drain_input(self) -> None:
        pass

    def open_port(self, port: str, baud: int) -> MemoryFeetPort:
        """The daemon's end (``Daemon(open_feet=...)``); ``port`` and ``baud`` are the config's."""
        return MemoryFeetPort(self)

    def close(self) -> None:
        self.buffer.clear()


class MemoryFeetPort:
    """The daemon's end of a :class:`MemoryFootMcu`, shaped as ``FeetPort``."""

    def __init__(self, mcu: MemoryFootMcu):
        self.mcu = mcu
        self.port = mcu.PORT

    def fileno(self) -> None:
        return None

    def read(self) -> bytes:
        data = bytes(self.mcu.buffer)
        self.mcu.buffer.clear()
        return data

    def close(self) -> None:
        pass
