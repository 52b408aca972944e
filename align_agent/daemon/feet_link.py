"""Foot pressure sensors: the DESIGN §5.3 frame parser, calibration and tare.

Frames (24 bytes, little-endian): sync A5 5A, version u8 = 1, seq u16,
t_us u32, raw[3] i32, status u8 (bit j = sensor j+1 fault), CRC-16/CCITT-FALSE
over bytes 2..21.  The parser is pure (bytes in, frames out) and never
raises on input: garbage is skipped and counted, a bad CRC drops one byte
and resynchronises.  :class:`FeetPort` is the pyserial edge.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass

import fastcrc

SYNC = b"\xa5\x5a"
FRAME_LEN = 24
READ_MAX = 4096  # bytes per read: 170 frames, far more than arrive between two wake-ups
SLOPE_FRAMES = 5  # frames a foot's load rate is fitted over: 8 ms at 500 Hz; 1.6 N/s of rate noise per 0.01 N
VERSION = 1
_BODY = struct.Struct("<BHIiiiB")
_crc = fastcrc.crc16.ibm_3740  # CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF


@dataclass(frozen=True)
class FootFrame:
    seq: int
    t_us: int
    raw: tuple[int, int, int]
    status: int


class FootFrameParser:
    """Byte stream to frames, with counters of everything dropped."""

    def __init__(self):
        self.buf = bytearray()
        self.frames = 0
        self.bad_crc = 0
        self.bad_version = 0
        self.skipped_bytes = 0
        self.seq_gaps = 0
        self._last_seq: int | None = None

    def feed(self, data: bytes) -> list[FootFrame]:
        buf = self.buf
        buf += data
        out: list[FootFrame] = []
        while True:
            i = buf.find(SYNC)
            if i < 0:
                keep = 1 if buf[-1:] == b"\xa5" else 0  # a sync may straddle reads
                self.skipped_bytes += len(buf) - keep
                del buf[: len(buf) - keep]
                break
            if i:
                self.skipped_bytes += i
                del buf[:i]
            if len(buf) < FRAME_LEN:
                break
            body = bytes(buf[2:22])
            crc = buf[22] | (buf[23] << 8)
            if _crc(body) != crc:
                self.bad_crc += 1
                self.skipped_bytes += 1
                del buf[:1]  # resynchronise from the next byte
                continue
            version, seq, t_us, r1, r2, r3, status = _BODY.unpack(body)
            del buf[:FRAME_LEN]
            if version != VERSION:
                self.bad_version += 1
                continue
            if self._last_seq is not None:
                gap = (seq - self._last_seq - 1) & 0xFFFF
                if gap and gap < 0x8000:  # a huge "gap" is a reordering or an MCU reset, not loss
                    self.seq_gaps += gap
            self._last_seq = seq
            self.frames += 1
            out.append(FootFrame(seq, t_us, (r1, r2, r3), status))
        if len(buf) > 4 * FRAME_LEN:  # cannot happen with the loop above; a bound for safety
            self.skipped_bytes += len(buf) - FRAME_LEN
            del buf[: len(buf) - FRAME_LEN]
        return out

    def counters(self) -> dict:
        return {
            "frames": self.frames,
            "bad_crc": self.bad_crc,
            "bad_version": self.bad_version,
            "skipped_bytes": self.skipped_bytes,
            "seq_gaps": self.seq_gaps,
        }


class FootCalibration:
    """Newtons = ``gain_j (raw_j - offset_j)``; offsets come from a tare.

    A tare averages ``samples`` frames; it is implausible (and the old
    offsets stay) when a sensor reports a fault, or the spread of a foot's
    samples exceeds ``max_spread_n`` (the foot is touching or the sensor is
    noisy).
    """

    def __init__(self, gains, samples: int, max_spread_n: float):
        self.gain = tuple(float(g) for g in gains)
        self.offset: tuple[float, float, float] | None = None
        self.samples = int(samples)
        self.max_spread_n = float(max_spread_n)
        self._acc: list[tuple[int, int, int]] | None = None
        self.failure = ""

    @property
    def calibrated(self) -> bool:
        return self.offset is not None

    def start_tare(self) -> None:
        self._acc = []
        self.failure = ""

    def add(self, frame: FootFrame) -> None:
        if self._acc is None:
            return
        if frame.status:
            self._acc = None
            self.failure = f"sensor fault bits 0x{frame.status:02x}"
            return
        self._acc.append(frame.raw)
        if len(self._acc) >= self.samples:
            acc, self._acc = self._acc, None
            cols = list(zip(*acc))
            for j, c in enumerate(cols):
                spread = (max(c) - min(c)) * abs(self.gain[j])
                if spread > self.max_spread_n:
                    self.failure = f"foot {j + 1} spread {spread:.2f} N > {self.max_spread_n:.2f} N"
                    return
            self.offset = tuple(sum(c) / len(c) for c in cols)

    def forces(self, raw) -> tuple[float, float, float]:
        if self.offset is None:
            return (0.0, 0.0, 0.0)
        g, o = self.gain, self.offset
        return (g[0] * (raw[0] - o[0]), g[1] * (raw[1] - o[1]), g[2] * (raw[2] - o[2]))


class LoadSlope:
    """Each foot's load rate (N/s): the least-squares slope of its last
    :data:`SLOPE_FRAMES` frames against their MCU times (``t_us`` wraps at 2^32).

    A fit rather than the last difference: white load-cell noise of σ N gives a
    two-frame rate of σ·√2/Δt, a fit over n frames σ/(Δt·√(n(n²−1)/12)).
    """

    def __init__(self, gains, frames: int = SLOPE_FRAMES):
        self.gain = tuple(float(g) for g in gains)
        self.n = int(frames)
        self._t: list[int] = []  # µs since the first kept frame
        self._raw: list[tuple[int, int, int]] = []
        self._t_last: int | None = None
        self._rates: tuple[float, float, float] | None = None  # the fit of the frames kept

    def reset(self) -> None:
        self._t.clear()
        self._raw.clear()
        self._t_last = None
        self._rates = None

    def add(self, t_us: int, raw) -> None:
        if self._t_last is None:
            t = 0
        else:
            step = (t_us - self._t_last) & 0xFFFFFFFF
            if step == 0 or step >= 0x80000000:  # a repeated or older time: an MCU reset
                self.reset()
                t = 0
            else:
                t = self._t[-1] + step
        self._t_last = t_us
        self._rates = None
        self._t.append(t)
        self._raw.append(tuple(raw))
        if len(self._t) > self.n:
            del self._t[0], self._raw[0]

    def rates(self) -> tuple[float, float, float]:
        """N/s per foot (0 with fewer than two frames); fitted once per new frame, not per cycle."""
        if self._rates is None:
            self._rates = self._fit()
        return self._rates

    def _fit(self) -> tuple[float, float, float]:
        ts = self._t
        k = len(ts)
        if k < 2:
            return (0.0, 0.0, 0.0)
        tm = sum(ts) / k
        sxx = sum((t - tm) * (t - tm) for t in ts)
        out = []
        for j in range(3):
            col = [r[j] for r in self._raw]
            ym = sum(col) / k
            sxy = sum((t - tm) * (y - ym) for t, y in zip(ts, col))
            out.append(self.gain[j] * 1e6 * sxy / sxx)
        return (out[0], out[1], out[2])


class FeetPort:
    """The serial port (pyserial), opened non-blocking."""

    def __init__(self, port: str, baud: int):
        import serial

        self.ser = serial.Serial(port, baud, timeout=0)  # pyserial opens it O_NONBLOCK
        self.port = port
        self._fd = self.ser.fileno()

    def fileno(self) -> int:
        return self.ser.fileno()

    def read(self) -> bytes:
        """What the port holds, called when it is readable; raises OSError once the adapter is
        gone (readable and nothing to read, as pyserial tells it). Read from the descriptor:
        pyserial's own read selects again, a second wake-up for what the caller's select saw."""
        try:
            data = os.read(self._fd, READ_MAX)
        except (BlockingIOError, InterruptedError):
            return b""
        if not data:
            raise OSError(f"{self.port}: device reports readiness to read but returned no data (disconnected?)")
        return data

    def close(self) -> None:
        self.ser.close()


class FeetInput:
    """The foot sensors as the daemon sees them: the port (reopened once a second after a
    failure), the parser, calibration, and the newest sample with its monotonic time.

    ``read`` takes whatever the port has; ``ok(now)`` says whether the data can be
    used (port open, tared, no sensor fault, not older than ``stale_after`` s).
    """

    def __init__(self, cfg, register, unregister, log, open_port=FeetPort):
        self._open_port = open_port
        fc = cfg.feet
        self.port_name, self.baud = cfg.links.feet_port, cfg.links.feet_baud
        self.stale_after = fc.stale_after
        self._register, self._unregister, self._log = register, unregister, log
        self.parser = FootFrameParser()
        self.calib = FootCalibration(fc.gain_n_per_count, fc.tare_samples, fc.tare_max_spread_n)
        self.calib.start_tare()  # the first tare at start-up, so forces read sensibly at once
        self.slope = LoadSlope(fc.gain_n_per_count)
        self.port: FeetPort | None = None
        self.last = float("-inf")  # monotonic time of the last good frame
        self.raw = (0, 0, 0)
        self.status = 0
        self.retry_at = 0.0
        self.open()

    def open(self) -> None:
        try:
            self.port = self._open_port(self.port_name, self.baud)
            if self.port.fileno() is not None:  # an in-process port is read on every wake-up
                self._register(self.port.fileno())
            self._log.info("foot sensors on %s", self.port_name)
        except Exception as e:  # a missing adapter is a state, not a crash
            self.port = None
            self._log.warning("cannot open foot sensors %s: %s", self.port_name, e)

    def close(self, why: str) -> None:
        if self.port is not None:
            try:
                if self.port.fileno() is not None:
                    self._unregister(self.port.fileno())
            except Exception:
                pass
            self.port.close()
            self.port = None
            self.slope.reset()
            self._log.warning("foot sensor link lost: %s", why)

    def maybe_reopen(self, now: float) -> None:
        if self.port is None and now >= self.retry_at:
            self.retry_at = now + 1.0
            self.open()

    def read(self, now: float) -> str:
        """Take the port's bytes; returns why a tare was implausible ("" if none was)."""
        try:
            data = self.port.read()
        except Exception as e:
            self.close(str(e))
            return ""
        for fr in self.parser.feed(data):
            self.calib.add(fr)
            self.slope.add(fr.t_us, fr.raw)
            self.raw, self.status = fr.raw, fr.status
            self.last = now
        failure, self.calib.failure = self.calib.failure, ""
        return failure

    def ok(self, now: float) -> bool:
        return (
            self.port is not None and self.calib.calibrated and self.status == 0 and now - self.last <= self.stale_after
        )

    def forces(self) -> list[float]:
        """N per foot from the newest sample."""
        return self.calib.forces(self.raw)

    def rates(self) -> tuple[float, float, float]:
        """N/s per foot over the newest frames (:class:`LoadSlope`)."""
        return self.slope.rates()
