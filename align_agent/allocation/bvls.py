"""Bounded-variable least squares, active-set (Lawson-Hanson / Stark-Parker).

Solves ``min ||M x - b||^2  s.t.  lo <= x <= hi`` for the small problems of
control allocation (n <= 24), warm-started from a previous solution.  Pure
numpy; no allocation of anything larger than the problem.
"""

from __future__ import annotations

import numpy as np


def bvls(
    M: np.ndarray,
    b: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    x0: np.ndarray | None = None,
    max_iter: int | None = None,
    tol: float = 1e-10,
) -> np.ndarray:
    """Return the bounded least-squares solution ``x``.

    ``x0`` (clipped into the box) is the starting point; variables it leaves
    on a bound start in the bound set.  Terminates when the KKT conditions
    hold to ``tol`` (scaled by ``|M|``) or after ``max_iter`` iterations
    (default ``4 n + 10``), returning the best feasible point found.
    """
    n = M.shape[1]
    x = np.clip(0.5 * (lo + hi) if x0 is None else x0, lo, hi)
    span = hi - lo
    eps = 1e-12 * np.maximum(span, 1.0)
    free = (x > lo + eps) & (x < hi - eps)
    scale = max(1.0, float(np.abs(M).max())) ** 2 * max(1.0, float(np.abs(b).max()))
    gtol = tol * scale
    if max_iter is None:
        max_iter = 4 * n + 10
    for _ in range(max_iter):
        if free.any():
            Mf = M[:, free]
            r = b - M[:, ~free] @ x[~free]
            z = np.linalg.lstsq(Mf, r, rcond=None)[0]
            xf = x[free]
            lof, hif = lo[free], hi[free]
            out = (z < lof) | (z > hif)
            if out.any():
                # Step from the feasible point towards z up to the first bound.
                d = z - xf
                with np.errstate(divide="ignore", invalid="ignore"):
                    alpha_lo = np.where(d < 0, (lof - xf) / d, np.inf)
                    alpha_hi = np.where(d > 0, (hif - xf) / d, np.inf)
                alpha = float(np.clip(np.min(np.minimum(alpha_lo, alpha_hi)), 0.0, 1.0))
                xf = xf + alpha * d
                idx = np.flatnonzero(free)
                at_lo = xf <= lof + eps[free]
                at_hi = xf >= hif - eps[free]
                xf = np.where(at_lo, lof, np.where(at_hi, hif, xf))
                x[idx] = xf
                hit = at_lo | at_hi
                if not hit.any():  # numerical corner: force the worst offender out
                    hit[int(np.argmax(np.maximum(lof - z, z - hif)))] = True
                free[idx[hit]] = False
                continue
            x[free] = z
        # KKT check on the bound variables.
        g = M.T @ (M @ x - b)
        at_lo = (~free) & (x <= lo + eps)
        viol = np.where(at_lo, -g, 0.0) + np.where((~free) & ~at_lo, g, 0.0)
        j = int(np.argmax(viol))
        if viol[j] <= gtol:
            return x
        free[j] = True
    return x
