"""The paper's Condition-2 experiment in SITL, two seeds each: what the harness
robustly shows, judged by ground truth (docs/validation.md has five seeds and the
full comparison)."""

import json
import math

import pytest

from hil.run import run
from tests.hil.conftest import GRID_SEED, two_at_a_time

pytestmark = pytest.mark.sitl


SEEDS = (GRID_SEED, 2)
NAMES = ("paper-group2", "paper-fref5", "paper-fref20")


def _fly(args):
    name, seed, root = args
    return run(name, seed, root / name)


@pytest.fixture(scope="module")
def by_seed(tmp_path_factory, grid):
    """Every seed's outcomes: the grid's seed (shared with the session), the other flown here
    two at a time."""
    out = {GRID_SEED: {name: grid.outcome(name) for name in NAMES}}
    for seed in SEEDS[1:]:
        root = tmp_path_factory.mktemp(f"paper{seed}")
        with two_at_a_time() as ex:
            out[seed] = dict(zip(NAMES, ex.map(_fly, [(n, seed, root) for n in NAMES])))
    return out


@pytest.fixture(params=SEEDS, ids=[f"seed{s}" for s in SEEDS])
def outcomes(request, by_seed):
    return by_seed[request.param]


def test_group2_aligns_safely(outcomes):
    o = outcomes["paper-group2"]
    assert o["aligned_truth"] and not o["aborted"] and not o["crashed"], o["state_changes"]
    assert o["impact_speed_m_s"] <= 0.3
    assert o["dcc_final_m"] < 0.002  # all three feet down: CC within 2 mm of the surface


def test_5_newton_never_aligns_and_exits_safely(outcomes):
    o = outcomes["paper-fref5"]  # Condition 2 broken on purpose: 5 N against 0.5 N m
    # Judged by ground truth: the daemon may see three feet for a moment, but they never stay loaded.
    assert not o["aligned_truth"] and o["aborted"] and not o["crashed"]
    assert o["final_state"] == "FREE_FLIGHT" and o["feet_touching_at_free_flight"] == 0


def test_20_newton_gives_a_lower_delta_than_5(by_seed):
    """Over the seeds, as the paper's figure: on the stiff round-2 plant one seed alone
    need not show it (seed 2: 20 N realigns on two feet and its delta rises), the mean
    does (docs/validation.md, five seeds: 1.3 at 5 N, 1.06 at 20 N)."""
    assert not any(o["paper-fref20"]["crashed"] for o in by_seed.values())
    hi = sum(o["paper-fref20"]["delta"] for o in by_seed.values()) / len(by_seed)
    lo = sum(o["paper-fref5"]["delta"] for o in by_seed.values()) / len(by_seed)
    assert hi < lo, (hi, lo)


def test_outcome_is_json_clean(outcomes):
    for o in outcomes.values():
        json.dumps(o, allow_nan=False)
        assert all(not (isinstance(v, float) and math.isnan(v)) for v in o.values())


def test_the_paper_quantities_come_from_the_pivot_and_aligned_phases(outcomes):
    o = outcomes["paper-group2"]
    assert set(o["slip_by_phase_m"]) == set(o["mu_max_by_phase"]) == {"impact", "pivot", "aligned", "release"}
    paper = [o["mu_max_by_phase"][p] for p in ("pivot", "aligned") if o["mu_max_by_phase"][p] is not None]
    assert o["mu_max"] == max(paper)
    assert 0.0 < o["max_penetration_m"] < 0.01 and o["pivot_s"] > 0.0
