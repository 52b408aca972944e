"""The ground-station side of an inspection: the Python client and ``gcs inspect``
against the harness and the daemon as processes; the shipped example, run as a user runs
it; the daemon finishing a measurement alone when the ground station goes away."""

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from align_agent.client import GroundStation
from align_agent.config.model import MeasureConfig
from align_agent.wire import S

from .conftest import start_daemon

pytestmark = pytest.mark.sitl

ROOT = Path(__file__).resolve().parents[2]


def _daemon(h, tmp_path):
    return start_daemon(h["daemon_config"], tmp_path / "logs")


def _inspect(mission):
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "align_agent.cli",
            "gcs",
            "--connect",
            "udpout:127.0.0.1:9",
            "inspect",
            "--mission",
            str(mission),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_example_flies_the_mission_and_reports_each_point(serve, tmp_path):
    """The shipped example on the first two points of its mission, the fake instrument
    told to fail the second."""
    import yaml

    from hil.scenario import builtin_dir

    mission = yaml.safe_load((ROOT / "examples" / "inspection-ceiling.mission.yaml").read_text())
    mission["points"] = mission["points"][:2]
    short = tmp_path / "two.yaml"
    short.write_text(yaml.safe_dump(mission))
    scn = yaml.safe_load((builtin_dir() / "inspection-ceiling.yaml").read_text())
    cmd = scn["config_overrides"]["measure"]["command"]
    cmd[cmd.index("--fail") + 1] = "2"
    scn_path = tmp_path / "inspection-fail-2.yaml"
    scn_path.write_text(yaml.safe_dump(scn))
    h = serve(str(scn_path))
    d = _daemon(h, tmp_path)
    try:
        r = subprocess.run(
            [
                sys.executable,
                str(ROOT / "examples" / "inspect_ceiling.py"),
                "--connect",
                h["gcs_url"],
                "--mission",
                str(short),
                "--report",
                str(tmp_path / "report"),
            ],
            capture_output=True,
            text=True,
            timeout=400,
        )
    finally:
        d.terminate()
        d.wait(timeout=30)
    h.stop()
    # The fake instrument fails the second measurement: exit 1, and why.
    assert r.returncode == 1, r.stdout + r.stderr[-2000:]
    pts = json.loads((tmp_path / "report" / "points.json").read_text())
    assert [p["name"] for p in pts] == ["facet-0", "facet-1"]
    assert [p["measured"] for p in pts] == [True, False]
    assert pts[1]["reason"].startswith("instrument: exit 3")
    # Settled means held for measure.settle_time after ALIGNED (the text carries 2 decimals).
    assert pts[0]["force_mean_n"] == pytest.approx(20.0, abs=1.0)
    assert pts[0]["settle_s"] >= MeasureConfig().settle_time - 0.005
    assert "1/2 points measured" in r.stdout
    assert "| facet-1 | no | instrument: exit 3" in (tmp_path / "report" / "points.md").read_text()


def test_an_invalid_mission_exits_2_naming_the_key(tmp_path):
    bad = tmp_path / "m.yaml"
    bad.write_text("points:\n  - {position: [0, 0, -2]}\n  - {position: [9, 0, -2]}\n")
    r = _inspect(bad)
    assert r.returncode == 2 and "points[1].position" in r.stderr and "Traceback" not in r.stderr
    bad.write_text("points:\n  - {position: [0, 0], force: 20}\n")
    r = _inspect(bad)
    assert r.returncode == 2 and "points[0].position" in r.stderr


def test_the_daemon_finishes_the_measurement_when_the_ground_station_goes_away(serve, tmp_path):
    h = serve("inspection-ceiling")
    d = _daemon(h, tmp_path)
    try:
        with GroundStation(h["gcs_url"]) as gs:
            assert gs.wait_state(S.IDLE, timeout=20) == S.IDLE
            assert gs.arm().accepted and gs.offboard().accepted
            assert gs.wait_state(S.FREE_FLIGHT, timeout=10) == S.FREE_FLIGHT
            # settle at the stand-off first (after take-over the hover is still settling)
            assert gs.setpoint(0.0, 0.0, -2.0).accepted and gs.wait_position((0.0, 0.0, -2.0), 0.05, 15.0)
            assert gs.enable().accepted
            assert gs.until_not_busy(lambda: gs.push(20.0, measure=True)).accepted
        # the ground station is gone: nothing more is sent
        records = tmp_path / "logs" / "measurements.jsonl"
        end = time.monotonic() + 120
        while time.monotonic() < end and not (records.exists() and records.read_text().strip()):
            time.sleep(0.5)
        (rec,) = [json.loads(x) for x in records.read_text().splitlines()]
        assert rec["measured"] and rec["reason"] is None, rec
        with GroundStation(h["gcs_url"]) as later:
            assert later.wait_state(S.FREE_FLIGHT, timeout=30) == S.FREE_FLIGHT  # released by itself
    finally:
        d.terminate()
        d.wait(timeout=30)
    figures = h.stop()
    assert not figures["crashed"]
