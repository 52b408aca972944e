"""QGroundControl ``.params`` files: ``vehicle comp name value type`` per line."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

INT32, REAL32 = 6, 9


@dataclass
class Param:
    name: str
    value: float
    type: int  # MAV_PARAM_TYPE


def default_params_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "firmware_params"


def read_params(path: str | Path) -> dict[str, Param]:
    out: dict[str, Param] = {}
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) != 5:
            raise ValueError(f"{path}:{n}: expected 5 fields, got {len(parts)}")
        _, _, name, value, ptype = parts
        out[name] = Param(name, float(value), int(ptype))
    return out
