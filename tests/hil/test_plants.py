"""Both plants (the harness's own and MuJoCo) against closed-form numbers.

Each test flies a plant without mismatch, spread, noise or disturbance, its rotors
commanded through the daemon's own allocator for a wanted body wrench (gravity
compensated at the attitude the plant has), and compares with mechanics worked by
hand: the tip-over torque of three feet, Coulomb breakaway, a free pivot about one
foot, hover, and each rotor's effectiveness column.
"""

import dataclasses
import math

import numpy as np
import pytest

from align_agent.allocation import command_to_thrust, make_allocator, thrust_to_command
from align_agent.conditions import face_clearance
from align_agent.geometry import GRAVITY_M_S2, axis_angle_to_rot, rot_to_quat
from align_agent.vehicle import build, effectiveness
from hil.physics.body import quat_to_rot
from hil.physics.engines import ENGINES, make_plant
from hil.scenario import load_scenario

pytest.importorskip("mujoco", reason="the MuJoCo plant needs align-agent[mujoco] (pip install mujoco)")

STATE_DT = 0.002  # s, one state period: the plant steps its physics twice in it


def quiet(engine, scenario="paper-group2", **surface):
    """The scenario's vehicle and surface with nothing drawn or disturbed."""
    scn = load_scenario(scenario, 1)
    exact = dataclasses.replace(
        scn.plant,
        engine=engine,
        mass_scale=1.0,
        inertia_scale=1.0,
        com_error=(0.0, 0.0, 0.0),
        thrust_scale=1.0,
        thrust_spread=0.0,
        axis_spread_deg=0.0,
        ceiling_effect=False,
    )
    srf = dataclasses.replace(scn.surface, tilt_deg=(0.0, 0.0), **surface)
    dist = dataclasses.replace(
        scn.disturbance, torque_amplitude=0.0, force_amplitude=0.0, constant_torque_body=(0.0, 0.0, 0.0)
    )
    scn = dataclasses.replace(
        scn, plant=exact, surface=srf, disturbance=dist, initial=dataclasses.replace(scn.initial, yaw_deg=(0.0, 0.0))
    )
    return scn, make_plant(scn.config, scn, np.random.default_rng(0))


class Flyer:
    """Commands a plant's rotors for a wanted body wrench (B, about the CoM), weight added."""

    def __init__(self, scn, plant):
        self.plant = plant
        self.model = build(scn.config)
        self.alloc = make_allocator(self.model)
        self.hi = np.asarray(self.model.rotors.t_max)
        self.k = self.model.thrust_curve_k
        self.mass = self.model.mass  # the config's: a plant whose mass is off must show it

    def command(self, w_B):
        R = quat_to_rot(self.plant.state.q)
        w = np.array(w_B, dtype=float)
        w[:3] += -self.mass * GRAVITY_M_S2 * R[2]  # R^T [0, 0, -m g]: weight held at this attitude
        res = self.alloc.allocate(w)
        assert not res.saturated, w
        return thrust_to_command(res.thrust_n, self.hi, self.k)

    def hold(self, seconds, wrench_of_t):
        """Fly ``seconds`` and return the plant."""
        for _ in self.fly(seconds, wrench_of_t):
            pass
        return self.plant

    def fly(self, seconds, wrench_of_t, settle_rotors=True):
        """Step for ``seconds``; yields (t, plant) after each state period."""
        p = self.plant
        if settle_rotors:
            p.rotors.thrust = p.rotors.target_thrust(self.command(wrench_of_t(0.0)), True)
        t = 0.0
        for _ in range(int(round(seconds / STATE_DT))):
            p.step(STATE_DT / 2, self.command(wrench_of_t(t)), True, 2)
            t += STATE_DT
            yield t, p


