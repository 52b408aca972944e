"""What the vehicle's sensors report: a noisy, delayed, biased state estimate
with time-correlated errors, and foot pressure sensors as they are (gain
error, hysteresis, drift, offsets, noise, quantisation, and the USB-serial
link's latency with jitter)."""

from __future__ import annotations

import collections
import math

import numpy as np

from .physics.body import quat_mul, quat_to_rot
from .scenario import draw


class GaussMarkov:
    """First-order Gauss–Markov process per axis: stationary standard deviation
    ``sigma`` and correlation time ``tau`` (s), started from its stationary law."""

    def __init__(self, sigma, tau: float, rng: np.random.Generator):
        self.sigma = np.asarray(sigma, dtype=float)
        self._sigma = self.sigma.ravel().tolist()
        self.tau = float(tau)
        self.rng = rng
        self.restart(rng)

    def restart(self, rng: np.random.Generator) -> None:
        """A fresh draw from the stationary law, on ``rng``."""
        self.rng = rng
        self.x = self.sigma * rng.standard_normal(self.sigma.shape)
        self.t = None

    def at(self, t: float) -> np.ndarray:
        if self.t is not None and t > self.t and self.tau > 0.0:
            a = math.exp(-(t - self.t) / self.tau)
            c = math.sqrt(1.0 - a * a)
            z = self.rng.standard_normal(self.sigma.shape).tolist()
            # Python floats per axis (a few values): a x + (c sigma) z, as numpy would.
            self.x = np.array([a * x + (c * s) * zz for x, s, zz in zip(self.x.tolist(), self._sigma, z)])
        self.t = t
        return self.x


