"""The PUSH interlocks and the tilt limit, at their boundaries and with their exact words
(``check`` and the ground station print them; the mutation run asked for each)."""

import dataclasses
import math

import numpy as np
import pytest

from align_agent import conditions as cond
from align_agent.allocation.envelope import PushEnvelope
from align_agent.daemon.interlocks import (
    com_lever,
    condition2_torque,
    envelope_denial,
    push_denial,
    push_parameter,
    tilt_limit,
)
from align_agent.load import load_config
from align_agent.vehicle import build

PAPER = load_config("paper-hex")


def _with(cfg, section, **kw):
    return dataclasses.replace(cfg, **{section: dataclasses.replace(getattr(cfg, section), **kw)})


@pytest.mark.parametrize("force", [0.0, -1.0, math.nan, math.inf])
def test_a_force_that_is_not_positive_and_finite_is_named_so(force):
    assert push_denial(PAPER, force).startswith("PUSH denied: force must be > 0 N")


def test_a_small_positive_force_meets_condition_2_not_the_positivity_check():
    assert push_denial(PAPER, 0.5) == "PUSH denied: Condition 2 needs >= 19.4 N, asked 0.5 N"


def test_max_force_itself_is_allowed_and_a_hair_more_is_not():
    top = PAPER.limits.max_force
    assert push_denial(PAPER, top) is None
    assert push_denial(PAPER, top + 1e-9) == f"PUSH denied: {top + 1e-9:.1f} N exceeds limits.max_force {top:.1f} N"


def test_push_parameter_at_its_upper_bound_and_defaults():
    assert push_parameter(40.0, 20.0, "force", "N", 40.0, "limits.max_force") == (40.0, None)
    assert push_parameter(0.0, 20.0, "force", "N", 40.0, "limits.max_force") == (20.0, None)
    assert push_parameter(math.nan, 20.0, "force", "N", 40.0, "limits.max_force") == (20.0, None)
    assert push_parameter(40.5, 20.0, "force", "N", 40.0, "limits.max_force") == (
        None,
        "PUSH denied: force 40.5 N exceeds limits.max_force 40",
    )
    assert push_parameter(-2.0, 20.0, "ramp", "N/s", 200.0, "force.max_ramp") == (
        None,
        "PUSH denied: ramp must be > 0 N/s (0 = default), asked -2",
    )


def test_the_envelope_denial_names_the_rotor_its_share_and_the_margin():
    cfg = load_config("wall-hex")
    env = PushEnvelope(build(cfg), cfg.limits.control_margin)
    room = env.headroom(np.eye(3), 20.0)
    why = envelope_denial(env, np.eye(3), 20.0, cfg.limits.max_force)
    best = env.max_force(np.eye(3), cfg.limits.max_force)
    assert why == (
        f"PUSH denied: 20.0 N leaves rotor {room.rotor} {max(0.0, room.share) * 100:.0f} % of its range, "
        f"limits.control_margin 12 %: at most {best:.1f} N at this attitude"
    )
    assert envelope_denial(env, np.eye(3), 0.9 * best, cfg.limits.max_force) is None


def test_the_tilt_limit_and_what_sets_it():
    lim, why = tilt_limit(PAPER)  # mu_S 0.6: the feet slide first
    expected = cond.max_beta_for_friction(0.6, 1.0) - math.radians(PAPER.limits.tilt_margin_deg)
    assert lim == pytest.approx(expected) and why == "Condition 1 at eta 1 (contact.mu_s) less limits.tilt_margin_deg"
    grippy = _with(PAPER, "contact", mu_s=1.2)
    assert tilt_limit(grippy) == (math.radians(15.0), "limits.max_tilt_deg")
    unsafe = _with(PAPER, "interlocks", allow_unsafe=True)
    assert tilt_limit(unsafe) == (math.radians(15.0), "limits.max_tilt_deg (interlocks.allow_unsafe)")
    slippery = _with(_with(PAPER, "contact", mu_s=0.01), "limits", tilt_margin_deg=20.0)
    assert tilt_limit(slippery)[0] == 0.0  # never negative


def test_condition_2_at_push_counts_the_lateral_forces_moment_at_the_coms_lever():
    wall = load_config("wall-hex")
    assert com_lever(wall) == pytest.approx(0.6) and com_lever(PAPER) == pytest.approx(0.3)
    bare = _with(wall, "contact", lateral_force_max=0.0)
    assert condition2_torque(bare) == pytest.approx(wall.contact.tau_d_max)
    assert push_denial(bare, 12.0) is None  # the paper's condition alone: 11.6 N
    wide = _with(bare, "contact", lateral_force_max=0.9)
    assert condition2_torque(wide) == pytest.approx(wall.contact.tau_d_max + 0.6 * 0.9)
    need = cond.min_force(math.radians(6.0), wall.end_effector.d_r, condition2_torque(wide))
    assert push_denial(wide, 12.0) == f"PUSH denied: Condition 2 needs >= {need:.1f} N, asked 12.0 N"
    # the lever is measured from the CoM: moving the CoM towards the feet shortens it
    near = dataclasses.replace(wide, vehicle=dataclasses.replace(wide.vehicle, com_offset=(0.1, 0.0, 0.0)))
    assert com_lever(near) == pytest.approx(0.5)