def on_surface(scn, plant, R, lowest_foot=None):
    """Place the vehicle at attitude ``R`` with its lowest foot (or ``lowest_foot``) just
    touching the surface plane (0.05 mm in)."""
    srf = plant.surface
    n = srf.n_W
    p = np.array(plant.state.p_W)
    centres = plant.feet.c_B @ R.T + p
    dist = (centres - srf.P_W) @ n - plant.feet.r
    j = int(np.argmin(dist)) if lowest_foot is None else lowest_foot
    p = p - (dist[j] + 5e-5) * n
    plant.place(p, tuple(rot_to_quat(R)))
    return j


def feet_in_E(plant):
    """Foot contact points about the CoM in the EE frame's x/y plane (m)."""
    E = np.column_stack((plant.E_B[:, 0], plant.E_B[:, 1]))
    return (plant.feet_B - plant.cc_B) @ E


# ------------------------------------------------------------------ 1. tip-over


@pytest.mark.parametrize("engine", ENGINES)
def test_tip_over_torque_on_three_feet_is_f_dr_over_2(engine):
    """Pushing f along a on a level ceiling, a torque about an axis along one edge of the
    feet's triangle lifts the opposite foot at f d_r / 2 (the triangle's inradius), ±5 %."""
    scn, plant = quiet(engine)
    on_surface(scn, plant, np.eye(3))
    fl = Flyer(scn, plant)
    f, d_r = 20.0, scn.config.end_effector.d_r
    a_B = plant.a_B
    xy = feet_in_E(plant)
    edge = xy[2] - xy[1]  # feet 2 and 3: foot 1 lifts
    edge_B = plant.E_B[:, 0] * edge[0] + plant.E_B[:, 1] * edge[1]
    axis = edge_B / np.linalg.norm(edge_B)
    tip = f * d_r / 2.0
    ramp_s = 3.0
    sign = None
    loads0 = fl.hold(0.5, lambda t: np.concatenate((f * a_B, np.zeros(3)))).last.feet_fn.copy()
    assert (loads0 > 0.2 * f / 3).all(), loads0
    for candidate in (1.0, -1.0):  # which sense of the edge axis unloads foot 1
        _, trial = quiet(engine)
        on_surface(scn, trial, np.eye(3))
        q = Flyer(scn, trial).hold(0.5, lambda t, c=candidate: np.concatenate((f * a_B, c * 0.3 * tip * axis)))
        if q.last.feet_fn[0] < loads0[0]:
            sign = candidate
            break
    assert sign is not None
    lift = None
    for t, p in fl.fly(ramp_s + 0.5, lambda t: np.concatenate((f * a_B, sign * min(1.3, t / ramp_s) * tip * axis))):
        if p.last.feet_fn[0] <= 1e-3 and lift is None:
            lift = min(1.3, t / ramp_s) * tip
            break
    assert lift is not None, "foot 1 never lifted"
    assert lift == pytest.approx(tip, rel=0.05)


# ---------------------------------------------------------------- 2. breakaway


@pytest.mark.parametrize("engine", ENGINES)
def test_breakaway_at_mu_s_times_the_normal_force(engine):
    """A lateral force applied at the tip centre (rotor force at the CoM plus the moment
    that moves it there), ramped to 1.3 mu_S against a 20 N push: while the tip sticks
    (under 0.1 mm of travel: the stick's elastic deflection is ~0.02 mm) the contact
    transmits up to mu_S F_n (±5 %), and beyond it the tip slides."""
    mu_s = 0.3
    scn, plant = quiet(engine, mu_s=mu_s, mu_k=0.8 * mu_s)
    on_surface(scn, plant, np.eye(3))
    fl = Flyer(scn, plant)
    f = 20.0
    a_B, x_E, r_cc = plant.a_B, plant.E_B[:, 0], plant.cc_B
    ramp_s = 6.0
    top = 1.3 * mu_s * f

    def wrench(t):
        F = min(top, top * max(0.0, t - 0.5) / ramp_s) * x_E
        return np.concatenate((f * a_B + F, np.cross(r_cc, F)))

    start, held, slid = None, 0.0, False
    n = plant.surface.n_W
    for t, p in fl.fly(ramp_s + 1.5, wrench):
        tip_W = p.state.p_W + quat_to_rot(p.state.q) @ r_cc
        if t >= 0.5 and start is None:
            start = tip_W.copy()
        if start is None:
            continue
        moved = float(np.linalg.norm(tip_W - start))
        fc = p.last.contact_force_W
        fn = float(fc @ n)
        if moved < 1e-4 and fn > 1.0:
            held = max(held, float(np.linalg.norm(fc - fn * n)) / fn)
        elif moved > 2e-3:
            slid = True
            break
    assert slid, "never slid"
    assert held == pytest.approx(mu_s, rel=0.05)


