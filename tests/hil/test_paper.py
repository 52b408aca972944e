"""The paper's Condition-2 experiment in SITL, one seed each: what the harness
robustly shows (docs/validation.md has several seeds and the full comparison)."""

import json
import math

import pytest

from hil.run import run

pytestmark = pytest.mark.sitl


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    root = tmp_path_factory.mktemp("paper")
    return {name: run(name, 1, root / name) for name in ("paper-group2", "paper-fref5", "paper-fref20")}


def test_group2_aligns_safely(outcomes):
    o = outcomes["paper-group2"]
    assert o["aligned"] and not o["aborted"] and not o["crashed"]
    assert o["impact_speed_m_s"] <= 0.3
    assert o["dcc_final_m"] < 0.002  # all three feet down: CC within 2 mm of the surface


def test_5_newton_never_aligns_and_exits_safely(outcomes):
    o = outcomes["paper-fref5"]  # Condition 2 broken on purpose: 5 N against 0.5 N m
    assert not o["aligned"] and o["aborted"] and not o["crashed"]
    assert o["final_state"] == "FREE_FLIGHT"


def test_20_newton_aligns_with_lower_delta_than_5(outcomes):
    hi, lo = outcomes["paper-fref20"], outcomes["paper-fref5"]
    assert hi["aligned"] and not hi["crashed"]
    assert hi["delta"] < lo["delta"]


def test_outcome_is_json_clean(outcomes):
    for o in outcomes.values():
        json.dumps(o, allow_nan=False)
        assert all(not (isinstance(v, float) and math.isnan(v)) for v in o.values())
