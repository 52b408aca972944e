"""Flight-controller parameters: QGroundControl ``.params`` files and their comparison.

A file lists ``vehicle-id component-id name value type`` per line (type 6 =
INT32, 9 = REAL32).  The daemon reads the same names from the flight
controller over the parameter protocol at start-up and refuses ENABLE while
any differs; ``align-agent check --params`` compares two files offline.
PX4 encodes INT32 values byte-wise in PARAM_VALUE's float field.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from pathlib import Path

INT32, REAL32 = 6, 9


@dataclass(frozen=True)
class Param:
    name: str
    value: float
    type: int


def read_params(path: str | Path) -> dict[str, Param]:
    """Parse a ``.params`` file; raises ValueError naming the line on a bad one."""
    out: dict[str, Param] = {}
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) != 5:
            raise ValueError(f"{path}:{n}: expected 5 fields, got {len(parts)}")
        try:
            out[parts[2]] = Param(parts[2], float(parts[3]), int(parts[4]))
        except ValueError:
            raise ValueError(f"{path}:{n}: bad value or type") from None
    return out


def decode_value(value: float, ptype: int) -> float:
    """A PARAM_VALUE's value as a number (INT32 byte-wise, as PX4 sends it)."""
    if ptype in (INT32, 5, 4, 3, 2, 1):  # integer types: the bits, not a cast
        return float(struct.unpack("<i", struct.pack("<f", value))[0])
    return float(value)


def differences(expected: dict[str, Param], actual: dict[str, float], tolerance: float = 1e-4) -> list[str]:
    """``NAME actual != expected`` for each parameter that differs or is missing."""
    out = []
    for name, p in sorted(expected.items()):
        if name not in actual:
            out.append(f"{name} missing (want {p.value:g})")
            continue
        a = actual[name]
        ok = a == p.value if p.type == INT32 else math.isclose(a, p.value, rel_tol=tolerance, abs_tol=1e-9)
        if not ok:
            out.append(f"{name} {a:g} != {p.value:g}")
    return out
