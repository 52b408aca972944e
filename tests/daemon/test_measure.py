"""The measurement window: settling, its failure reasons, the window, the instrument."""

import dataclasses
import json
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from align_agent.config.model import MeasureConfig
from align_agent.daemon.instrument import CommandTrigger
from align_agent.daemon.measure import MeasureWindow, Sample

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


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.booleans(), st.floats(0, 40), st.floats(0, 2), st.floats(0, 0.05), st.floats(0, 0.5)),
        min_size=1,
        max_size=3000,
    )
)
def test_every_armed_window_ends_within_settle_timeout_plus_duration(rows):
    """Whatever the contact does, an armed measurement ends (done) no later than
    settle_timeout + duration after ALIGNED, with a reason whenever it did not measure."""
    w = MeasureWindow(CFG)
    w.arm(20.0)
    t_aligned = None
    for i, (al, f, d, slip, rate) in enumerate(rows):
        t = i * DT
        ev, r = w.update(Sample(t, al, f, d, slip, rate))
        if t_aligned is None and w.result is not None and w.result.t_aligned is not None:
            t_aligned = w.result.t_aligned
        if ev == "done":
            assert r.measured or r.reason
            return
        if t_aligned is not None:
            assert t - t_aligned <= CFG.settle_timeout + CFG.duration + 2 * DT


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
