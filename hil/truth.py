"""Ground truth: recorded every state tick, saved as ``truth.npz``, and the
outcome figures only the harness can know (DESIGN §5.6)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from align_agent.touchdown import IMPACT_PEAK_S

COLUMNS = (
    "t",
    "px",
    "py",
    "pz",
    "vx",
    "vy",
    "vz",
    "qw",
    "qx",
    "qy",
    "qz",
    "wx",
    "wy",
    "wz",
    "fn1",
    "fn2",
    "fn3",
    "fa1",
    "fa2",
    "fa3",
    "fcx",
    "fcy",
    "fcz",
    "fax",
    "tdx",
    "tdy",
    "tdz",
    "slide1",
    "slide2",
    "slide3",
    "slip1",
    "slip2",
    "slip3",
    "beta",
    "dcc",
    "gap",
    "cp1x",
    "cp1y",
    "cp1z",
    "cp2x",
    "cp2y",
    "cp2z",
    "cp3x",
    "cp3y",
    "cp3z",
    "pen",
    "fp1",
    "fp2",
    "fp3",
    "fps",
    "armed",
    "offboard",
    "crashed",
    "dstate",
)
IDX = {c: i for i, c in enumerate(COLUMNS)}


class TruthLog:
    """Rows of :data:`COLUMNS`, in SI units (``beta`` in rad).

    Stored in fixed chunks, never copied while running: growing by copying
    stalled a real-time harness for over 100 ms at 65,536 rows (the daemon
    rightly called that stale state).  ``max_rows`` keeps only the newest
    chunks (long runs).
    """

    def __init__(self, chunk: int = 1 << 15, max_rows: int | None = None):
        self.chunk = int(chunk)
        self.chunks: list[np.ndarray] = [np.zeros((self.chunk, len(COLUMNS)))]
        self.fill = 0  # rows used in the last chunk
        self.max_rows = max_rows
        self.dropped = 0
        self._data: np.ndarray | None = None

    @property
    def n(self) -> int:
        return (len(self.chunks) - 1) * self.chunk + self.fill

    def add(self, row) -> None:
        if self.fill == self.chunk:
            self.chunks.append(np.zeros((self.chunk, len(COLUMNS))))  # calloc: no copy, no touch
            self.fill = 0
            if self.max_rows is not None and self.n > self.max_rows:
                self.chunks.pop(0)
                self.dropped += self.chunk
        self.chunks[-1][self.fill] = row
        self.fill += 1
        self._data = None

    @property
    def data(self) -> np.ndarray:
        if self._data is None:
            self._data = np.concatenate(self.chunks[:-1] + [self.chunks[-1][: self.fill]])
        return self._data

    def col(self, name: str) -> np.ndarray:
        return self.data[:, IDX[name]]

    def save(self, path: Path, meta: dict) -> None:
        np.savez_compressed(
            path, data=self.data, columns=np.array(COLUMNS), **{k: np.array(v) for k, v in meta.items()}
        )


def outcome_figures(
    log: TruthLog, n_W: np.ndarray | None, slip_limit_m: float = 0.005, normal_min_n: float = 1.0
) -> dict:
    """``slipped``, ``mu_max``, ``impact_speed_m_s``, ``impact_peak_n`` (the largest
    single-foot force within ``IMPACT_PEAK_S`` of the first touch, at any physics step),
    ``impact_peak_sum_n`` (of the three together), ``crashed``, ``max_tilt_deg``,
    ``dcc_final_m``, ``delta`` (ground truth), ``time_first_contact_s``."""
    d = log.data
    out = {
        "slipped": False,
        "mu_max": None,
        "impact_speed_m_s": None,
        "impact_peak_n": None,
        "impact_peak_sum_n": None,
        "crashed": bool(d[:, IDX["crashed"]].any()) if len(d) else False,
        "max_tilt_deg": None,
        "dcc_final_m": None,
        "delta_truth": None,
        "time_first_contact_s": None,
        "slip_max_m": 0.0,
    }
    if not len(d) or n_W is None:
        return out
    slip = d[:, [IDX["slip1"], IDX["slip2"], IDX["slip3"]]]
    out["slip_max_m"] = float(slip.max())
    out["slipped"] = bool(out["slip_max_m"] >= slip_limit_m)
    fc = d[:, [IDX["fcx"], IDX["fcy"], IDX["fcz"]]]
    fn = fc @ n_W
    ft = np.linalg.norm(fc - np.outer(fn, n_W), axis=1)
    loaded = fn > normal_min_n
    if loaded.any():
        out["mu_max"] = float(np.max(ft[loaded] / fn[loaded]))
    feet_fn = d[:, [IDX["fn1"], IDX["fn2"], IDX["fn3"]]]
    touching = (feet_fn > 0).any(axis=1)
    if touching.any():
        k = int(np.argmax(touching))
        out["time_first_contact_s"] = float(d[k, IDX["t"]])
        v = d[max(0, k - 1), [IDX["vx"], IDX["vy"], IDX["vz"]]]
        out["impact_speed_m_s"] = float(abs(v @ n_W))
        t = d[:, IDX["t"]]
        win = (t >= t[k]) & (t <= t[k] + IMPACT_PEAK_S)
        out["impact_peak_n"] = float(d[win][:, [IDX["fp1"], IDX["fp2"], IDX["fp3"]]].max())
        out["impact_peak_sum_n"] = float(d[win, IDX["fps"]].max())
        out["max_tilt_deg"] = float(math.degrees(np.nanmax(d[touching, IDX["beta"]])))
        out["dcc_final_m"] = dcc_final(d, touching)
    out["delta_truth"] = delta_over(d, loaded, normal_min_n)
    return out


def exits_to_free_flight(d: np.ndarray, free_flight: int, exit_states: tuple[int, ...]) -> list[dict]:
    """Each time the daemon reports FREE_FLIGHT right after an exit state: sim time, the
    tip-circle centre's gap to the surface (m, along its normal) and the feet touching
    (ground truth, the row where FREE_FLIGHT is first seen)."""
    st = d[:, IDX["dstate"]]
    out = []
    for k in np.flatnonzero((st[1:] == free_flight) & np.isin(st[:-1], exit_states)) + 1:
        fn = d[k, [IDX["fn1"], IDX["fn2"], IDX["fn3"]]]
        gap = d[k, IDX["gap"]]
        out.append(
            {
                "t": float(d[k, IDX["t"]]),
                "gap_m": float(gap) if np.isfinite(gap) else None,
                "feet_touching": int((fn > 0).sum()),
            }
        )
    return out


FOOT_LOADED_N = 0.5  # a foot carries load (ground truth) at or above this
ALIGNED_HOLD_S = 1.0  # three feet loaded this long, continuously: aligned by ground truth


def pivot_figures(d: np.ndarray) -> dict:
    """``pivot_s``: s from the first touch to three feet loaded (None if never);
    ``aligned_truth``: every foot loaded continuously for ``ALIGNED_HOLD_S`` at some point.
    Ground truth only, independent of what the daemon reports."""
    out = {"pivot_s": None, "aligned_truth": False}
    if not len(d):
        return out
    fn = d[:, [IDX["fn1"], IDX["fn2"], IDX["fn3"]]]
    t = d[:, IDX["t"]]
    touch = (fn > 0).any(axis=1)
    loaded = (fn >= FOOT_LOADED_N).all(axis=1)
    if touch.any():
        k0 = int(np.argmax(touch))
        after = np.flatnonzero(loaded[k0:])
        if len(after):
            out["pivot_s"] = float(t[k0 + after[0]] - t[k0])
    # Longest run of consecutive loaded rows.
    edges = np.diff(np.concatenate(([0], loaded.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    for a, b in zip(starts, ends):
        if t[b - 1] - t[a] >= ALIGNED_HOLD_S:
            out["aligned_truth"] = True
            break
    return out


CLAIM_CONFIRMED_SHARE = 0.98  # of the daemon's ALIGNED time with three feet truly loaded


def claim_figures(d: np.ndarray, aligned_state: int) -> dict:
    """Is the daemon's ALIGNED true?  ``aligned_truth_share``: the share of the rows the
    daemon reported ALIGNED on which every true foot load was at least ``FOOT_LOADED_N``;
    ``claim_confirmed``: that share is at least :data:`CLAIM_CONFIRMED_SHARE`.  Both None
    when the daemon never said ALIGNED (rows are state ticks: a share of rows is of time)."""
    if not len(d):
        return {"aligned_truth_share": None, "claim_confirmed": None}
    said = d[:, IDX["dstate"]] == aligned_state
    if not said.any():
        return {"aligned_truth_share": None, "claim_confirmed": None}
    fn = d[said][:, [IDX["fn1"], IDX["fn2"], IDX["fn3"]]]
    share = float((fn >= FOOT_LOADED_N).all(axis=1).mean())
    return {"aligned_truth_share": share, "claim_confirmed": share >= CLAIM_CONFIRMED_SHARE}


PHASES = ("impact", "pivot", "aligned", "release")
IMPACT_S = 0.1  # s after each touchdown that count as the impact


def _runs(mask: np.ndarray):
    """(start, end) of each run of True in ``mask``."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))


