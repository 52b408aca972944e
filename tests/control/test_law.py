"""The section-III control law: selection, motion, force, and closed loops."""

import math

import numpy as np
import pytest

from align_agent import vehicle
from align_agent.control import (
    ForceController,
    HybridController,
    MotionReference,
    VehicleState,
    approach_force,
    pose_errors,
    selection_matrix,
)
from align_agent.geometry import euler_to_rot, orthonormal_frame
from align_agent.load import load_config

from .rigid_body import free_step, pivot_step


@pytest.fixture(scope="module")
def cfg():
    return load_config("paper-hex")


@pytest.fixture(scope="module")
def model(cfg):
    return vehicle.build(cfg)


@pytest.mark.parametrize(
    ("a_B", "diag"),
    [([0, 0, -1], [1, 1, 0, 0, 0, 1]), ([1, 0, 0], [0, 1, 1, 1, 0, 0]), ([0, 0, 1], [1, 1, 0, 0, 0, 1])],
)
def test_selection_matrix_in_the_ee_frame(a_B, diag):
    R_B_E = orthonormal_frame(a_B, [0, 1, 0] if a_B[0] else [1, 0, 0])
    np.testing.assert_allclose(selection_matrix(R_B_E, 1.0, 1.0), np.diag(diag), atol=1e-12)
    np.testing.assert_allclose(selection_matrix(R_B_E, 0.0, 0.0), np.eye(6), atol=1e-12)


def test_selection_blend_is_linear():
    R = orthonormal_frame([0, 0, -1], [1, 0, 0])
    half = selection_matrix(R, 0.5, 0.25)
    np.testing.assert_allclose(np.diag(half), [1, 1, 0.5, 0.75, 0.75, 1], atol=1e-12)


def test_attitude_error_sign_and_size():
    s = VehicleState(0.0, np.zeros(3), np.zeros(3), euler_to_rot(0.1, 0, 0), np.zeros(3))
    e_p, _ = pose_errors(s, MotionReference(p_W=np.zeros(3), R_W_B=np.eye(3)))
    np.testing.assert_allclose(e_p[3:], [math.sin(0.1), 0, 0], atol=1e-12)


def test_motion_controller_settles_on_a_pose(cfg, model):
    ctl = HybridController(model.mass, model.J, model.ee.R_B_E, cfg.control.motion, cfg.force, cfg.limits.max_force)
    ref = MotionReference(p_W=np.array([1.0, -0.5, -2.0]), R_W_B=euler_to_rot(0, 0, 0.3))
    s = VehicleState(0.0, np.zeros(3), np.zeros(3), euler_to_rot(0.15, -0.1, 0.0), np.zeros(3))
    dt = 0.002
    for _ in range(int(10.0 / dt)):
        w = ctl.update(s, ref, dt)
        s = free_step(s, w, model.mass, model.J, dt)
    e_p, e_v = pose_errors(s, ref)
    assert np.linalg.norm(e_p[:3]) < 0.01
    assert np.linalg.norm(e_p[3:]) < math.radians(0.5)
    assert np.linalg.norm(e_v) < 0.01


