"""The core stack (``hil.stack``): the daemon's own objects stepped in the harness's process.

Its in-memory link carries MAVLink messages both ways, with the wire's headers; a core run
of the grid's paper-group2 ends as the grid's full-stack run of the same seed does, by
ground truth, and the same without logs; a fault asks for the full stack by name."""

import json
import subprocess
import sys

import pytest

from align_agent.daemon.state_machine import BACKOFF_FRACTION
from hil.links import MemoryLink
from hil.links import mavlink2 as mav
from tests.hil.conftest import GRID_SEED


@pytest.mark.parametrize("enabled", [True, False])
def test_the_memory_link_carries_mavlink_both_ways_and_a_cut_drops_both(enabled):
    link = MemoryLink("companion", 1, 1)
    conn = link.connection(1, 191)
    link.enabled = enabled
    link.send(link.mav.heartbeat_encode(mav.MAV_TYPE_HEXAROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 0))
    conn.mav.command_long_send(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 331, 2000, 0, 0, 0, 0, 0)
    got = conn.recv_msg()
    back = link.recv()
    if not enabled:
        assert got is None and back == []
        return
    assert got.get_type() == "HEARTBEAT" and got.get_srcComponent() == 1 and conn.recv_msg() is None
    (cmd,) = back
    assert cmd.get_type() == "COMMAND_LONG" and cmd.get_srcComponent() == 191 and cmd.param2 == 2000


def test_garbage_on_the_memory_link_is_counted_and_skipped():
    link = MemoryLink("companion", 1, 1)
    conn = link.connection(1, 191)
    link.from_companion.append(b"garbage that is no frame")
    conn.mav.heartbeat_send(18, 8, 0, 0, 0)
    msgs = link.recv()
    assert [m.get_type() for m in msgs] == ["HEARTBEAT"] and link.bad_frames >= 1


def test_the_memory_link_hands_over_the_message_with_its_wire_frame():
    """The receiver gets the sender's message object: its fields at the sender's double
    precision, its frame bytes (what the daemon's tlog records) those of the wire."""
    link = MemoryLink("companion", 1, 1)
    conn = link.connection(1, 191)
    for _ in range(2):
        link.send(link.mav.local_position_ned_encode(7, 0.1, 0.2, -1.0, 0.0, 0.0, 0.0))
    got = [conn.recv_msg(), conn.recv_msg()]
    assert [m.get_seq() for m in got] == [0, 1] and got[0].x == 0.1
    (parsed,) = mav.MAVLink(None).parse_buffer(bytes(got[1].get_msgbuf()))
    assert parsed.get_type() == "LOCAL_POSITION_NED" and parsed.get_seq() == 1 and parsed.x != 0.1  # float32


def test_a_memory_link_without_frames_keeps_the_wire_header():
    """Without frames (a daemon without a tlog) each message still carries its sequence
    number and ids, by which the daemon counts lost frames; the daemon's send callback
    still sees what it sends."""
    link = MemoryLink("companion", 1, 1)
    link.frames = False
    conn = link.connection(1, 191)
    for _ in range(3):
        link.send(link.mav.heartbeat_encode(mav.MAV_TYPE_HEXAROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 0))
    got = [conn.recv_msg() for _ in range(3)]
    assert [m.get_seq() for m in got] == [0, 1, 2]
    assert all(m.get_srcSystem() == 1 and m.get_srcComponent() == 1 for m in got)
    sent = []
    conn.mav.set_send_callback(sent.append)
    conn.mav.heartbeat_send(18, 8, 0, 0, 0)
    conn.mav.heartbeat_send(18, 8, 0, 0, 0)
    back = link.recv()
    assert [m.get_seq() for m in back] == [0, 1] and back[1].get_srcComponent() == 191 and sent == back