@pytest.mark.parametrize("engine", ENGINES)
def test_the_tip_sticks_under_nine_tenths_of_mu_s(engine):
    """A lateral force of 0.9 mu_S F_n at the tip centre, against a 20 N push, held for
    3 s after its 0.5 s ramp: the tip creeps under 0.1 mm (measured: 0.002 mm on the
    Python plant, 0.012 mm on MuJoCo).  Must fail: MuJoCo's friction reference stiffer
    than the step can settle (its slip overshoots each step and the tip walks
    millimetres), or next to none (a slip that has started is never taken out)."""
    mu_s, f = 0.3, 20.0
    scn, plant = quiet(engine, mu_s=mu_s, mu_k=0.8 * mu_s)
    on_surface(scn, plant, np.eye(3))
    fl = Flyer(scn, plant)
    a_B, r_cc = plant.a_B, plant.cc_B
    F = 0.9 * mu_s * f * plant.E_B[:, 0]
    fl.hold(0.5, lambda t: np.concatenate((f * a_B, np.zeros(3))))

    def tip():
        return plant.state.p_W + quat_to_rot(plant.state.q) @ r_cc

    def wrench(t):
        F_t = min(1.0, t / 0.5) * F
        return np.concatenate((f * a_B + F_t, np.cross(r_cc, F_t)))

    start = None
    for t, _p in fl.fly(3.5, wrench, settle_rotors=False):
        if t >= 0.5 and start is None:
            start = tip()
    assert float(np.linalg.norm(tip() - start)) < 1e-4


# -------------------------------------------------------------------- 3. pivot


def _pendulum(J, m, r_cg, force_B, theta0_axis, t_end, dt=1e-4):
    """A rigid body rotating about a fixed point (the touching foot) under a body-fixed
    force at the CoM: I_p th'' = (r_cg x F) . u, about the axis u (body and space)."""
    u = theta0_axis / np.linalg.norm(theta0_axis)
    I_p = float(u @ J @ u) + m * float(r_cg @ r_cg - (r_cg @ u) ** 2)
    torque = float(np.cross(r_cg, force_B) @ u)
    th, om, out = 0.0, 0.0, []
    for k in range(int(round(t_end / dt))):
        om += dt * torque / I_p
        th += dt * om
        out.append(((k + 1) * dt, th))
    return np.array(out), I_p, torque


@pytest.mark.parametrize("engine", ENGINES)
def test_free_pivot_about_one_foot_matches_the_rigid_pendulum(engine):
    """Tilted 5 deg with one foot on a level ceiling, the push along a and no attitude
    control: over the first 0.3 s the rotation about the foot follows the rigid pendulum
    about that foot (sticking) within 10 % of its angle."""
    scn, plant = quiet(engine, mu_s=1.2, mu_k=1.0)
    xy = feet_in_E(plant)
    foot = 0
    r_foot_B = plant.feet_B[foot]
    # Tilt about the axis in the EE plane perpendicular to the foot's direction: that foot down.
    radial_B = plant.E_B[:, 0] * xy[foot][0] + plant.E_B[:, 1] * xy[foot][1]
    u = np.cross(plant.a_B, radial_B)
    u /= np.linalg.norm(u)
    R0 = None
    for sgn in (1.0, -1.0):
        R = axis_angle_to_rot(sgn * u, math.radians(5.0))
        if on_surface(scn, plant, R) == foot:
            R0 = R
            break
    assert R0 is not None
    f = 10.0
    fl = Flyer(scn, plant)
    q0 = quat_to_rot(plant.state.q)
    angles = []
    for t, p in fl.fly(0.3, lambda t: np.concatenate((f * plant.a_B, np.zeros(3)))):
        R = quat_to_rot(p.state.q)
        E = q0.T @ R
        ang = math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(E) - 1.0))))
        angles.append((t, ang))
    angles = np.array(angles)
    r_cg = -(r_foot_B - plant.feet.r * plant.a_B)  # CoM about the contact point, B
    model = build(scn.config)  # the config's mass and inertia, not the plant's own
    ref, _, torque = _pendulum(np.asarray(model.J), model.mass, r_cg, f * plant.a_B, u, 0.3)
    assert abs(torque) > 0.05
    th_ref = np.interp(angles[:, 0], ref[:, 0], np.abs(ref[:, 1]))
    late = angles[:, 0] > 0.1
    np.testing.assert_allclose(angles[late, 1], th_ref[late], rtol=0.10, atol=math.radians(0.2))
    assert p.last.feet_fn[foot] > 0.0 and np.linalg.norm(p.last.feet_slip_m) < 2e-3  # it pivoted, not slid


