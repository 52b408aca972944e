"""The hybrid motion/force control law of the paper's section III.

III.B  motion control   ``w_mot = M dv_ref - D_v e_v - K_p e_p``
III.C  force control    ``f = f_ref - k_p e_f - k_i \\int e_f``,  ``e_f = f_est - f_ref``
III.D  hybrid law       ``w_a = Lambda w_mot + w_f + C v + g``

generalised to any end-effector axis ``a_B`` (DESIGN §3): the selection
``Lambda`` is built in the EE frame E (z_E = a_B) and rotated into B, so the
top-mounted ``a_B = [0, 0, -1]`` gives the paper's ``diag(1,1,0,0,0,1)``.
All wrenches are body frame (FRD) about the CoM: ``[fx fy fz tx ty tz]``,
N and N m.  Everything here is pure: time enters only as ``dt`` arguments.
"""

from __future__ import annotations

import numpy as np

from ..config.model import ForceConfig, MotionGains
from ..geometry import clip
from .dynamics import bias_wrench
from .state import MotionReference, VehicleState

_ZERO33 = np.zeros((3, 3))

# ---------------------------------------------------------------------------
# III.B Motion control


def pose_errors(state: VehicleState, ref: MotionReference) -> tuple[np.ndarray, np.ndarray]:
    """SE(3) errors in B: ``e_p = [R^T (p - p_ref); e_R]``, ``e_v = [v_B - R^T v_ref; w - R^T R_ref w_ref]``.

    ``e_R = 0.5 vee(R_ref^T R - R^T R_ref)`` (rad, small-angle exact).
    """
    R = state.R_W_B
    Rt = R.T
    E = ref.R_W_B.T @ R
    e_p = np.empty(6)
    e_v = np.empty(6)
    e_p[:3] = Rt @ (state.p_W - ref.p_W)
    (_, e01, e02), (e10, _, e12), (e20, e21, _) = E.tolist()  # vee of the skew part, in floats
    e_p[3] = 0.5 * (e21 - e12)
    e_p[4] = 0.5 * (e02 - e20)
    e_p[5] = 0.5 * (e10 - e01)
    if ref.moving:
        e_v[:3] = state.v_B - Rt @ ref.v_W
        e_v[3:] = state.w_B - E.T @ ref.w_B
    else:
        e_v[:3] = state.v_B
        e_v[3:] = state.w_B
    return e_p, e_v


class MotionController:
    """6-DoF pose controller with optional position integral.

    The integral is clamped to ``integral_limit`` and runs only within
    ``integral_zone`` of the setpoint (anti-windup).

    Gains are per body axis; ``K_p = diag(kp_pos, kp_att)`` (N/m, N m/rad),
    ``D_v = diag(kd_pos, kd_att)`` (N s/m, N m s/rad), ``ki_pos`` (N/(m s)).
    """

    def __init__(self, mass: float, J: np.ndarray, gains: MotionGains):
        self.mass = float(mass)
        self.J = np.array(J, dtype=float)
        self.Kp = np.array(gains.kp_pos + gains.kp_att, dtype=float)
        self.Dv = np.array(gains.kd_pos + gains.kd_att, dtype=float)
        self.Ki = np.array(gains.ki_pos, dtype=float)
        self._integrates = bool(self.Ki.any())
        self.i_limit = float(gains.integral_limit)
        self.i_zone2 = float(gains.integral_zone) ** 2
        self.integral = np.zeros(3)  # N: Ki * \int e_p (linear, B)

    def wrench(
        self,
        state: VehicleState,
        ref: MotionReference,
        dt: float,
        integrate_mask: np.ndarray | None = None,
        horizontal_scale: float = 1.0,
    ) -> np.ndarray:
        """``w_mot`` (6,).  ``integrate_mask`` (3x3 projector, B) selects the
        position directions whose integral may grow (released axes must not wind up);
        ``horizontal_scale`` in [0, 1] scales the horizontal part (in W) of the
        integral's output; its vertical part (weight support) always applies, and
        the integral itself is kept, not reset."""
        e_p, e_v = pose_errors(state, ref)
        # Conditional integration: not during large transients (no wind-up on steps).
        if dt > 0.0 and self._integrates and float(e_p[:3] @ e_p[:3]) < self.i_zone2:
            step = self.Ki * e_p[:3] * dt
            if integrate_mask is not None:
                step = integrate_mask @ step
            clip(self.integral + step, -self.i_limit, self.i_limit, out=self.integral)
        w = -self.Kp * e_p - self.Dv * e_v
        if horizontal_scale < 1.0:
            # Python floats: three components are too few for numpy to pay off (per cycle).
            ux, uy, uz = state.R_W_B[2].tolist()  # W's vertical in B
            ix, iy, iz = self.integral.tolist()
            v = ix * ux + iy * uy + iz * uz
            k = horizontal_scale
            w[0] -= v * ux + k * (ix - v * ux)
            w[1] -= v * uy + k * (iy - v * uy)
            w[2] -= v * uz + k * (iz - v * uz)
        else:
            w[:3] -= self.integral
        if ref.moving:  # feed-forward M dv_ref
            Rt = state.R_W_B.T
            w[:3] += self.mass * (Rt @ ref.a_W)
            w[3:] += self.J @ (Rt @ ref.R_W_B @ ref.dw_B)
        return w


