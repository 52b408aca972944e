"""Fault injection: the ``--fault`` grammar (pure), and every fault in a real-time SITL run
with the daemon as a real process (marked ``sitl``; ``pytest -m sitl -k faults`` alone)."""

import json
import math
import subprocess
import sys

import pytest

from align_agent.daemon.state_machine import BACKOFF_FRACTION
from hil.faults import DEFAULT_AT, KINDS, FaultSpecError, parse_fault
from hil.reliability import SPECS


@pytest.mark.parametrize(
    ("text", "name", "at", "arg"),
    [
        ("fc-link-drop@9:1.5", "fc-link-drop", 9.0, 1.5),
        ("fc-link-drop", "fc-link-drop", DEFAULT_AT, 1.0),
        ("mavlink-loss@4:0.5", "mavlink-loss", 4.0, 0.5),
        ("sigterm@2", "sigterm", 2.0, None),
        ("no-surface", "no-surface", 0.0, None),
        ("feet-unplug@3", "feet-unplug", 3.0, None),
    ],
)
def test_fault_spec_parses(text, name, at, arg):
    f = parse_fault(text)
    assert (f.name, f.at, f.arg) == (name, at, arg)


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("fc-link-dorp@1", "unknown fault"),
        ("fc-link-drop@x", "numbers"),
        ("fc-link-drop@-1", "T must be"),
        ("fc-link-drop@1:0", "must be > 0"),
        ("mavlink-loss@1:1.5", "(0, 1]"),
        ("sigterm@1:3", "takes no ARG"),
        ("state-nan@1:nan", "must be > 0"),
    ],
)
def test_bad_fault_spec_says_what_is_wrong(text, says):
    with pytest.raises(FaultSpecError) as e:
        parse_fault(text)
    assert says in str(e.value)


def test_fault_windows():
    assert parse_fault("fc-link-drop@9:1.5").end == 10.5
    assert parse_fault("feet-unplug@9").end == math.inf
    assert parse_fault("feet-unplug@9:2").end == 11.0
    assert parse_fault("mavlink-corrupt@9").end == 12.0