# -------------------------------------------------------------------- 4. hover


@pytest.mark.parametrize("engine", ENGINES)
def test_hover_thrust_is_the_configs(engine):
    """The config's hover thrust per rotor (what the daemon allocates) holds the plant still."""
    scn, plant = quiet(engine, "no-surface")
    fl = Flyer(scn, plant)
    p0 = np.array(plant.state.p_W)
    p = fl.hold(2.0, lambda t: np.zeros(6))
    assert np.linalg.norm(p.state.p_W - p0) < 1e-3 and np.linalg.norm(p.state.v_W) < 1e-3
    assert np.linalg.norm(p.state.w_B) < 1e-3


# ------------------------------------------------------------ 5. effectiveness


@pytest.mark.parametrize("engine", ENGINES)
def test_each_rotor_makes_the_daemons_effectiveness_column(engine):
    scn, _ = quiet(engine, "no-surface")
    cfg = scn.config
    model = build(cfg)
    r = model.rotors
    A = effectiveness(np.asarray(r.r_B), np.asarray(r.u_B), np.asarray(r.spin), np.asarray(r.c))
    n = len(cfg.vehicle.rotors)
    dt = 1.0 / scn.rates.physics_hz

    def wrench(cmd):
        _, pl = quiet(engine, "no-surface")
        pl.rotors.thrust = pl.rotors.target_thrust(cmd, True)
        pl.rotors.tau = pl.rotors.tau_down = 1e-9  # settled: no lag within the step
        R = quat_to_rot(pl.state.q)
        pl.step(dt, cmd, True, 1)
        f_W = model.mass * (pl.state.v_W / dt - np.array([0.0, 0.0, GRAVITY_M_S2]))
        return np.concatenate((R.T @ f_W, np.asarray(model.J) @ pl.state.w_B / dt))

    base = np.zeros(n)
    w0 = wrench(base)
    for i in range(n):
        cmd = base.copy()
        cmd[i] = 0.6
        dT = command_to_thrust(np.array([0.6]), np.array([r.t_max[i]]), model.thrust_curve_k)[0] - max(0.0, r.t_min[i])
        np.testing.assert_allclose(wrench(cmd) - w0, A[:, i] * dT, rtol=1e-3, atol=1e-4)


# ------------------------------------------------------------------ 6. the rate an IMU reports


