"""Shared output helpers for the CLI."""

from __future__ import annotations

import json
import math
import sys


def clean(obj):
    """JSON-safe copy: NaN/inf become null, numpy scalars and arrays become Python."""
    if hasattr(obj, "tolist"):
        obj = obj.tolist()
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def print_json(obj) -> None:
    json.dump(clean(obj), sys.stdout, sort_keys=False)
    sys.stdout.write("\n")


def fmt(v, unit: str = "", digits: int = 4) -> str:
    if v is None:
        return "n/a (input missing)"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"
