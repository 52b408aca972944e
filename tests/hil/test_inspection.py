"""The inspection mission end to end: the faceted ceiling, a measurement window per
point, the command trigger's fake instrument, scored against ground truth."""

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


def test_inspection_ceiling_measures_each_point_or_says_why(tmp_path):
    o, out = _run(tmp_path, "inspection-ceiling")
    pts = o["points"]
    assert [p["index"] for p in pts] == [1, 2, 3, 4]
    assert [p["facet"] for p in pts] == [0, 1, 2, 3]  # a different plane under each point
    for p in pts:
        assert p["measured"] or p["reason"], p
        assert p["settle_s"] is not None and p["settle_s"] > 0.3
    # The fake instrument fails point 3 (--fail 3); the others are measured.
    assert pts[2]["measured"] is False and pts[2]["reason"].startswith("instrument: exit 3")
    for p in (pts[0], pts[1], pts[3]):
        assert p["measured"] and p["instrument"]["index"] == p["index"]
        # ground truth over the window: all three feet loaded, the force at the target
        assert p["truth_three_feet"] is True
        assert p["truth_force_mean_n"] == pytest.approx(20.0, abs=1.0)
        assert abs(p["force_mean_n"] - p["truth_force_mean_n"]) < 1.0
    assert not o["crashed"] and o["mission_failures"] == []
    for e in o["exits"]:
        assert e["feet_touching"] == 0 and e["gap_m"] >= 0.8 * o["backoff_m"]
    recs = [json.loads(x) for x in (out / "daemon" / "measurements.jsonl").read_text().splitlines()]
    assert len(recs) == 4 and all(len(r["feet_mean_n"]) == 3 for r in recs if r["measured"])
    pushes = [json.loads(x) for x in (out / "daemon" / "pushes.jsonl").read_text().splitlines()]
    assert [p["measurement"]["measured"] for p in pushes] == [p["measured"] for p in pts]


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
