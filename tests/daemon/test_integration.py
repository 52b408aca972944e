"""The daemon as a process against the harness as a process (DESIGN §5), over UDP and a pty."""

import json
import os
import signal
import time
from pathlib import Path

import pytest

from align_agent.wire import ACCEPTED, DENIED, TEMPORARILY_REJECTED, Cmd, S

from .conftest import Gcs

pytestmark = pytest.mark.sitl


QGC_ACTIONS = Path(__file__).resolve().parents[2] / "firmware_params" / "qgc" / "align-actions.json"


def _qgc(g, label_start: str):
    """One action of the shipped QGroundControl file, sent as QGC sends it: COMMAND_LONG,
    confirmation 0, the file's parameters (unset ones 0.0)."""
    actions = json.loads(QGC_ACTIONS.read_text())["actions"]
    a = next(x for x in actions if x["label"].startswith(label_start))
    return g.command(a["compId"], a["mavCmd"], *[a.get(f"param{i}", 0.0) for i in range(1, 8)])


@pytest.mark.parametrize("transport", ["udp", "pty"])
def test_push_cycle(serve, daemon, transport):
    """A whole push driven by the QGroundControl actions file: engage, disengage, engage,
    push (udp: then release; pty: push and measure, which releases by itself), abort in
    free flight, each ACK and state checked."""
    h = serve("paper-group2", "--transport", transport)
    d = daemon(h["daemon_config"])
    g = Gcs(h["gcs_url"])
    g.wait_state(S.IDLE)
    assert g.command(191, Cmd.PUSH, 20)[0] == TEMPORARILY_REJECTED  # nothing engaged yet
    g.arm_offboard()
    g.wait_state(S.FREE_FLIGHT)
    assert g.command(191, Cmd.PUSH, 20)[0] == TEMPORARILY_REJECTED  # PUSH before ENABLE
    # As an operator would: let the hold settle after the takeover (docs/architecture.md, "IDLE").
    time.sleep(2.0)
    assert _qgc(g, "Align: engage")[0] == ACCEPTED
    g.wait_state(S.HANDOVER)
    assert _qgc(g, "Align: disengage")[0] == ACCEPTED
    g.wait_state(S.FREE_FLIGHT)
    assert _qgc(g, "Align: engage")[0] == ACCEPTED
    assert _qgc(g, "Align: engage")[0] == ACCEPTED  # a retry is harmless
    time.sleep(1.0)  # tare and handover
    assert g.command(191, Cmd.PUSH, 5)[0] == DENIED
    assert g.wait_text("PUSH denied: Condition 2 needs >= 19.4 N, asked 5.0 N"), g.texts[-8:]
    assert _qgc(g, "Align: push 20 N" if transport == "udp" else "Align: push and measure")[0] == ACCEPTED
    g.wait_state(S.CONTACT, timeout=40)
    g.wait_state(S.ALIGNED, timeout=40)
    if transport == "udp":
        time.sleep(1.0)
        assert _qgc(g, "Align: release")[0] == ACCEPTED
    g.wait_state(S.FREE_FLIGHT, timeout=40)  # pty: the measurement's own release
    assert _qgc(g, "Align: ABORT")[0] == ACCEPTED  # in free flight: nothing to abort
    assert d.stop() == 0
    figures = h.stop()
    assert not figures["crashed"]
    assert figures["impact_speed_m_s"] is not None and figures["impact_speed_m_s"] <= 0.3
    assert figures["lockstep_ticks"] > 1000 and figures["lockstep_misses"] <= 2  # time_usec echoed
    pushes = [json.loads(line) for line in open(os.path.join(d.log_dir, "pushes.jsonl"))]
    assert pushes and pushes[-1]["time_to_aligned_s"] > 0
    assert pushes[-1]["end_reason"] == "release"
    if transport == "pty":
        assert pushes[-1]["measurement"]["measured"] is True, pushes[-1]
    assert "Traceback" not in d.log()


def test_fc_link_cut_faults_and_stops_streaming(serve, daemon):
    h = serve("paper-group2", "--realtime")
    d = daemon(h["daemon_config"])
    g = Gcs(h["gcs_url"])
    g.wait_state(S.IDLE)
    g.arm_offboard()
    g.wait_state(S.FREE_FLIGHT)
    h.proc.send_signal(signal.SIGUSR1)  # cut the companion link
    time.sleep(1.5)
    h.proc.send_signal(signal.SIGUSR1)  # and restore it
    time.sleep(1.5)
    d.stop()
    figures = h.stop()
    log = d.log()
    assert "-> FAULT: flight-controller state stale" in log
    assert "FAULT -> IDLE" in log  # back once the flight controller had taken over
    events = " ".join(figures["fc_events"])
    assert "failsafe: offboard lost" in events  # the setpoints stopped: the FC's own failsafe flew it
    assert not figures["crashed"]


