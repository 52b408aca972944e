"""A strict reader for nested YAML mappings.

Every accessor names the key path it reads, so a bad value is reported as
``vehicle.rotors[3].axis: not a unit vector (norm 1.3)``.  Keys that nobody
read are reported by :meth:`Node.finish`, so typos never pass silently.
"""

from __future__ import annotations

import difflib
import math
from typing import Any

REQUIRED = object()
"""Sentinel default: the key must be present."""


class ConfigError(ValueError):
    """An invalid configuration value, with the key path that holds it."""

    def __init__(self, path: str, reason: str):
        super().__init__(f"{path}: {reason}" if path else reason)
        self.path = path
        self.reason = reason

    def __reduce__(self):  # picklable, so it crosses process pools and Dask workers intact
        return (type(self), (self.path, self.reason))


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class Node:
    """One mapping of the config, read key by key."""

    def __init__(self, raw: Any, path: str = ""):
        if raw is None:
            raw = {}
        if not isinstance(raw, dict):
            raise ConfigError(path or "(top level)", f"expected a mapping, got {type(raw).__name__}")
        for k in raw:
            if not isinstance(k, str):
                raise ConfigError(path or "(top level)", f"key {k!r} is not a string")
        self.raw = raw
        self.path = path
        self._read: set[str] = set()

    def key_path(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.raw and self.raw[key] is not None

    def _get(self, key: str, default: Any) -> Any:
        self._read.add(key)
        if key not in self.raw or self.raw[key] is None:
            if default is REQUIRED:
                raise ConfigError(self.key_path(key), "required key is missing")
            return default
        return self.raw[key]

    def number(self, key, default=REQUIRED, *, gt=None, ge=None, lt=None, le=None) -> float:
        """A finite real number, optionally bounded (``gt`` = strictly greater...)."""
        v = self._get(key, default)
        p = self.key_path(key)
        if not _is_number(v):
            raise ConfigError(p, f"expected a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise ConfigError(p, f"must be finite, got {v!r}")
        _bounds(p, v, gt, ge, lt, le)
        return v

    def integer(self, key, default=REQUIRED, *, ge=None, le=None) -> int:
        v = self._get(key, default)
        p = self.key_path(key)
        if not isinstance(v, int) or isinstance(v, bool):
            raise ConfigError(p, f"expected an integer, got {v!r}")
        _bounds(p, v, None, ge, None, le)
        return int(v)

    def boolean(self, key, default=REQUIRED) -> bool:
        v = self._get(key, default)
        if not isinstance(v, bool):
            raise ConfigError(self.key_path(key), f"expected true or false, got {v!r}")
        return v

    def string(self, key, default=REQUIRED, *, choices=None, allow_none=False) -> str | None:
        self._read.add(key)
        if allow_none and key in self.raw and self.raw[key] is None:
            return None
        v = self._get(key, default)
        if v is None and allow_none:
            return None
        p = self.key_path(key)
        if not isinstance(v, str) or not v:
            raise ConfigError(p, f"expected a non-empty string, got {v!r}")
        if choices is not None and v not in choices:
            raise ConfigError(p, f"must be one of {', '.join(choices)}; got {v!r}")
        return v

    def vector(self, key, n: int, default=REQUIRED, *, unit=False, ge=None, gt=None) -> tuple[float, ...]:
        """A list of ``n`` finite numbers; ``unit=True`` demands norm 1 (to 1e-3)."""
        v = self._get(key, default)
        if v is None and default is None:
            return None
        p = self.key_path(key)
        vals = number_list(p, v, n)
        for i, x in enumerate(vals):
            _bounds(f"{p}[{i}]", x, gt, ge, None, None)
        if unit:
            norm = math.sqrt(sum(x * x for x in vals))
            if abs(norm - 1.0) > 1e-3:
                raise ConfigError(p, f"not a unit vector (norm {norm:.4g})")
        return vals

    def int_list(self, key, default=REQUIRED, *, ge=None, le=None) -> tuple[int, ...]:
        v = self._get(key, default)
        p = self.key_path(key)
        if not isinstance(v, (list, tuple)):
            raise ConfigError(p, f"expected a list of integers, got {v!r}")
        out = []
        for i, x in enumerate(v):
            if not isinstance(x, int) or isinstance(x, bool):
                raise ConfigError(f"{p}[{i}]", f"expected an integer, got {x!r}")
            _bounds(f"{p}[{i}]", x, None, ge, None, le)
            out.append(int(x))
        return tuple(out)

    def section(self, key, required=False) -> Node:
        self._read.add(key)
        if key not in self.raw or self.raw[key] is None:
            if required:
                raise ConfigError(self.key_path(key), "required section is missing")
            return Node({}, self.key_path(key))
        return Node(self.raw[key], self.key_path(key))

    def sections(self, key) -> list[Node]:
        """A list of mappings, each as a :class:`Node` with an indexed path."""
        v = self._get(key, REQUIRED)
        p = self.key_path(key)
        if not isinstance(v, list) or not v:
            raise ConfigError(p, f"expected a non-empty list of mappings, got {v!r}")
        return [Node(item, f"{p}[{i}]") for i, item in enumerate(v)]

    def raw_value(self, key, default=None) -> Any:
        return self._get(key, default)

    def finish(self) -> None:
        """Raise on the first key that no accessor read."""
        for k in self.raw:
            if k not in self._read:
                close = difflib.get_close_matches(k, sorted(self._read), n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise ConfigError(self.key_path(k), f"unknown key{hint}")


def number_list(path: str, v: Any, n: int) -> tuple[float, ...]:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ConfigError(path, f"expected a list of {n} numbers, got {v!r}")
    out = []
    for i, x in enumerate(v):
        if not _is_number(x) or not math.isfinite(float(x)):
            raise ConfigError(f"{path}[{i}]", f"expected a finite number, got {x!r}")
        out.append(float(x))
    return tuple(out)


def _bounds(p, v, gt, ge, lt, le) -> None:
    if gt is not None and not v > gt:
        raise ConfigError(p, f"must be > {gt}, got {v}")
    if ge is not None and not v >= ge:
        raise ConfigError(p, f"must be >= {ge}, got {v}")
    if lt is not None and not v < lt:
        raise ConfigError(p, f"must be < {lt}, got {v}")
    if le is not None and not v <= le:
        raise ConfigError(p, f"must be <= {le}, got {v}")
