"""Rate limits, skip reports and the unclean-stop marker (pure, plain values)."""

import json

import pytest

from align_agent.daemon.health import RunMarker, SkipReport, Throttle


def test_throttle_allows_a_burst_then_the_rate():
    th = Throttle(rate=5.0, burst=10)
    allowed = sum(th.allow(0.0) for _ in range(100))
    assert allowed == 10 and th.suppressed == 90
    # One second later: five more tokens.
    assert sum(th.allow(1.0) for _ in range(100)) == 5
    # Over 10 s of a 1 kHz flood: burst + rate x time, no more.
    th = Throttle(rate=5.0, burst=10)
    n = sum(th.allow(k * 1e-3) for k in range(10_000))
    assert 10 + 49 <= n <= 10 + 50 + 1


@pytest.mark.parametrize(("rate", "burst"), [(0.0, 10), (-1.0, 10), (5.0, 0)])
def test_throttle_rejects_bad_settings(rate, burst):
    with pytest.raises(ValueError):
        Throttle(rate, burst)


def test_skip_report_names_only_what_grew():
    r = SkipReport()
    assert r.delta({"a": 0, "b": 0}) == ""
    assert r.delta({"a": 3, "b": 0}) == "a +3"
    assert r.delta({"a": 3, "b": 2}) == "b +2"
    assert r.delta({"a": 3, "b": 2}) == ""


def test_run_marker_tells_the_next_run(tmp_path):
    path = tmp_path / "daemon.run"
    first = RunMarker(path)
    assert first.previous is None
    first.write("ALIGNED", 123.0)
    # Killed here: the next run finds the marker and what it said.
    second = RunMarker(path)
    assert second.previous["state"] == "ALIGNED" and second.previous["t"] == 123.0
    second.write("BOOT", 124.0)
    second.clear()
    assert RunMarker(path).previous is None


def test_run_marker_survives_a_torn_file(tmp_path):
    path = tmp_path / "daemon.run"
    path.write_text('{"pid": 12, "sta')
    assert RunMarker(path).previous == {"state": "unknown"}
    path.write_text(json.dumps({"pid": 1, "state": "CONTACT"}))
    assert RunMarker(path).previous["state"] == "CONTACT"


def test_run_marker_in_an_unwritable_place_is_not_fatal(tmp_path):
    m = RunMarker(tmp_path / "missing-dir" / "daemon.run")
    m.write("BOOT", 0.0)  # must not raise
    m.clear()
