"""hil.tilt_ranges judges each campaign from its ground-truth rows alone."""

from hil.tilt_ranges import clear_exit, markdown, summarise, verdict


def _row(**kw):
    base = {
        "status": "ok",
        "aligned_truth": True,
        "aborted": False,
        "abort_reason": None,
        "crashed": False,
        "final_state": "FREE_FLIGHT",
        "feet_touching_at_free_flight": False,
        "gap_at_free_flight_m": 0.13,
        "max_tilt_deg": 5.0,
    }
    return {**base, **kw}


def test_a_clear_exit_needs_free_flight_no_foot_and_the_gap():
    assert clear_exit(_row(), 0.15, 0.8)
    assert not clear_exit(_row(gap_at_free_flight_m=0.11), 0.15, 0.8)  # 0.12 needed
    assert not clear_exit(_row(feet_touching_at_free_flight=True), 0.15, 0.8)
    assert not clear_exit(_row(final_state="FAULT"), 0.15, 0.8)
    assert not clear_exit(_row(gap_at_free_flight_m=None), 0.15, 0.8)


def test_the_counts_and_the_verdict_inside_and_beyond_a_range():
    rows = [
        _row(),
        _row(aligned_truth=False, aborted=True, abort_reason="tilt", max_tilt_deg=13.9),
        _row(aligned_truth=False, aborted=True, abort_reason="slip", gap_at_free_flight_m=0.125),
        {"status": "timeout"},
    ]
    s = summarise(rows, 0.15, 0.8)
    assert (s["runs"], s["failed"], s["aligned_truth"], s["aborted"], s["tilt_aborts"]) == (4, 1, 1, 2, 1)
    assert s["abort_reasons"] == {"slip": 1, "tilt": 1} and s["clear_exits"] == 3
    assert s["max_tilt_deg"] == 13.9 and s["min_exit_gap_m"] == 0.125
    assert not verdict("design-range-beyond", s)  # a failed run
    s = summarise(rows[:3], 0.15, 0.8)
    assert verdict("design-range-beyond", s)  # beyond: a tilt abort that ends clear is right
    assert not verdict("design-range-a", s)  # inside: no tilt abort
    assert verdict("design-range-a", summarise([rows[0], rows[2]], 0.15, 0.8))
    crashed = summarise([_row(crashed=True)], 0.15, 0.8)
    assert crashed["crashed"] == 1 and not verdict("design-range-beyond", crashed)
    # Before the normal is known the tilt abort is tilt-away: inside a range it fails too.
    away = summarise([rows[0], _row(aligned_truth=False, aborted=True, abort_reason="tilt-away")], 0.15, 0.8)
    assert away["tilt_aborts"] == 1 and not verdict("design-range-b", away)


def test_the_table_names_each_plant_and_campaign():
    s = summarise([_row(), _row(aborted=True, abort_reason="tilt")], 0.15, 0.8)
    text = markdown({"python": {"design-range-a": s}}, 2, "abc1234")
    assert "commit abc1234" in text
    assert "| python | `design-range-a` | 2 | 2 | 1 (tilt 1) | 1 | 0 | 0 | 2/2 | 5.0° | 0.130 m | NO |" in text
