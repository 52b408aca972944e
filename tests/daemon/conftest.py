"""Fixtures: the harness (``align-hil serve``) and the daemon (``align-agent run``) as real processes."""

import os
import subprocess
import sys
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from align_agent.client import StatustextJoiner, send_command  # noqa: E402
from align_agent.daemon.state_machine import S  # noqa: E402

M = mavutil.mavlink


class Daemon:
    def __init__(self, proc, log_dir):
        self.proc = proc
        self.log_dir = log_dir

    def stop(self, timeout=15):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def log(self) -> str:
        return open(os.path.join(self.log_dir, "daemon.stderr")).read()


@pytest.fixture
def daemon(tmp_path):
    started = []

    def _start(config_path):
        log_dir = tmp_path / f"daemon{len(started)}"
        log_dir.mkdir()
        err = open(log_dir / "daemon.stderr", "w")
        proc = subprocess.Popen(
            [sys.executable, "-m", "align_agent.cli", "run", "--config", config_path, "--log-dir", str(log_dir)],
            stdout=err,
            stderr=subprocess.STDOUT,
        )
        d = Daemon(proc, str(log_dir))
        started.append(d)
        return d

    yield _start
    for d in started:
        d.stop()


class Gcs:
    """A pymavlink ground station on the harness's ground-station link."""

    def __init__(self, url):
        self.conn = mavutil.mavlink_connection(url, source_system=255, source_component=190, dialect="common")
        self.conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        self.texts: list[str] = []
        self.states: list[int] = []
        self.seen: list[str] = []  # state names in the order the daemon reported them
        self._pos = 0  # wait_state consumes self.seen from here
        self._joiner = StatustextJoiner()  # a reason's chunks may straddle its ACK

    def _take(self, m, component: int = 191) -> None:
        if m.get_type() == "STATUSTEXT" and m.get_srcComponent() in (191, component):
            text = self._joiner.add(m)
            if text is not None:
                self._text(text)

    def command(self, component, cmd, *params, timeout=5.0):
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        n0 = len(self.texts)
        ack, _ = send_command(self.conn, 1, component, cmd, p, timeout, on_message=lambda m: self._take(m, component))
        assert ack is not None, f"no ACK for {cmd}"
        return ack.result, " ".join(self.texts[n0:])

    def arm_offboard(self):
        assert self.command(1, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == 0
        assert self.command(1, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6)[0] == 0

    def wait_text(self, needle: str, timeout: float = 3.0) -> bool:
        """Whether the daemon's STATUSTEXT containing ``needle`` arrives (or has) within
        ``timeout`` s: on a serial companion link the reason can trail its ACK."""
        t0 = time.monotonic()
        while True:
            if any(needle in t for t in self.texts):
                return True
            if time.monotonic() - t0 >= timeout:
                return False
            m = self.conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.2)
            if m is not None:
                self._take(m)

    def _text(self, text: str) -> None:
        self.texts.append(text)
        if " -> " in text:
            self.seen.append(text.split(" -> ", 1)[1].split(":", 1)[0].strip())

    def _consume(self, name: str) -> bool:
        """True if ``name`` was reported since the last state waited for (texts seen while
        waiting for an ACK count too)."""
        if name in self.seen[self._pos :]:
            self._pos += self.seen[self._pos :].index(name) + 1
            return True
        return False

    def wait_state(self, state: S, timeout=30.0) -> float:
        """Wait for the daemon's HEARTBEAT (or a STATUSTEXT) to show ``state``; returns the wall time taken."""
        t0 = time.monotonic()
        if self._consume(state.name):
            return 0.0
        while time.monotonic() - t0 < timeout:
            m = self.conn.recv_match(type=["HEARTBEAT", "STATUSTEXT"], blocking=True, timeout=0.2)
            if m is None or m.get_srcComponent() != 191:
                continue
            if m.get_type() == "HEARTBEAT":
                self.states.append(m.custom_mode)
                if m.custom_mode == int(state):
                    self._pos = len(self.seen)
                    return time.monotonic() - t0
            else:
                self._take(m)
                if self._consume(state.name):
                    return time.monotonic() - t0
        raise AssertionError(f"daemon never reached {state.name}; texts: {self.texts[-8:]}")


@pytest.fixture(scope="session")
def cfg():
    """The paper's platform (built-in ``paper-hex``)."""
    from align_agent.load import load_config

    return load_config("paper-hex")
