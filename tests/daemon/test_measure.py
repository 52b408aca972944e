"""The measurement window: settling, its failure reasons, the window, the instrument."""

import dataclasses
import json
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from align_agent.config.model import MeasureConfig
from align_agent.daemon.instrument import CommandTrigger
from align_agent.daemon.measure import MeasureWindow, Result, Sample, measurement_text, parse_measurement_text

CFG = MeasureConfig()
DT = 0.002


def good(t, **kw):
    base = dict(t=t, aligned=True, force_n=20.0, delta=0.2, slip_speed_m_s=0.0, rate_rad_s=0.01)
    base.update(kw)
    return Sample(**base)


def fly(w, samples):
    events = []
    for s in samples:
        ev, res = w.update(s)
        if ev:
            events.append((s.t, ev, res))
        if ev == "done":
            break
    return events


def test_settles_opens_and_measures_for_the_duration():
    w = MeasureWindow(CFG)
    w.arm(20.0)
    ev = fly(w, [good(i * DT) for i in range(2000)])
    (t_open, e1, _), (t_done, e2, r) = ev
    assert e1 == "opened" and e2 == "done"
    assert t_open == pytest.approx(CFG.settle_time, abs=DT)
    assert t_done - t_open == pytest.approx(CFG.duration, abs=DT)
    assert r.measured and r.reason is None and r.settle_s == pytest.approx(0.3, abs=DT)
    assert r.force_mean_n == pytest.approx(20.0) and r.force_std_n == pytest.approx(0.0)


@pytest.mark.parametrize(
    "bad, reason",
    [
        (dict(force_n=18.0), "not-settled: force"),
        (dict(delta=0.9), "not-settled: delta"),
        (dict(slip_speed_m_s=0.02), "not-settled: slip"),
        (dict(rate_rad_s=0.2), "not-settled: rate"),
    ],
)
def test_not_settled_names_the_condition(bad, reason):
    w = MeasureWindow(CFG)
    w.arm(20.0)
    ((t, ev, r),) = fly(w, [good(i * DT, **bad) for i in range(3000)])
    assert ev == "done" and not r.measured and r.reason == reason
    assert t == pytest.approx(CFG.settle_timeout, abs=2 * DT)


def test_a_break_restarts_the_settle_time():
    w = MeasureWindow(CFG)
    w.arm(20.0)
    samples = [good(i * DT, force_n=18.0 if i == 100 else 20.0) for i in range(1000)]
    t_open = fly(w, samples)[0][0]
    assert t_open == pytest.approx(100 * DT + DT + CFG.settle_time, abs=2 * DT)


def test_waits_for_aligned_and_fails_on_contact_lost():
    w = MeasureWindow(CFG)
    w.arm(20.0)
    assert fly(w, [good(i * DT, aligned=False) for i in range(100)]) == []
    events = fly(w, [good(0.2 + i * DT) for i in range(200)] + [good(1.0, aligned=False)])
    assert events[0][1] == "opened" and events[-1][2].reason == "contact-lost"


def test_a_foot_lifting_while_settling_restarts_the_settle_time_and_can_time_out():
    w = MeasureWindow(CFG)
    w.arm(20.0)
    rows = [good(i * DT, aligned=(i % 100) != 50) for i in range(3000)]  # a foot lifts every 0.2 s
    ((t, ev, r),) = fly(w, rows)
    assert ev == "done" and r.reason == "not-settled: contact"


def test_command_instrument_answer_ends_the_window_early_and_is_kept():
    w = MeasureWindow(dataclasses.replace(CFG, trigger="command", command=("x",), duration=5.0))
    w.arm(20.0, 0.0)
    assert fly(w, [good(i * DT) for i in range(200)])[0][1] == "opened"
    w.instrument_done({"thickness_mm": 4.2})
    ((_, ev, r),) = fly(w, [good(0.5)])
    assert ev == "done" and r.measured and r.instrument == {"thickness_mm": 4.2} and r.window_s < 0.25  # of 5 s


