"""MAVLink 2 message signing, verified in the order the C library uses.

pymavlink records a stream's timestamp *before* it checks the signature, so
one forged frame with a far-future timestamp blocks every genuine packet
after it (DESIGN §9).  The daemon therefore verifies commands itself:

1. the frame must be signed (incompatibility flag 0x01);
2. ``sha256(key + frame[:-6])[:6]`` must equal the signature;
3. only then the timestamp (10 us units since 2015-01-01) must exceed the
   last one of its stream ``(system, component, link id)``; a stream not
   seen before must not be more than a minute old.

Pure: the current signing time is passed in.  The stream table can be
saved and restored, so a restart does not reopen a replay window.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import time
from pathlib import Path

from ..config import ConfigError

EPOCH_2015 = 1420070400
ONE_MINUTE = 60 * 100_000  # in 10 us units


def signing_time(t_wall: float | None = None) -> int:
    """Now in MAVLink signing units (10 us since 2015-01-01 GMT)."""
    return int(((time.time() if t_wall is None else t_wall) - EPOCH_2015) * 100_000)


def load_key(path: str) -> bytes:
    """The 32-byte key (raw, or 64 hex characters); refuses a file others can read."""
    try:
        st = os.stat(path)
    except OSError as e:
        raise ConfigError("mavlink.signing_key_file", f"cannot read {path}: {e.strerror}") from None
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ConfigError(
            "mavlink.signing_key_file",
            f"{path} is accessible by group or others (mode {stat.S_IMODE(st.st_mode):o}); chmod 600 it",
        )
    key = key_from_bytes(Path(path).read_bytes())
    if key is None:
        raise ConfigError("mavlink.signing_key_file", f"{path} must hold 32 bytes (or 64 hex digits)")
    return key


def key_from_bytes(data: bytes) -> bytes | None:
    """A key file's key: 32 raw bytes or 64 hex digits; None for anything else."""
    if len(data) == 32:
        return data
    text = data.decode(errors="replace").strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            return None
    return None


class SignatureCheck:
    def __init__(self, key: bytes):
        if len(key) != 32:
            raise ValueError("a MAVLink signing key has 32 bytes")
        self.key = key
        self.streams: dict[tuple[int, int, int], int] = {}
        self.counts = {"unsigned": 0, "bad_signature": 0, "replay": 0, "accepted": 0}

    def check(self, frame: bytes, now: int) -> str:
        """ "" (accepted) or why the frame is refused: unsigned, bad_signature, replay."""
        if len(frame) < 12 + 13 or frame[0] != 0xFD or not frame[2] & 0x01:
            self.counts["unsigned"] += 1
            return "unsigned"
        sig = frame[-13:]
        if hashlib.sha256(self.key + frame[:-6]).digest()[:6] != sig[7:13]:
            self.counts["bad_signature"] += 1
            return "bad_signature"
        ts = int.from_bytes(sig[1:7], "little")
        stream = (frame[5], frame[6], sig[0])
        last = self.streams.get(stream)
        if (last is not None and ts <= last) or (last is None and ts < now - ONE_MINUTE):
            self.counts["replay"] += 1
            return "replay"
        self.streams[stream] = ts
        self.counts["accepted"] += 1
        return ""

    def save(self, path: Path) -> None:
        path.write_text(json.dumps({f"{s}:{c}:{link}": ts for (s, c, link), ts in self.streams.items()}))

    def restore(self, path: Path) -> None:
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            return
        for k, ts in data.items():
            s, c, link = (int(x) for x in k.split(":"))
            self.streams[(s, c, link)] = int(ts)


def keep_signing_clock(mav, t_wall: float | None = None) -> None:
    """Raise a pymavlink sender's signing timestamp to the wall clock.

    pymavlink adds 10 us a packet, so a fast sender falls behind real time
    and, after about a minute, a freshly started receiver takes it for a
    replay.  Call every few seconds (MAVProxy does every 10 s).
    """
    now = signing_time(t_wall)
    if mav.signing.timestamp < now:
        mav.signing.timestamp = now
