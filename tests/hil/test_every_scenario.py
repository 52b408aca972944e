"""Every scenario the harness ships, flown once in lockstep on each plant (the harness's
own with the daemon as a process, MuJoCo on the core stack) and judged by ground truth: no
run crashes, and every time the daemon reports FREE_FLIGHT after a release or an abort no
foot touches and the tip circle is at least 80 % of ``sequence.backoff`` from the surface.

The runs are the session's grid (``tests/hil/conftest.py``), flown two at a time, up front."""

import json

import pytest

from align_agent.daemon.state_machine import BACKOFF_FRACTION
from hil.scenario import ENGINES, builtin_names
from tests.hil.conftest import HAVE_MUJOCO

pytestmark = pytest.mark.sitl

# Scenarios that push: each must leave its push through an exit the harness sees.
NO_SURFACE = {"no-surface"}
NO_MUJOCO = "the MuJoCo plant needs align-agent[mujoco] (pip install mujoco; the [test] extra brings it)"


def _plants():
    """Both plants as parameters; the MuJoCo one skipped, with the reason, where it is not installed."""
    return [
        pytest.param(p, marks=pytest.mark.skipif(p == "mujoco" and not HAVE_MUJOCO, reason=NO_MUJOCO)) for p in ENGINES
    ]


@pytest.fixture
def outcomes(grid):
    return grid


def _outcome(grid, name, plant="python"):
    return grid.outcome(name, plant)


@pytest.mark.parametrize("plant", _plants())
@pytest.mark.parametrize("name", builtin_names())
def test_no_scenario_crashes_and_every_exit_ends_clear(outcomes, name, plant):
    o = _outcome(outcomes, name, plant)
    assert not o["crashed"], o["crash_reason"]
    assert o["control_cycles"], "the daemon never controlled"
    if name in NO_SURFACE:
        return
    assert o["exits"], f"no exit to FREE_FLIGHT seen: {o['state_changes']}"
    for e in o["exits"]:
        assert e["feet_touching"] == 0, e
        assert e["gap_m"] >= BACKOFF_FRACTION * o["backoff_m"], e
    assert o["final_state"] == "FREE_FLIGHT"


def test_the_inclined_end_effector_aligns_and_comes_back(outcomes):
    o = _outcome(outcomes, "incline-45")
    assert o["aligned_truth"] and o["aligned"] and not o["aborted"], o["state_changes"]  # ground truth too


@pytest.mark.parametrize("plant", _plants())
def test_the_wall_push_aligns_by_ground_truth_and_comes_back_clear(outcomes, plant):
    """wall-hex's tip circle is sized by Condition 2 with the lateral force at its 0.6 m
    boom (``contact.lateral_force_max``, docs/mujoco.md): the push aligns by ground truth,
    the daemon's ALIGNED is confirmed by it, and the release ends clear of the wall."""
    o = _outcome(outcomes, "wall", plant)
    assert not o["crashed"] and not o["aborted"] and o["final_state"] == "FREE_FLIGHT", o["state_changes"]
    assert o["aligned_truth"] and o["aligned"] and o["claim_confirmed"], o["state_changes"]
    assert o["gap_at_free_flight_m"] >= BACKOFF_FRACTION * o["backoff_m"]


def test_a_push_that_tips_the_vehicle_aborts_by_name_and_ends_clear(outcomes):
    o = _outcome(outcomes, "paper-unsafe-c2-strong")
    assert o["aborted"] and o["abort_reason"], o["state_changes"]
    assert not o["crashed"] and o["gap_at_free_flight_m"] >= BACKOFF_FRACTION * o["backoff_m"]