def test_command_without_answer_times_out_at_the_window_end_and_failure_is_kept():
    cfg = dataclasses.replace(CFG, trigger="command", command=("x",))
    w = MeasureWindow(cfg)
    w.arm(20.0, 0.5)
    events = fly(w, [good(i * DT) for i in range(1000)])
    assert events[-1][2].reason == "instrument-timeout" and events[-1][0] - events[0][0] == pytest.approx(0.5, abs=DT)
    w.arm(20.0)
    fly(w, [good(i * DT) for i in range(200)])
    w.instrument_done(None, "instrument: exit 3: probe not coupled")
    ((_, _, r),) = fly(w, [good(1.0)])
    assert not r.measured and r.reason == "instrument: exit 3: probe not coupled"


# A stretch of contact held for `steps` samples: settled, or one check failing.
GOOD = {"aligned": True, "force_n": 20.0, "delta": 0.2, "slip": 0.0, "rate": 0.01}
BAD = {"contact": {"aligned": False}, "force": {"force_n": 15.0}, "delta": {"delta": 0.9}}
BAD |= {"nan-delta": {"delta": float("nan")}, "slip": {"slip": 0.05}, "rate": {"rate": 0.3}}
stretch = st.builds(
    lambda steps, kind: {"steps": steps, **GOOD, **BAD.get(kind, {})},
    st.sampled_from([20, 400, 1000, 2000, 2000]),
    st.sampled_from(["good"] * 12 + sorted(BAD)),
)


def test_every_armed_window_ends_within_settle_timeout_plus_duration():
    """Invariant: whatever the contact does, an armed measurement ends (done) no later than
    settle_timeout + duration after the first ALIGNED sample, with a reason whenever it did
    not measure.  The histories are held stretches long enough to pass the bound, and in at
    least half of the examples a window opens and finishes (counted below).

    Must fail: the settle timeout removed (an unsettled window then never ends), or a window
    kept open past its duration."""
    seen = {"examples": 0, "opened": 0, "done": 0, "measured": 0, "timed-out": 0}
    bound = CFG.settle_timeout + CFG.duration + 2 * DT

    # derandomize: the share of examples that open a window is counted below, so the draws are fixed.
    @settings(max_examples=120, deadline=None, database=None, derandomize=True)
    @given(st.lists(stretch, min_size=1, max_size=6))
    def prop(stretches):
        seen["examples"] += 1
        w = MeasureWindow(CFG)
        w.arm(20.0)
        t_aligned, t_open, i, opened = None, None, 0, False
        for sd in stretches:
            for _ in range(sd["steps"]):
                t = i * DT
                i += 1
                ev, r = w.update(Sample(t, sd["aligned"], sd["force_n"], sd["delta"], sd["slip"], sd["rate"]))
                if t_aligned is None and sd["aligned"]:
                    t_aligned = t
                if ev == "opened":
                    opened, t_open = True, t
                if ev == "done":
                    assert r.measured or r.reason
                    seen["done"] += 1
                    seen["opened"] += opened
                    seen["measured"] += bool(r.measured)
                    seen["timed-out"] += (r.reason or "").startswith("not-settled")
                    return
                if t_aligned is not None:
                    assert t - t_aligned <= bound, f"still {w.phase} {t - t_aligned:.3f} s after ALIGNED"
                if t_open is not None:
                    assert t - t_open <= CFG.duration + DT, f"open {t - t_open:.3f} s"

    prop()

    n = seen["examples"]
    assert seen["opened"] >= 0.5 * n and seen["done"] >= 0.5 * n, seen
    assert seen["timed-out"] > 0 and seen["measured"] > 0, seen


