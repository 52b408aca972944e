"""One declaration per key: a file section as a frozen dataclass whose fields carry
their default, unit, bounds and meaning (:func:`key`).

- :func:`read_section` builds the dataclass from a :class:`~.reader.Node`, every error
  naming its key path, and rejects keys no field reads;
- :func:`defaults` is the mapping of the section's defaults (what a file may leave out);
- :func:`key_table` is the section's table for the documentation, from the same fields.

A field's ``kind`` says how it is read: ``number``, ``integer``, ``boolean``, ``string``
(``choices``), ``vector`` (``n``, ``unit``, ``optional``), ``range`` (a value or
``[lo, hi]``), ``optional`` (a number or null), or a function ``(node, key) -> value``
for a shape of its own.  Bounds (``gt``, ``ge``, ``lt``, ``le``) go to the reader.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from .reader import ConfigError, Node, number_list

_NO_VALUE = dataclasses.MISSING


def key(default: Any, *, unit: str = "", doc: str = "", kind: Any = "number", value: Any = _NO_VALUE, **opts):
    """A section field: ``default`` as a file would write it, ``unit``, ``doc`` (one
    line), ``kind`` and its reader options.  ``value``: the dataclass's own default for
    code that builds the section directly (tests, ``dataclasses.replace``)."""
    md = {"default": default, "unit": unit, "doc": doc, "kind": kind, "opts": opts}
    if value is _NO_VALUE:
        return dataclasses.field(metadata=md)
    return dataclasses.field(default=value, metadata=md)


def read_range(n: Node, name: str) -> tuple[float, float]:
    """A value ``x`` as ``(x, x)``, or ``[lo, hi]`` with ``lo <= hi``."""
    v = n.raw_value(name, None)
    p = n.key_path(name)
    if isinstance(v, (list, tuple)):
        lo, hi = number_list(p, v, 2)
        if lo > hi:
            raise ConfigError(p, f"[lo, hi] with lo <= hi, got {list(v)}")
        return (lo, hi)
    x = Node({name: v}, n.path).number(name)
    return (x, x)


def read_optional(n: Node, name: str, **bounds) -> float | None:
    """A number, or None when the key is null."""
    return None if n.raw_value(name, None) is None else n.number(name, **bounds)


def _vector(n: Node, name: str, n_values: int, unit: bool = False, optional: bool = False):
    if optional:
        return n.vector(name, n_values, None, unit=unit)
    return n.vector(name, n_values, unit=unit)


_KINDS = {
    "number": lambda n, k, o: n.number(k, **o),
    "integer": lambda n, k, o: n.integer(k, **o),
    "boolean": lambda n, k, o: n.boolean(k),
    "string": lambda n, k, o: n.string(k, **o),
    "vector": lambda n, k, o: _vector(n, k, o["n"], o.get("unit", False), o.get("optional", False)),
    "range": lambda n, k, o: read_range(n, k),
    "optional": lambda n, k, o: read_optional(n, k, **o),
}


def _keys(cls) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if "kind" in f.metadata]


def read_section(n: Node, cls):
    """``cls`` from the node's mapping (defaults already merged in); ConfigError names the key."""
    values = {}
    for f in _keys(cls):
        kind, opts = f.metadata["kind"], f.metadata["opts"]
        values[f.name] = kind(n, f.name, **opts) if callable(kind) else _KINDS[kind](n, f.name, opts)
    n.finish()
    return cls(**values)


def defaults(cls) -> dict[str, Any]:
    """The section's defaults, as a file would write them."""
    return {f.name: f.metadata["default"] for f in _keys(cls)}


def _shown(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, str):
        return v
    return json.dumps(v)


def key_table(section: str, cls) -> str:
    """The section's keys as a markdown table: key, default, unit, meaning."""
    rows = ["| key | default | unit | meaning |", "|---|---|---|---|"]
    for f in _keys(cls):
        md = f.metadata
        rows.append(f"| `{section}.{f.name}` | `{_shown(md['default'])}` | {md['unit']} | {md['doc']} |")
    return "\n".join(rows)
