"""The fake flight controller and foot MCU against real clients on loopback.

The harness runs as its own process (``align-hil serve``); the clients are a
plain pymavlink ground station, pyserial on the feet pty, and MAVSDK.
"""

import os
import struct
import threading
import time

import numpy as np
import pytest
import serial

from hil.hover_client import HoverClient
from hil.scenario import load_scenario

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

M = mavutil.mavlink


class Streamer:
    """A hover client in a background thread (a companion streaming setpoints)."""

    def __init__(self, url, cfg, **kw):
        self.client = HoverClient(url, cfg, **kw)
        self.running = True
        self.t = threading.Thread(target=self._loop, daemon=True)
        self.t.start()

    def _loop(self):
        while self.running:
            self.client.poll(0.01)

    def stop(self):
        self.running = False
        self.t.join(timeout=5)
        self.client.close()


def gcs_connect(url):
    g = mavutil.mavlink_connection(url, source_system=255, source_component=190)
    g.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    hb = g.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
    assert hb is not None and hb.autopilot == M.MAV_AUTOPILOT_PX4
    return g


def command(g, cmd, *params, timeout=2.0):
    p = list(params) + [0.0] * (7 - len(params))
    g.mav.command_long_send(1, 1, cmd, 0, *p)
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        ack = g.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
        if ack is not None and ack.command == cmd:
            return ack, time.monotonic() - t0
    raise AssertionError(f"no COMMAND_ACK for {cmd}")


