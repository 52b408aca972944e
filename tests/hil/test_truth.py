"""The ground-truth log's storage (pure)."""

import numpy as np
import pytest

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


# ---------------------------------------------------------------- scoring by phase

from hil.sim import DAEMON_STATES as ST  # noqa: E402
from hil.truth import IDX, exits_to_free_flight, phase_figures, phase_masks, pivot_figures  # noqa: E402

DT = 0.002
N_W = np.array([0.0, 0.0, 1.0])  # ceiling normal (NED: from the surface down to the vehicle)


def _push(slip_in=None):
    """A synthetic push: 1 s APPROACH, foot 1 touches at 1.0 s, foot 2 at 1.2 s, foot 3 at
    1.5 s (three loaded: pivot 1.0-1.5 s), ALIGNED until 4.0 s, RELEASING until 5.0 s."""
    t = np.arange(0.0, 6.0, DT)
    d = np.zeros((len(t), len(COLUMNS)))
    d[:, IDX["t"]] = t
    st = np.full(len(t), ST["FREE_FLIGHT"])
    st[(t >= 0.0) & (t < 1.0)] = ST["APPROACH"]
    st[(t >= 1.0) & (t < 1.5)] = ST["CONTACT"]
    st[(t >= 1.5) & (t < 4.0)] = ST["ALIGNED"]
    st[(t >= 4.0) & (t < 5.0)] = ST["RELEASING"]
    d[:, IDX["dstate"]] = st
    for j, t_on in enumerate((1.0, 1.2, 1.5)):
        on = (t >= t_on) & (t < 4.6)
        d[on, IDX[f"fn{j + 1}"]] = 5.0
        d[:, IDX[f"cp{j + 1}x"]] = 0.05 * j
    d[:, IDX["fcz"]] = d[:, [IDX["fn1"], IDX["fn2"], IDX["fn3"]]].sum(axis=1)
    if slip_in is not None:  # foot 1 slides 8 mm along x during the given window
        a, b = slip_in
        m = (t >= a) & (t < b)
        d[m, IDX["cp1x"]] = np.linspace(0.0, 0.008, m.sum())
        d[t >= b, IDX["cp1x"]] = 0.008
        d[m, IDX["fcx"]] = 2.0  # tangential force while it slides
    return t, d


def test_phases_from_ground_truth():
    t, d = _push()
    m = phase_masks(d, ST)
    assert t[m["pivot"]].min() == pytest.approx(1.1) and t[m["pivot"]].max() < 1.5  # impact takes 1.0-1.1 s
    assert t[m["impact"]].min() == pytest.approx(1.0) and m["impact"][(t >= 1.5) & (t < 1.6)].all()
    assert t[m["aligned"]].min() == pytest.approx(1.6) and t[m["aligned"]].max() < 4.0
    assert t[m["release"]].min() == pytest.approx(4.0) and t[m["release"]].max() < 5.0
    assert not (m["pivot"] & m["aligned"]).any()


def test_pivot_time_and_aligned_truth():
    _, d = _push()
    p = pivot_figures(d)
    assert p["pivot_s"] == pytest.approx(0.5) and p["aligned_truth"]
    d[:, IDX["fn3"]] = 0.0  # the third foot never comes down
    p = pivot_figures(d)
    assert p["pivot_s"] is None and not p["aligned_truth"]


@pytest.mark.parametrize(
    ("window", "phase"), [((4.1, 4.5), "release"), ((2.0, 2.5), "aligned"), ((1.3, 1.45), "pivot")]
)
def test_slip_and_mu_are_attributed_to_their_phase(window, phase):
    _, d = _push(slip_in=window)
    f = phase_figures(d, N_W, ST)
    assert f["slip_by_phase_m"][phase] == pytest.approx(0.008, abs=1e-4)
    for other in ("pivot", "aligned", "release"):
        if other != phase:
            assert f["slip_by_phase_m"][other] < 1e-4  # slip elsewhere does not leak in
    assert f["mu_max_by_phase"][phase] == pytest.approx(2.0 / d[d[:, IDX["fcx"]] > 0, IDX["fcz"]].min())


def test_exit_figures_read_the_row_where_free_flight_is_reported():
    t, d = _push()
    d[:, IDX["gap"]] = np.where(t >= 4.0, 0.13, 0.0)
    e = exits_to_free_flight(d, ST["FREE_FLIGHT"], (ST["RELEASING"], ST["ABORTING"]))
    assert e == [{"t": pytest.approx(5.0), "gap_m": pytest.approx(0.13), "feet_touching": 0}]
