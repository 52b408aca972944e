"""The simulated vehicle: rigid body + rotors + feet contact + disturbance.

Built from the daemon's own config (the *nominal* vehicle) and the
scenario's mismatch, so the controller never sees the plant's true mass,
inertia, CoM or thrust coefficient.  Geometry is recomputed here from the
config values, independently of the daemon's code.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from align_agent.config.model import Config
from align_agent.geometry import unit_quat_to_rows

from ..scenario import draw
from .body import BodyState, RigidBody, cross3, quat_to_rot, rot_to_quat
from .disturbance import Loads
from .feet import FeetContact, Surface
from .rotors import RotorBank

_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)
_NO3 = np.zeros(3, dtype=bool)
_DOWN = np.array([0.0, 0.0, 1.0])
NEAR_M = 0.02  # m: a foot this close to the surface steps the contact's sub-steps


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _rot_about(axis, ang) -> np.ndarray:
    a = _unit(axis)
    K = np.array(((0, -a[2], a[1]), (a[2], 0, -a[0]), (-a[1], a[0], 0)))
    return np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K


def ee_frame(cfg: Config) -> np.ndarray:
    """Columns x_E, y_E, z_E (= a_B) in B, from the config (as DESIGN §2 defines them)."""
    e = cfg.end_effector
    z = _unit(e.axis)
    if e.x_axis is not None:
        hint = np.asarray(e.x_axis, dtype=float)
    else:
        hint = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = _unit(hint - (hint @ z) * z)
    return np.column_stack((x, np.cross(z, x), z))


def foot_points_ref(cfg: Config) -> np.ndarray:
    """Foot contact points (3, 3) in the config's geometric reference frame (B axes)."""
    e = cfg.end_effector
    E = ee_frame(cfg)
    cc = np.asarray(e.position, dtype=float)
    phi0 = math.radians(e.first_foot_deg)
    return np.array(
        [
            cc
            + e.d_r * (math.cos(phi0 + j * 2 * math.pi / 3) * E[:, 0] + math.sin(phi0 + j * 2 * math.pi / 3) * E[:, 1])
            for j in range(3)
        ]
    )


@dataclass
class StepTruth:
    """Ground truth after a physics step."""

    t: float
    contact_force_W: np.ndarray  # total force of the surface on the feet, N
    feet_fn: np.ndarray  # (3,) normal force per foot, N
    feet_sliding: np.ndarray  # (3,) bool
    feet_slip_m: np.ndarray  # (3,) cumulative slip, m
    tau_d_W: np.ndarray  # disturbance torque, N m
    crashed: bool
    # The largest normal force per foot, and of their sum, at any physics step of the
    # period: a stiff touchdown peaks and rebounds within a few ms, between two state samples.
    feet_fn_peak: np.ndarray = field(default_factory=lambda: np.zeros(3))  # N
    fn_sum_peak: float = 0.0  # N


def _rotor_bank(v, pl, com_true: np.ndarray) -> RotorBank:
    """The config's rotors about the true CoM, with the scenario's motor lag and thrust scale."""
    return RotorBank(
        [np.asarray(r.position) - com_true for r in v.rotors],
        [_unit(r.axis) for r in v.rotors],
        [r.spin for r in v.rotors],
        [r.torque_ratio for r in v.rotors],
        [r.thrust_min for r in v.rotors],
        [r.thrust_max for r in v.rotors],
        v.thrust_curve_k,
        pl.motor_tau,
        pl.thrust_scale,
        pl.motor_tau_down,
    )


def heights(R: np.ndarray, p_W: np.ndarray, surface) -> tuple[np.ndarray, float]:
    """``surface``'s normal in B and the CoM's height above it (m) with the body at
    ``p_W``, ``R``: a body point ``x_B`` stands ``h0 + x_B . n_B`` above the surface."""
    n = surface.n_W
    return R.T @ n, float((p_W - surface.P_W) @ n)


def _rotor_hull(rotors: RotorBank, prop_radius: float) -> np.ndarray:
    """Rotor hubs and four prop tips each (m, B): the points of the hull a crash checks."""
    hull = []
    for r, u in zip(rotors.r_B, rotors.u_B):
        t1 = _unit(np.cross(u, [1.0, 0, 0]) if abs(u[0]) < 0.9 else np.cross(u, [0, 1.0, 0]))
        t2 = np.cross(u, t1)
        hull.append(r)
        hull += [r + prop_radius * (math.cos(k * math.pi / 2) * t1 + math.sin(k * math.pi / 2) * t2) for k in range(4)]
    return np.array(hull)