def test_feet_unplugged_while_touching_aborts(serve, daemon):
    h = serve("paper-group2")
    daemon(h["daemon_config"])
    g = Gcs(h["gcs_url"])
    g.wait_state(S.IDLE)
    g.arm_offboard()
    g.wait_state(S.FREE_FLIGHT)
    assert g.command(191, Cmd.ENABLE, 1)[0] == ACCEPTED
    time.sleep(1.0)
    assert g.command(191, Cmd.PUSH, 20)[0] == ACCEPTED
    g.wait_state(S.ALIGNED, timeout=40)
    h.proc.send_signal(signal.SIGUSR2)  # unplug the foot MCU
    g.wait_state(S.ABORTING, timeout=20)
    assert any("feet-stale" in t for t in g.texts)
    g.wait_state(S.FREE_FLIGHT, timeout=20)
    figures = h.stop()
    assert not figures["crashed"]


def test_parameter_mismatch_blocks_enable(serve, daemon, tmp_path):
    import yaml

    from hil.scenario import builtin_dir

    raw = yaml.safe_load((builtin_dir() / "paper-group2.yaml").read_text())
    raw["name"] = "params-mismatch"
    raw["config"] = "paper-hex"
    raw["fc"] = {"param_overrides": {"COM_OF_LOSS_T": 2.0, "SER_TEL2_BAUD": 57600}}
    scn = tmp_path / "mismatch.yaml"
    scn.write_text(yaml.safe_dump(raw))
    h = serve(str(scn))
    d = daemon(h["daemon_config"])
    g = Gcs(h["gcs_url"])
    g.wait_state(S.IDLE)
    g.arm_offboard()
    g.wait_state(S.FREE_FLIGHT)
    result, text = g.command(191, Cmd.ENABLE, 1)
    assert result == DENIED
    assert "COM_OF_LOSS_T 2 != 0.1" in text and "SER_TEL2_BAUD 57600 != 921600" in text
    d.stop()
    assert "FC parameters differ" in d.log()
    h.stop()


def test_sigkill_leaves_a_readable_tlog(serve, daemon):
    from pymavlink import mavutil

    h = serve("paper-group2", "--realtime")
    d = daemon(h["daemon_config"])
    g = Gcs(h["gcs_url"])
    g.wait_state(S.IDLE)
    time.sleep(1.0)
    d.proc.send_signal(signal.SIGKILL)
    t_kill = time.time()
    d.proc.wait(timeout=10)
    tlog = next(p for p in os.listdir(d.log_dir) if p.endswith(".tlog"))
    conn = mavutil.mavlink_connection(os.path.join(d.log_dir, tlog), dialect="common")
    last = None
    while (m := conn.recv_match()) is not None:
        last = m
    assert last is not None
    assert t_kill - last._timestamp <= 0.2  # flushed every 100 ms (plus the kill's own latency)
    h.stop()


def test_named_values_at_the_telemetry_rate(serve, daemon):
    # DESIGN §5.2: NAMED_VALUE_FLOAT f_ref, f_est, n_contact, beta_deg, dcc_mm, delta at 10-50 Hz
    # (the daemon's TELEMETRY_HZ is 20), forwarded by the flight controller to the ground station.
    h = serve("paper-group2", "--realtime")
    d = daemon(h["daemon_config"])
    g = Gcs(h["gcs_url"])
    g.wait_state(S.IDLE)
    counts: dict[str, int] = {}
    t0 = time.monotonic()
    while time.monotonic() - t0 < 2.0:
        m = g.conn.recv_match(type="NAMED_VALUE_FLOAT", blocking=True, timeout=0.2)
        if m is not None and m.get_srcComponent() == 191:
            name = m.name if isinstance(m.name, str) else m.name.decode()
            counts[name.rstrip("\x00")] = counts.get(name.rstrip("\x00"), 0) + 1
    d.stop()
    h.stop()
    # DESIGN's six, the hold's two (the least-loaded foot's share, the centre of pressure's
    # offset), and the loop's timing (ms): answer-time p99 and the busiest wake-up since the last
    design = {"f_ref", "f_est", "n_contact", "beta_deg", "dcc_mm", "delta"}
    assert set(counts) == design | {"foot_share", "cop_mm", "loop_p99", "loop_max"}, counts
    assert all(20 <= n <= 100 for n in counts.values()), counts  # 10-50 Hz over 2 s
