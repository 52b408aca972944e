"""The plants the harness can fly: ``plant.engine`` in a scenario, ``--plant`` on the CLI."""

from __future__ import annotations

import numpy as np

from align_agent.config import ConfigError
from align_agent.config.model import Config

from ..scenario import ENGINES
from .plant import Plant

__all__ = ["ENGINES", "make_plant"]


def make_plant(cfg: Config, scn, rng: np.random.Generator) -> Plant:
    """The scenario's plant (``scn.plant.engine``), built from the config and the scenario."""
    if scn.plant.engine == "mujoco":
        try:  # an optional dependency: align-agent[mujoco]
            from .mujoco_plant import MujocoPlant
        except ImportError as e:
            raise ConfigError(
                "plant.engine", f"mujoco is not installed ({e}): pip install 'align-agent[mujoco]'"
            ) from None
        return MujocoPlant(cfg, scn, rng)
    return Plant(cfg, scn, rng)
