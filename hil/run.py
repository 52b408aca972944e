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

With faults (:mod:`hil.faults`) the run is paced in real time: the daemon's
staleness checks run on its wall clock and the flight controller's failsafe
on the simulation clock, and only in real time do the two agree.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from align_agent.client import state_change
from align_agent.daemon.measure import parse_measurement_text
from align_agent.daemon.reasons import NORMAL_ENDS
from align_agent.report import read_pushes
from align_agent.wire import COMPONENT, FC_COMPONENT, PX4_OFFBOARD, Cmd

from .faults import Fault, Injector
from .gcs import ScriptedGcs
from .links import mavlink2 as mav
from .scenario import load_scenario, with_firmware, with_plant, with_stack
from .sim import DAEMON_STATES, Harness
from .stack import InProcessDaemon
from .truth import (
    IDX,
    claim_figures,
    dcc_final,
    delta_over,
    exits_to_free_flight,
    force_tracking,
    phase_figures,
    pivot_figures,
)

STATE_NAMES = {v: k for k, v in DAEMON_STATES.items()}
# The scripted ground station's commands: (target component, command id).
CMD = {
    "arm": (FC_COMPONENT, mav.MAV_CMD_COMPONENT_ARM_DISARM),
    "offboard": (FC_COMPONENT, mav.MAV_CMD_DO_SET_MODE),
    "enable": (COMPONENT, Cmd.ENABLE),
    "disable": (COMPONENT, Cmd.ENABLE),
    "push": (COMPONENT, Cmd.PUSH),
    "release": (COMPONENT, Cmd.RELEASE),
    "abort": (COMPONENT, Cmd.ABORT),
    "setpoint": (COMPONENT, Cmd.SETPOINT),
}


class Mission:
    def __init__(self, steps, harness: Harness, key: bytes | None = None):
        """``steps``: :class:`hil.scenario.MissionStep` s."""
        self.steps = list(steps)
        self.h = harness
        self.i = 0
        self.t_step = None
        self.log: list[str] = []
        self.failures: list[str] = []
        self.gcs = ScriptedGcs(255, 190, key)
        self.t_done: float | None = None
        self.texts_at_step = 0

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
            kind = step.do
            if step.at is not None and rel < step.at:
                return
            if kind in ("wait_state", "wait_measure"):
                if kind == "wait_state":
                    reached = h.daemon_state == DAEMON_STATES[step.state]
                    what = step.state
                    seen = f"reached {step.state}"
                else:  # the daemon's STATUSTEXT for the measurement this push asked for
                    texts = [x for _, x in h.daemon_texts[self.texts_at_step :] if parse_measurement_text(x)]
                    reached, what = bool(texts), "a measurement"
                    seen = texts[0] if texts else ""
                if reached:
                    self._next(f"{rel:8.3f} {seen}")
                    continue
                if rel - self.t_step > step.timeout:
                    self.failures.append(f"{what} not reached within {step.timeout} s")
                    self._next(f"{rel:8.3f} timeout waiting for {what}")
                    continue
                return
            if kind == "hold":
                if rel - self.t_step < step.duration:
                    return
                self._next(f"{rel:8.3f} held {step.duration} s")
                continue
            self._command(kind, step)
            self._next(f"{rel:8.3f} {kind}")
        self.t_done = h.t

    def _next(self, text: str) -> None:
        self.log.append(text)
        self.i += 1
        self.t_step = None
        self.texts_at_step = len(self.h.daemon_texts)

    def _command(self, kind: str, step) -> None:
        comp, cmd = CMD[kind]
        p = [0.0] * 7
        if kind == "arm":
            p[0] = 1.0
        elif kind == "offboard":
            p[0], p[1] = float(mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(PX4_OFFBOARD)
        elif kind == "enable":
            p[0] = 1.0
        elif kind == "push":
            p[0], p[1], p[2] = step.force, step.ramp, step.hold
            p[3], p[4] = (1.0 if step.measure else 0.0), step.measure_duration
        elif kind == "setpoint":
            p[0], p[1], p[2] = step.xyz
            p[3] = math.radians(step.yaw_deg) if step.yaw_deg is not None else math.nan
        self.gcs.command(self.h, comp, cmd, p)


class DaemonProcess:
    """The daemon as a child process, restarted after a SIGKILL as systemd's
    ``Restart=on-failure`` would (after ``delay`` s of wall time)."""

    def __init__(self, argv: list[str], stderr_path: Path):
        self.argv = argv
        self.err = open(stderr_path, "a")
        self.proc: subprocess.Popen | None = None
        self.exit_codes: list[int] = []
        self.restarts = 0
        self.restart_at: float | None = None
        self.exited_at: float | None = None  # monotonic, once it exited for good

    def start(self) -> None:
        self.proc = subprocess.Popen(self.argv, stdout=self.err, stderr=subprocess.STDOUT)
        self.exited_at = None

    @property
    def restarted(self) -> bool:
        return self.restarts > 0 and self.restart_at is None

    def signal(self, signum: int) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signum)

    def kill_and_restart(self, delay: float) -> None:
        self.signal(signal.SIGKILL)
        self.proc.wait()
        self.exit_codes.append(self.proc.returncode)
        self.restart_at = time.monotonic() + delay

    def poll(self) -> None:
        if self.restart_at is not None:
            if time.monotonic() >= self.restart_at:
                self.restart_at = None
                self.restarts += 1
                self.start()
            return
        if self.exited_at is None and self.proc.poll() is not None:
            self.exit_codes.append(self.proc.returncode)
            self.exited_at = time.monotonic()

    def gone_for(self) -> float:
        """s since it exited for good (0 while it runs or a restart is pending)."""
        return 0.0 if self.exited_at is None else time.monotonic() - self.exited_at

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self.exit_codes.append(self.proc.returncode)
        self.err.close()


