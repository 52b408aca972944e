"""Bounded-variable least squares, active-set (Lawson-Hanson / Stark-Parker).

Solves ``min ||M x - b||^2  s.t.  lo <= x <= hi`` for the small problems of
control allocation (n <= 24), warm-started from a previous solution.  It
works on the normal equations ``G = M^T M``, ``c = M^T b`` formed once, and
keeps the bookkeeping in Python lists: for n = 6 that is several times
faster than masked numpy operations, and this runs inside the control cycle.
"""

from __future__ import annotations

import math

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
    hold to ``tol`` (relative to ``|M| |b|``) or after ``max_iter`` iterations
    (default ``4 n + 10``), returning the best feasible point found.
    """
    n = M.shape[1]
    lo_l, hi_l = lo.tolist(), hi.tolist()
    start = [0.5 * (a + h) for a, h in zip(lo_l, hi_l)] if x0 is None else np.asarray(x0, dtype=float).tolist()
    x = [a if v < a else (h if v > h else v) for v, a, h in zip(start, lo_l, hi_l)]
    eps = [1e-12 * max(h - lo_, 1.0) for lo_, h in zip(lo_l, hi_l)]
    free = [lo_l[i] + eps[i] < x[i] < hi_l[i] - eps[i] for i in range(n)]
    G = M.T @ M
    c = M.T @ b
    # The gradient M^T (M x - b) scales with |M| |b|.
    gtol = tol * max(1.0, float(np.abs(M).max())) * max(1.0, float(np.abs(b).max()))
    if max_iter is None:
        max_iter = 4 * n + 10
    xa = np.array(x)
    for _ in range(max_iter):
        F = [i for i in range(n) if free[i]]
        if F:
            if len(F) == n:  # nothing on a bound: the whole system, no indexing
                Gf, rhs = G, c
            else:
                # Row then column selection: two small takes, where np.ix_ costs more than the solve.
                Bd = [i for i in range(n) if not free[i]]
                GF = G[F]
                Gf = GF[:, F]
                rhs = c[F] - GF[:, Bd] @ xa[Bd]
            z = _solve(Gf, rhs, len(F) > M.shape[0])
            if _step_to_bound(F, z, x, free, lo_l, hi_l, eps):
                xa = np.array(x)
                continue
            for k, i in enumerate(F):
                x[i] = z[k]
            xa = np.array(x)
        j = _most_violating((G @ xa - c).tolist(), x, free, lo_l, eps, gtol)
        if j < 0:
            return xa
        free[j] = True
    return xa


def _step_to_bound(F, z, x, free, lo_l, hi_l, eps) -> bool:
    """Step the free variables ``F`` from the feasible ``x`` towards ``z`` up to the first
    bound, moving the variables that reach one into the bound set; False (``x`` untouched)
    when ``z`` itself is inside the box."""
    alpha, hit = 1.0, -1
    for k, i in enumerate(F):
        zi = z[k]
        if zi < lo_l[i]:
            a = (lo_l[i] - x[i]) / (zi - x[i])
        elif zi > hi_l[i]:
            a = (hi_l[i] - x[i]) / (zi - x[i])
        else:
            continue
        if a < alpha:
            alpha, hit = a, i
    if hit < 0:
        return False
    alpha = max(0.0, alpha)
    for k, i in enumerate(F):
        xi = x[i] + alpha * (z[k] - x[i])
        if xi <= lo_l[i] + eps[i]:
            x[i], free[i] = lo_l[i], False
        elif xi >= hi_l[i] - eps[i]:
            x[i], free[i] = hi_l[i], False
        else:
            x[i] = xi
    if free[hit]:  # rounding kept it inside: put it on its bound
        free[hit] = False
        x[hit] = lo_l[hit] if z[F.index(hit)] < lo_l[hit] else hi_l[hit]
    return True


def _most_violating(g, x, free, lo_l, eps, gtol) -> int:
    """KKT on the bound variables (gradient ``g``): the one that most wants to move into
    the box by more than ``gtol``, or -1 when none does."""
    worst, j = gtol, -1
    for i in range(len(g)):
        if free[i]:
            continue
        v = -g[i] if x[i] <= lo_l[i] + eps[i] else g[i]
        if v > worst:
            worst, j = v, i
    return j


def _solve(Gf: np.ndarray, r: np.ndarray, rank_deficient: bool) -> list[float]:
    """Solve the normal equations of the free set; the minimum-norm solution
    (SVD) when there are more free variables than wrench rows (redundant rotor
    sets) or the system is singular."""
    if not rank_deficient:
        try:
            z = np.linalg.solve(Gf, r).tolist()
            if all(map(math.isfinite, z)):
                return z
        except np.linalg.LinAlgError:
            pass
    return np.linalg.lstsq(Gf, r, rcond=None)[0].tolist()
