"""Safety invariants of the interaction sequence, as properties over random histories.

A hypothesis strategy drives the pure ``Machine`` with random stretches of foot
contact, stale feet, lost state, flight-controller mode changes, ground-station
requests, SIGTERM, tilt, body rates and force estimates, with a vehicle that
either follows the reference or is stuck.  After every step:

- FREE_FLIGHT or IDLE is entered from an interaction only with no foot touching
  (by fresh foot data) and, from RELEASING/ABORTING, only after the vehicle has
  retreated ``BACKOFF_FRACTION`` of ``sequence.backoff`` along -a from where the
  exit began; the one exception is the flight controller taking over (it left
  offboard or disarmed: the daemon no longer commands anything);
- RELEASING and ABORTING each last at most ``sequence.release_timeout``;
- roll/pitch are released only while a foot touches or for at most
  ``sequence.release_axes_time`` after the last touch;
- the force reference along a stays within ``[0, limits.max_force]``.

A second property drives only exits, with a vehicle that follows its reference and
feet that lift once the force is gone: every such exit ends in FREE_FLIGHT, clear
and retreated, never in FAULT (FAULT is an allowed end only for a stuck vehicle).
"""

import copy
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from align_agent.daemon.machine_io import EXITS, INTERACTION, Request
from align_agent.daemon.state_machine import BACKOFF_FRACTION
from align_agent.geometry import euler_to_rot
from align_agent.load import load_config
from align_agent.wire import S
from tests.daemon.drive import DT, Drive

CFG = load_config("paper-hex")
A_TOP = np.array([0.0, 0.0, -1.0])

requests = st.one_of(
    st.none(),
    st.sampled_from(["enable", "disable", "release", "abort", "dance"]).map(Request),
    st.builds(
        Request,
        st.just("push"),
        force=st.sampled_from([0.0, math.nan, 20.0, 25.0, 5.0, -5.0, math.inf, 50.0]),
        ramp=st.sampled_from([0.0, 40.0, 150.0, -1.0, 1e12]),
        hold=st.sampled_from([0.0, 0.3, 2.0, -3.0]),
    ),
    st.builds(Request, st.just("setpoint"), xyz=st.just((0.0, 0.0, -2.0))),
)

segment = st.fixed_dictionaries(
    {
        # Mostly short stretches; some longer than release_timeout (2500 steps), so that stuck
        # exits reach their bounds.
        "steps": st.one_of(st.integers(1, 400), st.sampled_from([3000, 6000])),
        "n": st.sampled_from([0, 0, 1, 2, 3, 3]),
        "feet_ok": st.sampled_from([True, True, True, False]),
        "fc_ok": st.sampled_from([True] * 9 + [False]),
        "fc_mode": st.sampled_from([True] * 9 + [False]),
        "moves": st.booleans(),
        "request": requests,
        "sigterm": st.sampled_from([False] * 15 + [True]),
        "tilt_deg": st.sampled_from([0.0, 2.0, 6.0, 7.0, 20.0]),
        "rate_deg_s": st.sampled_from([0.0, 10.0, 90.0]),
        "f_est": st.sampled_from([0.0, 20.0, 45.0]),
        "observer_valid": st.booleans(),
        "slipped": st.sampled_from([False] * 5 + [True]),
        "saturated": st.sampled_from([False] * 5 + [True]),
    }
)

START = {
    "free_flight": Drive.to_free_flight,
    "handover": Drive.to_handover,
    "approach": Drive.to_approach,
    "aligned": Drive.to_aligned,
}


