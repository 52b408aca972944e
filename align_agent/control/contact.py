"""Contact indicators (paper section IV-A; DESIGN §3).

- per-foot contact with hysteresis and a sample counter, ``n_contact`` (the paper's i);
- ``beta``: angle between the EE axis and the inward surface normal ``-n``;
- ``d_CC``: distance of the tip centre CC from the surface plane, taken
  through the touching feet (they lie on the plane), so only the attitude and
  the normal are needed;
- ``delta``: mean over feet of RMSE(S_j / S_ref, 1), ``S_ref = |f_axis| / 3``;
- slip: tangential travel of each touching foot since its touchdown.

Surface normals ``n_W`` are unit vectors in W pointing from the surface
towards the vehicle.
"""

from __future__ import annotations

import math

import numpy as np


class FootContactDetector:
    """Hysteresis on each foot's force (N): on above ``on_n``, off below
    ``off_n``, each only after ``samples`` consecutive samples agree."""

    def __init__(self, on_n: float, off_n: float, samples: int):
        if not 0.0 < off_n < on_n:
            raise ValueError("need 0 < off_n < on_n")
        self.on_n, self.off_n, self.samples = float(on_n), float(off_n), int(samples)
        self.reset()

    def reset(self) -> None:
        self.touching = np.zeros(3, dtype=bool)
        self._count = [0, 0, 0]

    @property
    def n_contact(self) -> int:
        return int(self.touching.sum())

    def update(self, forces_n) -> np.ndarray:
        """Feed one sample of the three foot forces (N); returns the touching mask."""
        for j in range(3):
            f = float(forces_n[j])
            flip = (f < self.off_n) if self.touching[j] else (f > self.on_n)
            self._count[j] = self._count[j] + 1 if flip else 0
            if self._count[j] >= self.samples:
                self.touching[j] = not self.touching[j]
                self._count[j] = 0
        return self.touching


def beta_of(R_W_B: np.ndarray, a_B: np.ndarray, n_W: np.ndarray) -> float:
    """|beta| (rad): angle between the EE axis in W and ``-n_W``."""
    return beta_from_axis(R_W_B @ a_B, n_W)


def beta_from_axis(axis_W: np.ndarray, n_W: np.ndarray) -> float:
    """|beta| (rad) from the EE axis already expressed in W."""
    return math.acos(max(-1.0, min(1.0, -float(n_W @ axis_W))))


def dcc_of(R_W_B: np.ndarray, r_cc_B: np.ndarray, r_feet_B: np.ndarray, n_W: np.ndarray, touching) -> float:
    """d_CC (m): mean over touching feet of ``|n . R (r_cc - r_foot)|``; NaN if none touches."""
    nx, ny, nz = (R_W_B.T @ n_W).tolist()
    d = (r_cc_B - r_feet_B).tolist()
    total, k = 0.0, 0
    for j in range(3):
        if touching[j]:
            dj = d[j]
            total += abs(nx * dj[0] + ny * dj[1] + nz * dj[2])
            k += 1
    return total / k if k else math.nan


class SurfaceNormal:
    """The surface normal: configured, or learned as the mean ``-R a_B`` over the
    first ``samples`` samples with all three feet touching."""

    def __init__(self, configured_W=None, samples: int = 50):
        self.n_W = None if configured_W is None else np.asarray(configured_W, dtype=float)
        self.learned = False
        self._samples = int(samples)
        self._sum = np.zeros(3)
        self._k = 0

    def forget(self) -> None:
        """Drop a learned normal (a configured one stays): the next full contact learns anew."""
        if self.learned:
            self.n_W = None
            self.learned = False
        self._sum[:] = 0.0
        self._k = 0

    @property
    def known(self) -> bool:
        return self.n_W is not None

    def observe(self, R_W_B: np.ndarray, a_B: np.ndarray, n_contact: int) -> None:
        if self.n_W is not None or n_contact < 3:
            return
        self._sum -= R_W_B @ a_B
        self._k += 1
        if self._k >= self._samples:
            self.n_W = self._sum / np.linalg.norm(self._sum)
            self.learned = True


