"""Reading the daemon's push records, and the report they make (its page in a real browser)."""

import json

import pytest

from align_agent.report import read_pushes
from tests.browser import assert_page_complete


def test_a_torn_last_line_is_skipped(tmp_path):
    p = tmp_path / "pushes.jsonl"
    p.write_text(json.dumps({"end_reason": "release"}) + "\n" + '{"t_push": 3.0, "targ')  # killed mid-write
    assert read_pushes(p) == [{"end_reason": "release"}]


def test_no_file_no_pushes(tmp_path):
    assert read_pushes(tmp_path / "missing.jsonl") == [] and read_pushes(None) == []


def test_measurements_give_a_point_table_and_figure(tmp_path):
    import json

    from align_agent.report import make_report

    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "pushes.jsonl").write_text(json.dumps({"target_force_n": 20.0, "end_reason": "release"}) + "\n")
    recs = [
        {
            "index": 1,
            "measured": True,
            "reason": None,
            "force_mean_n": 20.1,
            "force_std_n": 0.07,
            "delta": 0.3,
            "dcc_m": 0.0003,
            "slip_speed_max_m_s": 0.004,
            "settle_s": 1.2,
            "instrument": {"mm": 4.1},
            "position_m": [0.0, 0.0, -2.0],
        },
        {"index": 2, "measured": False, "reason": "not-settled: slip", "position_m": [1.0, 0.0, -2.0]},
    ]
    (logs / "measurements.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    out = make_report(logs, tmp_path / "out")
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "| 1 | yes | - | 20.1 ± 0.07 | 0.3 | 0.3 | 4 | 1.2 |" in md
    assert "| 2 | no | not-settled: slip |" in md
    assert (tmp_path / "out" / "points.png").exists() and "points.png" in out["plots"]
    # The same report as one page: both tables have rows and both plots load in Chromium.
    seen = assert_page_complete(tmp_path / "out" / "index.html", min_images=2, min_tables=2)
    assert {src for src, _, _ in seen["images"]} == {"mu_lim.png", "points.png"}


def test_the_page_check_sees_a_missing_plot(tmp_path):
    """The browser check fails when a plot does not load (a page naming a missing file)."""
    from align_agent.html_page import write_page

    write_page(tmp_path, "# r\n\n| a |\n|---|\n| 1 |\n\n![gone](gone.png)\n", "r")
    with pytest.raises(AssertionError, match="gone.png"):
        assert_page_complete(tmp_path / "index.html", min_images=1, min_tables=1)
