"""Fixtures: the harness as a real process (``align-hil serve``)."""

import json
import os
import signal
import subprocess
import sys

import pytest

os.environ.setdefault("MAVLINK20", "1")


class Served:
    def __init__(self, proc, info):
        self.proc = proc
        self.info = info

    def __getitem__(self, k):
        return self.info[k]

    def stop(self) -> dict:
        """SIGTERM, wait, and return the harness's figures."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            self.proc.wait(timeout=30)
        with open(os.path.join(self.info["out_dir"], "harness.json")) as f:
            return json.load(f)


@pytest.fixture
def serve(tmp_path):
    started = []

    def _start(scenario="paper-group2", *extra):
        out = tmp_path / f"serve{len(started)}"
        cmd = [sys.executable, "-m", "hil.cli", "serve", "--scenario", scenario, "--out", str(out), *extra]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = proc.stdout.readline()
        if not line:
            raise RuntimeError(f"align-hil serve failed: {proc.stderr.read()}")
        s = Served(proc, json.loads(line))
        started.append(s)
        return s

    yield _start
    for s in started:
        if s.proc.poll() is None:
            s.proc.kill()
            s.proc.wait(timeout=10)


def start_daemon(config: str, log_dir) -> subprocess.Popen:
    """``align-agent run`` as a process on a harness's ``daemon_config``."""
    return subprocess.Popen(
        [sys.executable, "-m", "align_agent.cli", "run", "--config", str(config), "--log-dir", str(log_dir)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