def read_tlog(path: Path) -> dict:
    """Whether a tlog reads back to its end: records walked by their headers (a torn last
    record shows as ``unread_bytes``), and messages pymavlink parses from it."""
    from pymavlink import mavutil

    data = path.read_bytes()
    off = records = 0
    while off + 8 < len(data):
        magic = data[off + 8]
        if magic == 0xFD and off + 10 <= len(data):
            n = 8 + 12 + data[off + 9] + (13 if data[off + 10] & 0x01 else 0)
        elif magic == 0xFE and off + 10 <= len(data):
            n = 8 + 8 + data[off + 9]
        else:
            break
        if off + n > len(data):
            break
        off += n
        records += 1
    conn = mavutil.mavlink_connection(str(path), dialect="common", robust_parsing=True)
    n = bad = 0
    while (m := conn.recv_match()) is not None:
        if m.get_type() == "BAD_DATA":
            bad += 1
        else:
            n += 1
    conn.close()
    left = len(data) - off
    return {
        "file": path.name,
        "records": records,
        "messages": n,
        "bad": bad,
        "bytes": len(data),
        "unread_bytes": left,
        "ok": bad == 0 and left == 0 and n == records,
    }


def _points(h: Harness, path: Path) -> list[dict]:
    """One entry per measurement the daemon recorded (``measurements.jsonl``): what it says
    (``measured``, ``reason``, ``force_mean_n``, ``delta``, ``settle_s``, the instrument's
    answer) and, from ground truth over its window, the contact force along the surface
    normal of the facet under the vehicle and whether all three feet stayed loaded."""
    try:
        recs = [json.loads(x) for x in path.read_text().splitlines() if x.strip()]
    except (OSError, ValueError):
        return []
    d = h.truth.data
    out = []
    for r in recs:
        pt = {k: r.get(k) for k in ("index", "measured", "reason", "force_mean_n", "force_std_n", "delta", "settle_s")}
        pt["instrument"] = r.get("instrument")
        pt["position_m"] = r.get("position_m")
        pt["truth_force_mean_n"] = pt["truth_three_feet"] = pt["facet"] = None
        t0, w = r.get("t_open"), r.get("window_s")
        if len(d) and t0 is not None and w:
            m = (d[:, IDX["t"]] >= t0) & (d[:, IDX["t"]] <= t0 + w)
            facet = _facet_at(h, t0)
            if m.any() and facet is not None:
                n_W = h.plant.facets[facet][1].n_W if h.plant.facets else h.plant.surface.n_W
                fc = d[m][:, [IDX["fcx"], IDX["fcy"], IDX["fcz"]]] @ n_W
                fn = d[m][:, [IDX["fn1"], IDX["fn2"], IDX["fn3"]]]
                pt["truth_force_mean_n"] = float(fc.mean())
                pt["truth_three_feet"] = bool((fn > 0.5).all())
                pt["facet"] = facet
        out.append(pt)
    return out