@dataclass(frozen=True)
class Hull:
    """The parts that must never touch the surface: rotor hubs and prop tips (points, m,
    B about the true CoM) and the EE face, a disc of ``face_radius`` (0: none) at ``face_B``."""

    points_B: np.ndarray
    face_B: np.ndarray
    face_radius: float

    def hits(self, R: np.ndarray, p_W: np.ndarray, surface, E_B: np.ndarray) -> bool:
        """A hull point or the face beyond ``surface`` with the body at ``p_W``, ``R``."""
        n_B, h0 = heights(R, p_W, surface)
        if min((self.points_B @ n_B).tolist()) + h0 < 0.0:
            return True
        if not self.face_radius:
            return False
        # The face disc's nearest point to the plane lies on its rim, where the rim
        # leans most towards the plane: centre height less radius x |n across the disc|.
        e1, e2 = (n_B @ E_B[:, :2]).tolist()
        return float(self.face_B @ n_B) + h0 - self.face_radius * math.hypot(e1, e2) < 0.0


@dataclass(frozen=True)
class Ceiling:
    """The ceiling effect: a rotor whose thrust axis points at the surface from ``z`` along
    that axis has its thrust times ``1 / (1 - k (R_p / z)^2)``, capped at 2 (``k`` 0: none)."""

    k: float
    prop_radius: float  # R_p, m

    def gains(self, rotors: RotorBank, R: np.ndarray, p_W: np.ndarray, surface) -> np.ndarray:
        """Thrust gain per rotor with the body at ``p_W``, ``R`` near ``surface``."""
        n_B, h0 = heights(R, p_W, surface)
        dist = (rotors.r_B @ n_B).tolist()  # hub heights above the surface, less h0
        cos = (rotors.u_B @ n_B).tolist()  # less: thrust axis towards the surface
        k, rp = self.k, self.prop_radius
        gains = []
        for d, c in zip(dist, cos):
            z = (d + h0) / max(-c, 1e-6) if -c > 0.3 else math.inf
            ratio = rp / max(z, 1e-6) if z > 0.0 else 0.0
            gains.append(1.0 / max(0.5, 1.0 - k * ratio * ratio))
        return np.array(gains)


class _Views:
    """The plant's memos: ``R`` for the quaternion ``q`` it was converted from, the axial
    foot forces ``fa`` for the step truth ``of`` they were computed on."""

    def __init__(self):
        self.q = self.R = self.of = None
        self.fa = _ZERO3


class Facets:
    """A faceted surface: its ``planes`` (centre, surface, tilt rad), the one in use
    (``current``) and ``log``, ``(t, index)`` each time the plane in use changed."""

    def __init__(self, planes: list):
        self.planes = planes
        self.current: int | None = None
        self.log: list[tuple[float, int]] = []

    def __bool__(self) -> bool:
        return bool(self.planes)


