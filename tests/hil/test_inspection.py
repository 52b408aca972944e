"""The mavlink trigger of an inspection push, end to end (the four-point
``inspection-ceiling`` mission itself is judged in test_every_scenario.py, on the run
that file flies anyway)."""

import json
import subprocess
import sys

import pytest
import yaml

from hil.scenario import builtin_dir

pytestmark = pytest.mark.sitl


def _run(tmp_path, scenario):
    out = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, "-m", "hil.cli", "run", "--scenario", str(scenario), "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1]), out


def test_mavlink_relay_trigger_reaches_the_flight_controller(tmp_path):
    raw = yaml.safe_load((builtin_dir() / "inspection-ceiling.yaml").read_text())
    raw["name"] = "inspection-relay"
    raw["config_overrides"]["measure"] = {"trigger": "mavlink", "mavlink": "relay", "relay": 2, "duration": 0.5}
    raw["mission"] = raw["mission"][:7]  # the first point only
    raw["duration"] = 30.0
    scn = tmp_path / "relay.yaml"
    scn.write_text(yaml.safe_dump(raw))
    o, _ = _run(tmp_path, scn)
    (p,) = o["points"]
    assert p["measured"] and p["reason"] is None
    assert [(t["output"], t["value"]) for t in o["fc_triggers"]] == [("relay 2", 1), ("relay 2", 0)]
    on, off = (t["t"] for t in o["fc_triggers"])
    assert off - on == pytest.approx(0.5, abs=0.05)
