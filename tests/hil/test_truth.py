"""The ground-truth log's storage (pure)."""

import numpy as np

from hil.truth import COLUMNS, TruthLog


def test_rows_come_back_in_order_across_chunks():
    t = TruthLog(chunk=4)
    for k in range(10):
        t.add(np.full(len(COLUMNS), float(k)))
    assert t.n == 10 and t.data.shape == (10, len(COLUMNS))
    assert t.col("t").tolist() == [float(k) for k in range(10)]


def test_max_rows_keeps_the_newest():
    t = TruthLog(chunk=4, max_rows=8)
    for k in range(30):
        t.add(np.full(len(COLUMNS), float(k)))
    kept = t.col("t").tolist()
    assert kept == [float(k) for k in range(30 - len(kept), 30)] and len(kept) <= 12
    assert t.dropped == 30 - len(kept)
