"""The outcome of one run (``outcome.json``, DESIGN §5.6 keys and the harness's own), judged
from ground truth (``hil.truth``) beside what the daemon's logs say; with faults, what they
did (hil/README.md lists the keys)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from align_agent.client import state_change
from align_agent.daemon.reasons import NORMAL_ENDS
from align_agent.report import read_pushes

from .faults import Injector
from .sim import DAEMON_STATES, Harness
from .supervisor import DaemonProcess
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
                n_W = h.plant.facets.planes[facet][1].n_W if h.plant.facets else h.plant.surface.n_W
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
    for t_k, f in h.plant.facets.log:
        if t_k <= t:
            k = f
    return k


def _window_figures(h: Harness) -> dict:
    """Ground truth over the daemon's interaction windows: delta over CONTACT and
    ALIGNED, ``delta_aligned`` over ALIGNED alone (the hold), d_CC over the last second
    of ALIGNED."""
    d = h.truth.data
    if not len(d):
        return {"delta": None, "delta_aligned": None, "dcc_final_m": None}
    st = d[:, IDX["dstate"]]
    aligned = st == DAEMON_STATES["ALIGNED"]
    inter = aligned | (st == DAEMON_STATES["CONTACT"])
    return {
        "delta": delta_over(d, inter),
        "delta_aligned": delta_over(d, aligned),
        "dcc_final_m": dcc_final(d, aligned),
    }


def build_outcome(h: Harness, fig: dict, log_dir: Path, mission, transport: str) -> dict:
    """The outcome of the run ``h`` flew: its figures ``fig`` (``Harness.figures``), the
    daemon's files in ``log_dir``, the ``mission``'s log; non-finite numbers as None."""
    pushes = read_pushes(log_dir / "pushes.jsonl")
    daemon = json.loads((log_dir / "daemon.json").read_text()) if (log_dir / "daemon.json").exists() else {}
    push = pushes[-1] if pushes else {}
    outcome = {
        **_run_keys(h, fig, transport, daemon),
        **_push_keys(h, pushes, push),
        **_truth_keys(h, fig, push),
        **_mission_keys(h, fig, mission, log_dir),
    }
    for k, v in list(outcome.items()):
        if isinstance(v, float) and not math.isfinite(v):
            outcome[k] = None
    return outcome


def _run_keys(h: Harness, fig: dict, transport: str, daemon: dict) -> dict:
    """What flew, on what, and how fast."""
    scn = h.scn
    return {
        "scenario": scn.name,
        "seed": scn.seed,
        "plant": scn.plant.engine,
        "fc": scn.fc.firmware,
        "transport": transport,
        "stack": scn.companion.stack,
        "setpoints_received": fig["setpoints_received"],
        "setpoints_ignored": fig["setpoints_ignored"],
        "link": {
            **fig["link"],
            "tx_dropped_frames": fig["tx_dropped_frames"]["companion"],
            "tx_dropped_last": fig["tx_dropped_last"]["companion"],
        },
        "sim_time_s": fig["sim_time_s"],
        "wall_time_s": fig["wall_time_s"],
        "realtime_factor": fig["realtime_factor"],
        "control_cycles": daemon.get("cycles"),
        "missed_cycles": (daemon.get("missed") or 0) + fig["lockstep_misses"],
        "final_state": STATE_NAMES.get(h.daemon.state, str(h.daemon.state)),
    }


def _push_keys(h: Harness, pushes: list, push: dict) -> dict:
    """What the daemon says of its last push (pushes.jsonl) and said on the way."""
    normal_end = push.get("end_reason") in NORMAL_ENDS
    return {
        "aligned": push.get("time_to_aligned_s") is not None,
        "time_to_aligned_s": push.get("time_to_aligned_s"),
        "slip_detected": any(p.get("end_reason") == "slip" for p in pushes),
        "aborted": not normal_end,
        "abort_reason": None if normal_end else push.get("end_reason"),
        "delta_daemon": push.get("delta"),
        "impact_speed_daemon_m_s": push.get("impact_speed_m_s"),
        "impact_peak_daemon_n": push.get("impact_peak_n"),
        "target_force_n": push.get("target_force_n"),
        "state_changes": [x for _, x in h.daemon.texts if state_change(x) is not None],
        "denials": [x for _, x in h.daemon.texts if " denied: " in x],
    }


def _truth_keys(h: Harness, fig: dict, push: dict) -> dict:
    """Ground truth: the paper's quantities over the pivot and aligned phases, the claim,
    the touchdown and every exit."""
    scn, d = h.scn, h.truth.data
    n_W = h.plant.surface.n_W if h.plant.surface is not None else None
    win = _window_figures(h)
    exits = exits_to_free_flight(
        d, DAEMON_STATES["FREE_FLIGHT"], (DAEMON_STATES["RELEASING"], DAEMON_STATES["ABORTING"])
    )
    gaps = [e["gap_m"] for e in exits if e["gap_m"] is not None]
    piv = pivot_figures(d)
    ph = phase_figures(d, n_W, DAEMON_STATES)
    paper = [x for x in (ph["slip_by_phase_m"]["pivot"], ph["slip_by_phase_m"]["aligned"]) if x is not None]
    paper_mu = [x for x in (ph["mu_max_by_phase"]["pivot"], ph["mu_max_by_phase"]["aligned"]) if x is not None]
    return {
        "crashed": fig["crashed"],
        "crash_reason": fig["crash_reason"] or None,
        "delta": win["delta"],
        "delta_aligned": win["delta_aligned"],
        "dcc_final_m": win["dcc_final_m"],
        "mu_max": max(paper_mu) if paper_mu else None,
        "slipped": bool(paper) and max(paper) >= scn.config.limits.slip_distance,
        "slip_by_phase_m": ph["slip_by_phase_m"],
        "mu_max_by_phase": ph["mu_max_by_phase"],
        "max_penetration_m": float(d[:, IDX["pen"]].max()) if len(d) else None,
        "slip_max_m": fig["slip_max_m"],
        "impact_speed_m_s": fig["impact_speed_m_s"],
        "impact_peak_n": fig["impact_peak_n"],
        "impact_peak_sum_n": fig["impact_peak_sum_n"],
        "max_tilt_deg": fig["max_tilt_deg"],
        "surface_tilt_deg": fig["surface_tilt_deg"],
        **force_tracking(d, n_W, DAEMON_STATES, push.get("target_force_n")),
        "aligned_truth": piv["aligned_truth"],
        **claim_figures(d, DAEMON_STATES["ALIGNED"]),
        "pivot_s": piv["pivot_s"],
        "final_gap_m": float(d[-1, IDX["gap"]]) if len(d) else None,
        "gap_at_free_flight_m": min(gaps) if gaps else None,
        "feet_touching_at_free_flight": max((e["feet_touching"] for e in exits), default=None),
        "exits": exits,
        "backoff_m": scn.config.sequence.backoff,
    }


def _mission_keys(h: Harness, fig: dict, mission, log_dir: Path) -> dict:
    """The scripted ground station's log, the flight controller's events, the measurements."""
    return {
        "mission_failures": mission.failures,
        "mission_log": mission.log,
        "fc_events": fig["fc_events"],
        "points": _points(h, log_dir / "measurements.jsonl"),
        "fc_triggers": [{"t": t, "output": o, "value": v} for t, o, v in h.fc.triggers],
    }


def fault_outcome(h: Harness, inj: Injector, proc: DaemonProcess, pushes, log_dir: Path, out_dir: Path) -> dict:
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
    texts = [text for t, text in h.daemon.texts if t_fault is not None and t >= t_fault]
    restart = None
    if inj.restart_t is not None:
        changes = (state_change(text) for t, text in h.daemon.texts if t > inj.restart_t)
        after_states = [c.new for c in changes if c is not None]
        restart = {
            "killed_at_s": round(inj.restart_t - t0, 3),
            "state_after_restart": after_states[0] if after_states else None,
            "states_after_restart": after_states,
            "unclean_stop_reported": any(t > inj.restart_t and "did not stop cleanly" in x for t, x in h.daemon.texts),
            # The FC switching to its own hold, then back to the restarted daemon's setpoints:
            "failsafe_switch_step": h.steps.max_step(inj.restart_t, inj.restart_t + 1.0),
            "offboard_reentered_at_s": None if inj.recovery_t is None else round(inj.recovery_t - t0, 3),
            "setpoint_jump_after_restart": None
            if inj.recovery_t is None
            else h.steps.max_step(inj.recovery_t, inj.recovery_t + 2.0),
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
        "setpoint_jump_before_fault": h.steps.max_step(t0 + 2.0, t_fault) if t_fault is not None else None,
        "daemon_acks_after_fault": [[round(t - t0, 3), c, r] for t, c, r in h.daemon.acks if t_fault and t >= t_fault][
            :50
        ],
        "tlogs": [read_tlog(p) for p in sorted(log_dir.glob("*.tlog"))],
        "fc_failsafe": any("failsafe" in e for e in h.fc.events),
        "fc_bad_frames": h.links["companion"].bad_frames,
    }


__all__ = ["STATE_NAMES", "build_outcome", "fault_outcome", "read_tlog"]
