"""End to end: ``align-agent demo`` and ``align-hil run`` as a user runs them."""

import json
import os
import subprocess
import sys

import pytest

from tests.browser import assert_page_complete

pytestmark = pytest.mark.sitl

OUTCOME_KEYS = {
    "scenario",
    "seed",
    "aligned",
    "time_to_aligned_s",
    "slip_detected",
    "aborted",
    "abort_reason",
    "final_state",
    "crashed",
    "delta",
    "delta_aligned",
    "dcc_final_m",
    "mu_max",
    "slipped",
    "impact_speed_m_s",
    "impact_peak_n",
    "impact_peak_sum_n",
    "impact_peak_daemon_n",
    "max_tilt_deg",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
    "control_cycles",
    "missed_cycles",
}


def test_demo_pushes_and_writes_plots(tmp_path):
    out = tmp_path / "demo"
    r = subprocess.run(
        [sys.executable, "-m", "align_agent.cli", "demo", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "aligned: True" in r.stdout
    for png in ("force_feet_state.png", "mu_lim.png", "mu_dcc.png"):
        assert (out / png).stat().st_size > 10_000
    outcome = json.loads((out / "run" / "outcome.json").read_text())
    assert outcome.keys() >= OUTCOME_KEYS
    assert outcome["aligned"] and not outcome["crashed"] and outcome["final_state"] == "FREE_FLIGHT"
    assert outcome["impact_speed_m_s"] <= 0.3
    # The touchdown the feet survive: within the sensor's range and 2.5 x the 20 N push.
    assert outcome["impact_peak_n"] <= min(100.0, 2.5 * outcome["target_force_n"]), outcome["impact_peak_n"]
    assert "peak" in r.stdout
    assert outcome["control_cycles"] > 3000
    # The tlog reads back to its end with pymavlink.
    from pymavlink import mavutil

    tlog = next((out / "run" / "daemon").glob("*.tlog"))
    conn = mavutil.mavlink_connection(str(tlog), dialect="common")
    n, types = 0, set()
    while (m := conn.recv_match()) is not None:
        n, types = n + 1, types | {m.get_type()}
    assert n > 10_000 and {"ODOMETRY", "SET_ACTUATOR_CONTROL_TARGET", "DEBUG_FLOAT_ARRAY", "STATUSTEXT"} <= types
    summary = (out / "summary.md").read_text()
    assert "| 1 | 20 |" in summary
    # The same report as one page in Chromium: the push table has its row, all three plots load.
    seen = assert_page_complete(out / "index.html", min_images=3, min_tables=1)
    assert seen["tables"][0] == 1


def test_push_into_air_aborts_with_no_contact(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "hil.cli", "run", "--scenario", "no-surface", "--out", str(tmp_path / "r"), "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    o = json.loads(r.stdout)
    assert o.keys() >= OUTCOME_KEYS
    assert o["aborted"] and o["abort_reason"] == "no-contact"
    assert not o["crashed"] and o["final_state"] == "FREE_FLIGHT"
    assert os.path.exists(tmp_path / "r" / "truth.npz")