def phase_masks(d: np.ndarray, states: dict) -> dict[str, np.ndarray]:
    """Rows of each push phase, from ground truth (the daemon's state only marks where a
    push starts, APPROACH, and where its release or abort starts, RELEASING/ABORTING):

    - ``pivot``: from the first touch until all three feet are loaded (``FOOT_LOADED_N``);
    - ``aligned``: from then until the release starts;
    - ``release``: from the release (or abort) start until the push ends (FREE_FLIGHT,
      IDLE or FAULT reported);
    - ``impact``: the first ``IMPACT_S`` after each foot's touchdown, outside the release
      (those rows leave ``pivot`` and ``aligned``).
    """
    n = len(d)
    out = {p: np.zeros(n, dtype=bool) for p in PHASES}
    if not n:
        return out
    t = d[:, IDX["t"]]
    st = d[:, IDX["dstate"]]
    fn = d[:, [IDX["fn1"], IDX["fn2"], IDX["fn3"]]]
    touch = (fn > 0).any(axis=1)
    loaded = (fn >= FOOT_LOADED_N).all(axis=1)
    approach = st == states["APPROACH"]
    exiting = np.isin(st, (states["RELEASING"], states["ABORTING"]))
    ended = np.isin(st, (states["IDLE"], states["FREE_FLIGHT"], states["FAULT"]))
    in_push = [states[k] for k in ("APPROACH", "CONTACT", "ALIGNED", "RELEASING", "ABORTING")]
    starts = np.flatnonzero(approach & ~np.concatenate(([False], np.isin(st[:-1], in_push))))
    for a in starts:
        after = np.flatnonzero(ended[a:])
        b = a + int(after[0]) if len(after) else n
        r_rel = np.flatnonzero(exiting[a:b])
        r = a + int(r_rel[0]) if len(r_rel) else b
        out["release"][r:b] = True
        k = np.flatnonzero(touch[a:r])
        if len(k):
            k0 = a + int(k[0])
            kl = np.flatnonzero(loaded[k0:r])
            k1 = k0 + int(kl[0]) if len(kl) else r
            out["pivot"][k0:k1] = True
            out["aligned"][k1:r] = True
        for j in range(3):
            on = fn[a:b, j] > 0
            for s, _ in _runs(on):
                i0 = a + int(s)
                win = (t >= t[i0]) & (t < t[i0] + IMPACT_S)
                win[:a] = False
                win[b:] = False
                out["impact"] |= win & ~out["release"]
    out["pivot"] &= ~out["impact"]
    out["aligned"] &= ~out["impact"]
    return out


