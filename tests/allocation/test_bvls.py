"""The bounded least-squares solver against scipy on generic problems."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from align_agent.allocation.bvls import bvls


@pytest.mark.parametrize(("rows", "cols"), [(6, 6), (6, 8), (6, 12), (10, 4)])
def test_matches_scipy(rows, cols):
    rng = np.random.default_rng(rows * 100 + cols)
    for _ in range(200):
        M = rng.normal(size=(rows, cols))
        b = rng.normal(size=rows) * 5
        lo = rng.uniform(-1, 0, cols)
        hi = lo + rng.uniform(0.1, 2, cols)
        x = bvls(M, b, lo, hi)
        ref = lsq_linear(M, b, bounds=(lo, hi), method="bvls", tol=1e-12).x
        assert np.all(x >= lo) and np.all(x <= hi)
        c, c_ref = np.sum((M @ x - b) ** 2), np.sum((M @ ref - b) ** 2)
        assert c <= c_ref * (1 + 1e-7) + 1e-9
