"""Fixtures: the harness as a real process (``align-hil serve``), and the grid: every
shipped scenario flown once a session on each installed plant, shared by the modules
that judge it."""

import importlib.util
import json
import os
import signal
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor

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


HAVE_MUJOCO = importlib.util.find_spec("mujoco") is not None
GRID_SEED = 1
# The companion stack each plant's grid cells fly (hil.stack): the daemon as a process on the
# harness's own plant, every scenario; its objects in-process on MuJoCo, where the question is
# the physics (tests/hil/test_stack.py and docs/campaign.md hold the two stacks to each other).
GRID_STACK = {"python": "full", "mujoco": "core"}


def _no_spin() -> None:
    # Two lockstep runs share two cores: a harness spinning for its setpoint would take
    # the other run's daemon's time (the campaign's workers run the same way).
    os.environ["ALIGN_HIL_SPIN_S"] = "0"


def two_at_a_time() -> ProcessPoolExecutor:
    """A pool that flies two lockstep runs at once, in processes of their own."""
    return ProcessPoolExecutor(max_workers=2, initializer=_no_spin)


def _fly(cell_root):
    from hil.run import run

    (name, plant), root = cell_root
    return run(name, GRID_SEED, root / f"{plant}-{name}", plant=plant, stack=GRID_STACK[plant])


class Grid:
    """Every built-in scenario, seed :data:`GRID_SEED`, on each installed plant (on the stack
    :data:`GRID_STACK` names): flown two at a time, up front, the first time a test asks for
    one, then shared by the session."""

    def __init__(self, root):
        from hil.scenario import ENGINES, builtin_names

        self.root = root
        self.plants = [p for p in ENGINES if p != "mujoco" or HAVE_MUJOCO]
        self.cells = [(name, plant) for plant in self.plants for name in builtin_names()]
        self._cache: dict = {}

    def outcome(self, name: str, plant: str = "python") -> dict:
        if not self._cache:
            with two_at_a_time() as ex:
                self._cache.update(zip(self.cells, ex.map(_fly, [(c, self.root) for c in self.cells])))
        return self._cache[(name, plant)]

    def dir(self, name: str, plant: str = "python"):
        """The run's output directory (``daemon/``, ``truth.npz``, ``outcome.json``)."""
        return self.root / f"{plant}-{name}"


@pytest.fixture(scope="session")
def grid(tmp_path_factory):
    return Grid(tmp_path_factory.mktemp("grid"))