class DeltaWindow:
    """The paper's delta over the last ``size`` samples with ``S_ref >= min_ref_n``."""

    def __init__(self, size: int = 500, min_ref_n: float = 1.0 / 3.0):
        self.ratio = np.zeros((size, 3))
        self.size = int(size)
        self.min_ref_n = float(min_ref_n)
        self.count = 0
        self._i = 0

    def reset(self) -> None:
        self.count = 0
        self._i = 0

    def push(self, forces_n, f_axis_n: float) -> None:
        s_ref = abs(f_axis_n) / 3.0
        if s_ref < self.min_ref_n:
            return
        r = self.ratio[self._i]
        r[0], r[1], r[2] = forces_n[0] / s_ref, forces_n[1] / s_ref, forces_n[2] / s_ref
        self._i = (self._i + 1) % self.size
        self.count = min(self.count + 1, self.size)

    def delta(self) -> float:
        """Mean over feet of RMSE(S_j/S_ref, 1); NaN with no samples."""
        if not self.count:
            return math.nan
        e = self.ratio[: self.count] - 1.0
        return float(np.mean(np.sqrt(np.mean(e * e, axis=0))))


def delta_of(forces_n: np.ndarray, f_axis_n: np.ndarray) -> float:
    """The paper's delta of whole sequences (n, 3) and (n,), for reports."""
    forces_n = np.asarray(forces_n)
    s_ref = np.abs(np.asarray(f_axis_n)) / 3.0
    ok = s_ref > 0
    e = forces_n[ok] / s_ref[ok, None] - 1.0
    return float(np.mean(np.sqrt(np.mean(e * e, axis=0)))) if ok.any() else math.nan


class SlipMonitor:
    """Tangential travel (m) of each touching foot from a slowly following anchor.

    A foot's point moves as ``p_W + rho_j``, its lever ``rho_j = R r_j`` turned
    by the body rates from touchdown (``d rho_j = R (w x r_j) dt``), never read
    from the attitude estimate.  Only the motion since touchdown counts, so the
    tracked point starts at ``p_W`` and the lever's own value never enters.  Over seconds the gyro is drift-free
    while the fused attitude's tilt error wanders (0.5 deg of it at a 0.3 m
    lever reads as 2.6 mm of slip); pivoting about the foot still moves
    nothing, and a yaw slip still counts.  ``slipped`` latches once a foot is
    ``limit_m`` along the surface from its anchor, which starts at touchdown
    and follows the foot with time constant ``window_s`` (inf: travel since
    touchdown), so only a slide faster than about ``limit_m / window_s``
    counts and slow estimate drift over a long push does not.  Pass the
    surface normal, or ``-R a_B`` as a proxy while it is unknown.
    """

    def __init__(self, limit_m: float, window_s: float = math.inf):
        self.limit_m = float(limit_m)
        self.window_s = float(window_s)
        self.reset()

    def reset(self) -> None:
        self._anchor: list[list[float] | None] = [None, None, None]
        self._rho: list[list[float] | None] = [None, None, None]
        self.travel = [0.0, 0.0, 0.0]
        self.slipped = False
        self.slipped_foot = -1
        self._t: float | None = None

    def update(self, p_W, R_W_B, w_B, r_feet_B, touching, n_W, t: float) -> bool:
        """Feed one estimate (position m, attitude, body rates rad/s) at ``t`` (s)."""
        dt = 0.0 if self._t is None else max(0.0, t - self._t)
        self._t = t
        leak = 1.0 - math.exp(-dt / self.window_s)  # 0 for an infinite window
        # Python floats throughout: 3 feet x 3 axes is too small for numpy calls.
        px, py, pz = map(float, p_W)
        nx, ny, nz = map(float, n_W)
        R = None
        for j in range(3):
            if not touching[j]:
                self._anchor[j] = self._rho[j] = None
                self.travel[j] = 0.0
                continue
            if R is None:
                R = R_W_B.tolist()
                wx, wy, wz = w_B.tolist()
            rho = self._rho[j]
            a0, a1, a2 = map(float, r_feet_B[j])
            if rho is None:  # touchdown
                rho = [0.0, 0.0, 0.0]
            else:  # turned by the body rates: rho += R (w x r) dt
                c0, c1, c2 = (wy * a2 - wz * a1) * dt, (wz * a0 - wx * a2) * dt, (wx * a1 - wy * a0) * dt
                rho = [rho[i] + R[i][0] * c0 + R[i][1] * c1 + R[i][2] * c2 for i in range(3)]
            self._rho[j] = rho
            x = (px + rho[0], py + rho[1], pz + rho[2])
            a = self._anchor[j]
            if a is None:
                self._anchor[j] = list(x)
                continue
            dx, dy, dz = x[0] - a[0], x[1] - a[1], x[2] - a[2]
            if leak:
                self._anchor[j] = [a[0] + leak * dx, a[1] + leak * dy, a[2] + leak * dz]
            dn = dx * nx + dy * ny + dz * nz
            dx, dy, dz = dx - dn * nx, dy - dn * ny, dz - dn * nz
            travel = math.sqrt(dx * dx + dy * dy + dz * dz)
            self.travel[j] = travel
            if travel >= self.limit_m and not self.slipped:
                self.slipped, self.slipped_foot = True, j
        return self.slipped