def _facet_at(h: Harness, t: float) -> int | None:
    """The facet in use at sim time ``t`` (0 for a plain surface)."""
    if h.plant.surface is None:
        return None
    k = 0
    for t_k, f in h.plant.facet_log:
        if t_k <= t:
            k = f
    return k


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
) -> dict:
    """One run; returns the outcome (also written to ``out_dir/outcome.json``).

    ``faults`` (see :mod:`hil.faults`) force real-time pacing.  ``fc``: the fake firmware
    (``px4-1.13`` | ``px4-1.15``; None: the scenario's); ``transport``: the companion link
    (``udp`` | ``pty``); ``plant``: the physics engine (``python`` | ``mujoco``; None: the
    scenario's ``plant.engine``); ``stack``: the companion (``full`` | ``core``, :mod:`hil.stack`;
    None: the scenario's ``companion.stack``); ``wall_limit_s``: the run stops after this long.
    Raises ValueError for faults on the core stack (they need the daemon's process).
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
    cfg_path = h.write_daemon_config(out_dir / "daemon.yaml", log_dir=str(log_dir))
    key = None
    if any(f.name == "forged-command" for f in faults):
        import yaml

        key, key_path = _signing_key(out_dir)
        raw = yaml.safe_load(cfg_path.read_text())
        raw.setdefault("mavlink", {})["signing_key_file"] = str(key_path)
        cfg_path.write_text(yaml.safe_dump(raw, sort_keys=False))
    (out_dir / "daemon.stderr").write_text("")
    if core:
        dproc = InProcessDaemon(h, cfg_path, log_dir, out_dir / "daemon.stderr")
    else:
        dproc = DaemonProcess(
            [sys.executable, "-m", "align_agent.cli", "run", "--config", str(cfg_path), "--log-dir", str(log_dir)],
            out_dir / "daemon.stderr",
        )
        dproc.start()
    mission = Mission(scn.mission, h, key)
    injector = Injector(faults, dproc, scn.seed, key, mission.gcs) if faults else None
    wall0 = time.monotonic()
    last_print = [0.0]

    def on_tick(hh):
        dproc.poll()
        if injector is not None:
            injector.tick(hh)
        mission.tick(hh)
        if progress and time.monotonic() - last_print[0] > 0.5:
            last_print[0] = time.monotonic()
            name = STATE_NAMES.get(hh.daemon_state, "?")
            progress(f"\r{scn.name} seed {scn.seed}: t = {hh.t:6.2f} s, daemon {name:12s}")

    def stop():
        # A daemon that exited for good: 3 s more to see what the flight controller does.
        return mission.done or dproc.gone_for() > (3.0 if faults else 0.0) or time.monotonic() - wall0 > wall_limit_s

    try:
        h.run(duration=scn.duration, stop=stop, on_tick=on_tick)
    finally:
        dproc.stop()
        h.save_truth(out_dir / "truth.npz")
    if progress:
        progress("\n")
    fig = h.figures()
    h.close()
    pushes = read_pushes(log_dir / "pushes.jsonl")
    daemon = json.loads((log_dir / "daemon.json").read_text()) if (log_dir / "daemon.json").exists() else {}
    push = pushes[-1] if pushes else {}
    end = push.get("end_reason")
    normal_end = end in NORMAL_ENDS
    states = [x for _, x in h.daemon_texts if state_change(x) is not None]
    win = _window_figures(h)
    d = h.truth.data
    exits = exits_to_free_flight(
        d, DAEMON_STATES["FREE_FLIGHT"], (DAEMON_STATES["RELEASING"], DAEMON_STATES["ABORTING"])
    )
    gaps = [e["gap_m"] for e in exits if e["gap_m"] is not None]
    final_gap = float(d[-1, IDX["gap"]]) if len(d) else None
    piv = pivot_figures(d)
    ph = phase_figures(d, h.plant.surface.n_W if h.plant.surface is not None else None, DAEMON_STATES)
    paper = [x for x in (ph["slip_by_phase_m"]["pivot"], ph["slip_by_phase_m"]["aligned"]) if x is not None]
    paper_mu = [x for x in (ph["mu_max_by_phase"]["pivot"], ph["mu_max_by_phase"]["aligned"]) if x is not None]
    outcome = {
        "scenario": scn.name,
        "seed": scn.seed,
        "plant": scn.plant.engine,
        "fc": scn.fc.firmware,
        "transport": transport,
        "stack": scn.companion.stack,
        "setpoints_received": fig["setpoints_received"],
        "setpoints_ignored": fig["setpoints_ignored"],
        "link": {**fig["link"], "tx_dropped_frames": fig["tx_dropped_frames"]["companion"]},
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
        # The paper's quantities: pivot and aligned phases only (ground truth).
        "mu_max": max(paper_mu) if paper_mu else None,
        "slipped": bool(paper) and max(paper) >= scn.config.limits.slip_distance,
        "slip_by_phase_m": ph["slip_by_phase_m"],
        "mu_max_by_phase": ph["mu_max_by_phase"],
        "max_penetration_m": float(d[:, IDX["pen"]].max()) if len(d) else None,
        "slip_max_m": fig["slip_max_m"],
        "impact_speed_m_s": fig["impact_speed_m_s"],
        "impact_speed_daemon_m_s": push.get("impact_speed_m_s"),
        "impact_peak_n": fig["impact_peak_n"],
        "impact_peak_sum_n": fig["impact_peak_sum_n"],
        "impact_peak_daemon_n": push.get("impact_peak_n"),
        "max_tilt_deg": fig["max_tilt_deg"],
        "surface_tilt_deg": fig["surface_tilt_deg"],
        "sim_time_s": fig["sim_time_s"],
        "wall_time_s": fig["wall_time_s"],
        "realtime_factor": fig["realtime_factor"],
        "control_cycles": daemon.get("cycles"),
        "missed_cycles": (daemon.get("missed") or 0) + fig["lockstep_misses"],
        "target_force_n": push.get("target_force_n"),
        **force_tracking(
            d, h.plant.surface.n_W if h.plant.surface is not None else None, DAEMON_STATES, push.get("target_force_n")
        ),
        "aligned_truth": piv["aligned_truth"],
        **claim_figures(d, DAEMON_STATES["ALIGNED"]),
        "pivot_s": piv["pivot_s"],
        "final_gap_m": final_gap,
        "gap_at_free_flight_m": min(gaps) if gaps else None,
        "feet_touching_at_free_flight": max((e["feet_touching"] for e in exits), default=None),
        "exits": exits,
        "backoff_m": scn.config.sequence.backoff,
        "mission_failures": mission.failures,
        "state_changes": states,
        "denials": [x for _, x in h.daemon_texts if " denied: " in x],
        "mission_log": mission.log,
        "fc_events": fig["fc_events"],
        "points": _points(h, log_dir / "measurements.jsonl"),
        "fc_triggers": [{"t": t, "output": o, "value": v} for t, o, v in h.fc.triggers],
    }
    if faults:
        outcome.update(_fault_outcome(h, injector, dproc, pushes, log_dir, out_dir))
    for k, v in list(outcome.items()):
        if isinstance(v, float) and not math.isfinite(v):
            outcome[k] = None
    (out_dir / "outcome.json").write_text(json.dumps(outcome, indent=1))
    return outcome


def _fault_outcome(h: Harness, inj: Injector, proc: DaemonProcess, pushes, log_dir: Path, out_dir: Path) -> dict:
    """What the faults did: the reason the daemon named, its counters, restarts, tlogs, jumps."""
    t0 = h.t_ready or 0.0
    t_fault = min((t0 + x for x in inj.started.values()), default=None)
    # Pushes that ended at or after the first injection (t_end is on the FC's clock: sim time).
    after = [p for p in pushes if t_fault is not None and (p.get("t_end") or -1.0) >= t_fault - 0.01]
    ended = [p.get("end_reason") for p in after if p.get("end_reason") not in NORMAL_ENDS]
    if ended:
        reason = ended[0]
    elif proc.restarts:
        reason = "daemon-killed"
    else:
        reason = "tolerated"
    texts = [text for t, text in h.daemon_texts if t_fault is not None and t >= t_fault]
    restart = None
    if inj.restart_t is not None:
        changes = (state_change(text) for t, text in h.daemon_texts if t > inj.restart_t)
        after_states = [c.new for c in changes if c is not None]
        restart = {
            "killed_at_s": round(inj.restart_t - t0, 3),
            "state_after_restart": after_states[0] if after_states else None,
            "states_after_restart": after_states,
            "unclean_stop_reported": any(t > inj.restart_t and "did not stop cleanly" in x for t, x in h.daemon_texts),
            # The FC switching to its own hold, then back to the restarted daemon's setpoints:
            "failsafe_switch_step": h.max_cmd_step(inj.restart_t, inj.restart_t + 1.0),
            "offboard_reentered_at_s": None if inj.recovery_t is None else round(inj.recovery_t - t0, 3),
            "setpoint_jump_after_restart": None
            if inj.recovery_t is None
            else h.max_cmd_step(inj.recovery_t, inj.recovery_t + 2.0),
        }
    stderr = (out_dir / "daemon.stderr").read_text(errors="replace").splitlines()
    status = json.loads((log_dir / "daemon.json").read_text()) if (log_dir / "daemon.json").exists() else {}
    cycles = status.get("cycles") or 0
    return {
        "faults": inj.report(h),
        "fault_log": inj.notes,
        "fault_reason": reason,
        "fault_ok": reason == inj.faults[0].kind.reason and not h.plant.crashed,
        "daemon_texts_after_fault": texts[:40],
        "daemon_log_warnings": [x for x in stderr if " WARNING " in x or " ERROR " in x or " CRITICAL " in x][:40],
        "daemon_tracebacks": sum("Traceback" in x for x in stderr),
        "daemon_exit_codes": proc.exit_codes,
        "daemon_restarts": proc.restarts,
        "daemon_status": status,
        "missed_cycle_fraction": round(status.get("missed", 0) / cycles, 5) if cycles else None,
        "restart": restart,
        "setpoint_jump_before_fault": h.max_cmd_step(t0 + 2.0, t_fault) if t_fault is not None else None,
        "daemon_acks_after_fault": [[round(t - t0, 3), c, r] for t, c, r in h.daemon_acks if t_fault and t >= t_fault][
            :50
        ],
        "tlogs": [read_tlog(p) for p in sorted(log_dir.glob("*.tlog"))],
        "fc_failsafe": any("failsafe" in e for e in h.fc.events),
        "fc_bad_frames": h.links["companion"].bad_frames,
    }


def progress_to_terminal():
    if sys.stderr.isatty():
        return lambda s: (sys.stderr.write(s), sys.stderr.flush())
    return None


__all__ = ["Mission", "progress_to_terminal", "run"]