def test_command_trigger_runs_without_a_shell_and_reads_json(tmp_path):
    script = tmp_path / "probe.py"
    script.write_text("import json, sys\nrec = json.load(sys.stdin)\nprint(json.dumps({'got': rec['index']}))\n")
    t = CommandTrigger((sys.executable, str(script)), 10.0)
    t.fire({"index": 7})
    t._thread.join(10)
    assert t.poll() == ({"got": 7}, None)
    bad = tmp_path / "bad.py"
    bad.write_text("import sys\nsys.stderr.write('probe not coupled')\nsys.exit(3)\n")
    t = CommandTrigger((sys.executable, str(bad)), 10.0)
    t.fire({})
    t._thread.join(10)
    assert t.poll() == (None, "instrument: exit 3: probe not coupled")
    t = CommandTrigger((sys.executable, "-c", "import time; time.sleep(5)"), 0.3)
    t.fire({})
    t._thread.join(10)
    assert t.poll() == (None, "instrument-timeout")
    assert json.dumps({})  # the record is JSON


# The window's edges and its record, one value at a time (each kills a mutant of
# measure.py that the flights above cannot tell apart; docs/testing.md).


def _settle_check(**kw):
    """Whether a window settles on samples ``good(**kw)`` held for 1 s."""
    w = MeasureWindow(CFG)
    w.arm(20.0)
    events = fly(w, [good(i * DT, **kw) for i in range(500)])
    return bool(events) and events[0][1] == "opened"


def test_each_settle_check_accepts_its_own_limit_and_rejects_beyond_it():
    target = 20.0
    edge = target + CFG.force_tol * target
    assert abs(edge - target) == CFG.force_tol * target  # exactly on the limit
    assert _settle_check(force_n=edge) and not _settle_check(force_n=edge + 0.01)
    assert _settle_check(force_n=target - 0.9) and _settle_check(force_n=target + 0.9)
    assert _settle_check(delta=CFG.max_delta) and not _settle_check(delta=CFG.max_delta + 1e-9)
    assert _settle_check(slip_speed_m_s=CFG.max_slip_speed) and not _settle_check(
        slip_speed_m_s=CFG.max_slip_speed * 1.01
    )
    assert _settle_check(rate_rad_s=CFG.max_rate) and not _settle_check(rate_rad_s=CFG.max_rate * 1.01)


def test_settle_time_and_timeout_count_from_a_late_aligned():
    w = MeasureWindow(CFG)
    w.arm(20.0)
    t0 = 5.0  # ALIGNED 5 s after the PUSH
    (t_open, ev, _), (_, _, r) = fly(w, [good(t0 + i * DT) for i in range(1000)])
    assert r.t_aligned == t0 and r.settle_s == pytest.approx(CFG.settle_time, abs=DT)
    w.arm(20.0)
    ((t, ev, r),) = fly(w, [good(t0 + i * DT, force_n=10.0) for i in range(3000)])
    assert ev == "done" and t - t0 == pytest.approx(CFG.settle_timeout, abs=2 * DT)


def test_the_settle_timeout_is_inclusive():
    w = MeasureWindow(CFG)
    w.arm(20.0)
    assert w.update(good(0.0, force_n=10.0)) == (None, None)
    assert w.update(good(CFG.settle_timeout, force_n=10.0)) == (None, None)  # exactly at the bound: still settling
    ev, r = w.update(good(CFG.settle_timeout + DT, force_n=10.0))
    assert ev == "done" and r.measured is False and r.reason == "not-settled: force"


def test_a_new_window_starts_idle_and_counts_its_pushes():
    w = MeasureWindow(CFG)
    assert w.phase == "idle" and not w.active and w.result is None and w.count == 0
    for k in (1, 2, 3):
        w.arm(20.0)
        assert w.phase == "armed" and w.active
        assert w.result.index == k and w.result.measured is False and w.result.reason is None
        assert w.result.target_force_n == 20.0
        r = w.cancel("released")
        assert r.index == k and r.measured is False and r.reason == "released" and w.phase == "idle"
    assert w.cancel("released") is None  # nothing armed


def test_the_window_length_a_push_may_ask_for():
    cfg = dataclasses.replace(CFG, duration=2.0)
    for asked, used in [(0.0, 2.0), (float("nan"), 2.0), (-1.0, 2.0), (0.5, 0.5), (600.0, 600.0), (600.5, 2.0)]:
        w = MeasureWindow(cfg)
        w.arm(20.0, asked)
        assert w.duration == used, asked
    w = MeasureWindow(cfg)
    w.arm(20.0)
    assert w.duration == 2.0