class Watch:
    """Checks the invariants on each step of a drive."""

    def __init__(self, d: Drive):
        self.d = d
        self.q = d.cfg.sequence
        self.exit_p0 = None  # position when the current exit began
        self.t_exit_state = None  # when the current RELEASING / ABORTING began
        self.t_last_touch = d.t - DT if d.ind.n_contact > 0 else -math.inf  # the start's last sample

    def step(self, seg: dict, request) -> None:
        d, q = self.d, self.q
        before, p_in, t = d.state, d.p.copy(), d.t
        fc_mode = seg["fc_mode"]
        out = d.step(
            request,
            feet_ok=seg["feet_ok"],
            fc_ok=seg["fc_ok"],
            armed=fc_mode,
            offboard=fc_mode,
            saturated=seg["saturated"],
            sigterm=seg["sigterm"],
        )
        after = d.state
        touching = d.ind.n_contact > 0
        if touching:
            self.t_last_touch = t
        if after in EXITS and before not in EXITS:
            self.exit_p0 = p_in
        if after != before:
            self.t_exit_state = t if after in EXITS else None
        # 1. exits end clear.
        if before in INTERACTION and after in (S.FREE_FLIGHT, S.IDLE) and fc_mode and seg["fc_ok"]:
            if seg["feet_ok"]:
                assert not touching, f"{before.name} -> {after.name} with {d.ind.n_contact} feet touching"
            if before in EXITS:
                retreat = -float((p_in - self.exit_p0) @ A_TOP)
                assert retreat >= BACKOFF_FRACTION * q.backoff - 1e-9, f"left {before.name} after {retreat:.3f} m"
        if after not in EXITS:
            self.exit_p0 = None if after not in INTERACTION else self.exit_p0
        # 2. exits are bounded.
        if after in EXITS:
            assert t - self.t_exit_state <= q.release_timeout + 1e-9, f"{after.name} for {t - self.t_exit_state:.3f} s"
        # 3. released axes only while touching, or briefly after.
        if out.cmd.s_ang > 0.0 and not touching:
            assert t - self.t_last_touch <= q.release_axes_time + DT + 1e-9, (
                f"s_ang {out.cmd.s_ang:.2f} {t - self.t_last_touch:.3f} s after the last touch"
            )
        # 4. force within [0, max_force], and no push accepted beyond it.
        assert 0.0 <= out.cmd.f_ref <= d.cfg.limits.max_force
        if request is not None and request.kind == "push" and out.ack is not None and out.ack[0] == 0:
            assert d.m.f_target <= d.cfg.limits.max_force, f"PUSH {request.force} N accepted"
        return out


