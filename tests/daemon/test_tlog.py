"""tlog writing: readable by pymavlink, signatures stripped, SETUP_SIGNING never written,
rotation, and at most the last 100 ms lost when the daemon is killed."""

import os

from align_agent.daemon.tlog import TlogWriter

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402


def _read(path):
    conn = mavutil.mavlink_connection(str(path), dialect="common")
    out = []
    while (m := conn.recv_match()) is not None:
        out.append(m)
    return out


def test_signed_frames_are_stripped_and_setup_signing_dropped(tmp_path):
    mav = mavlink2.MAVLink(None, 1, 191)
    mav.signing.secret_key = b"k" * 32
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = 1
    signed = mav.heartbeat_encode(18, 8, 0, 3, 4).pack(mav)
    assert signed[2] & 1 and len(signed) == 12 + 9 + 13
    w = TlogWriter(tmp_path / "a.tlog")
    w.write(signed)
    w.write(mav.setup_signing_encode(1, 1, b"s" * 32, 123).pack(mav))
    w.close()
    msgs = _read(tmp_path / "a.tlog")
    assert [m.get_type() for m in msgs] == ["HEARTBEAT"]
    assert msgs[0].custom_mode == 3
    assert b"s" * 32 not in (tmp_path / "a.tlog").read_bytes()


def test_rotation_by_size(tmp_path):
    mav = mavlink2.MAVLink(None, 1, 191)
    w = TlogWriter(tmp_path / "f.tlog", max_bytes=2000)
    for k in range(300):
        w.write(mav.named_value_float_encode(k, b"x", float(k)).pack(mav))
        if k % 20 == 0:
            w.flush()
    w.close()
    parts = [tmp_path / "f.tlog"] + sorted(tmp_path.glob("f-*.tlog"))
    assert len(parts) > 3
    values = [m.value for p in parts for m in _read(p)]
    assert values == [float(k) for k in range(300)]


def test_unwritable_directory_is_counted_not_raised(tmp_path):
    w = TlogWriter(tmp_path / "missing" / "x.tlog")
    w.write(b"\xfd" + bytes(20))
    w.flush()
    w.drain()
    assert w.errors == 1 and w.f is None


def test_retention_deletes_the_oldest_logs_first(tmp_path):
    old = tmp_path / "flight-20260101-000000.tlog"
    old.write_bytes(b"\x00" * 5000)
    os.utime(old, (1e9, 1e9))  # long ago
    mav = mavlink2.MAVLink(None, 1, 191)
    w = TlogWriter(tmp_path / "f.tlog", max_bytes=2000, keep_bytes=4000)
    assert not old.exists() and w.pruned == [old.name]  # 5000 B of old log do not fit in 4000
    for k in range(600):
        w.write(mav.named_value_float_encode(k, b"x", float(k)).pack(mav))
        if k % 20 == 0:
            w.flush()
    w.close()
    logs = sorted(tmp_path.glob("*.tlog"))
    total = sum(p.stat().st_size for p in logs)
    assert len(w.pruned) > 3  # rotation pruned as it went
    assert total <= 4000 + 2000 + 700  # the limit, plus the part being written and one flush
    # What is left is the newest data, contiguous up to the last value written.
    values = sorted(m.value for p in logs for m in _read(p))
    assert values[-1] == 599.0 and values == [float(k) for k in range(int(values[0]), 600)]


def test_sync_does_not_wait_for_the_disk_and_close_does(tmp_path):
    import threading

    mav = mavlink2.MAVLink(None, 1, 191)
    w = TlogWriter(tmp_path / "s.tlog")
    gate = threading.Event()
    w._io.submit(gate.wait, 10.0)  # a disk that does not answer
    for k in range(20):
        w.write(mav.named_value_float_encode(k, b"x", float(k)).pack(mav))
        w.sync()  # handed to the worker: returns although the disk is stuck
    assert len(_read(tmp_path / "s.tlog")) == 0 and w.synced == 0
    gate.set()
    w.drain()
    assert len(_read(tmp_path / "s.tlog")) == 20  # written, in order, once the disk answers
    w.close()
    assert w.synced >= 20 and w.errors == 0


def test_fsync_failure_is_counted_not_raised(tmp_path):
    w = TlogWriter(tmp_path / "e.tlog")
    w.f.close()
    w.f = open(os.devnull, "ab", buffering=0)  # fsync of /dev/null fails (EINVAL)
    w.write(b"\xfd" + bytes(20))
    w.close()
    assert w.errors >= 1 and "fsync" in w.last_error
