"""The systemd unit (checked with systemd-analyze, which exits 0 even on misspelled
keys, so any output fails) and the daemon's sd_notify READY/WATCHDOG protocol."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

UNIT = Path(__file__).resolve().parent.parent / "systemd" / "align-agent.service"


NO_ANALYZE = "systemd-analyze not installed (Debian/Ubuntu: apt-get install systemd); .ci/run installs it"


def _verify(unit_text: str, tmp_path) -> str:
    if shutil.which("systemd-analyze") is None:
        pytest.skip(NO_ANALYZE)
    exe = shutil.which("align-agent") or str(Path(sys.executable).parent / "align-agent")
    p = tmp_path / "align-agent.service"
    p.write_text(unit_text.replace("/opt/align-agent/venv/bin/align-agent", exe))
    r = subprocess.run(["systemd-analyze", "verify", str(p)], capture_output=True, text=True, timeout=60)
    return (r.stdout + r.stderr).strip()


def test_unit_verifies_without_any_output(tmp_path):
    assert _verify(UNIT.read_text(), tmp_path) == ""


def test_the_check_catches_a_misspelled_key(tmp_path):
    assert _verify(UNIT.read_text().replace("WatchdogSec=", "WatchdogSecs="), tmp_path) != ""


def test_unit_has_what_the_vehicle_needs():
    text = UNIT.read_text()
    for line in (
        "Type=notify",
        "Restart=on-failure",
        "SupplementaryGroups=dialout",
        "NoNewPrivileges=yes",
        "ProtectSystem=strict",
        "DevicePolicy=closed",
        "LogsDirectory=align-agent",
        "LimitRTPRIO=",
    ):
        assert line in text
    assert "WatchdogSec=" in text


@pytest.mark.sitl
def test_ready_and_watchdog_pings_stop_when_the_loop_stalls(serve, tmp_path):
    sock_path = tmp_path / "notify.sock"
    s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    s.bind(str(sock_path))
    s.settimeout(0.05)
    h = serve("paper-group2", "--realtime")
    env = dict(os.environ, NOTIFY_SOCKET=str(sock_path), WATCHDOG_USEC="200000")
    d = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "align_agent.cli",
            "run",
            "--config",
            h["daemon_config"],
            "--log-dir",
            str(tmp_path / "logs"),
        ],
        env=env,
        stderr=subprocess.DEVNULL,
    )
    got = []

    def collect(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                got.append((time.monotonic(), s.recv(1024).decode()))
            except TimeoutError:
                pass

    try:
        collect(4.0)
        assert any(m.startswith("READY=1") for _, m in got)
        pings = [t for t, m in got if m == "WATCHDOG=1"]
        assert len(pings) >= 10 and max(b - a for a, b in zip(pings, pings[1:])) < 0.3
        d.send_signal(signal.SIGSTOP)  # the loop stalls
        t_stop = time.monotonic()
        got.clear()
        collect(1.0)
        assert not [m for t, m in got if m == "WATCHDOG=1" and t > t_stop + 0.05]
        d.send_signal(signal.SIGCONT)
        got.clear()
        collect(1.0)
        assert [m for _, m in got if m == "WATCHDOG=1"]
    finally:
        d.send_signal(signal.SIGCONT)
        d.terminate()
        d.wait(timeout=20)
        h.stop()
    collect(0.2)