# ---------------------------------------------------------------------------
# III.C Force control


class ForceController:
    """PI force control along the EE axis.

    ``f = f_ref - k_p e_f - k_i \\int e_f`` with ``e_f = f_est - f_ref`` (N);
    the integral runs only while ``integrate`` is true (a foot touches), is
    clamped to ``integral_limit``, is frozen while the output saturates in the
    direction it would push, and is cleared by :meth:`reset`.  Output in
    ``[0, max_force]``: the EE can push, never pull.
    """

    def __init__(self, cfg: ForceConfig, max_force: float):
        self.kp, self.ki = float(cfg.kp), float(cfg.ki)
        self.i_limit = float(cfg.integral_limit)
        self.max_force = float(max_force)
        self.integral = 0.0  # N: k_i \int e_f

    def reset(self) -> None:
        self.integral = 0.0

    def update(self, f_ref: float, f_est: float, dt: float, integrate: bool, valid: bool = True) -> float:
        """Force along a (N) for reference ``f_ref`` and estimate ``f_est`` (N).

        ``valid``: the estimate can be used.  While it cannot (the observer has
        just re-anchored), the output is the reference less the frozen integral:
        no feedback on, and no integration of, a meaningless error.
        """
        if not valid:
            return min(self.max_force, max(0.0, f_ref - self.integral))
        e_f = f_est - f_ref
        f = f_ref - self.kp * e_f - self.integral
        if integrate and dt > 0.0:
            # Conditional integration: no wind-up against a saturated output.
            pushing_past_max = f >= self.max_force and e_f < 0.0
            pulling_past_zero = f <= 0.0 and e_f > 0.0
            if not (pushing_past_max or pulling_past_zero):
                self.integral = min(self.i_limit, max(-self.i_limit, self.integral + self.ki * e_f * dt))
                f = f_ref - self.kp * e_f - self.integral
        return min(self.max_force, max(0.0, f))


def approach_force(f_cmd: float, v_axis: float, v_limit: float, speed_gain: float, mass: float) -> float:
    """Speed-limited push while no foot touches (N along the EE axis).

    A speed loop ``m k_v (v_limit - v_axis)`` caps the push ``f_cmd``; above
    ``v_limit`` it brakes.  ``v_axis`` is the CoM velocity along a (m/s,
    positive towards the surface).  Bounds the impact speed at first contact.
    """
    return min(f_cmd, mass * speed_gain * (v_limit - v_axis))


# ---------------------------------------------------------------------------
# III.D Hybrid motion/force control


def selection_matrix(R_B_E: np.ndarray, s_lin: float, s_ang: float) -> np.ndarray:
    """``Lambda`` (6x6) in B, blended: 0 = full motion control, 1 = the paper's selection.

    Linear: ``I - s_lin z_E z_E^T`` (z_E force-controlled);
    angular: ``I - s_ang (x_E x_E^T + y_E y_E^T)`` (rotation about x_E, y_E passive).
    Blending the two weights separately lets the passive axes be released at
    first contact only (roll/pitch stay controlled in free air).
    """
    a = R_B_E[:, 2]
    aa = np.outer(a, a)
    L = np.zeros((6, 6))
    L[:3, :3] = np.eye(3) - s_lin * aa
    L[3:, 3:] = (1.0 - s_ang) * np.eye(3) + s_ang * aa
    return L