class TiltAway:
    """How far (rad) the EE axis has turned where no pivot on the feet takes it,
    while the surface normal is unknown (docs/architecture.md, "Before the normal is known").

    The foot (or feet) that touch first are the nearest to the surface, so the
    surface normal leans from the EE axis at that moment, ``a0``, towards them:
    within 60 deg of their centroid's direction ``c``, the *wedge*.  A passive
    pivot turns the axis into that wedge (about one foot towards it, about the
    edge of two towards their midpoint, on the wedge's side) and no further than
    the normal.  A turn outside it is the vehicle rolling off its feet, which no
    alignment needs; about the edge of two feet it swings the EE face towards the
    surface, faster than the tilt from the approach axis shows, which does not
    know the direction.

    ``angle`` is the distance of the axis's displacement from ``a0`` (across
    ``a0``) to the wedge: 0 inside it, ``|d| sin(psi - 60 deg)`` at ``psi`` from
    ``c`` (``|d|`` beyond 150 deg).  It is 0 until a foot touches, and stays 0 if
    all three land at once (no direction).
    """

    HALF_WEDGE = math.radians(60.0)

    def __init__(self, a_B, r_cc_B, r_feet_B):
        self._a_B = tuple(float(v) for v in a_B)
        cc = np.asarray(r_cc_B, dtype=float)
        self._feet_B = [tuple(float(v) for v in np.asarray(r, dtype=float) - cc) for r in r_feet_B]
        self._cos_half = math.cos(self.HALF_WEDGE)
        self._sin_half = math.sin(self.HALF_WEDGE)
        self.reset()

    def reset(self) -> None:
        self.angle = 0.0
        self._a0: tuple[float, float, float] | None = None
        self._c: tuple[float, float, float] | None = None

    def update(self, R_W_B: np.ndarray, touching) -> float:
        """Feed the attitude and the touching feet; the angle outside the wedge (rad)."""
        if self._a0 is None:
            if not (touching[0] or touching[1] or touching[2]):
                return 0.0
            self._start(R_W_B, touching)
        if self._c is None:
            return 0.0
        R = R_W_B.tolist()
        a = self._a_B
        x = [R[i][0] * a[0] + R[i][1] * a[1] + R[i][2] * a[2] for i in range(3)]
        a0, c = self._a0, self._c
        k = x[0] * a0[0] + x[1] * a0[1] + x[2] * a0[2]
        d = [x[i] - k * a0[i] for i in range(3)]
        n = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if n < 1e-12:
            self.angle = 0.0
            return 0.0
        cos_psi = (d[0] * c[0] + d[1] * c[1] + d[2] * c[2]) / n
        if cos_psi >= self._cos_half:
            self.angle = 0.0
        else:  # sin(psi - 60 deg), capped at 1 beyond 150 deg
            sin_psi = math.sqrt(max(0.0, 1.0 - cos_psi * cos_psi))
            s = sin_psi * self._cos_half - cos_psi * self._sin_half
            self.angle = math.asin(min(1.0, n)) * (1.0 if cos_psi < -self._sin_half else s)
        return self.angle

    def _start(self, R_W_B: np.ndarray, touching) -> None:
        R = np.asarray(R_W_B, dtype=float)
        a0 = R @ np.array(self._a_B)
        c = R @ np.mean([self._feet_B[j] for j in range(3) if touching[j]], axis=0)
        c = c - (c @ a0) * a0
        nc = float(np.linalg.norm(c))
        self._a0 = tuple(float(v) for v in a0)
        self._c = tuple(float(v) for v in c / nc) if nc > 1e-9 else None
