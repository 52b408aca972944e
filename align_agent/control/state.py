"""Inputs of the control core: timestamped vehicle state and motion references."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class VehicleState:
    """One state-estimate sample.

    Attributes
    ----------
    t : s, flight-controller timestamp of the sample (``time_usec`` / 1e6).
    p_W : (3,) m, CoM position, NED.
    v_B : (3,) m/s, CoM velocity in B (FRD).
    R_W_B : (3, 3) attitude, maps B coordinates to W.
    w_B : (3,) rad/s, body rates (FRD).
    """

    t: float
    p_W: np.ndarray
    v_B: np.ndarray
    R_W_B: np.ndarray
    w_B: np.ndarray

    @classmethod
    def from_world_velocity(cls, t, p_W, v_W, R_W_B, w_B) -> VehicleState:
        R = np.asarray(R_W_B, dtype=float)
        return cls(t, np.asarray(p_W, dtype=float), R.T @ np.asarray(v_W, dtype=float), R, np.asarray(w_B, dtype=float))

    @property
    def v_W(self) -> np.ndarray:
        return self.R_W_B @ self.v_B


@dataclass
class MotionReference:
    """Pose reference with feed-forward (all zero-derivative by default); treat as immutable.

    p_W (m), v_W (m/s), a_W (m/s^2): NED.  R_W_B: reference attitude.
    w_B (rad/s), dw_B (rad/s^2): reference body rates, reference body frame.
    """

    p_W: np.ndarray
    R_W_B: np.ndarray
    v_W: np.ndarray = field(default_factory=lambda: np.zeros(3))
    a_W: np.ndarray = field(default_factory=lambda: np.zeros(3))
    w_B: np.ndarray = field(default_factory=lambda: np.zeros(3))
    dw_B: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        # References are replaced, not mutated, so this is computed once.
        self.moving = any(self.v_W.tolist() + self.a_W.tolist() + self.w_B.tolist() + self.dw_B.tolist())

    @classmethod
    def hold(cls, state: VehicleState) -> MotionReference:
        """Hold the current pose (bumpless entry into pose control)."""
        return cls(p_W=np.array(state.p_W, dtype=float), R_W_B=np.array(state.R_W_B, dtype=float))
