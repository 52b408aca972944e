"""Reading the daemon's push records (pure file parsing)."""

import json

from align_agent.report import read_pushes


def test_a_torn_last_line_is_skipped(tmp_path):
    p = tmp_path / "pushes.jsonl"
    p.write_text(json.dumps({"end_reason": "release"}) + "\n" + '{"t_push": 3.0, "targ')  # killed mid-write
    assert read_pushes(p) == [{"end_reason": "release"}]


def test_no_file_no_pushes(tmp_path):
    assert read_pushes(tmp_path / "missing.jsonl") == [] and read_pushes(None) == []