def phase_figures(d: np.ndarray, n_W: np.ndarray | None, states: dict, normal_min_n: float = 1.0) -> dict:
    """Per phase (:func:`phase_masks`): ``slip_by_phase_m``, the largest net displacement
    along the surface of a touching foot's contact point since its touchdown or the
    phase's start, whichever is later; ``mu_max_by_phase``, the largest tangential/normal
    ratio of the total contact force while its normal part exceeds ``normal_min_n``.
    None where the phase has no such rows."""
    slip = dict.fromkeys(PHASES)
    mu = dict.fromkeys(PHASES)
    if not len(d) or n_W is None:
        return {"slip_by_phase_m": slip, "mu_max_by_phase": mu}
    masks = phase_masks(d, states)
    fn = d[:, [IDX["fn1"], IDX["fn2"], IDX["fn3"]]]
    fc = d[:, [IDX["fcx"], IDX["fcy"], IDX["fcz"]]]
    f_n = fc @ n_W
    f_t = np.linalg.norm(fc - np.outer(f_n, n_W), axis=1)
    for p, m in masks.items():
        ok = m & (f_n > normal_min_n)
        if ok.any():
            mu[p] = float(np.max(f_t[ok] / f_n[ok]))
        worst = None
        for j in range(3):
            cp = d[:, [IDX[f"cp{j + 1}x"], IDX[f"cp{j + 1}y"], IDX[f"cp{j + 1}z"]]]
            for s, e in _runs(m & (fn[:, j] > 0)):
                disp = cp[s:e] - cp[s]
                disp -= np.outer(disp @ n_W, n_W)
                v = float(np.sqrt((disp * disp).sum(axis=1)).max())
                worst = v if worst is None else max(worst, v)
        slip[p] = worst
    return {"slip_by_phase_m": slip, "mu_max_by_phase": mu}


