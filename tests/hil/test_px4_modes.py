"""Both output modes flown end to end: the daemon as a process, the fake as the PX4
it claims to be, over UDP and over a pty serial link; scored from ground truth."""

import json
import subprocess
import sys

import pytest

from .conftest import start_daemon

pytestmark = pytest.mark.sitl


def _run(tmp_path, fc, transport, scenario="paper-group2"):
    out = tmp_path / f"{fc}-{transport}"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "hil.cli",
            "run",
            "--scenario",
            scenario,
            "--fc",
            fc,
            "--transport",
            transport,
            "--out",
            str(out),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1]), out


@pytest.mark.parametrize("transport", ["pty"])  # UDP: test_mavsdk4.py, the bench smoke, docs/validation.md
def test_attitude_thrust_on_px4_115_aligns_and_exits_clear(tmp_path, transport):
    o, out = _run(tmp_path, "px4-1.15", transport)
    assert o["fc"] == "px4-1.15" and o["transport"] == transport
    assert o["setpoints_received"] > 1000 and o["setpoints_ignored"] == 0
    assert not o["crashed"], o["crash_reason"]
    assert o["aligned_truth"] and o["slipped"] is False
    assert o["force_aligned_rms_err_n"] < 2.0
    assert o["gap_at_free_flight_m"] >= 0.8 * o["backoff_m"] and o["feet_touching_at_free_flight"] == 0
    # the daemon chose the mode from the parameter file it verifies
    assert "fc_output: attitude_thrust" in (out / "daemon.yaml").read_text()


def test_actuator_controls_reach_nothing_on_px4_115(tmp_path):
    """A daemon told to stream actuator controls to a current PX4: every setpoint is
    ignored (no handler), OFFBOARD is never entered, and nothing crashes."""
    import yaml

    from hil.scenario import load_scenario, with_firmware
    from hil.sim import Harness

    scn = with_firmware(load_scenario("paper-group2"), "px4-1.15")
    h = Harness(scn, out_dir=tmp_path)
    try:
        cfg_path = h.write_daemon_config(tmp_path / "daemon.yaml", log_dir=str(tmp_path / "logs"))
        raw = yaml.safe_load(cfg_path.read_text())
        raw["links"]["fc_output"] = "actuator_controls"
        cfg_path.write_text(yaml.safe_dump(raw))
        d = start_daemon(cfg_path, tmp_path / "logs")
        try:
            h.run(duration=3.0, stop=lambda: False)
        finally:
            d.terminate()
            d.wait(timeout=20)
        fig = h.figures()
        assert fig["setpoints_ignored"] > 100 and fig["setpoints_received"] == 0
        assert not fig["crashed"]
    finally:
        h.close()


def test_odometry_over_a_serial_link_gets_the_budgets_rate_and_the_daemon_says_so(tmp_path):
    """ODOMETRY asked for at 500 Hz on 921600 baud: PX4's budget (MAV_1_RATE of the served
    file) streams it slower; the daemon controls at that rate, measures it, warns once, and
    counts as lost exactly the frames the fake's TX buffer dropped before a frame that got
    through (none on a quiet machine; beside a second load the daemon is sometimes away
    long enough for the buffer to fill, and a run may end before the next frame fits)."""
    import yaml

    from align_agent.params import read_params
    from hil.link_budget import LinkBudget
    from hil.links import mavlink2 as mav
    from hil.params import default_params_dir
    from hil.scenario import builtin_dir

    raw = yaml.safe_load((builtin_dir() / "paper-group2.yaml").read_text())
    raw["name"] = "paper-group2-odometry"
    raw.setdefault("config_overrides", {}).setdefault("links", {})["fc_state"] = "odometry"
    raw["mission"] = raw["mission"][:2]  # arm, offboard: streaming is what is measured
    raw["duration"] = 8.0
    scn = tmp_path / "scn.yaml"
    scn.write_text(yaml.safe_dump(raw))
    served = read_params(default_params_dir() / "px4-v1.15-paper-hex.params")
    budget = LinkBudget("serial", int(served["SER_TEL2_BAUD"].value), int(served["MAV_1_RATE"].value))
    hz = 500.0 * budget.rate_mult({mav.MAVLINK_MSG_ID_ODOMETRY: 0.002, mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0})
    assert hz < 450.0  # ODOMETRY at 500 Hz does not fit this link
    o, out = _run(tmp_path, "px4-1.15", "pty", scenario=str(scn))
    assert o["link"]["kind"] == "serial" and o["link"]["state_hz"] == pytest.approx(hz, abs=0.5)
    status = json.loads((out / "daemon" / "daemon.json").read_text())
    assert status["state_rate_hz"] == pytest.approx(hz, rel=0.05)
    assert status["state_lost"] == o["link"]["tx_dropped_frames"] - o["link"]["tx_dropped_last"]
    assert "state stream at" in (out / "daemon.stderr").read_text()  # said once, when first measured
    assert not o["crashed"]
