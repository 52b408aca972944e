"""Momentum-based external wrench observer (Ruggiero et al. 2014; Tomic & Ott).

Every channel lives in the body frame B (FRD), about the CoM, like the rest
of the control law: generalised momentum ``p = M [v_B; w_B]`` and

    ``w_e_hat(t) = K (p(t) - p(t0) - \\int_{t0}^{t} (w_a - C v - g + w_e_hat) dt)``

so that ``d w_e_hat / dt = K (w_e - w_e_hat)``: a first-order filter of the
true external wrench with time constant ``1/K_i`` per channel.  Discretised
with the left rectangle rule it is
``w_k+1 = (1 - K dt) w_k + K dt w_e``: stable for ``0 < K dt < 2``.

Inputs are timestamped; ``w_a`` is the wrench *actually applied* since the
previous sample (the allocator's achieved wrench, not the request).  A gap
longer than ``max_gap`` (or a non-increasing timestamp) re-anchors the
integral at the current momentum while holding the estimate, and marks the
output invalid until ``settle`` good samples have passed.
"""

from __future__ import annotations

import numpy as np

from .dynamics import bias_wrench
from .state import VehicleState


class MomentumObserver:
    def __init__(
        self,
        mass: float,
        J: np.ndarray,
        gain: tuple[float, ...] | np.ndarray,
        max_gap: float,
        settle: int = 5,
        bias_time: float = 0.0,
    ):
        self.mass = float(mass)
        self.bias_time = float(bias_time)  # s: the bias's running mean forgets with this time constant (0: never)
        self.J = np.array(J, dtype=float)
        self.K = np.array(gain, dtype=float)
        if self.K.shape != (6,) or np.any(self.K <= 0):
            raise ValueError("observer gain must be 6 positive values (1/s)")
        self.max_gap = float(max_gap)
        self.settle = int(settle)
        self.reset()

    def reset(self) -> None:
        """Forget everything, including the bias."""
        self.w_hat = np.zeros(6)  # raw estimate, N / N m
        self.bias = np.zeros(6)
        self._t: float | None = None
        self._I = np.zeros(6)  # p(t0) + \int (...)
        self._n_prev = np.zeros(6)  # -C v - g at the previous sample
        self._good = 0
        self._bias_mean = np.zeros(6)
        self._bias_n = 0
        self.learning_bias = False
        self.reanchors = 0

    @property
    def valid(self) -> bool:
        """True once ``settle`` consecutive samples have been integrated."""
        return self._good >= self.settle

    @property
    def estimate(self) -> np.ndarray:
        """Bias-corrected external wrench on the vehicle (6,), B, N and N m."""
        return self.w_hat - self.bias

    def _momentum(self, s: VehicleState) -> np.ndarray:
        p = np.empty(6)
        p[:3] = self.mass * s.v_B
        p[3:] = self.J @ s.w_B
        return p

    def update(self, state: VehicleState, w_applied_B: np.ndarray, h: np.ndarray | None = None) -> np.ndarray:
        """Advance to ``state`` given the wrench applied since the previous sample.

        ``h`` is ``C v + g`` at ``state`` if the caller already has it.
        """
        p = self._momentum(state)
        dt = None if self._t is None else state.t - self._t
        if dt is None or not (0.0 < dt <= self.max_gap):
            # Missing or old input: re-anchor so that K (p - I) equals the held estimate.
            if dt is not None:
                self.reanchors += 1
            self._I = p - self.w_hat / self.K
            self._good = 0
        else:
            self._I += dt * (w_applied_B + self._n_prev + self.w_hat)
            self.w_hat = self.K * (p - self._I)
            self._good += 1
            if self.learning_bias:
                # The plain mean of the samples so far, until it spans bias_time: from then
                # on an exponential mean of that time constant (docs/architecture.md).
                self._bias_n += 1
                k = 1.0 / self._bias_n
                if self.bias_time > 0.0:
                    k = max(k, dt / self.bias_time)
                self._bias_mean += k * (self.w_hat - self._bias_mean)
        if h is None:
            h = bias_wrench(self.mass, self.J, state.v_B, state.w_B, state.R_W_B)
        self._n_prev = -h
        self._t = state.t
        return self.estimate

    # Bias: the mean raw estimate over free flight (model error, thrust-coefficient
    # mismatch, CoM offset) is removed from the output.  A window of about bias_time
    # averages out a disturbance that varies faster; a short one would adopt it.
    def start_bias(self) -> None:
        self._bias_mean[:] = 0.0
        self._bias_n = 0
        self.learning_bias = True

    def freeze_bias(self) -> int:
        """Adopt the running mean as the bias; returns the number of samples it saw."""
        self.learning_bias = False
        if self._bias_n:
            self.bias = self._bias_mean.copy()
        return self._bias_n


def ee_force_on_surface(w_e_B: np.ndarray, a_B: np.ndarray) -> float:
    """``f_est``: force the EE applies to the surface along a (N, positive = pushing).

    The surface pushes the vehicle along ``-a``; the EE pushes the surface along ``+a``.
    """
    return -float(a_B @ w_e_B[:3])
