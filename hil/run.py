"""``align-hil run``: one SITL run with the daemon as a separate process and a
scripted ground station flying the scenario's mission; the outcome JSON.

Mission steps (``mission`` in the scenario), executed in order on the
simulation clock, times relative to the moment the daemon starts streaming:

- ``{at: T, do: arm | offboard | enable | disable | push | release | abort}``
  (``push`` takes ``force``, ``ramp``, ``hold``; 0 = the daemon's defaults);
- ``{do: wait_state, state: NAME, timeout: S}``: until the daemon reports it;
- ``{do: hold, duration: S}``.

The scripted ground station injects its COMMAND_LONGs into the fake flight
controller's ground-station link, exactly as a ground station's frames
arrive, so the flight controller handles or forwards them as it would.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

from .links import mavlink2
from .scenario import load_scenario
from .sim import DAEMON_STATES, Harness
from .truth import IDX, dcc_final, delta_over

STATE_NAMES = {v: k for k, v in DAEMON_STATES.items()}
CMD = {
    "arm": (1, 400),
    "offboard": (1, 176),
    "enable": (191, 31010),
    "disable": (191, 31010),
    "push": (191, 31011),
    "release": (191, 31012),
    "abort": (191, 31013),
}


class Mission:
    def __init__(self, steps: list[dict], harness: Harness):
        self.steps = list(steps)
        self.h = harness
        self.i = 0
        self.t_step = None
        self.log: list[str] = []
        self.failures: list[str] = []
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.parser = mavlink2.MAVLink(None)
        self.t_done: float | None = None

    @property
    def done(self) -> bool:
        return self.t_done is not None and self.h.t - self.t_done > 1.0

    def tick(self, h: Harness) -> None:
        if h.t_ready is None or self.t_done is not None:
            return
        rel = h.t - h.t_ready
        while self.i < len(self.steps):
            step = self.steps[self.i]
            if self.t_step is None:
                self.t_step = rel
            kind = step["do"]
            if "at" in step and rel < float(step["at"]):
                return
            if kind == "wait_state":
                want = DAEMON_STATES[step["state"]]
                if h.daemon_state == want:
                    self._next(f"{rel:8.3f} reached {step['state']}")
                    continue
                if rel - self.t_step > float(step.get("timeout", 30.0)):
                    self.failures.append(f"{step['state']} not reached within {step.get('timeout', 30.0)} s")
                    self._next(f"{rel:8.3f} timeout waiting for {step['state']}")
                    continue
                return
            if kind == "hold":
                if rel - self.t_step < float(step["duration"]):
                    return
                self._next(f"{rel:8.3f} held {step['duration']} s")
                continue
            self._command(kind, step)
            self._next(f"{rel:8.3f} {kind}")
        self.t_done = h.t

    def _next(self, text: str) -> None:
        self.log.append(text)
        self.i += 1
        self.t_step = None

    def _command(self, kind: str, step: dict) -> None:
        comp, cmd = CMD[kind]
        p = [0.0] * 7
        if kind == "arm":
            p[0] = 1.0
        elif kind == "offboard":
            p[0], p[1] = 1.0, 6.0  # MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4 OFFBOARD
        elif kind == "enable":
            p[0] = 1.0
        elif kind == "push":
            p[0], p[1], p[2] = float(step.get("force", 0.0)), float(step.get("ramp", 0.0)), float(step.get("hold", 0.0))
        msg = self.mav.command_long_encode(self.h.cfg.mavlink.system_id, comp, cmd, 0, *p)
        for m in self.parser.parse_buffer(msg.pack(self.mav)) or []:
            self.h.fc.handle("gcs", m, self.h.t)


def _pushes(path: Path) -> list[dict]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


def _window_figures(h: Harness) -> dict:
    """Ground truth over the daemon's interaction windows: delta over CONTACT and
    ALIGNED, d_CC over the last second of ALIGNED."""
    d = h.truth.data
    if not len(d):
        return {"delta": None, "dcc_final_m": None}
    st = d[:, IDX["dstate"]]
    aligned = st == DAEMON_STATES["ALIGNED"]
    inter = aligned | (st == DAEMON_STATES["CONTACT"])
    return {"delta": delta_over(d, inter), "dcc_final_m": dcc_final(d, aligned)}


def run(scenario: str, seed: int | None, out_dir: Path, realtime: bool = False, progress=None) -> dict:
    """One run; returns the outcome (also written to ``out_dir/outcome.json``)."""
    scn = load_scenario(scenario, seed)
    out_dir.mkdir(parents=True, exist_ok=True)
    h = Harness(scn, realtime=realtime, out_dir=out_dir)
    log_dir = out_dir / "daemon"
    cfg_path = h.write_daemon_config(out_dir / "daemon.yaml", log_dir=str(log_dir))
    err = open(out_dir / "daemon.stderr", "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "align_agent.cli", "run", "--config", str(cfg_path), "--log-dir", str(log_dir)],
        stdout=err,
        stderr=subprocess.STDOUT,
    )
    mission = Mission(scn.raw["mission"], h)
    wall0 = time.monotonic()
    last_print = [0.0]

    def on_tick(hh):
        mission.tick(hh)
        if progress and time.monotonic() - last_print[0] > 0.5:
            last_print[0] = time.monotonic()
            name = STATE_NAMES.get(hh.daemon_state, "?")
            progress(f"\r{scn.name} seed {scn.raw['seed']}: t = {hh.t:6.2f} s, daemon {name:12s}")

    def stop():
        return mission.done or proc.poll() is not None or time.monotonic() - wall0 > 600

    try:
        h.run(duration=float(scn.raw["duration"]), stop=stop, on_tick=on_tick)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        err.close()
        h.save_truth(out_dir / "truth.npz")
    if progress:
        progress("\n")
    fig = h.figures()
    h.close()
    pushes = _pushes(log_dir / "pushes.jsonl")
    daemon = json.loads((log_dir / "daemon.json").read_text()) if (log_dir / "daemon.json").exists() else {}
    push = pushes[-1] if pushes else {}
    end = push.get("end_reason")
    normal_end = end in (None, "release", "hold-complete")
    states = [s for _, s in ((t, x) for t, x in h.daemon_texts) if " -> " in s]
    win = _window_figures(h)
    outcome = {
        "scenario": scn.name,
        "seed": int(scn.raw["seed"]),
        "aligned": push.get("time_to_aligned_s") is not None,
        "time_to_aligned_s": push.get("time_to_aligned_s"),
        "slip_detected": any(p.get("end_reason") == "slip" for p in pushes),
        "aborted": not normal_end,
        "abort_reason": None if normal_end else end,
        "final_state": STATE_NAMES.get(h.daemon_state, str(h.daemon_state)),
        "crashed": fig["crashed"],
        "crash_reason": fig["crash_reason"] or None,
        "delta": win["delta"],
        "delta_daemon": push.get("delta"),
        "dcc_final_m": win["dcc_final_m"],
        "mu_max": fig["mu_max"],
        "slipped": fig["slipped"],
        "slip_max_m": fig["slip_max_m"],
        "impact_speed_m_s": fig["impact_speed_m_s"],
        "impact_speed_daemon_m_s": push.get("impact_speed_m_s"),
        "max_tilt_deg": fig["max_tilt_deg"],
        "surface_tilt_deg": fig["surface_tilt_deg"],
        "sim_time_s": fig["sim_time_s"],
        "wall_time_s": fig["wall_time_s"],
        "realtime_factor": fig["realtime_factor"],
        "control_cycles": daemon.get("cycles"),
        "missed_cycles": (daemon.get("missed") or 0) + fig["lockstep_misses"],
        "target_force_n": push.get("target_force_n"),
        "mission_failures": mission.failures,
        "state_changes": states,
        "mission_log": mission.log,
        "fc_events": fig["fc_events"],
    }
    for k, v in list(outcome.items()):
        if isinstance(v, float) and not math.isfinite(v):
            outcome[k] = None
    (out_dir / "outcome.json").write_text(json.dumps(outcome, indent=1))
    return outcome


def progress_to_terminal():
    if sys.stderr.isatty():
        return lambda s: (sys.stderr.write(s), sys.stderr.flush())
    return None


__all__ = ["Mission", "progress_to_terminal", "run"]