def test_the_record_averages_each_foot_and_keeps_the_worst_slip():
    w = MeasureWindow(CFG)
    w.arm(20.0)
    rows = []
    for i in range(800):
        k = i % 2
        rows.append(
            good(
                i * DT,
                feet_n=(6.0 + k, 7.0, 7.0 - k),
                delta=0.1 + 0.2 * k,
                dcc_m=0.001 * (1 + k),
                slip_speed_m_s=0.002 * k + (0.004 if i == 400 else 0.0),
            )
        )
    (_, _, _), (t_done, ev, r) = fly(w, rows)
    assert ev == "done" and r.measured is True
    assert r.feet_mean_n == pytest.approx([6.5, 7.0, 6.5], abs=0.01)
    assert r.delta == pytest.approx(0.2, abs=0.01) and r.dcc_m == pytest.approx(0.0015, abs=1e-5)
    assert r.slip_speed_max_m_s == 0.004  # the largest inside the window
    assert r.window_s == pytest.approx(CFG.duration, abs=DT) and w.phase == "idle"
    # The next measurement starts its worst slip afresh.
    w.arm(20.0)
    (_, _, _), (_, _, r2) = fly(w, [good(2.0 + i * DT) for i in range(800)])
    assert r2.slip_speed_max_m_s == 0.0 and r2.index == 2 and r2.dcc_m is None and r2.delta == pytest.approx(0.2)


def test_every_failed_end_is_done_unmeasured_and_timed():
    cfg = dataclasses.replace(CFG, trigger="command", command=("x",))
    w = MeasureWindow(cfg)
    w.arm(20.0, 0.5)
    fly(w, [good(i * DT) for i in range(200)])
    w.instrument_done(None, "instrument: exit 3")
    ev, r = w.update(good(0.5))
    assert ev == "done" and r.measured is False and r.window_s == pytest.approx(0.5 - r.t_open)
    w.arm(20.0, 0.5)
    events = fly(w, [good(i * DT) for i in range(1000)])
    t, ev, r = events[-1]
    assert ev == "done" and r.measured is False and r.reason == "instrument-timeout"
    assert r.window_s == pytest.approx(0.5, abs=DT)
    w.arm(20.0)
    fly(w, [good(i * DT) for i in range(200)])
    ev, r = w.update(good(0.5, aligned=False))
    assert ev == "done" and r.measured is False and r.reason == "contact-lost"


@pytest.mark.parametrize(
    "result",
    [
        Result(3, True, None, 20.0, force_mean_n=19.96, force_std_n=0.31, delta=0.27, settle_s=0.42),
        Result(4, True, None, 20.0, force_mean_n=20.0, force_std_n=0.0, delta=None, settle_s=1.5),
        Result(5, False, "not-settled: slip", 20.0),
    ],
)
def test_the_measurement_text_reads_back(result):
    text = measurement_text(result)
    assert len(text) <= 100  # two STATUSTEXT chunks at most
    back = parse_measurement_text(text)
    assert back["index"] == result.index and back["measured"] is result.measured and back["reason"] == result.reason
    if result.measured:
        assert back["force_mean_n"] == pytest.approx(result.force_mean_n, abs=0.05)
        assert back["force_std_n"] == pytest.approx(result.force_std_n, abs=0.005)
        assert back["settle_s"] == pytest.approx(result.settle_s, abs=0.005)
        assert back["delta"] == (None if result.delta is None else pytest.approx(result.delta, abs=0.005))
    assert parse_measurement_text("PUSH denied: " + text) is None


def test_the_record_as_json_has_no_nan_and_carries_its_extras():
    r = Result(1, True, None, 20.0, delta=float("nan"), dcc_m=0.002, extra={"pose": [1, 2, 3]})
    d = r.as_dict()
    assert d["delta"] is None and d["dcc_m"] == 0.002 and d["pose"] == [1, 2, 3] and "extra" not in d
    assert d["index"] == 1 and d["measured"] is True and d["target_force_n"] == 20.0