def test_a_mangle_on_the_memory_link_acts_both_ways():
    """A link's ``mangle`` sees every frame, the daemon's included: one that drops them all
    leaves nothing to read at either end, and one that keeps them delivers them."""
    link = MemoryLink("companion", 1, 1)
    conn = link.connection(1, 191)
    seen = []
    link.mangle = lambda data: seen.append(data) and None  # record, then drop
    link.send(link.mav.heartbeat_encode(mav.MAV_TYPE_HEXAROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 0))
    conn.mav.heartbeat_send(18, 8, 0, 0, 0)
    assert conn.recv_msg() is None and link.recv() == [] and len(seen) == 2
    link.mangle = lambda data: data
    conn.mav.heartbeat_send(18, 8, 0, 0, 0)
    (back,) = link.recv()
    assert back.get_type() == "HEARTBEAT" and back.get_srcComponent() == 191


def test_a_message_on_the_memory_link_keeps_what_was_sent_when_the_sender_reuses_its_buffer():
    """The daemon fills one controls buffer every cycle: the setpoint the flight controller
    got still holds the values sent, as a frame on a wire would."""
    link = MemoryLink("companion", 1, 1)
    conn = link.connection(1, 191)
    controls = [0.1] * 8
    conn.mav.set_actuator_control_target_send(1, 0, 1, 1, controls)
    controls[:] = [0.9] * 8
    (got,) = link.recv()
    assert got.controls == [0.1] * 8


@pytest.fixture(scope="module")
def core_group2(tmp_path_factory):
    from hil.run import run

    out = tmp_path_factory.mktemp("core") / "paper-group2"
    return run("paper-group2", GRID_SEED, out, stack="core"), out


@pytest.mark.sitl
def test_a_core_run_without_logs_flies_the_same_run(core_group2, tmp_path):
    """A campaign's core run keeps no tlog and no ``truth.npz`` (its directory is deleted
    after): the run is the same, figure for figure, neither file is written, and the
    daemon says at start that it keeps no log."""
    from hil.run import run

    core, out = core_group2
    bare = run("paper-group2", GRID_SEED, tmp_path / "bare", stack="core", keep_logs=False)
    same = (
        "final_state",
        "aligned",
        "aborted",
        "abort_reason",
        "pivot_s",
        "delta",
        "mu_max",
        "gap_at_free_flight_m",
        "max_tilt_deg",
        "sim_time_s",
        "control_cycles",
    )
    assert {k: bare[k] for k in same} == {k: core[k] for k in same}
    assert list((out / "daemon").glob("*.tlog")) and (out / "truth.npz").exists()
    assert not list((tmp_path / "bare" / "daemon").glob("*.tlog"))
    assert not (tmp_path / "bare" / "truth.npz").exists()
    assert "no tlog" in (tmp_path / "bare" / "daemon.stderr").read_text()  # said where it starts


@pytest.mark.sitl
def test_a_core_run_ends_as_the_full_stack_run_of_the_same_seed(core_group2, grid):
    """Same draw, both stacks, judged by ground truth: both align and release clear; the
    pivot, the true slip and the exit gap agree to within what latency explains
    (docs/campaign.md: the paired campaign)."""
    core, out = core_group2
    full = grid.outcome("paper-group2")
    assert core["stack"] == "core" and full["stack"] == "full"
    for o in (core, full):
        assert o["aligned_truth"] and o["aligned"] and not o["aborted"] and not o["crashed"], o["state_changes"]
        assert o["final_state"] == "FREE_FLIGHT" and o["feet_touching_at_free_flight"] == 0
        assert o["gap_at_free_flight_m"] >= BACKOFF_FRACTION * o["backoff_m"]
    # The same states, and the same end. Scheduling moves a foot's load by a few ms, so on one
    # stack and not the other a hold may drop to CONTACT and re-align (a foot near
    # aligned_exit_n), and the first touch may bounce off and touch again at once (a foot
    # near contact_off_n at touchdown).
    core_changes, full_changes = ([x.split(":")[0] for x in o["state_changes"]] for o in (core, full))
    for changes in (core_changes, full_changes):
        for i, c in enumerate(changes):
            if c == "CONTACT -> APPROACH":
                assert changes[i + 1] == "APPROACH -> CONTACT", changes
    timing = {"ALIGNED -> CONTACT", "CONTACT -> ALIGNED", "CONTACT -> APPROACH"}
    assert set(core_changes) - timing == set(full_changes) - timing
    assert core_changes[-2:] == full_changes[-2:] == ["ALIGNED -> RELEASING", "RELEASING -> FREE_FLIGHT"]
    assert abs(core["pivot_s"] - full["pivot_s"]) < 0.5, (core["pivot_s"], full["pivot_s"])
    assert abs(core["gap_at_free_flight_m"] - full["gap_at_free_flight_m"]) < 0.02
    assert core["missed_cycles"] == 0 and core["control_cycles"] > 5000


