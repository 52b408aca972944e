"""The fake flight controller's parameter store, loaded from a ``firmware_params/`` file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from align_agent.params import INT32, REAL32
from align_agent.params import read_params as _read

__all__ = ["INT32", "REAL32", "Param", "default_params_dir", "read_params"]


@dataclass
class Param:
    """A live parameter: PARAM_SET changes ``value``."""

    name: str
    value: float
    type: int  # MAV_PARAM_TYPE


def default_params_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "firmware_params"


def read_params(path: str | Path) -> dict[str, Param]:
    return {k: Param(p.name, p.value, p.type) for k, p in _read(path).items()}