class StateEstimate:
    """White noise (per sample), a Gauss–Markov error on roll/pitch and on
    position, a constant attitude bias and a delay (s).

    Returns quaternions ([w, x, y, z], B->W) as ODOMETRY carries them; the
    attitude errors are small rotations applied in W.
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
        g = math.radians(noise.attitude_gm_deg)
        self.att_gm = GaussMarkov((g, g, 0.0), noise.attitude_gm_tau, rng)  # roll, pitch in W
        self.pos_gm = GaussMarkov((noise.position_gm,) * 3, noise.position_gm_tau, rng)
        self._buf: collections.deque = collections.deque()

    def rng_reset(self, rng: np.random.Generator) -> None:
        """Restart every noise stream from ``rng`` (the harness does so when the
        companion starts streaming, so a run does not depend on how long it idled)."""
        self.rng = rng
        self.att_gm.restart(rng)
        self.pos_gm.restart(rng)

    def sample(self, t: float, p_W, v_W, q, w_B):
        """Push the true sample at ``t``; return the estimate due now: (t, p, v, q, w)."""
        self._buf.append((t, p_W, v_W, q, w_B))
        while len(self._buf) > 1 and self._buf[1][0] <= t - self.delay + 1e-12:
            self._buf.popleft()
        _, p, v, q, w = self._buf[0]
        # Python floats per component: a dozen values, cheaper than numpy's per-call cost.
        e = (self.rng.standard_normal(12) * self.sigma).tolist()
        ax, ay, az = self.att_gm.at(t).tolist()
        dq = (1.0, 0.5 * (e[6] + ax), 0.5 * (e[7] + ay), 0.5 * (e[8] + az))
        q0, q1, q2, q3 = quat_mul(quat_mul(self.bias_q, dq), q)
        n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        gx, gy, gz = self.pos_gm.at(t).tolist()
        px, py, pz = p.tolist()
        vx, vy, vz = v.tolist()
        wx, wy, wz = w.tolist()
        return (
            t,
            np.array((px + e[0] + gx, py + e[1] + gy, pz + e[2] + gz)),
            np.array((vx + e[3], vy + e[4], vz + e[5])),
            (q0 / n, q1 / n, q2 / n, q3 / n),
            np.array((wx + e[9], wy + e[10], wz + e[11])),
        )


class PressureSensors:
    """The three load cells and the foot MCU's ADC, sampled at the MCU's rate.

    Per foot: ``F_meas = play_h((1 + g_j) F) + drift_j(t) + noise``, then
    ``raw = F_meas / gain + offset``, rounded.  ``g_j``: a gain error drawn per
    seed in ±``gain_error``; ``play_h``: hysteresis as a play operator of
    width ``hysteresis_n`` (the output follows the input only once it has
    moved ``h/2`` the other way); ``drift_j``: a random walk of
    ``drift_n_per_s`` N/√s.  Frames reach the daemon ``latency`` s after
    the sample plus up to ``jitter`` s, in order (a USB-serial adapter
    buffers, it does not reorder).
    """

    def __init__(self, gains, noise, rng: np.random.Generator):
        """``gains``: the config's N per count; ``noise``: a :class:`hil.scenario.NoiseSpec`."""
        self.gain = np.asarray(gains, dtype=float)
        self.noise = float(noise.feet_noise_n)
        self.offset = np.asarray(draw(rng, noise.feet_offset_counts, 3), dtype=float)
        g = noise.feet_gain_error
        self.gain_error = rng.uniform(-g, g, 3) if g > 0 else np.zeros(3)
        self.hyst = float(noise.feet_hysteresis_n)
        self.drift_rate = float(noise.feet_drift_n_per_s)
        self.latency = float(noise.feet_latency)
        self.jitter = float(noise.feet_jitter)
        self.rng = rng
        self.fault = 0  # status bits (bit j = sensor j+1 fault)
        self._play = [0.0] * 3
        self._drift = [0.0] * 3
        self._gain, self._offset = self.gain.tolist(), self.offset.tolist()
        self._gain_error = self.gain_error.tolist()
        self._t = None
        self._queue: collections.deque = collections.deque()  # (due_t, t_sample, raw, status)

    def raw(self, forces_n: np.ndarray, t: float | None = None) -> list[int]:
        """ADC counts for the true axial foot forces ``forces_n`` (N) sampled at ``t`` (s)."""
        # Python floats per foot: three values, cheaper than numpy's per-call cost.
        h = 0.5 * self.hyst
        f = [(1.0 + g) * x for g, x in zip(self._gain_error, np.asarray(forces_n, dtype=float).tolist())]
        self._play = [min(max(pl, x - h), x + h) for pl, x in zip(self._play, f)]
        if t is not None and self._t is not None and self.drift_rate > 0.0:
            k = self.drift_rate * math.sqrt(max(0.0, t - self._t))
            self._drift = [d + k * z for d, z in zip(self._drift, self.rng.standard_normal(3).tolist())]
        self._t = t
        noise = self.rng.standard_normal(3).tolist()
        counts = [
            (pl + d + z * self.noise) / g + o
            for pl, d, z, g, o in zip(self._play, self._drift, noise, self._gain, self._offset)
        ]
        return [max(-(2**31), min(2**31 - 1, round(c))) for c in counts]

    def rng_reset(self, rng: np.random.Generator) -> None:
        """Restart the noise and drift from ``rng``; frames still on the link are dropped."""
        self.rng = rng
        self._drift = [0.0] * 3
        self._t = None
        self._queue.clear()

    def sample(self, t: float, forces_n: np.ndarray) -> None:
        """Take the MCU's sample at ``t`` and queue its frame on the link."""
        # jitter x random(): what uniform(0, jitter) computes from the same draw, without its wrapper.
        due = t + self.latency + (self.jitter * self.rng.random() if self.jitter > 0 else 0.0)
        if self._queue:
            due = max(due, self._queue[-1][0])
        self._queue.append((due, t, self.raw(forces_n, t), self.fault))

    def due(self, t: float):
        """Frames that have reached the daemon by ``t``: (t_sample, raw, status) each."""
        q = self._queue
        while q and q[0][0] <= t + 1e-12:
            _, ts, raw, st = q.popleft()
            yield ts, raw, st


__all__ = ["GaussMarkov", "PressureSensors", "StateEstimate", "quat_to_rot"]