@pytest.mark.parametrize("plant", _plants())
def test_a_push_that_turns_off_its_feet_aborts_tilt_away_long_before_the_face(outcomes, plant):
    """paper-tip-off: on one foot the vehicle turns away from its other feet.  The tilt from
    the approach axis lets it reach 23 deg (1.9 deg short of the EE face) before ``tilt``;
    ``tilt-away`` must stop it under the 15 deg ``limits.max_tilt_deg``, and it ends clear."""
    o = _outcome(outcomes, "paper-tip-off", plant)
    assert o["aborted"] and o["abort_reason"] == "tilt-away", o["state_changes"]
    assert o["max_tilt_deg"] < 15.0
    assert not o["crashed"] and o["gap_at_free_flight_m"] >= BACKOFF_FRACTION * o["backoff_m"]


def test_inspection_ceiling_measures_each_point_or_says_why(outcomes):
    """The faceted ceiling, a measurement window per point, the command trigger's fake
    instrument (it fails point 3), scored against ground truth."""
    o = _outcome(outcomes, "inspection-ceiling")
    out = outcomes.dir("inspection-ceiling")
    pts = o["points"]
    assert [p["index"] for p in pts] == [1, 2, 3, 4]
    assert [p["facet"] for p in pts] == [0, 1, 2, 3]  # a different plane under each point
    for p in pts:
        assert p["measured"] or p["reason"], p
        assert p["settle_s"] is not None and p["settle_s"] > 0.3
    # The fake instrument fails point 3 (--fail 3); the others are measured.
    assert pts[2]["measured"] is False and pts[2]["reason"].startswith("instrument: exit 3")
    for p in (pts[0], pts[1], pts[3]):
        assert p["measured"] and p["instrument"]["index"] == p["index"]
        # ground truth over the window: all three feet loaded, the force at the target
        assert p["truth_three_feet"] is True
        assert p["truth_force_mean_n"] == pytest.approx(20.0, abs=1.0)
        assert abs(p["force_mean_n"] - p["truth_force_mean_n"]) < 1.0
    assert not o["crashed"] and o["mission_failures"] == []
    for e in o["exits"]:
        assert e["feet_touching"] == 0 and e["gap_m"] >= 0.8 * o["backoff_m"]
    recs = [json.loads(x) for x in (out / "daemon" / "measurements.jsonl").read_text().splitlines()]
    assert len(recs) == 4 and all(len(r["feet_mean_n"]) == 3 for r in recs if r["measured"])
    pushes = [json.loads(x) for x in (out / "daemon" / "pushes.jsonl").read_text().splitlines()]
    assert [p["measurement"]["measured"] for p in pushes] == [p["measured"] for p in pts]


@pytest.mark.parametrize("plant", _plants())
def test_a_wall_push_without_rotor_headroom_is_refused_and_handover_holds(outcomes, plant):
    """20 N against the wall is inside limits.max_force and both conditions, but leaves the
    busiest rotor about 3 % of its range: DENIED by the daemon process, with the largest
    force it would take. The vehicle then waits 10 s in HANDOVER at zero force: by ground
    truth no foot touches and the tip drifts less than 20 mm towards the wall (a model error
    along the released axis once crept it into the wall). The default push follows."""
    import numpy as np

    from hil.sim import DAEMON_STATES
    from hil.truth import IDX

    o = _outcome(outcomes, "wall-envelope", plant)
    assert len(o["denials"]) == 1, o["denials"]
    why = o["denials"][0]
    assert why.startswith("PUSH denied: 20.0 N leaves rotor") and "limits.control_margin 12 %: at most" in why
    approaches = [s for s in o["state_changes"] if s.startswith("HANDOVER -> APPROACH")]
    assert approaches and all(s.endswith("push 13.0 N") for s in approaches)
    d = np.load(outcomes.dir("wall-envelope", plant) / "truth.npz")["data"]
    hand = d[:, IDX["dstate"]] == DAEMON_STATES["HANDOVER"]
    assert hand.sum() * 0.002 > 10.0
    feet = d[hand][:, [IDX["fn1"], IDX["fn2"], IDX["fn3"]]]
    assert (feet == 0.0).all()
    gap = d[hand, IDX["gap"]]
    assert gap[0] - gap.min() < 0.02, f"crept {1000 * (gap[0] - gap.min()):.1f} mm towards the wall"


