"""The loop's timing figures: histogram quantiles, pause warnings (rate-limited, with
what the wake-up did), GC pauses counted, and the IO worker's order and errors."""

import gc
import threading

import pytest

from align_agent.daemon.io_worker import IoWorker
from align_agent.daemon.timing import EDGES_MS, Histogram, LoopTiming


def test_histogram_quantiles_are_bin_edges_and_the_max_is_exact():
    h = Histogram()
    for _ in range(990):
        h.add(0.08)  # bin (0.05, 0.1]
    for _ in range(10):
        h.add(3.7)  # bin (3, 5]
    assert h.quantile(0.5) == 0.1 and h.quantile(0.99) == 0.1 and h.quantile(0.999) == 5.0
    h.add(250.0)  # beyond the last edge
    assert h.max_ms == 250.0 and h.quantile(1.0) == 250.0
    assert h.above(1.0) == 11 and h.n == 1001
    assert len(h.as_dict()["counts"]) == len(EDGES_MS) + 1


def test_a_pause_warns_once_per_interval_and_names_what_the_wake_up_did():
    t = LoopTiming(warn_ms=5.0, warn_every_s=10.0)
    assert t.wake_done(0.0, 0.002, "cycle") is None  # 2 ms: no pause
    w = t.wake_done(1.0, 1.012, "cycle, state change")
    assert w is not None and "12.0 ms" in w and "state change" in w
    assert t.wake_done(2.0, 2.020, "cycle") is None  # within 10 s of the last warning
    assert t.pauses == 2 and t.slowest[0]["ms"] == pytest.approx(20.0)
    assert t.wake_done(12.0, 12.006, "timers") is not None
    assert t.window_max() == pytest.approx(20.0) and t.window_max() == 0.0  # since the last read
    t.gc.close()


def test_gc_pauses_are_counted_by_generation():
    t = LoopTiming()
    gc.collect(2)
    d = t.gc.as_dict()
    assert d["collections"][2] >= 1 and d["max_ms"][2] > 0.0
    t.gc.reset()
    assert t.gc.as_dict()["collections"] == [0, 0, 0]
    t.gc.close()


def test_io_worker_runs_in_order_off_the_callers_thread_and_counts_errors():
    io = IoWorker()
    seen, threads = [], []
    gate = threading.Event()
    io.submit(gate.wait, 5.0)  # a stuck disk: submit still returns at once
    for k in range(5):
        io.submit(lambda k=k: (seen.append(k), threads.append(threading.get_ident())))
    io.submit(lambda: 1 / 0)
    assert seen == []
    gate.set()
    assert io.drain()
    assert seen == [0, 1, 2, 3, 4] and threading.get_ident() not in threads
    assert io.errors == 1 and "division" in io.last_error
    io.close()


@pytest.mark.parametrize("n", [1, 3])
def test_drain_waits_for_everything_queued(n):
    io = IoWorker()
    out = []
    for k in range(n):
        io.submit(out.append, k)
    assert io.drain() and out == list(range(n))
    io.close()