class Plant:
    """The Python plant: its own rigid body and contact model (module docstring).

    The harness uses this interface, which :class:`hil.physics.mujoco_plant.MujocoPlant`
    keeps: ``step``, ``on_stand``, ``state``, ``last``, ``t``, ``surface``, ``feet``
    (geometry and per-foot :class:`FootState`), ``foot_axis_forces``, ``reference_pose``,
    ``crashed``/``crash_reason``, ``loads`` (the disturbances) and the geometry
    (``a_B``, ``cc_B``, ``feet_B``, ``hull``).
    """

    engine = "python"

    def __init__(self, cfg: Config, scn, rng: np.random.Generator):
        """``scn``: a :class:`hil.scenario.Scenario` (its plant, surface, disturbance,
        initial and rates sections)."""
        v, e = cfg.vehicle, cfg.end_effector
        pl = scn.plant
        self.cfg = cfg
        self.rng = rng
        self.mass = v.mass * pl.mass_scale
        J = np.array(v.inertia, dtype=float) * pl.inertia_scale
        self.body = RigidBody(self.mass, J)
        # True CoM in the reference frame, and its error w.r.t. what the config says.
        self.com_error_B = np.asarray(pl.com_error, dtype=float)
        com_true = np.asarray(v.com_offset, dtype=float) + self.com_error_B
        self.rotors = _rotor_bank(v, pl, com_true)
        self.E_B = ee_frame(cfg)
        self.a_B = self.E_B[:, 2]
        self.feet_B = foot_points_ref(cfg) - com_true  # contact points, about the true CoM
        self.cc_B = np.asarray(e.position, dtype=float) - com_true
        centres = self.feet_B - e.foot_radius * self.a_B
        # The EE face (end_effector.face_radius, foot_protrusion behind the tips); 0: none.
        face_B = self.cc_B - e.foot_protrusion * self.a_B
        self.hull = Hull(_rotor_hull(self.rotors, pl.prop_radius), face_B, e.face_radius or 0.0)
        # Initial state and the surface placed relative to the initial EE tip.
        ini = scn.initial
        R0 = _rot_about([0, 0, 1], math.radians(draw(self.rng, ini.yaw_deg)))
        p_ref0 = np.asarray(ini.position, dtype=float)  # where the config's CoM is
        p0 = p_ref0 + R0 @ self.com_error_B
        self.state = BodyState(p0, np.zeros(3), rot_to_quat(R0), np.zeros(3))
        self.w_mean_B = np.zeros(3)  # body rate averaged over the last step: what a delta-angle IMU reports
        self.surface, self.surface_tilt_rad = self._make_surface(scn.surface, R0, p0)
        self.facets = Facets(self._make_facets(scn.surface) if self.surface is not None else [])
        if self.facets:
            self._select_facet(p0 + R0 @ self.cc_B)
        self.feet = FeetContact(centres, e.foot_radius, self.surface) if self.surface else None
        self.loads = Loads(scn.disturbance, rng)
        self._draw_rotor_spread(pl, rng)
        if pl.weak_rotor >= 0:  # (load_scenario checked the index)
            self.rotors.t_cap[pl.weak_rotor] *= pl.weak_rotor_max_scale
        self.ceiling = Ceiling(pl.ceiling_k if pl.ceiling_effect and self.surface is not None else 0.0, pl.prop_radius)
        self.substeps = scn.rates.contact_substeps
        self.t = 0.0
        self.crashed = False
        self.crash_reason = ""
        self._views = _Views()
        self.last = StepTruth(0.0, np.zeros(3), np.zeros(3), np.zeros(3, bool), np.zeros(3), np.zeros(3), False)

    def _draw_rotor_spread(self, pl, rng: np.random.Generator) -> None:
        """Per-seed manufacturing spread: thrust within +-thrust_spread, each axis
        tilted by up to axis_spread_deg about a random perpendicular."""
        n = self.rotors.n
        if pl.thrust_spread > 0.0:
            self.rotors.scale = self.rotors.scale * (1.0 + rng.uniform(-pl.thrust_spread, pl.thrust_spread, n))
        if pl.axis_spread_deg > 0.0:
            axes = []
            for u in self.rotors.u_B:
                perp = _unit(np.cross(u, rng.normal(size=3)))
                axes.append(_rot_about(perp, math.radians(rng.uniform(0.0, pl.axis_spread_deg))) @ u)
            self.rotors.set_axes(axes)

    def _make_facets(self, s) -> list[tuple[np.ndarray, object, float]]:
        """Planes of a faceted surface: through the nominal surface's height at each centre,
        tilted by the facet's tilt about a horizontal axis at its azimuth."""
        out = []
        n0, P0 = self.surface.n_W, self.surface.P_W
        for cx, cy, tilt, az in s.facets:
            a = math.radians(az)
            axis = np.array([math.cos(a), math.sin(a), 0.0])
            n = _rot_about(axis, math.radians(tilt)) @ n0
            c = np.array([cx, cy, 0.0])
            c[2] = P0[2] - ((c[:2] - P0[:2]) @ n0[:2]) / n0[2]  # on the nominal plane
            out.append((c, dataclasses.replace(self.surface, P_W=c, n_W=n), math.radians(tilt)))
        return out

    def _select_facet(self, tip_W: np.ndarray) -> None:
        """The facet whose centre is nearest the EE tip (horizontally) becomes the surface."""
        f = self.facets
        d = [float(np.hypot(*(tip_W[:2] - c[:2]))) for c, _, _ in f.planes]
        k = int(np.argmin(d))
        if k != f.current:
            f.current = k
            _, self.surface, self.surface_tilt_rad = f.planes[k]
            if getattr(self, "feet", None) is not None:
                self.feet.s = self.surface
            f.log.append((getattr(self, "t", 0.0), k))

    def _make_surface(self, s, R0: np.ndarray, p0: np.ndarray):
        if not s.present:
            return None, 0.0
        axis_W = R0 @ self.a_B
        n_nom = _unit(s.normal) if s.normal is not None else -axis_W
        tilt_deg = float(draw(self.rng, s.tilt_deg))
        # Tilt about a random axis in the nominal plane.
        helper = np.array([1.0, 0, 0]) if abs(n_nom[0]) < 0.9 else np.array([0, 1.0, 0])
        u = _unit(np.cross(n_nom, helper))
        w = np.cross(n_nom, u)
        phi = self.rng.uniform(0, 2 * math.pi)  # drawn either way: the seed's stream stays as it was
        if s.tilt_azimuth_deg is not None:
            phi = math.radians(s.tilt_azimuth_deg)
        n = _rot_about(math.cos(phi) * u + math.sin(phi) * w, math.radians(tilt_deg)) @ n_nom
        tip0 = p0 + R0 @ self.cc_B
        mu_s = s.mu_s
        mu_k = s.mu_k if s.mu_k is not None else 0.8 * mu_s
        surf = Surface(
            P_W=tip0 + s.gap * (-n_nom),
            n_W=n,
            mu_s=mu_s,
            mu_k=min(mu_k, mu_s),
            k_n=s.k_n,
            restitution=s.restitution,
            v_ref=s.v_ref,
            k_t=s.k_t,
            # critical damping of the bristle on a third of the vehicle (a foot's share)
            c_t=s.c_t if s.c_t is not None else 2.0 * math.sqrt(s.k_t * self.mass / 3.0),
        )
        return surf, math.radians(tilt_deg)

    def place(self, p_W, q, v_W=(0.0, 0.0, 0.0), w_B=(0.0, 0.0, 0.0)) -> None:
        """Put the true CoM at ``p_W`` with attitude ``q`` (and velocities): tests, set-ups."""
        self.state = BodyState(
            np.array(p_W, dtype=float), np.array(v_W, dtype=float), tuple(q), np.array(w_B, dtype=float)
        )
        self.w_mean_B = np.array(w_B, dtype=float)
        if self.feet is not None:
            self.feet.reset()

    def on_stand(self, dt: float) -> None:
        """Disarmed: the vehicle rests on its stand for ``dt`` s (time passes, nothing moves)."""
        self.t += dt
        self.state.v_W[:] = 0.0
        self.state.w_B[:] = 0.0
        self.w_mean_B = np.zeros(3)

    def step(self, dt: float, command: np.ndarray, armed: bool, n_steps: int = 1) -> StepTruth:
        """Advance by ``n_steps`` physics steps of ``dt`` (s) with rotor ``command`` held.

        The command, the disturbance sample and the crash check are per call
        (one state period); rotor lag, contact and the rigid body per step,
        with contact sub-steps near the surface.  Returns the ground truth.
        """
        target = self.rotors.target_thrust(command, armed)
        s = self.state
        R = self.R_W_B
        tau_d_W, f_d_W = self._loads(dt * n_steps, R)
        near = self.surface is not None and self._lowest_foot(R) < NEAR_M
        k = self.substeps if near else 1
        h = dt / k
        fdx, fdy, fdz = f_d_W.tolist()
        tdx, tdy, tdz = tau_d_W.tolist()
        f_c = (0.0, 0.0, 0.0)
        sx = sy = sz = 0.0
        if near:
            self.feet.reset_peaks()
        # The state in Python floats through the sub-steps (a few 3-vectors each, cheaper
        # than numpy's per-call cost), written back as arrays after the period.
        body, feet = self.body, self.feet
        p, v, q, w = s.p_W.tolist(), s.v_W.tolist(), s.q, s.w_B.tolist()
        for _ in range(n_steps):
            self.rotors.step(target, dt)
            w0, w1, w2, w3, w4, w5 = self.rotors.wrench_B().tolist()
            for _ in range(k):
                Rl = unit_quat_to_rows(q)
                (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = Rl
                f_W = (
                    r00 * w0 + r01 * w1 + r02 * w2 + fdx,
                    r10 * w0 + r11 * w1 + r12 * w2 + fdy,
                    r20 * w0 + r21 * w1 + r22 * w2 + fdz,
                )
                tx = w3 + r00 * tdx + r10 * tdy + r20 * tdz  # rotors' torque + R^T tau_d
                ty = w4 + r01 * tdx + r11 * tdy + r21 * tdz
                tz = w5 + r02 * tdx + r12 * tdy + r22 * tdz
                if near:
                    f_c, (cx, cy, cz) = feet.wrench_floats(p, v, Rl, w)
                    p, v, q, w = body.step_floats(p, v, q, w, f_W, (tx + cx, ty + cy, tz + cz), h, f_c)
                else:
                    p, v, q, w = body.step_floats(p, v, q, w, f_W, (tx, ty, tz), h)
                sx, sy, sz = sx + w[0], sy + w[1], sz + w[2]
        s.p_W, s.v_W, s.q, s.w_B = np.array(p), np.array(v), q, np.array(w)
        m = n_steps * k
        self.w_mean_B = np.array((sx / m, sy / m, sz / m))
        self.t += dt * n_steps
        if self.feet is not None and not near:
            self.feet.reset()
            if self.facets:  # no foot can touch: the plane under the tip may change
                self._select_facet(s.p_W + self.R_W_B @ self.cc_B)
        self._check_crash(self.R_W_B)
        f_c = np.array(f_c)
        if near:
            return self._truth(f_c, tau_d_W, np.array(self.feet.peak_fn), self.feet.peak_sum)
        return self._truth(f_c, tau_d_W)

    def _lowest_foot(self, R: np.ndarray) -> float:
        """Height (m) above the surface of the lowest foot sphere's centre."""
        n_B, h0 = heights(R, self.state.p_W, self.surface)
        return min((self.feet.c_B @ n_B).tolist()) + h0

    def _loads(self, period: float, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The disturbance torque and force (W) for the next ``period`` s, and the rotors'
        ceiling-effect gain at attitude ``R``: what acts on the body besides rotors and contacts."""
        n_W = self.surface.n_W if self.surface else _DOWN
        tau_d_W, f_d_W = self.loads.sample(self.t, period, R, R @ self.a_B, n_W)
        if self.ceiling.k > 0.0:
            self.rotors.gain = self.ceiling.gains(self.rotors, R, self.state.p_W, self.surface)
        return tau_d_W, f_d_W

    def _truth(
        self, f_c: np.ndarray, tau_d_W: np.ndarray, peak: np.ndarray | None = None, peak_sum: float = 0.0
    ) -> StepTruth:
        """The ground truth of the step just taken (``self.last``); ``peak``/``peak_sum``: the
        period's largest normal force per foot and of the sum (N; default: the last sample's)."""
        feet = self.feet.feet if self.feet is not None else None
        fn = np.array([f.f_n for f in feet]) if feet else _ZERO3
        if peak is None:
            peak, peak_sum = fn, float(fn.sum())
        self.last = StepTruth(
            t=self.t,
            contact_force_W=f_c,
            feet_fn=fn,
            feet_sliding=np.array([f.sliding for f in feet]) if feet else _NO3,
            feet_slip_m=np.array([f.slip_m for f in feet]) if feet else _ZERO3,
            tau_d_W=tau_d_W,
            crashed=self.crashed,
            feet_fn_peak=np.maximum(peak, fn),
            fn_sum_peak=max(peak_sum, float(fn.sum())),
        )
        return self.last

    def _check_crash(self, R: np.ndarray) -> None:
        if self.crashed:
            return
        s = self.state
        if self.surface is not None and self.hull.hits(R, s.p_W, self.surface, self.E_B):
            self.crashed, self.crash_reason = True, "a non-foot part hit the surface"
            return
        if R[2, 2] < math.cos(math.radians(70.0)):
            self.crashed, self.crash_reason = True, "capsized (tilt beyond 70 deg)"

    # Ground-truth views -------------------------------------------------
    @property
    def R_W_B(self) -> np.ndarray:
        """The true attitude now (B to W), converted once per attitude: a memo on the
        quaternion object, which every integration step replaces."""
        q, v = self.state.q, self._views
        if q is not v.q:
            v.q, v.R = q, quat_to_rot(q)
        return v.R

    def foot_axis_forces(self) -> np.ndarray:
        """Per-foot force along the EE axis (what each foot's load cell measures), N; one
        computation per step (a memo on its ground truth, ``last``)."""
        v = self._views
        if v.of is not self.last:
            v.of, v.fa = self.last, self._axis_forces()
        return v.fa

    def _axis_forces(self) -> np.ndarray:
        if self.feet is None or not any(f.f_n > 0.0 for f in self.feet.feet):
            return _ZERO3
        ax, ay, az = (self.R_W_B @ self.a_B).tolist()
        return np.array(
            [max(0.0, -(fx * ax + fy * ay + fz * az)) for fx, fy, fz in (f.force_W.tolist() for f in self.feet.feet)]
        )

    def reference_pose(self):
        """Pose and velocity of the config's CoM point (what mocap tracks): p_W, v_W, q, w_B.

        ``w_B`` is the body rate averaged over the last step, as an IMU's integrated
        delta angle gives it: the stiff contact's vibration is far above the state rate,
        and an instantaneous sample of it aliases into a steady false rate."""
        s = self.state
        R = self.R_W_B
        p = s.p_W - R @ self.com_error_B
        v = s.v_W - R @ cross3(s.w_B, self.com_error_B)
        return p, v, s.q, self.w_mean_B.copy()