@pytest.mark.sitl
def test_a_core_run_writes_the_daemons_own_files(core_group2):
    """The daemon's logs as the process writes them: the push record, the status file, a
    tlog that reads back whole, and its log lines in daemon.stderr."""
    from hil.run import read_tlog

    core, out = core_group2
    pushes = [json.loads(x) for x in (out / "daemon" / "pushes.jsonl").read_text().splitlines()]
    assert len(pushes) == 1 and pushes[0]["end_reason"] == "release" and pushes[0]["time_to_aligned_s"] > 0
    status = json.loads((out / "daemon" / "daemon.json").read_text())
    assert status["cycles"] == core["control_cycles"] and status["feet"]["frames"] > 5000
    (tlog,) = (out / "daemon").glob("*.tlog")
    assert read_tlog(tlog)["ok"]
    text = (out / "daemon.stderr").read_text()
    assert "align-agent up" in text and "stopped after" in text


@pytest.mark.sitl
def test_a_core_run_repeats_exactly_from_its_seed(core_group2, tmp_path):
    """The daemon's clock is the simulated time and the feet come from a buffer, so the
    machine's load cannot move a core run: the same seed flies the same trajectory, bit for
    bit, and the daemon takes the same decisions at the same instants."""
    import numpy as np

    from hil.run import run

    first, first_out = core_group2
    again = run("paper-group2", GRID_SEED, tmp_path / "again", stack="core")
    with np.load(first_out / "truth.npz") as a, np.load(tmp_path / "again" / "truth.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for k in a.files:
            assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k
    assert again["state_changes"] == first["state_changes"]
    assert again["control_cycles"] == first["control_cycles"]


def test_a_fault_on_the_core_stack_is_refused_by_name(tmp_path):
    argv = [sys.executable, "-m", "hil.cli", "run", "--scenario", "paper-group2", "--stack", "core"]
    r = subprocess.run([*argv, "--fault", "feet-unplug@1", "--out", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and "--stack full" in r.stderr, r.stderr


def test_the_daemons_cycle_reads_each_foot_ahead_on_its_falling_rate(tmp_path):
    """The cycle hands the feet's fitted rates to the core: frames of foot 1 falling at
    50 N/s through the daemon's own parser give ``feet_ahead_n`` = load + lead x rate for
    it and the load itself for the steady feet (the exit's input, docs/architecture.md)."""
    import numpy as np

    from align_agent.control.state import VehicleState
    from align_agent.daemon.loop import Daemon
    from align_agent.load import load_config
    from hil.feet_mcu import MemoryFootMcu

    cfg = load_config("paper-hex")
    link, mcu = MemoryLink("companion", 1, 1), MemoryFootMcu()
    d = Daemon(
        cfg,
        str(tmp_path),
        connect=lambda url, sysid: link.connection(sysid, 191),
        open_feet=mcu.open_port,
        clock=lambda: 0.0,
    )
    try:
        gain = cfg.feet.gain_n_per_count[0]
        for k in range(8):  # 2 ms frames: foot 1 from 5 N down at 50 N/s, feet 2 and 3 at 5 N
            mcu.send(2000 * k, [round((5.0 - 0.1 * k) / gain), round(5.0 / gain), round(5.0 / gain)])
        d._read_feet()
        d._cycle(0, VehicleState(0.0, np.array([0.0, 0.0, -2.0]), np.zeros(3), np.eye(3), np.zeros(3)))
        lead = cfg.contact.aligned_exit_lead
        ind = d.core.ind
        assert ind.feet_ahead_n[0] == pytest.approx(ind.feet_n[0] - 50.0 * lead, abs=1e-6)
        assert ind.feet_ahead_n[1:] == pytest.approx(tuple(ind.feet_n[1:]))
    finally:
        d.close()
