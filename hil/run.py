"""``align-hil run``: one SITL run with the daemon (a separate process, :mod:`hil.supervisor`;
on the core stack its objects in this process, :mod:`hil.stack`) and a scripted ground
station flying the scenario's mission; the outcome JSON (:mod:`hil.outcome`).

Mission steps (``mission`` in the scenario, :mod:`hil.mission`), executed in order on the
simulation clock, times relative to the moment the daemon starts streaming:

- ``{at: T, do: arm | offboard | enable | disable | push | release | abort}``
  (``push`` takes ``force``, ``ramp``, ``hold``; 0 = the daemon's defaults);
- ``{do: wait_state, state: NAME, timeout: S}``: until the daemon reports it;
- ``{do: hold, duration: S}``.

The scripted ground station injects its COMMAND_LONGs into the fake flight
controller's ground-station link, exactly as a ground station's frames
arrive, so the flight controller handles or forwards them as it would.

With faults (:mod:`hil.faults`) the run is paced in real time: the daemon's
staleness checks run on its wall clock and the flight controller's failsafe
on the simulation clock, and only in real time do the two agree.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path

from align_agent.report import read_pushes

from .faults import Fault, Injector
from .mission import CMD, Mission
from .outcome import STATE_NAMES, build_outcome, fault_outcome, read_tlog
from .scenario import load_scenario, with_firmware, with_plant, with_stack
from .sim import Harness
from .stack import InProcessDaemon
from .supervisor import DaemonProcess


def _signing_key(out_dir: Path) -> tuple[bytes, Path]:
    key = os.urandom(32)
    path = out_dir / "signing.key"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(key.hex().encode())
    return key, path


def run(
    scenario: str,
    seed: int | None,
    out_dir: Path,
    realtime: bool = False,
    progress=None,
    faults: list[Fault] | None = None,
    fc: str | None = None,
    transport: str = "udp",
    plant: str | None = None,
    stack: str | None = None,
    wall_limit_s: float = 600.0,
    keep_logs: bool = True,
) -> dict:
    """One run; returns the outcome (also written to ``out_dir/outcome.json``).

    ``faults`` (see :mod:`hil.faults`) force real-time pacing.  ``fc``: the fake firmware
    (``px4-1.13`` | ``px4-1.15``; None: the scenario's); ``transport``: the companion link
    (``udp`` | ``pty``); ``plant``: the physics engine (``python`` | ``mujoco``; None: the
    scenario's ``plant.engine``); ``stack``: the companion (``full`` | ``core``, :mod:`hil.stack`;
    None: the scenario's ``companion.stack``); ``wall_limit_s``: the run stops after this long;
    ``keep_logs`` false: no tlog and no ``truth.npz`` (a campaign deletes a run's files; its
    figures come from the truth in memory). Raises ValueError for faults on the core stack
    (they need the daemon's process).
    """
    faults = list(faults or [])
    scn = with_stack(with_plant(with_firmware(load_scenario(scenario, seed), fc), plant), stack)
    core = scn.companion.stack == "core"
    if core and faults:
        raise ValueError("faults need --stack full: they act on the daemon's process, its links and real time")
    if core:
        transport = "memory"
    if any(f.name == "no-surface" for f in faults):
        scn = dataclasses.replace(scn, surface=dataclasses.replace(scn.surface, present=False))
    realtime = realtime or bool(faults)
    out_dir.mkdir(parents=True, exist_ok=True)
    h = Harness(scn, transport=transport, realtime=realtime, out_dir=out_dir)
    log_dir = out_dir / "daemon"
    cfg_path = h.write_daemon_config(out_dir / "daemon.yaml", log_dir=str(log_dir), tlog=keep_logs)
    key = _signed_config(cfg_path, out_dir) if any(f.name == "forged-command" for f in faults) else None
    (out_dir / "daemon.stderr").write_text("")
    dproc = _companion(core, h, cfg_path, log_dir, out_dir / "daemon.stderr")
    mission = Mission(scn.mission, h, key)
    injector = Injector(faults, dproc, scn.seed, key, mission.gcs) if faults else None
    try:
        _fly(h, dproc, mission, injector, progress, wall_limit_s)
    finally:
        dproc.stop()
        if keep_logs:
            h.save_truth(out_dir / "truth.npz")
    if progress:
        progress("\n")
    fig = h.figures()
    h.close()
    outcome = build_outcome(h, fig, log_dir, mission, transport)
    if faults:
        outcome.update(fault_outcome(h, injector, dproc, read_pushes(log_dir / "pushes.jsonl"), log_dir, out_dir))
        outcome = {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in outcome.items()}
    (out_dir / "outcome.json").write_text(json.dumps(outcome, indent=1))
    return outcome


def _signed_config(cfg_path: Path, out_dir: Path) -> bytes:
    """The daemon config with a fresh signing key (the forged-command fault); returns the key."""
    import yaml

    key, key_path = _signing_key(out_dir)
    raw = yaml.safe_load(cfg_path.read_text())
    raw.setdefault("mavlink", {})["signing_key_file"] = str(key_path)
    cfg_path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return key


def _companion(core: bool, h: Harness, cfg_path: Path, log_dir: Path, stderr_path: Path):
    """The daemon the run flies against: its objects in this process, or a process started."""
    if core:
        return InProcessDaemon(h, cfg_path, log_dir, stderr_path)
    proc = DaemonProcess(
        [sys.executable, "-m", "align_agent.cli", "run", "--config", str(cfg_path), "--log-dir", str(log_dir)],
        stderr_path,
    )
    proc.start()
    return proc


def _fly(h: Harness, dproc, mission: Mission, injector, progress, wall_limit_s: float) -> None:
    """Until the mission is done, the daemon gone (3 s more with faults, to see what the flight
    controller does), the scenario's duration or ``wall_limit_s`` of wall time."""
    scn = h.scn
    grace = 3.0 if injector is not None else 0.0
    wall0 = time.monotonic()
    last_print = [0.0]

    def on_tick(hh):
        dproc.poll()
        if injector is not None:
            injector.tick(hh)
        mission.tick(hh)
        if progress and time.monotonic() - last_print[0] > 0.5:
            last_print[0] = time.monotonic()
            name = STATE_NAMES.get(hh.daemon.state, "?")
            progress(f"\r{scn.name} seed {scn.seed}: t = {hh.t:6.2f} s, daemon {name:12s}")

    def stop():
        return mission.done or dproc.gone_for() > grace or time.monotonic() - wall0 > wall_limit_s

    h.run(duration=scn.duration, stop=stop, on_tick=on_tick)


def progress_to_terminal():
    if sys.stderr.isatty():
        return lambda s: (sys.stderr.write(s), sys.stderr.flush())
    return None


__all__ = ["CMD", "Mission", "progress_to_terminal", "read_tlog", "run"]