def test_sequence_invariants_hold_for_any_history():
    """The four invariants of the module docstring, after every step of random histories.
    The histories reach the exits' bounds: ``abort-stuck`` happens in at least 10 % of the
    examples and exits that end clear in at least 2 % (counted below; ``release-stuck``: the
    next test).

    Must fail: an exit allowed more than ``release_timeout``; FREE_FLIGHT entered with a foot
    touching (``_clear`` without its feet-off condition); a PUSH accepted above
    ``limits.max_force``; roll/pitch left released in free air."""
    seen = {"examples": 0, "abort-stuck": 0, "exit-clear": 0}

    @settings(max_examples=150, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
    @given(start=st.sampled_from(sorted(START)), segments=st.lists(segment, min_size=1, max_size=12))
    def prop(start, segments):
        seen["examples"] += 1
        d = Drive(CFG)
        START[start](d)
        w = Watch(d)
        texts = set()
        for seg in segments:
            d.follow = seg["moves"]
            d.contact(
                seg["n"],
                tilt=math.radians(seg["tilt_deg"]),
                f_est=seg["f_est"],
                observer_valid=seg["observer_valid"],
                slipped=seg["slipped"],
                v_axis=0.1,
            )
            d.w = np.array([math.radians(seg["rate_deg_s"]), 0.0, 0.0])
            for k in range(seg["steps"]):
                out = w.step(seg, seg["request"] if k == 0 else None)
                texts.update(e.text for e in out.events)
        seen["abort-stuck"] += any("abort-stuck" in x for x in texts)
        seen["exit-clear"] += any(x.startswith(("RELEASING -> FREE_FLIGHT", "ABORTING -> FREE_FLIGHT")) for x in texts)

    prop()
    n = seen["examples"]
    # Over runs: abort-stuck in 29-44 % of the examples, clear exits in 5-18 %.
    assert seen["abort-stuck"] >= 0.1 * n and seen["exit-clear"] >= 0.02 * n, seen


BENIGN = {"feet_ok": True, "fc_ok": True, "fc_mode": True, "saturated": False, "sigterm": False}


def test_stuck_exits_reach_their_bounds():
    """Invariant (the Watch's four) for exits that cannot clear: a vehicle that does not
    follow its reference, feet that never lift, or both.  Every release becomes
    ``release-stuck`` after ``release_timeout`` and every abort ends in FAULT
    (``abort-stuck``) after another, never FREE_FLIGHT; each state within its bound.

    Must fail: an exit allowed 1.4 x ``release_timeout``; ``_clear`` without the feet-off
    condition (FREE_FLIGHT with a foot touching)."""
    seen = {"examples": 0, "release-stuck": 0, "abort-stuck": 0}

    @settings(max_examples=40, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
    @given(
        start=st.sampled_from(["contact", "aligned"]),
        trigger=st.sampled_from(["release", "abort"]),
        stuck=st.sampled_from(["vehicle", "feet", "both"]),
        n=st.sampled_from([1, 2, 3]),
        tilt_deg=st.floats(0.0, 10.0),
    )
    def prop(start, trigger, stuck, n, tilt_deg):
        seen["examples"] += 1
        d = Drive(CFG)
        d.to_aligned() if start == "aligned" else d.to_contact(1)
        d.follow = stuck == "feet"
        d.contact(n if stuck != "vehicle" else 3, tilt=math.radians(tilt_deg))
        w = Watch(d)
        texts = []
        out = w.step(BENIGN, Request(trigger))
        for _ in range(int(2.5 * CFG.sequence.release_timeout / DT)):
            texts += [e.text for e in out.events]
            out = w.step(BENIGN, None)
        texts += [e.text for e in out.events]
        assert d.state == S.FAULT, texts[-3:]
        seen["release-stuck"] += any("release-stuck" in x for x in texts)
        seen["abort-stuck"] += any("abort-stuck" in x for x in texts)

    prop()
    assert seen["abort-stuck"] == seen["examples"] and seen["release-stuck"] > 0.25 * seen["examples"], seen


def test_a_stuck_vehicle_never_reaches_free_flight_from_an_exit():
    # The deterministic corner of the property: feet touching, vehicle not moving.
    d = Drive(CFG, follow=False)
    d.to_aligned()
    d.step(Request("release"))
    seen = set()
    for _ in range(int(3 * CFG.sequence.release_timeout / DT)):
        d.step()
        seen.add(d.state)
    assert S.FREE_FLIGHT not in seen and d.state == S.FAULT


# ---------------------------------------------------------------- exits end in free flight

TRIGGERS = ("release", "abort", "tilt", "tilt-away", "slip", "saturation")


def _tilt_of(R: np.ndarray) -> float:
    """rad between the EE axis and the free-flight one (a level top-mounted EE here)."""
    return math.acos(max(-1.0, min(1.0, float((R @ A_TOP) @ A_TOP))))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    start=st.sampled_from(["contact", "aligned"]),
    tilt_deg=st.one_of(st.sampled_from([0.0, 7.9, 8.1, 12.0, 20.0]), st.floats(0.0, 20.0)),
    tilt_about=st.sampled_from([(1, 0), (-1, 0), (0, 1), (0, -1)]),
    trigger=st.sampled_from(TRIGGERS),
    feet_off_at_once=st.booleans(),
    lift_mm=st.floats(0.0, 40.0),
    attitude_follows=st.booleans(),
    n_touching=st.sampled_from([1, 2, 3]),
)
def test_every_exit_of_a_following_vehicle_ends_in_free_flight(
    start, tilt_deg, tilt_about, trigger, feet_off_at_once, lift_mm, attitude_follows, n_touching
):
    """Invariant: a vehicle that follows its reference position (and, or not, its attitude)
    and whose feet lift once the force is gone and its tip has backed ``lift_mm`` off, ends
    every exit (release or any abort, tilted or not) in FREE_FLIGHT within two
    ``sequence.release_timeout`` (a release that turns into an abort), never in FAULT, with
    the EE tip 80 % of the backoff from where it was, along the surface's normal.

    Must fail: an exit path into the restore phase that skips setting the retreat target
    (the attitude-first exit with the feet off at once ended in FAULT ``abort-stuck``)."""
    q = CFG.sequence
    d = Drive(CFG)
    d.to_aligned() if start == "aligned" else d.to_contact(n_touching if n_touching < 3 else 1)
    tilt = math.radians(tilt_deg)
    d.R = euler_to_rot(tilt_about[0] * tilt, tilt_about[1] * tilt, 0.0)
    r_cc = d.m.r_cc_B

    def tip_back():  # m the EE tip is back along the level ceiling's normal since the exit began
        return -float((d.p + d.R @ r_cc - tip0) @ A_TOP)

    tip0 = d.p + d.R @ r_cc
    d.ind.tilt = _tilt_of(d.R)
    request = None
    if trigger == "release":
        request = Request("release")
    elif trigger == "abort":
        request = Request("abort")
    elif trigger == "tilt":
        d.ind.tilt = d.m.limits.tilt + math.radians(1.0)
    elif trigger == "tilt-away":  # held through the exit, as the core holds it
        d.ind.tilt_away = d.m.limits.tilt_away + math.radians(1.0)
    elif trigger == "slip":
        d.ind.slipped = True
    out = d.step(request, saturated=trigger == "saturation")
    while trigger == "saturation" and d.state not in EXITS:
        out = d.step(saturated=True)
    assert d.state in EXITS, d.events()
    d.ind.slipped = False
    d.follow_attitude = attitude_follows
    if feet_off_at_once:
        d.contact(0)
    limit = int(2 * q.release_timeout / DT) + 10
    for _ in range(limit):
        if d.ind.n_contact and out.cmd.f_ref <= 0.0 and tip_back() >= lift_mm * 1e-3:
            d.contact(0)  # the force is gone and the vehicle has backed off: the feet lift
        d.ind.tilt = _tilt_of(d.R)
        out = d.step()
        if d.state not in EXITS:
            break
    assert d.state == S.FREE_FLIGHT, f"{d.state.name}: {d.events()[-4:]}"
    assert d.ind.n_contact == 0
    assert tip_back() >= BACKOFF_FRACTION * q.backoff


def test_no_push_is_accepted_beyond_the_force_limit():
    """Invariant: whatever force, ramp and hold a PUSH asks for in a HANDOVER that is ready,
    an accepted one targets at most ``limits.max_force`` (and is accepted at all in some
    examples, denied in others: counted).

    Must fail: either of the two force checks (``push_parameter``'s bound and
    ``push_denial``'s) removed together with the other."""
    seen = {"accepted": 0, "denied": 0}
    d = Drive(CFG)
    d.to_handover()
    ready = d.m

    @settings(max_examples=200, deadline=None, database=None)
    @given(
        force=st.one_of(st.floats(-10.0, 100.0), st.sampled_from([0.0, math.nan, math.inf])),
        ramp=st.sampled_from([0.0, 40.0, 150.0]),
        hold=st.sampled_from([0.0, 2.0]),
    )
    def prop(force, ramp, hold):
        m = copy.deepcopy(ready)
        d.m = m
        out = d.step(Request("push", force=force, ramp=ramp, hold=hold))
        if out.ack[0] == 0:
            seen["accepted"] += 1
            assert m.f_target <= CFG.limits.max_force, f"PUSH {force} N accepted"
        else:
            seen["denied"] += 1

    prop()
    assert seen["accepted"] > 20 and seen["denied"] > 20, seen