@pytest.mark.parametrize("engine", ENGINES)
def test_reported_body_rate_is_the_attitude_change_over_the_period(engine):
    """Pushed onto three stiff feet, each state period's reported ``w_B`` turns the
    attitude by what the plant really turned (a delta-angle IMU), within 2e-4 rad/s.
    An instantaneous sample of the feet's vibration, far above the state rate, would
    alias into a steady false rate (and read as slip)."""
    from align_agent.geometry import vee

    scn, plant = quiet(engine)
    on_surface(scn, plant, axis_angle_to_rot(np.array([1.0, 0.0, 0.0]), math.radians(3.0)))
    fl = Flyer(scn, plant)
    push = np.concatenate((20.0 * plant.a_B, np.zeros(3)))
    worst, vib = 0.0, 0.0
    R0 = quat_to_rot(plant.state.q)
    for _t, p in fl.fly(1.5, lambda t: push):
        R1 = quat_to_rot(p.state.q)
        dR = R0.T @ R1
        turned = vee(0.5 * (dR - dR.T)) / STATE_DT  # body frame, rad/s (a small turn)
        _, _, _, w = p.reference_pose()
        worst = max(worst, float(np.linalg.norm(w - turned)))
        vib = max(vib, float(np.linalg.norm(p.state.w_B - turned)))
        R0 = R1
    assert worst < 2e-4, (worst, vib)


@pytest.mark.parametrize("engine", ENGINES)
def test_each_foot_is_a_spring_of_k_n_under_a_steady_push(engine):
    """Pushed with 20 N on a level ceiling for 1 s, each foot carries f/3 at a penetration
    of (f/3) / k_n (within 10 %): the contact is ``surface.k_n`` in the static sense, as in
    the touchdown's dynamic one.  Must fail: MuJoCo's impedance near 1, whose steady
    penetration is about (1 - d)/d of the spring's."""
    scn, plant = quiet(engine)
    on_surface(scn, plant, np.eye(3))
    f = 20.0
    Flyer(scn, plant).hold(1.0, lambda t: np.concatenate((f * plant.a_B, np.zeros(3))))
    srf = plant.surface
    centres = plant.feet.c_B @ quat_to_rot(plant.state.q).T + np.array(plant.state.p_W)
    depth = plant.feet.r - (centres - srf.P_W) @ srf.n_W
    np.testing.assert_allclose(plant.last.feet_fn, f / 3.0, rtol=0.05)
    np.testing.assert_allclose(depth, f / 3.0 / scn.surface.k_n, rtol=0.1)


# ------------------------------------------------------------------ 7. touchdown


def _foot_effective_mass(model, plant, R, foot):
    """kg: the foot's effective mass along the surface normal (the rigid body seen from it)."""
    n_B = R.T @ plant.surface.n_W
    r_B = plant.feet.c_B[foot] - plant.feet.r * n_B  # contact point about the CoM
    rn = np.cross(r_B, n_B)
    return 1.0 / (1.0 / model.mass + float(rn @ np.linalg.solve(np.asarray(model.J), rn)))


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("tilt_deg, speed", [(5.0, 0.05), (5.0, 0.1), (0.0, 0.08)])
def test_touchdown_peak_is_the_one_dof_impact_of_the_foot(engine, tilt_deg, speed):
    """Falling onto a level ceiling at ``speed`` with hover thrust, no control, one foot first
    (tilted) or three together (level): each foot's largest force at any physics step is
    the 1-DOF impact of its effective mass on ``surface.k_n``, v sqrt(k m_eff), times what
    the contact's damping at restitution 0.2 adds: 0.93 for a linear spring-damper
    (MuJoCo), 1.05 to 1.42 for Hunt-Crossley from 0.05 to 0.15 m/s (the Python plant).
    Band 0.85..1.45.  A stiffness in MuJoCo's acceleration units left unnormalised makes a
    one-foot touchdown about twice it."""
    scn, plant = quiet(engine)
    R = axis_angle_to_rot(np.array([1.0, 0.0, 0.0]), math.radians(tilt_deg))
    foot = on_surface(scn, plant, R)
    n = plant.surface.n_W
    plant.place(np.array(plant.state.p_W) + 0.002 * n, plant.state.q, v_W=tuple(-speed * n))
    model = build(scn.config)
    m_eff = model.mass / 3.0 if tilt_deg == 0.0 else _foot_effective_mass(model, plant, R, foot)
    fl = Flyer(scn, plant)
    peak = np.zeros(3)
    for _t, p in fl.fly(0.1, lambda t: np.zeros(6)):
        peak = np.maximum(peak, p.last.feet_fn_peak)
    elastic = speed * math.sqrt(scn.surface.k_n * m_eff)
    loaded = peak > 0.0
    assert loaded.sum() == (3 if tilt_deg == 0.0 else 1), peak
    ratio = peak[loaded] / elastic
    assert ((ratio > 0.85) & (ratio < 1.45)).all(), ratio