def force_tracking(d: np.ndarray, n_W: np.ndarray | None, states: dict, f_ref: float | None) -> dict:
    """Ground-truth contact force along the surface normal over the ``aligned`` phase:
    ``force_aligned_mean_n`` and ``force_aligned_rms_err_n`` against ``f_ref`` (N); None
    without that phase, a surface or a target."""
    out = {"force_aligned_mean_n": None, "force_aligned_rms_err_n": None}
    if not len(d) or n_W is None or f_ref is None:
        return out
    m = phase_masks(d, states)["aligned"]
    if not m.any():
        return out
    f_n = d[m][:, [IDX["fcx"], IDX["fcy"], IDX["fcz"]]] @ n_W
    out["force_aligned_mean_n"] = float(f_n.mean())
    out["force_aligned_rms_err_n"] = float(np.sqrt(np.mean((f_n - f_ref) ** 2)))
    return out


def delta_over(d: np.ndarray, mask: np.ndarray, min_axis_n: float = 1.0) -> float | None:
    """The paper's delta over the rows in ``mask``: per-foot load cells against
    ``S_ref = |f_axis| / 3``, ``f_axis`` from the F/T sensor (rows below ``min_axis_n`` skipped)."""
    fa = d[:, [IDX["fa1"], IDX["fa2"], IDX["fa3"]]]
    f_axis = np.abs(d[:, IDX["fax"]])
    ok = mask & (f_axis > min_axis_n)
    if not ok.any():
        return None
    e = fa[ok] / (f_axis[ok, None] / 3.0) - 1.0
    return float(np.mean(np.sqrt(np.mean(e * e, axis=0))))


def dcc_final(d: np.ndarray, mask: np.ndarray, window_s: float = 1.0) -> float | None:
    """Median d_CC (m) over the last ``window_s`` of the rows in ``mask``."""
    if not mask.any():
        return None
    t = d[:, IDX["t"]]
    vals = d[mask & (t >= t[mask].max() - window_s), IDX["dcc"]]
    vals = vals[np.isfinite(vals)]
    return float(np.median(vals)) if len(vals) else None