def test_integral_rejects_a_constant_force(cfg, model):
    ctl = HybridController(model.mass, model.J, model.ee.R_B_E, cfg.control.motion, cfg.force, cfg.limits.max_force)
    ref = MotionReference(p_W=np.zeros(3), R_W_B=np.eye(3))
    s = VehicleState(0.0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
    dt, push = 0.002, np.array([3.0, 0, 0, 0, 0, 0])  # a steady 3 N wind
    for _ in range(int(20.0 / dt)):
        s = free_step(s, ctl.update(s, ref, dt) + push, model.mass, model.J, dt)
    assert abs(s.p_W[0]) < 0.005  # without the integral: 3/36 = 8 cm


def test_gravity_and_coriolis_are_not_selected_away(cfg, model):
    ctl = HybridController(model.mass, model.J, model.ee.R_B_E, cfg.control.motion, cfg.force, cfg.limits.max_force)
    s = VehicleState(0.0, np.zeros(3), np.array([0.1, 0, 0]), euler_to_rot(0.05, 0, 0), np.array([0, 0, 0.5]))
    ref = MotionReference.hold(s)
    w_full = ctl.update(s, ref, 0.0, s_lin=1.0, s_ang=1.0)
    from align_agent.control.dynamics import coriolis, gravity

    expected = coriolis(model.mass, model.J, s.v_B, s.w_B) + gravity(model.mass, s.R_W_B)
    L = selection_matrix(model.ee.R_B_E, 1.0, 1.0)
    np.testing.assert_allclose(w_full - L @ ctl.last_w_mot, expected, atol=1e-12)


class TestForceController:
    def make(self, cfg, kp=0.3, ki=2.0, limit=10.0, max_force=40.0):
        from dataclasses import replace

        return ForceController(replace(cfg.force, kp=kp, ki=ki, integral_limit=limit), max_force)

    def test_tracks_with_zero_error(self, cfg):
        fc = self.make(cfg)
        assert fc.update(20.0, 20.0, 0.002, True) == pytest.approx(20.0)

    def test_integrates_only_in_contact(self, cfg):
        fc = self.make(cfg)
        for _ in range(100):
            fc.update(20.0, 15.0, 0.01, integrate=False)
        assert fc.integral == 0.0
        for _ in range(100):
            fc.update(20.0, 15.0, 0.01, integrate=True)
        assert fc.integral < 0.0  # e_f = -5: the integral term raises the push

    def test_integral_is_clamped_and_reset(self, cfg):
        fc = self.make(cfg, limit=3.0)
        for _ in range(10000):
            fc.update(20.0, 10.0, 0.01, True)
        assert fc.integral == pytest.approx(-3.0)
        fc.reset()
        assert fc.integral == 0.0

    def test_output_limited_and_no_windup_when_saturated(self, cfg):
        fc = self.make(cfg, max_force=25.0, limit=100.0)
        for _ in range(1000):
            f = fc.update(24.0, 0.0, 0.01, True)  # surface gives nothing: output pinned at max
        assert f == 25.0
        assert fc.integral > -25.0  # stopped integrating once saturated
        assert self.make(cfg).update(0.0, 30.0, 0.01, True) == 0.0  # never pulls


def test_approach_force_limits_speed():
    assert approach_force(20.0, 0.0, 0.15, 4.0, 4.2) == pytest.approx(4.2 * 4 * 0.15)
    assert approach_force(1.0, 0.0, 0.15, 4.0, 4.2) == 1.0
    assert approach_force(20.0, 0.3, 0.15, 4.0, 4.2) < 0.0  # brakes above the limit


def _pivot_run(cfg, model, force_n, tau_d_nm, beta0_deg=5.0, t_end=6.0):
    """Foot 1 pinned on a ceiling, the others below it; selection active, constant push.

    Lateral position stiffness and integral are off, so the rotation is
    decided by the push's torque about the foot against tau_d alone, as in
    the paper's pendulum model (position stiffness would add a torque
    ``k_p |l_C|^2 theta`` that depends on where the reference was set).
    Returns the tilt history (rad) of the EE axis from the ceiling normal.
    """
    from dataclasses import replace

    ee = model.ee
    motion = replace(cfg.control.motion, kp_pos=(0.0, 0.0, 0.0), ki_pos=(0.0, 0.0, 0.0))
    ctl = HybridController(
        model.mass, model.J, ee.R_B_E, motion, replace(cfg.force, kp=0.0, ki=0.0), cfg.limits.max_force
    )
    r_f = np.array(ee.r_feet_B[0])  # foot 1 at +x_E = +x_B
    P_W = np.array([0.0, 0.0, -3.0])
    R = euler_to_rot(0.0, math.radians(beta0_deg), 0.0)  # +pitch lowers the -x feet
    s = VehicleState(0.0, P_W - R @ r_f, np.zeros(3), R, np.zeros(3))
    ref = MotionReference(p_W=P_W - r_f, R_W_B=np.eye(3))  # the aligned pose
    tau_d = np.array([0.0, tau_d_nm, 0.0])  # +y: opposes the aligning (-pitch) rotation
    dt, tilt = 0.001, []
    for _ in range(int(t_end / dt)):
        w = ctl.update(s, ref, dt, s_lin=1.0, s_ang=1.0, f_ref=force_n, f_est=force_n, in_contact=True)
        s = pivot_step(s, w, tau_d, model.mass, model.J, r_f, P_W, dt)
        pitch = math.asin(-s.R_W_B[2, 0])
        tilt.append(pitch)
        if pitch <= 0.0:  # feet 2 and 3 reach the ceiling
            break
        if abs(pitch) > math.radians(30):
            break
    return np.array(tilt)


def test_pivot_aligns_when_condition2_holds(cfg, model):
    tilt = _pivot_run(cfg, model, force_n=20.0, tau_d_nm=0.5)  # paper: 20 N > 19.4 N
    assert tilt[-1] <= 0.0


@pytest.mark.parametrize(("force_n", "tau_d_nm"), [(5.0, 0.5), (20.0, 1.5)])
def test_pivot_fails_when_the_disturbance_wins(cfg, model, force_n, tau_d_nm):
    tilt = _pivot_run(cfg, model, force_n=force_n, tau_d_nm=tau_d_nm)
    assert tilt[-1] > math.radians(5.0)  # rotated away from full contact


def test_horizontal_position_integral_fades_out_while_the_passive_axes_are_released():
    # Measured in SITL (docs/margin_sweep.md): a free-flight integral applied at the CoM,
    # a lever arm away from the touching feet, stalled pivots near Condition 2's boundary.
    from align_agent.control.core import ControlCore
    from align_agent.load import load_config

    cfg = load_config("paper-hex")
    core = ControlCore(cfg)
    law = core.law
    law.motion.integral[:] = [2.0, -1.0, 0.5]
    st = VehicleState(0.0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
    ref = MotionReference(p_W=np.zeros(3), R_W_B=np.eye(3))
    law.update(st, ref, 0.0, s_lin=1.0, s_ang=0.0)
    np.testing.assert_allclose(law.last_w_mot[:2], [-2.0, 1.0])
    law.update(st, ref, 0.0, s_lin=1.0, s_ang=1.0)
    np.testing.assert_allclose(law.last_w_mot[:3], [0.0, 0.0, -0.5], atol=1e-12)  # weight support stays
    np.testing.assert_allclose(law.motion.integral, [2.0, -1.0, 0.5])  # kept, not reset


def test_motion_command_is_bounded_by_what_the_rotors_can_add_to_hover(cfg):
    """A pose error of metres and a spin (what a vehicle knocked off a wall shows) gives a
    motion command within the rotors' reach per component, not one growing with the error."""
    from align_agent.control.core import ControlCore
    from align_agent.control.state import MotionReference, VehicleState

    core = ControlCore(cfg)
    below, above = core.law._w_lo, core.law._w_hi
    st = VehicleState(
        0.0,
        np.array([3.0, -4.0, 1.0]),
        np.array([2.0, 0.0, -1.0]),
        euler_to_rot(0.6, -0.4, 0.3),
        np.array([4.0, -3.0, 2.0]),
    )
    ref = MotionReference(p_W=np.zeros(3), R_W_B=np.eye(3))
    core.law.update(st, ref, 0.002)
    w = core.law.last_w_mot
    assert (w >= below - 1e-12).all() and (w <= above + 1e-12).all()
    assert np.isclose(w, below).any() or np.isclose(w, above).any()  # the bound is what acted
    unbounded = -core.law.motion.Kp[:3] * (st.R_W_B.T @ st.p_W)
    assert ((unbounded < below[:3]) | (unbounded > above[:3])).any()  # the error alone asks for more
