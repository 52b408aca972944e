"""The checks of a config that need the vehicle model it describes and its allocator:
full actuation (rank 6), the tip ahead of every rotor, hover within ``vehicle.hover_margin``
and the default push reachable from hover (docs/architecture.md, "Layers")."""

from __future__ import annotations

import numpy as np

from ..config import Config, ConfigError
from ..geometry import GRAVITY_M_S2
from ..vehicle import build
from . import make_allocator


def _rotor_path(cfg: Config) -> str:
    return "vehicle.rotors"


def check(cfg: Config) -> None:
    """Raise :class:`ConfigError` on the first inconsistency between sections."""
    if cfg.force.target > cfg.limits.max_force:
        raise ConfigError("force.target", f"{cfg.force.target} N exceeds limits.max_force ({cfg.limits.max_force} N)")
    model = build(cfg)
    alloc = make_allocator(model)
    rank = int(np.linalg.matrix_rank(alloc.A, tol=1e-6 * float(np.abs(alloc.A).max())))
    if rank < 6:
        raise ConfigError(
            _rotor_path(cfg), f"allocation matrix has rank {rank}: the vehicle is not fully actuated (needs rank 6)"
        )
    a = model.ee.a_B
    tip = float(a @ model.ee.r_cc_B)
    reach = float(np.max(model.rotors.r_B @ a))
    if tip <= reach:
        raise ConfigError(
            "end_effector.position",
            f"the tip must protrude beyond every rotor along end_effector.axis (tip {tip:.3f} m, rotor {reach:.3f} m)",
        )
    weight = model.mass * GRAVITY_M_S2
    hover = np.array([0.0, 0.0, -weight, 0.0, 0.0, 0.0])
    res = alloc.allocate(hover)
    rs = model.rotors
    allowed = rs.t_min + (1.0 - cfg.vehicle.hover_margin) * (rs.t_max - rs.t_min)
    if res.saturated or np.any(np.abs(res.thrust_n) > allowed + 1e-9):
        i = int(np.argmax(np.abs(res.thrust_n) - allowed))
        raise ConfigError(
            _rotor_path(cfg),
            f"hover needs {abs(res.thrust_n[i]):.2f} N on rotor {i}, above the {allowed[i]:.2f} N "
            f"that vehicle.hover_margin ({cfg.vehicle.hover_margin}) allows",
        )
    # Pushing at the default force from level hover must be reachable too
    # (ceiling: the push adds to the lift; wall: it needs lateral thrust).
    push = hover.copy()
    push[:3] += cfg.force.target * a
    if alloc.allocate(push).saturated:
        raise ConfigError("force.target", f"hovering while pushing {cfg.force.target} N exceeds the rotor limits")
