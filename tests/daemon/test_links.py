"""The daemon's MAVLink edge against a scripted flight controller: the setpoint
echoes the state's ``time_usec``, bad state samples are dropped, and the
``gcs`` command's exit codes."""

import math
import os
import socket
import subprocess
import sys
import time

import pytest
import yaml

from align_agent.config import builtin_path
from hil.feet_mcu import FootMcu

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

NAN21 = [math.nan] + [0.0] * 20


class ScriptedFc:
    """A UDP 'flight controller' that sends what the test says and collects the replies."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        self.rx = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        self.rx.robust_parsing = True
        self.peer = None
        self.got = []

    def pump(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                data, self.peer = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            self.got += [m for m in self.rx.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]

    def wait_peer(self, timeout=15.0):
        """Pump until the daemon has spoken (its start-up takes longer on a loaded machine), then 1 s more."""
        end = time.monotonic() + timeout
        while self.peer is None and time.monotonic() < end:
            self.pump(0.1)
        self.pump(1.0)

    def send(self, msg):
        self.sock.sendto(msg.pack(self.mav), self.peer)

    def odometry(self, t_us, x=0.0, z=-2.0, q=(1.0, 0.0, 0.0, 0.0)):
        return self.mav.odometry_encode(t_us, 1, 12, x, 0.0, z, list(q), 0, 0, 0, 0, 0, 0, NAN21, NAN21, 0, 0, 0)


@pytest.fixture
def setup(tmp_path):
    fc, feet = ScriptedFc(), FootMcu()
    raw = yaml.safe_load(builtin_path("paper-hex").read_text())
    raw["links"].update(fc=f"udpout:127.0.0.1:{fc.port}", feet_port=feet.port)
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    proc = subprocess.Popen(
        [sys.executable, "-m", "align_agent.cli", "run", "--config", str(cfg), "--log-dir", str(tmp_path)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    yield fc, feet, proc
    proc.terminate()
    proc.wait(timeout=10)
    feet.close()


def _feet(feet, n=150):
    for k in range(n):
        feet.send(k * 2000, [100, 200, 300])


def test_setpoint_echoes_time_usec_and_skips_bad_samples(setup):
    fc, feet, proc = setup
    fc.wait_peer()
    assert fc.peer is not None, "the daemon never spoke"
    assert any(m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 191 for m in fc.got)
    assert any(m.get_type() == "COMMAND_LONG" and m.command == 511 and m.param1 == 331 for m in fc.got)
    _feet(feet)
    hb = fc.mav.heartbeat_encode(13, 12, 1, 3 << 16, 3)
    fc.send(hb)
    sent = [1_000_000 + 2000 * k for k in range(50)]
    for t in sent:
        fc.send(fc.odometry(t))
        fc.pump(0.004)
    fc.send(fc.odometry(9_999_000, x=math.nan))  # a corrupt estimate: no setpoint for it
    fc.pump(0.3)
    echoes = [m.time_usec for m in fc.got if m.get_type() == "SET_ACTUATOR_CONTROL_TARGET"]
    assert echoes, "no setpoints"
    assert set(echoes) <= set(sent)
    assert len(set(echoes)) >= 40  # one per state sample, a few may be coalesced
    last = next(m for m in reversed(fc.got) if m.get_type() == "SET_ACTUATOR_CONTROL_TARGET")
    assert all(0.0 <= c <= 1.0 for c in last.controls[:6])
    assert last.target_component == 1


def test_gcs_command_exit_codes(serve):
    h = serve("paper-group2", "--realtime")
    base = [sys.executable, "-m", "align_agent.cli", "gcs", "--connect", h["gcs_url"], "--timeout", "3"]
    r = subprocess.run(base + ["arm"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and "ACCEPTED" in r.stdout
    r = subprocess.run(base + ["offboard"], capture_output=True, text=True, timeout=30)  # no companion streaming
    assert r.returncode == 1 and "DENIED" in r.stdout
    r = subprocess.run(base + ["--timeout", "1.5", "enable"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 3 and "no answer" in r.stdout  # no daemon on this vehicle
    h.stop()
