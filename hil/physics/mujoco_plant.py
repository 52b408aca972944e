"""The same vehicle in MuJoCo: a second, independently solved plant.

What is shared with :class:`hil.physics.plant.Plant` is what describes the
vehicle and the scenario, so that both plants fly the same draw of a seed:
the mass, inertia and CoM mismatch, the rotors (:class:`RotorBank`: lag,
thrust curve, limits, per-seed spread, the ceiling effect's gain), the
surface's drawn tilt and position, the disturbance processes, the geometry of
the feet and the hull.  What MuJoCo solves instead is the physics the Python
plant writes itself: the rigid body (a free joint, MuJoCo's integrator) and
every contact (its soft-constraint solver), including the frame's hull.

Mapping (docs/mujoco.md):

- world frame NED, gravity ``+9.81`` along z; the body frame is FRD about the
  true CoM; MuJoCo's quaternion ``[w, x, y, z]`` rotates B into W, as ours;
- rotor and disturbance wrenches enter as ``xfrc_applied`` (world frame, at
  the CoM), recomputed every physics step;
- feet: spheres of ``end_effector.foot_radius`` at the feet's centres; the
  surface: a plane whose +z is the surface normal (towards the vehicle);
- normal contact: each foot a linear spring of ``surface.k_n`` (N/m) and a
  damper, in the static and the dynamic sense alike.  The feet meet the plane
  only through their own contact pairs, whose parameters are not mixed with
  the spheres' defaults; their impedance is MuJoCo's least (``MIN_IMP``), where
  the solver's force for the direct ``solref`` ``(-k, -b)`` is
  ``m (k depth + b closing speed)``, m the body's translational weight (its
  mass).  The damping gives the configured restitution on a foot's share
  ``m / max(n, 1)`` of the vehicle, n the feet reaching into the surface;
- friction: elliptic cone, ``condim`` 3, one coefficient ``mu = surface.mu_s``
  (MuJoCo has no kinetic coefficient; a sliding foot is resisted at mu_S, not
  mu_K), ``impratio`` and ``noslip_iterations`` as in ``SOLVER``, and a
  friction reference that settles a slip at ``FRICTION_SETTLE`` per step (the
  stick inside the cone is measured by ``tests/hil/test_plants.py``);
- crash: any contact of a non-foot geom (arms, rotor discs, body, EE face)
  with the surface, or a tilt beyond 70 deg.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from align_agent.config.model import Config

from .body import BodyState, cross3, quat_to_rot
from .plant import _ZERO3, Plant, StepTruth

# Solver settings (measured: tests/hil/test_plants.py, docs/mujoco.md).
SOLVER = {"timestep_substeps": 2, "impratio": 10.0, "noslip_iterations": 20, "iterations": 50}
ARM_RADIUS = 0.01  # m
BODY_HALF = (0.08, 0.08, 0.04)  # m, the central box
DISC_HALF_HEIGHT = 0.004  # m, a rotor disc
FACE_HALF_THICKNESS = 0.002  # m, the EE face disc
SLIDE_SPEED = 0.002  # m/s: a touching foot moving faster along the surface is sliding
FRICTION_SETTLE = 0.5  # share of a foot's slip speed the no-slip pass takes out per step (stable under 2)
MIN_IMP = 1.0e-4  # MuJoCo's least impedance (mjMINIMP): the contact force is the spring-damper's (docs/mujoco.md)


def _quat_z_to(n) -> tuple[float, float, float, float]:
    """The quaternion [w, x, y, z] turning +z onto the unit vector ``n``."""
    n = np.asarray(n, dtype=float)
    n = n / np.linalg.norm(n)
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ n)
    if c < -1.0 + 1e-12:
        return (0.0, 1.0, 0.0, 0.0)
    axis = np.cross(z, n)
    w = 1.0 + c
    q = np.array([w, *axis])
    return tuple((q / np.linalg.norm(q)).tolist())


def _fmt(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


class MujocoPlant(Plant):
    """:class:`Plant`'s interface with MuJoCo's rigid body and contact solver."""

    engine = "mujoco"

    def __init__(self, cfg: Config, scn, rng: np.random.Generator):
        super().__init__(cfg, scn, rng)
        self.model = mujoco.MjModel.from_xml_string(self._mjcf(cfg, scn))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
        self._plane = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "surface") if self.surface else -1
        self._feet_geoms = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot{j}") for j in range(3)]
        self._foot_of = {g: j for j, g in enumerate(self._feet_geoms)}
        mujoco.mj_forward(self.model, self.data)
        self._f6 = np.zeros(6)
        self._n_touch = 0  # feet reaching into the surface before the step (sets the pairs' damping)
        self._applied_surface = None
        self._sync_surface()

    # --------------------------------------------------------------- model
    def _mjcf(self, cfg: Config, scn) -> str:
        s = self.state
        J = self.body.J
        sub = SOLVER["timestep_substeps"]
        h = 1.0 / (scn.rates.physics_hz * sub)
        geoms = []
        r_foot = max(cfg.end_effector.foot_radius, 1e-3)
        for j, c in enumerate(self.feet_B - cfg.end_effector.foot_radius * self.a_B):
            geoms.append(
                f'<geom name="foot{j}" type="sphere" size="{r_foot:.6g}" pos="{_fmt(c)}" contype="0" conaffinity="0"/>'
            )
        geoms.append(f'<geom name="hull_body" type="box" size="{_fmt(BODY_HALF)}" pos="0 0 0"/>')
        pr = scn.plant.prop_radius
        for i, (r, u) in enumerate(zip(self.rotors.r_B, self.rotors.u_B)):
            geoms.append(f'<geom name="hull_arm{i}" type="capsule" size="{ARM_RADIUS}" fromto="0 0 0 {_fmt(r)}"/>')
            if pr > 0.0:
                geoms.append(
                    f'<geom name="hull_disc{i}" type="cylinder" size="{pr:.6g} {DISC_HALF_HEIGHT}" '
                    f'pos="{_fmt(r)}" quat="{_fmt(_quat_z_to(u))}"/>'
                )
        e = cfg.end_effector
        # The disc's front (towards the surface) in the face's plane, foot_protrusion behind the tips.
        face = self.cc_B - (e.foot_protrusion + FACE_HALF_THICKNESS) * self.a_B
        if e.face_radius:
            geoms.append(
                f'<geom name="hull_ee_face" type="cylinder" size="{e.face_radius:.6g} {FACE_HALF_THICKNESS}" '
                f'pos="{_fmt(face)}" quat="{_fmt(_quat_z_to(self.a_B))}"/>'
            )
        mast_end = face - 0.003 * self.a_B
        geoms.append(f'<geom name="hull_ee_mast" type="capsule" size="0.008" fromto="0 0 0 {_fmt(mast_end)}"/>')
        world, pairs = self._surface_xml(h)
        full = f"{J[0, 0]:.9g} {J[1, 1]:.9g} {J[2, 2]:.9g} {J[0, 1]:.9g} {J[0, 2]:.9g} {J[1, 2]:.9g}"
        return f"""