@pytest.mark.parametrize("plant", _plants())
def test_a_saturation_abort_ends_clear_with_a_bounded_command(outcomes, plant):
    """The push envelope switched off and 20 N asked: the rotors saturate at the wall, the
    push aborts for saturation and ends clear without capsize; over the whole flight the
    commanded wrench stays within the rotors' reach on top of hover (force components
    under 2 m g, torques under 1.05 x the reach), never a demand that grows with the error."""
    import numpy as np

    from align_agent.allocation.envelope import wrench_reach
    from align_agent.daemon.tlog import ALIGN_LAYOUT
    from align_agent.geometry import GRAVITY_M_S2
    from align_agent.report import read_align_rows
    from align_agent.vehicle import build
    from hil.scenario import load_scenario

    o = _outcome(outcomes, "wall-saturation", plant)
    assert o["abort_reason"] == "saturation", o["state_changes"]
    assert not o["crashed"] and o["final_state"] == "FREE_FLIGHT"
    cfg = load_scenario("wall-saturation").config
    model = build(cfg)
    below, above = wrench_reach(model)
    tlog = sorted((outcomes.dir("wall-saturation", plant) / "daemon").glob("*.tlog"))[-1]
    rows = read_align_rows(tlog, ALIGN_LAYOUT)
    forces = np.column_stack([rows[k] for k in ("wa_fx", "wa_fy", "wa_fz")])
    torques = np.column_stack([rows[k] for k in ("wa_tx", "wa_ty", "wa_tz")])
    assert len(forces) > 1000
    assert np.abs(forces).max() < 2.0 * model.mass * GRAVITY_M_S2
    assert (np.abs(torques) <= 1.05 * np.maximum(below, above)[3:]).all()


@pytest.mark.parametrize("plant", _plants())
def test_the_hold_under_twice_the_disturbance_is_truly_aligned(outcomes, plant):
    """Group 2 under 0.4 N m band-limited: with the feet as feedback, every moment the daemon
    says ALIGNED all three true foot loads are at least 0.5 N (>= 98 % of the time), and the
    push's own figures agree: it stayed ALIGNED and its least-loaded foot kept a share."""
    o = _outcome(outcomes, "paper-group2-tau04", plant)
    assert o["aligned"] and o["aligned_truth"] and not o["aborted"], o["state_changes"]
    assert o["claim_confirmed"], o["aligned_truth_share"]
    pushes = [json.loads(x) for x in (outcomes.dir("paper-group2-tau04", plant) / "daemon" / "pushes.jsonl").open()]
    p = pushes[-1]
    assert p["aligned_share"] > 0.95 and p["foot_min_share_p5"] > 0.1, p


@pytest.mark.parametrize("plant", _plants())
def test_touchdowns_stay_in_the_feet_range_and_the_daemon_sees_them(outcomes, plant):
    """Every shipped scenario that touches, by ground truth: the first 0.3 s after the first
    touch never put more than feet.max_force_n on a foot, and the demo's (paper-group2)
    stays under 2.5 x its 20 N push. The daemon's impact speed (the largest approach speed
    just before it detected the contact) is within 20 % of the true one."""
    for name in sorted(set(builtin_names()) - NO_SURFACE):
        o = _outcome(outcomes, name, plant)
        if o["impact_peak_n"] is None:
            continue
        assert o["impact_peak_n"] <= 100.0, (name, o["impact_peak_n"])
        if name == "paper-group2":
            assert o["impact_peak_n"] <= 2.5 * o["target_force_n"], o["impact_peak_n"]
        v, vd = o["impact_speed_m_s"], o["impact_speed_daemon_m_s"]
        if vd is not None:
            assert abs(vd - v) <= 0.2 * v, (name, v, vd)