@pytest.mark.parametrize("engine", ENGINES)
def test_the_touchdown_peak_does_not_depend_on_the_state_period(engine):
    """A level touchdown (three feet together, nothing turns, so the held command is the
    same whatever the period) read at 2 ms and at 8 ms state periods: each foot's
    per-physics-step peak is the same, while the forces sampled at the end of each 8 ms
    period miss it.  Must fail: the peak taken as the period's last sample."""

    def touchdown(n_steps):
        scn, plant = quiet(engine)
        on_surface(scn, plant, np.eye(3))
        n = plant.surface.n_W
        plant.place(np.array(plant.state.p_W) + 0.002 * n, plant.state.q, v_W=tuple(-0.08 * n))
        fl = Flyer(scn, plant)
        command = fl.command(np.zeros(6))
        plant.rotors.thrust = plant.rotors.target_thrust(command, True)
        peak, sampled = np.zeros(3), np.zeros(3)
        for _ in range(int(round(0.1 / (n_steps * STATE_DT / 2)))):
            plant.step(STATE_DT / 2, command, True, n_steps)
            peak = np.maximum(peak, plant.last.feet_fn_peak)
            sampled = np.maximum(sampled, plant.last.feet_fn)
        return peak, sampled

    peak_2ms, _ = touchdown(2)
    peak_8ms, sampled_8ms = touchdown(8)
    assert (peak_2ms > 20.0).all(), peak_2ms
    np.testing.assert_allclose(peak_8ms, peak_2ms, rtol=1e-6)
    assert (sampled_8ms < 0.9 * peak_8ms).all(), (sampled_8ms, peak_8ms)  # the case tells them apart


# ------------------------------------------------------------ 6. the EE face


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("first_foot_deg", [0.0, 15.0])
@pytest.mark.parametrize("offset_deg, crashed", [(-0.5, False), (0.5, True)])
def test_the_face_rim_meets_the_surface_at_the_edge_tilt_worked_by_hand(engine, first_foot_deg, offset_deg, crashed):
    """Tipped about the edge of feet 2 and 3, away from foot 1, the face's rim touches
    (a crash) within half a degree of ``conditions.face_clearance`` (24.8 deg on paper-hex),
    and not before, whatever the feet's azimuth on the face: the rim is a circle."""
    scn, _ = quiet(engine)
    cfg = scn.config
    cfg = dataclasses.replace(cfg, end_effector=dataclasses.replace(cfg.end_effector, first_foot_deg=first_foot_deg))
    scn = dataclasses.replace(scn, config=cfg)
    plant = make_plant(cfg, scn, np.random.default_rng(0))
    xy = feet_in_E(plant)
    mid = (xy[1] + xy[2]) / 2.0
    out_E = mid - xy[0]  # from foot 1 across the edge
    axis_B = np.cross(plant.a_B, plant.E_B[:, 0] * out_E[0] + plant.E_B[:, 1] * out_E[1])
    e = cfg.end_effector
    theta = face_clearance(e.d_r, e.foot_radius, e.face_radius, e.foot_protrusion) + math.radians(offset_deg)
    best = None
    for sign in (1.0, -1.0):  # the sense that lifts foot 1
        R = axis_angle_to_rot(axis_B / np.linalg.norm(axis_B), sign * theta)
        c = plant.feet.c_B @ R.T
        lift = float((c[0] - c[1]) @ plant.surface.n_W)
        if best is None or lift > best[0]:
            best = (lift, R)
    R = best[1]
    on_surface(scn, plant, R, lowest_foot=1)
    plant.step(STATE_DT / 2, np.zeros(6), True, 2)  # one step: the pose barely moves, contacts are found
    assert plant.crashed is crashed, (math.degrees(theta), plant.crash_reason)