<mujoco model="align-vehicle">
  <option timestep="{h:.9g}" gravity="0 0 9.80665" cone="elliptic" integrator="implicitfast"
          impratio="{SOLVER["impratio"]}" noslip_iterations="{SOLVER["noslip_iterations"]}"
          iterations="{SOLVER["iterations"]}"/>
  <default><geom contype="1" conaffinity="1" condim="3" friction="0.5 0 0"/></default>
  <worldbody>
    {world}
    <body name="vehicle" pos="{_fmt(s.p_W)}" quat="{_fmt(s.q)}">
      <freejoint/>
      <inertial pos="0 0 0" mass="{self.mass:.9g}" fullinertia="{full}"/>
      {" ".join(geoms)}
    </body>
  </worldbody>
  <contact>{pairs}</contact>
</mujoco>"""

    def _surface_xml(self, h: float) -> tuple[str, str]:
        """The surface plane and the feet's contact pairs with it ("" without a surface)."""
        if self.surface is None:
            return "", ""
        srf = self.surface
        k, b = self._solref(1)
        world = (
            f'<geom name="surface" type="plane" size="0 0 1" pos="{_fmt(srf.P_W)}" '
            f'quat="{_fmt(_quat_z_to(srf.n_W))}" friction="{srf.mu_s:.6g} 0 0" condim="3" '
            f'solref="{-k:.6g} {-b:.6g}" priority="1"/>'
        )
        # The feet meet the surface only through these pairs: a spring-damper normal
        # (MIN_IMP), and a friction whose reference (solreffriction, B = b / MIN_IMP)
        # brings a slip to rest at FRICTION_SETTLE per step (docs/mujoco.md).
        pairs = "".join(
            f'<pair geom1="foot{j}" geom2="surface" condim="3" friction="{srf.mu_s:.6g} {srf.mu_s:.6g} 0 0 0" '
            f'solref="{-k:.6g} {-b:.6g}" solimp="{MIN_IMP} {MIN_IMP} 0.001 0.5 2" '
            f'solreffriction="-1 {-FRICTION_SETTLE * MIN_IMP / h:.6g}"/>'
            for j in range(3)
        )
        return world, pairs

    def _solref(self, n_touch: int) -> tuple[float, float]:
        """The contact's direct (stiffness, damping), 1/s^2 and 1/s, for ``n_touch`` feet touching:
        ``surface.k_n`` and the damping of its restitution on ``m / max(n_touch, 1)``, per kg."""
        srf = self.surface
        share = self.mass / max(n_touch, 1)
        c = 2.0 * _damping_ratio(srf.restitution) * math.sqrt(srf.k_n * share)
        return srf.k_n / self.mass, c / self.mass

    def _set_touching(self, n_touch: int) -> None:
        if n_touch != self._n_touch and self._plane >= 0:
            self.model.pair_solref[:, 1] = -self._solref(n_touch)[1]
        self._n_touch = n_touch

    def _sync_surface(self) -> None:
        """The plane follows the Python plant's choice of facet (faceted surfaces)."""
        if self._plane < 0 or self._applied_surface is self.surface:
            return
        self.model.geom_pos[self._plane] = self.surface.P_W
        self.model.geom_quat[self._plane] = _quat_z_to(self.surface.n_W)
        self.model.geom_friction[self._plane, 0] = self.surface.mu_s
        self.model.pair_friction[:, :2] = self.surface.mu_s
        self._applied_surface = self.surface

    # ---------------------------------------------------------------- step
    def place(self, p_W, q, v_W=(0.0, 0.0, 0.0), w_B=(0.0, 0.0, 0.0)) -> None:
        super().place(p_W, q, v_W, w_B)
        d = self.data
        d.qpos[:3], d.qpos[3:7] = p_W, q
        d.qvel[:3], d.qvel[3:6] = v_W, w_B
        mujoco.mj_forward(self.model, d)

    def on_stand(self, dt: float) -> None:
        super().on_stand(dt)
        self.data.qvel[:] = 0.0

    def step(self, dt: float, command: np.ndarray, armed: bool, n_steps: int = 1) -> StepTruth:
        target = self.rotors.target_thrust(command, armed)
        d, m = self.data, self.model
        tau_d_W, f_d_W = self._loads(dt * n_steps, self.R_W_B)
        sub = max(1, int(round(dt / m.opt.timestep)))
        w_sum = np.zeros(3)
        peak, peak_sum = np.zeros(3), 0.0
        for _ in range(n_steps):
            self.rotors.step(target, dt)
            w_rot = self.rotors.wrench_B()
            for _ in range(sub):
                R = d.xmat[self._body].reshape(3, 3)
                d.xfrc_applied[self._body, :3] = R @ w_rot[:3] + f_d_W
                d.xfrc_applied[self._body, 3:] = R @ w_rot[3:] + tau_d_W
                self._set_touching(self._feet_in())
                mujoco.mj_step(m, d)
                w_sum += d.qvel[3:6]
                if d.ncon:
                    fns = self._normal_forces()
                    np.maximum(peak, fns, out=peak)
                    peak_sum = max(peak_sum, float(fns.sum()))
        self._contacts(dt * n_steps)
        self.t += dt * n_steps
        self._read_state()
        self.w_mean_B = w_sum / (n_steps * sub)
        if self.facets and not any(f.f_n > 0.0 for f in self.feet.feet):
            self._select_facet(self.state.p_W + self.R_W_B @ self.cc_B)
            self._sync_surface()
        self._check_crash(self.R_W_B)
        feet = self.feet.feet if self.feet is not None else None
        f_c = sum((f.force_W for f in feet), np.zeros(3)) if feet else _ZERO3
        return self._truth(f_c, tau_d_W, peak, peak_sum)

    def _feet_in(self) -> int:
        """How many feet reach into the surface at the present pose: the contacts the next
        step will solve, so that a touchdown's first step is damped for them."""
        if self._plane < 0:
            return 0
        q = self.data.qpos
        c_W = q[:3] + self.feet.c_B @ quat_to_rot(q[3:7]).T
        return int((((c_W - self.surface.P_W) @ self.surface.n_W) < self.feet.r).sum())

    def _normal_forces(self) -> np.ndarray:
        """Normal force per foot (N) at the current MuJoCo step."""
        d, m = self.data, self.model
        out = np.zeros(3)
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if self._plane not in (g1, g2):
                continue
            j = self._foot_of.get(g2 if g1 == self._plane else g1)
            if j is not None:
                mujoco.mj_contactForce(m, d, i, self._f6)
                out[j] += self._f6[0]  # along the contact normal
        return out

    def _read_state(self) -> None:
        d = self.data
        q = d.qpos[3:7]
        self.state = BodyState(
            np.array(d.qpos[:3]),
            np.array(d.qvel[:3]),
            tuple(float(x) for x in q / np.linalg.norm(q)),
            np.array(d.qvel[3:6]),
        )

    def _contacts(self, dt: float) -> None:
        """Per-foot force (of the surface on the foot, W), sliding and slip over the last ``dt``
        (one state period: its last sample), and whether a hull part touches."""
        if self.feet is None:
            return
        d, m = self.data, self.model
        forces = [np.zeros(3) for _ in range(3)]
        hull_hit = False
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if self._plane not in (g1, g2):
                continue
            other = g2 if g1 == self._plane else g1
            j = self._foot_of.get(other)
            if j is None:
                hull_hit = True
                continue
            mujoco.mj_contactForce(m, d, i, self._f6)
            frame = c.frame.reshape(3, 3)
            f_W = frame.T @ self._f6[:3]  # on geom2, from geom1
            forces[j] += f_W if other == g2 else -f_W
        R = d.xmat[self._body].reshape(3, 3)
        v, w_W = d.qvel[:3], R @ d.qvel[3:6]
        n = self.surface.n_W
        for j, foot in enumerate(self.feet.feet):
            f = forces[j]
            f_n = float(f @ n)
            if f_n <= 0.0:
                foot.f_n, foot.force_W, foot.sliding = 0.0, np.zeros(3), False
                continue
            r = R @ self.feet.c_B[j] - self.feet.r * n  # contact point about the CoM, W
            v_cp = v + cross3(w_W, r)
            v_t = v_cp - float(v_cp @ n) * n
            speed = float(np.linalg.norm(v_t))
            foot.f_n, foot.force_W = f_n, f
            foot.sliding = speed > SLIDE_SPEED
            if foot.sliding:
                foot.slip_m += speed * dt
        if hull_hit and not self.crashed:
            self.crashed, self.crash_reason = True, "a non-foot part hit the surface"

    def foot_axis_forces(self) -> np.ndarray:
        if self.feet is None:
            return _ZERO3
        axis_W = self.R_W_B @ self.a_B
        return np.array([max(0.0, -float(f.force_W @ axis_W)) for f in self.feet.feet])


def _damping_ratio(restitution: float) -> float:
    """Damping ratio of a linear spring-damper contact whose restitution is ``restitution``."""
    e = min(max(restitution, 1e-6), 0.999)
    ln = math.log(e)
    return -ln / math.sqrt(math.pi**2 + ln * ln)
