"""``align-agent qgc-actions``: QGroundControl's MavlinkActions format, and the shipped file current."""

import json
from pathlib import Path

from align_agent.cli import main
from align_agent.cli.qgc_actions import actions
from align_agent.load import load_config
from align_agent.wire import COMPONENT, Cmd

SHIPPED = Path(__file__).resolve().parents[2] / "firmware_params" / "qgc" / "align-actions.json"


def test_the_format_qgroundcontrol_reads():
    doc = actions(load_config("paper-hex"))
    assert doc["version"] == 1 and doc["fileType"] == "MavlinkActions"
    for a in doc["actions"]:
        assert set(a) <= {"label", "description", "mavCmd", "compId"} | {f"param{i}" for i in range(1, 8)}
        assert a["label"] and a["description"] and a["compId"] == COMPONENT and a["mavCmd"] in set(Cmd)
    by = {a["label"]: a for a in doc["actions"]}
    assert by["Align: engage"]["param1"] == 1.0 and by["Align: disengage"]["param1"] == 0.0
    assert by["Align: push 20 N"]["param1"] == 20.0 and by["Align: push and measure"]["param4"] == 1.0
    assert all(a["param1"] <= 40.0 for a in doc["actions"] if a["mavCmd"] == Cmd.PUSH)  # limits.max_force


def test_the_shipped_file_is_what_the_command_writes(tmp_path):
    out = tmp_path / "a.json"
    assert main(["qgc-actions", "--config", "paper-hex", "--out", str(out)]) == 0
    assert json.loads(out.read_text()) == json.loads(SHIPPED.read_text())