def wait_heartbeat(g, pred, timeout=5.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        hb = g.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is not None and hb.get_srcComponent() == 1 and pred(hb):
            return hb
    raise AssertionError("heartbeat condition not reached")


@pytest.fixture(scope="module")
def cfg():
    return load_scenario("paper-group2").config


def test_gcs_arms_offboard_odometry_rate_and_params(serve, cfg):
    h = serve("paper-group2", "--realtime")
    streamer = Streamer(h["daemon_url"], cfg)
    try:
        g = gcs_connect(h["gcs_url"])
        ack, dt = command(g, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack.result == M.MAV_RESULT_ACCEPTED and dt < 0.5
        ack, _ = command(g, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        hb = wait_heartbeat(g, lambda hb: hb.custom_mode == 6 << 16)
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        # ODOMETRY at 250 Hz on the ground-station link, in real time.
        ack, _ = command(g, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ODOMETRY, 4000)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        g.recv_match(type="ODOMETRY", blocking=True, timeout=1)
        n, t0, last = 0, time.monotonic(), None
        while time.monotonic() - t0 < 2.0:
            m = g.recv_match(type="ODOMETRY", blocking=True, timeout=0.5)
            if m is not None:
                n, last = n + 1, m
        assert n / 2.0 >= 245  # 250 Hz requested; allow one late packet
        assert last.child_frame_id == M.MAV_FRAME_BODY_FRD and last.frame_id == M.MAV_FRAME_LOCAL_NED
        assert abs(last.z - (-2.0)) < 0.5  # hovering near the start
        # Parameters: list, read, set.
        g.mav.param_request_list_send(1, 1)
        names, t0 = {}, time.monotonic()
        while time.monotonic() - t0 < 2.0 and len(names) < 10:
            p = g.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
            if p is not None:
                names[p.param_id] = p
        assert "COM_OF_LOSS_T" in names and names["COM_OF_LOSS_T"].param_value == pytest.approx(0.1)
        baud = names["SER_TEL2_BAUD"]
        assert baud.param_type == M.MAV_PARAM_TYPE_INT32
        assert struct.unpack("<i", struct.pack("<f", baud.param_value))[0] == 921600  # byte-wise, as PX4
        g.mav.param_set_send(1, 1, b"COM_OF_LOSS_T", 1.5, M.MAV_PARAM_TYPE_REAL32)
        p = g.recv_match(type="PARAM_VALUE", blocking=True, timeout=2)
        assert p.param_id == "COM_OF_LOSS_T" and p.param_value == pytest.approx(1.5)
        g.mav.param_request_read_send(1, 1, b"COM_OF_LOSS_T", -1)
        p = g.recv_match(type="PARAM_VALUE", blocking=True, timeout=2)
        assert p.param_value == pytest.approx(1.5)
        ack, _ = command(g, 12345)  # unknown command addressed to the autopilot
        assert ack.result == M.MAV_RESULT_UNSUPPORTED
    finally:
        streamer.stop()
    figures = h.stop()
    assert not figures["crashed"]


def test_offboard_refused_without_setpoints(serve):
    h = serve("paper-group2", "--realtime")
    g = gcs_connect(h["gcs_url"])
    command(g, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    ack, _ = command(g, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6)
    assert ack.result == M.MAV_RESULT_DENIED
    h.stop()


def test_offboard_loss_failsafe(serve, cfg):
    h = serve("paper-group2", "--realtime")
    streamer = Streamer(h["daemon_url"], cfg)
    g = gcs_connect(h["gcs_url"])
    command(g, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    time.sleep(0.3)
    command(g, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6)
    wait_heartbeat(g, lambda hb: hb.custom_mode == 6 << 16)
    streamer.stop()  # the companion goes silent
    t_stop = time.monotonic()
    text = g.recv_match(type="STATUSTEXT", blocking=True, timeout=3)
    assert text is not None and "offboard" in text.text.lower()
    assert 0.05 <= time.monotonic() - t_stop <= 1.2  # COM_OF_LOSS_T = 0.1 s (PX4 1.13 file)
    hb = wait_heartbeat(g, lambda hb: (hb.custom_mode >> 16) & 0xFF == 4)
    assert (hb.custom_mode >> 24) & 0xFF == 3  # AUTO LOITER: the harness's own hold
    time.sleep(1.0)
    figures = h.stop()
    assert not figures["crashed"]
    assert any("failsafe" in e for e in figures["fc_events"])


def _crc16(data: bytes) -> int:
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def test_feet_frames_on_the_pty(serve):
    h = serve("paper-group2", "--realtime")
    port = serial.Serial(h["feet_pty"], 460800, timeout=0.1)
    port.reset_input_buffer()
    time.sleep(0.05)
    port.reset_input_buffer()
    t0 = time.monotonic()
    buf = b""
    while time.monotonic() - t0 < 2.0:
        buf += port.read(4096)
    port.close()
    h.stop()
    frames, i = [], buf.find(b"\xa5\x5a")
    while 0 <= i <= len(buf) - 24:
        f = buf[i : i + 24]
        if f[:2] == b"\xa5\x5a":
            frames.append(f)
            i += 24
        else:
            i = buf.find(b"\xa5\x5a", i + 1)
    assert len(frames) >= 900  # 500 Hz for 2 s, less start-up slack
    for f in frames:
        assert f[2] == 1
        assert struct.unpack("<H", f[22:24])[0] == _crc16(f[2:22])
    seqs = [struct.unpack("<H", f[3:5])[0] for f in frames]
    assert all((b - a) & 0xFFFF == 1 for a, b in zip(seqs, seqs[1:]))
    t_us = [struct.unpack("<I", f[5:9])[0] for f in frames]
    assert np.median(np.diff(t_us)) == 2000  # 500 Hz in MCU microseconds
    raw = np.array([struct.unpack("<3i", f[9:21]) for f in frames])
    assert np.ptp(raw, axis=0).max() < 50  # no load: offset and noise only (0.03 N / 0.01 N per count)


def test_companion_over_a_pty(serve):
    h = serve("paper-group2", "--realtime", "--transport", "pty")
    assert h["daemon_url"].startswith("/dev/") and h["daemon_url"].endswith(",921600")
    c = mavutil.mavlink_connection(h["daemon_url"], source_system=1, source_component=191)
    c.mav.heartbeat_send(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    m = c.recv_match(type="ODOMETRY", blocking=True, timeout=3)
    assert m is not None
    c.mav.set_actuator_control_target_send(m.time_usec, 0, 1, 1, [0.5] * 8)
    time.sleep(0.3)
    c.close()
    figures = h.stop()
    assert figures["setpoints_received"] >= 1


def test_lockstep_same_seed_same_trajectory(serve, cfg):
    scn = load_scenario("paper-fref20")
    runs = []
    for _ in range(2):
        h = serve("paper-fref20", "--autostart", "--seed", "7")
        c = HoverClient(h["daemon_url"], scn.config, feet_port=h["feet_pty"], hold_at=(scn.initial.position, 0.0))
        while c.last_time_usec < 4_000_000:  # 4 s of sim time
            c.poll(0.05)
        t_end = c.last_time_usec
        c.close()
        figures = h.stop()
        assert figures["lockstep_ticks"] > 1500
        data = np.load(os.path.join(h["out_dir"], "truth.npz"))["data"]
        t = data[:, 0]
        t_ready = float(next(e.split()[0] for e in figures["fc_events"] if e.endswith("companion streaming")))
        window = (t >= t_ready) & (t <= t_ready + 2.5)
        assert t_end / 1e6 > t_ready + 2.5
        runs.append(data[window, 1:])  # relative to the companion's start
    a, b = runs
    n = min(len(a), len(b))
    assert n > 1000
    np.testing.assert_array_equal(a[:n], b[:n])


def test_a_late_real_time_harness_skips_states_instead_of_bursting(monkeypatch):
    """A harness that falls behind its real-time schedule does what PX4's stream
    scheduler does: it skips the states whose slot has passed rather than sending
    them back to back (which the daemon would count as unanswered)."""
    import socket
    import time as _time

    from hil.sim import Harness

    scn = load_scenario("no-surface")
    h = Harness(scn, realtime=True)
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.connect((h.links["companion"].host, h.links["companion"].port))
    peer.send(b"\xfd\x09\x00\x00\x00\xff\xbe\x00\x00\x00" + bytes(11))  # any datagram makes it a peer
    h.service(0.05)
    step = h.plant.step
    calls = [0]

    def slow_step(*a, **k):
        calls[0] += 1
        if calls[0] % 50 == 0:
            _time.sleep(5 * h.dt_state)  # a stall of 5 periods every 50
        return step(*a, **k)

    monkeypatch.setattr(h.plant, "step", slow_step)
    h.fc.armed = True
    h.measure_latency()
    try:
        h.run(duration=h.t + 0.6)
    finally:
        h.close()
        peer.close()
    sends = list(h.probe.send_log)
    assert len(sends) > 100 and h.pacing.states_skipped_late >= 10
    gaps = [b - a for a, b in zip(sends, sends[1:])]
    assert min(gaps) > 0.3 * h.dt_state, sorted(gaps)[:5]