class HybridController:
    """``w_a = Lambda w_mot + w_f + C v + g``: motion, force and selection together.

    Call :meth:`update` once per state sample.  Gravity and Coriolis terms
    are added after the selection and are never scaled.  ``w_mot_bounds``
    ``(below, above)``, each (6,) N and N m: the motion command is clipped to
    ``[-below, above]`` per component (what the rotors can add to hover), so a
    pose error cannot wind up into a demand beyond them.
    """

    def __init__(
        self,
        mass: float,
        J: np.ndarray,
        R_B_E: np.ndarray,
        motion: MotionGains,
        force: ForceConfig,
        max_force: float,
        w_mot_bounds: tuple[np.ndarray, np.ndarray] | None = None,
    ):
        self.mass = float(mass)
        self.J = np.array(J, dtype=float)
        self.R_B_E = np.array(R_B_E, dtype=float)
        self.a_B = self.R_B_E[:, 2].copy()
        self.motion = MotionController(mass, J, motion)
        self.force = ForceController(force, max_force)
        self._L_cache: tuple[float, float, np.ndarray] | None = None
        self._w_lo = self._w_hi = None
        if w_mot_bounds is not None:
            self._w_lo = -np.asarray(w_mot_bounds[0], dtype=float)
            self._w_hi = np.asarray(w_mot_bounds[1], dtype=float)
        self.last_w_mot = np.zeros(6)
        self.last_f_axis = 0.0

    def selection(self, s_lin: float, s_ang: float) -> np.ndarray:
        c = self._L_cache
        if c is None or c[0] != s_lin or c[1] != s_ang:
            c = (s_lin, s_ang, selection_matrix(self.R_B_E, s_lin, s_ang))
            self._L_cache = c
        return c[2]

    def update(
        self,
        state: VehicleState,
        ref: MotionReference,
        dt: float,
        *,
        s_lin: float = 0.0,
        s_ang: float = 0.0,
        f_ref: float = 0.0,
        f_est: float = 0.0,
        in_contact: bool = False,
        approach_speed: float | None = None,
        approach_gain: float = 4.0,
        h: np.ndarray | None = None,
        f_ff: float = 0.0,
        f_valid: bool = True,
    ) -> np.ndarray:
        """Actuation wrench ``w_a`` (6,) for one sample.

        ``s_lin``/``s_ang``: selection blend (0 free flight, 1 interaction).
        ``f_ref``: force reference along a (N); ``f_est``: estimated EE force on
        the surface along a (N).  ``approach_speed``: if given (no foot
        touching), the push is speed-limited to it (m/s).  ``h``: ``C v + g``
        at ``state`` if the caller already has it.  ``f_ff`` (N along a):
        model-error compensation on the released axis (the observer's
        free-flight bias); without it, z_E has nothing to cancel a thrust or
        mass mismatch once its position control is released.  ``f_valid``:
        ``f_est`` may be used (the observer is valid).  The total push
        (PI + feed-forward) stays in ``[0, max_force]`` while ``in_contact``
        (the EE never pulls), in ``[-max_force, max_force]`` in free air.
        """
        L = self.selection(s_lin, s_ang)
        # No position integral along released axes, nor at all while the
        # passive axes are free (it would act about the touching foot).
        lin_mask = (_ZERO33 if s_ang > 0.0 else L[:3, :3]) if s_lin > 0.0 else None
        # While the passive axes are released the horizontal part of the free-flight
        # position integral fades out (and back in after): it balanced biases of the
        # free-flight attitude, and applied at the CoM, a lever arm away from the touching
        # feet, it turns the vehicle against the alignment (measured: it stalled pivots near
        # Condition 2's boundary, docs/margin_sweep.md).  Its vertical part is weight
        # support (mass and thrust mismatch) and stays: without it a wall push sags and tips.
        w_mot = self.motion.wrench(state, ref, dt, lin_mask, horizontal_scale=1.0 - s_ang)
        if self._w_lo is not None:
            clip(w_mot, self._w_lo, self._w_hi, out=w_mot)
        f = self._axial_force(state, dt, s_lin, f_ref, f_est, in_contact, approach_speed, approach_gain, f_ff, f_valid)
        w_a = L @ w_mot
        w_a[:3] += f * self.a_B
        if h is None:
            h = bias_wrench(self.mass, self.J, state.v_B, state.w_B, state.R_W_B)
        w_a += h
        self.last_w_mot = w_mot
        return w_a

    def _axial_force(
        self,
        state: VehicleState,
        dt: float,
        s_lin: float,
        f_ref: float,
        f_est: float,
        in_contact: bool,
        approach_speed: float | None,
        approach_gain: float,
        f_ff: float,
        f_valid: bool,
    ) -> float:
        """The push along a (N): the force PI, speed-limited on approach, plus ``f_ff``,
        faded in with ``s_lin`` (the arguments as :meth:`update`'s)."""
        if not s_lin > 0.0:
            self.force.reset()
            self.last_f_axis = 0.0
            return 0.0
        f = self.force.update(f_ref, f_est, dt, integrate=in_contact and f_valid, valid=f_valid)
        if approach_speed is not None:
            v_axis = float(self.a_B @ state.v_B)
            f = approach_force(f, v_axis, approach_speed, approach_gain, self.mass)
        self.last_f_axis = f
        # Clamp the total: a feed-forward added after the PI's clamp could exceed the limit, or,
        # in contact, pull.  In free air a negative total is thrust away from the surface that
        # cancels the model error f_ff stands for; clamped at 0 it let that error push the
        # vehicle towards the surface at zero force.
        lowest = 0.0 if in_contact else -self.force.max_force
        f = min(self.force.max_force, max(lowest, f + f_ff))
        return f * s_lin  # bumpless: the force path fades in with the selection