def test_cli_rejects_a_bad_fault_with_exit_2():
    r = subprocess.run(
        [sys.executable, "-m", "hil.cli", "run", "--scenario", "fault-push", "--fault", "bogus@1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "unknown fault 'bogus'" in r.stderr and "Traceback" not in r.stderr


def test_cli_lists_every_fault():
    r = subprocess.run([sys.executable, "-m", "hil.cli", "run", "--fault", "list"], capture_output=True, text=True)
    assert r.returncode == 0
    for name in KINDS:
        assert name in r.stdout


# ----------------------------------------------------------------------------- SITL


def _run(tmp_path, spec):
    out = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, "-m", "hil.cli", "run", "--scenario", "fault-push", "--fault", spec, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    o = json.loads((out / "outcome.json").read_text())
    log = (out / "daemon.stderr").read_text()
    # Common to every fault: no crash, no traceback, the named reason, every tlog readable to its end.
    assert not o["crashed"], o["crash_reason"]
    assert o["daemon_tracebacks"] == 0 and "Traceback" not in log
    assert o["fault_reason"] == KINDS[spec.split("@")[0]].reason, o["fault_log"]
    assert o["fault_ok"]
    assert o["tlogs"] and all(t["ok"] for t in o["tlogs"]), o["tlogs"]
    assert sum(t["messages"] for t in o["tlogs"]) > 5000
    # Every FREE_FLIGHT after a release or an abort: no foot touching, backed off (ground truth).
    for e in o["exits"]:  # (no gap without a surface)
        assert e["feet_touching"] == 0 and (e["gap_m"] is None or e["gap_m"] >= BACKOFF_FRACTION * o["backoff_m"]), e
    return o, log


sitl = pytest.mark.sitl


@sitl
def test_fc_link_drop(tmp_path):
    o, log = _run(tmp_path, SPECS["fc-link-drop"])
    assert o["aligned"] and o["abort_reason"] == "fc-stale"
    assert "ALIGNED -> FAULT: flight-controller state stale" in log
    assert o["fc_failsafe"] and o["final_state"] == "IDLE"  # the FC holds; the daemon stays out
    assert o["daemon_exit_codes"] == [0]


@sitl
def test_fc_link_flap(tmp_path):
    o, log = _run(tmp_path, SPECS["fc-link-flap"])
    assert o["abort_reason"] == "fc-stale" and o["fc_failsafe"]
    assert log.count("ALIGNED -> FAULT") == 1  # one FAULT for the interaction, not one per gap
    assert o["final_state"] == "IDLE"


@sitl
def test_feet_unplug(tmp_path):
    o, log = _run(tmp_path, SPECS["feet-unplug"])
    assert o["abort_reason"] == "feet-stale" and "ALIGNED -> ABORTING: feet-stale" in log
    assert o["final_state"] == "FREE_FLIGHT" and not o["fc_failsafe"]


@sitl
def test_feet_garbage(tmp_path):
    o, log = _run(tmp_path, SPECS["feet-garbage"])
    feet = o["daemon_status"]["feet"]
    assert feet["bad_crc"] > 50 and feet["skipped_bytes"] > 1000
    assert "bad foot frames +" in log
    assert o["aligned"] and o["abort_reason"] is None and o["final_state"] == "FREE_FLIGHT"


@sitl
def test_mavlink_corrupt(tmp_path):
    o, log = _run(tmp_path, SPECS["mavlink-corrupt"])
    assert o["daemon_status"]["bad_mavlink"]["fc"] > 10 and o["fc_bad_frames"] > 10
    assert "bad MAVLink frames (fc) +" in log
    assert o["abort_reason"] is None and o["final_state"] == "FREE_FLIGHT"


@sitl
def test_mavlink_loss(tmp_path):
    o, log = _run(tmp_path, SPECS["mavlink-loss"])
    assert o["daemon_status"]["state_lost"] > 100  # 20 % of 1500 samples
    assert "FC frames lost +" in log
    assert o["abort_reason"] is None and o["final_state"] == "FREE_FLIGHT"


@sitl
def test_state_nan(tmp_path):
    o, log = _run(tmp_path, SPECS["state-nan"])
    assert o["daemon_status"]["bad_state"] > 100
    assert "ALIGNED -> FAULT: flight-controller state invalid" in log
    assert o["abort_reason"] == "fc-state-invalid" and o["fc_failsafe"] and o["final_state"] == "IDLE"


@sitl
def test_sigterm(tmp_path):
    o, log = _run(tmp_path, SPECS["sigterm"])
    assert "ALIGNED -> RELEASING: SIGTERM: releasing first" in log
    assert o["daemon_exit_codes"] == [0] and o["daemon_restarts"] == 0
    assert o["final_state"] == "FREE_FLIGHT" and o["fc_failsafe"]
    assert "align-agent stopped after" in log


@pytest.fixture(scope="module")
def sigkill_run(tmp_path_factory):
    """One SIGKILL-and-restart run, shared by the tests below."""
    return _run(tmp_path_factory.mktemp("sigkill"), SPECS["sigkill-restart"])


@sitl
def test_sigkill_restart(sigkill_run):
    o, log = sigkill_run
    assert o["daemon_exit_codes"][0] == -9 and o["daemon_restarts"] == 1
    r = o["restart"]
    assert r["state_after_restart"] == "IDLE" and r["unclean_stop_reported"]
    assert "did not stop cleanly, in ALIGNED" in log
    assert "FREE_FLIGHT" in r["states_after_restart"]  # re-entered into OFFBOARD, it holds
    assert len(o["tlogs"]) == 2  # the killed run's log is whole, the new run has its own
    # The takeover is not bumpless: the FC's hold levels the vehicle and carries its own
    # integral, the daemon's IDLE setpoints follow the vehicle with neither (docs/reliability.md).
    # The step is bounded well under the FC's own switch to failsafe, and under 0.08
    # (a 0.15 m/s touchdown stepped the rotors 0.068).
    jump = r["setpoint_jump_after_restart"]
    assert jump is not None
    assert jump <= 0.5 * r["failsafe_switch_step"] and jump <= 0.08, (jump, r)


@sitl
def test_cmd_flood(tmp_path):
    o, log = _run(tmp_path, SPECS["cmd-flood"])
    st = o["daemon_status"]
    assert st["bad_commands"] > 1000 and st["messages_not_logged"] > 1000
    assert log.count("ignored: not in mavlink.gcs_system_ids") < 60  # rate-limited, not 1300 lines
    # The loop is not starved: setpoints never stopped long enough for the FC's failsafe.
    assert not o["fc_failsafe"] and o["missed_cycle_fraction"] < 0.25
    assert o["aligned"] and o["abort_reason"] is None and o["final_state"] == "FREE_FLIGHT"


@sitl
def test_forged_command(tmp_path):
    o, log = _run(tmp_path, SPECS["forged-command"])
    sig = o["daemon_status"]["signing"]
    assert sig["unsigned"] == 1 and sig["bad_signature"] == 2 and sig["replay"] == 1
    assert o["daemon_status"]["bad_commands"] == 5
    assert "ignored: bad signature" in log and "ignored: replay" in log
    # The genuine ENABLE sent right after the forgeries is answered (rejected in ALIGNED, but heard).
    assert any(c == 31010 for _, c, _ in o["daemon_acks_after_fault"])
    assert o["aligned"] and o["abort_reason"] is None and o["final_state"] == "FREE_FLIGHT"


@sitl
def test_no_surface(tmp_path):
    o, log = _run(tmp_path, SPECS["no-surface"])
    assert o["abort_reason"] == "no-contact" and "APPROACH -> ABORTING: no-contact" in log
    assert o["final_state"] == "FREE_FLIGHT"


def test_link_mangles_hit_their_fraction():
    from hil.faults import Injector

    inj = Injector([], daemon=None, seed=3)
    frame = bytes(range(60))
    corrupt = inj._corrupt(0.25)
    changed = sum(corrupt(frame) != frame for _ in range(4000))
    assert 0.22 < changed / 4000 < 0.28
    flipped = next(x for x in (corrupt(frame) for _ in range(100)) if x != frame)
    assert len(flipped) == len(frame) and sum(a != b for a, b in zip(flipped, frame)) == 1  # one byte
    garbage = inj._garbage(0.5)
    outs = [garbage(frame) for _ in range(2000)]
    assert 0.45 < sum(o != frame for o in outs) / 2000 < 0.55
    assert any(len(o) > len(frame) for o in outs)  # line noise before some frames


def test_tlog_reader_sees_a_torn_tail(tmp_path):
    import os

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import common as mavlink2

    from align_agent.daemon.tlog import TlogWriter
    from hil.run import read_tlog

    mav = mavlink2.MAVLink(None, 1, 191)
    w = TlogWriter(tmp_path / "a.tlog")
    for k in range(50):
        w.write(mav.named_value_float_encode(k, b"x", float(k)).pack(mav))
    w.close()
    whole = read_tlog(tmp_path / "a.tlog")
    assert whole["ok"] and whole["messages"] == 50
    data = (tmp_path / "a.tlog").read_bytes()
    (tmp_path / "b.tlog").write_bytes(data[:-7])  # a write cut short
    torn = read_tlog(tmp_path / "b.tlog")
    assert not torn["ok"] and torn["messages"] == 49
