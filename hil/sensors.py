"""What the vehicle's sensors report: a noisy, delayed, biased state estimate
and quantised foot pressure sensors."""

from __future__ import annotations

import collections
import math

import numpy as np

from .physics.body import quat_mul, quat_to_rot
from .scenario import draw


class StateEstimate:
    """Noise (white, per sample), a constant attitude bias and a delay (s).

    Returns quaternions ([w, x, y, z], B->W) as ODOMETRY carries them; the
    attitude noise is a small random rotation applied in W.
    """

    def __init__(self, noise, rng: np.random.Generator):
        """``noise``: a :class:`hil.scenario.NoiseSpec`."""
        self.rng = rng
        self.sigma = np.repeat(
            [
                noise.position,
                noise.velocity,
                math.radians(noise.attitude_deg),
                noise.rate,
            ],
            3,
        )
        self.delay = noise.delay
        bias = float(draw(rng, noise.attitude_bias_deg))
        axis = rng.normal(size=3)
        axis[2] = 0.0  # roll/pitch bias: what leaves feet off the surface
        axis /= np.linalg.norm(axis)
        half = 0.5 * math.radians(bias)
        self.bias_q = (math.cos(half), *(math.sin(half) * axis).tolist())
        self.bias_deg = bias
        self._buf: collections.deque = collections.deque()

    def sample(self, t: float, p_W, v_W, q, w_B):
        """Push the true sample at ``t``; return the estimate due now: (t, p, v, q, w)."""
        self._buf.append((t, p_W, v_W, q, w_B))
        while len(self._buf) > 1 and self._buf[1][0] <= t - self.delay + 1e-12:
            self._buf.popleft()
        _, p, v, q, w = self._buf[0]
        e = self.rng.standard_normal(12) * self.sigma
        ex, ey, ez = (0.5 * e[6:9]).tolist()
        dq = (1.0, ex, ey, ez)
        qn = quat_mul(quat_mul(self.bias_q, dq), q)
        n = math.sqrt(sum(c * c for c in qn))
        return t, p + e[0:3], v + e[3:6], tuple(c / n for c in qn), w + e[9:12]


class PressureSensors:
    """Raw ADC counts: ``raw = F / gain + offset + noise``, rounded to integers."""

    def __init__(self, gains, noise_n: float, offset_counts, rng: np.random.Generator):
        self.gain = np.asarray(gains, dtype=float)
        self.noise = float(noise_n)
        if isinstance(offset_counts, tuple) and len(offset_counts) == 2:  # a Range
            self.offset = np.asarray(draw(rng, offset_counts, 3), dtype=float)
        else:
            self.offset = np.full(3, float(offset_counts))
        self.rng = rng
        self.fault = 0  # status bits (bit j = sensor j+1 fault)

    def raw(self, forces_n: np.ndarray) -> list[int]:
        counts = ((forces_n + self.rng.standard_normal(3) * self.noise) / self.gain + self.offset).tolist()
        return [max(-(2**31), min(2**31 - 1, round(c))) for c in counts]


__all__ = ["PressureSensors", "StateEstimate", "quat_to_rot"]
