"""One declaration per key: a file section as a frozen dataclass whose fields carry
their default, unit, bounds and meaning (:func:`key`).

- :func:`read_section` builds the dataclass from a :class:`~.reader.Node`, every error
  naming its key path, and rejects keys no field reads;
- :func:`defaults` is the mapping of the section's defaults (what a file may leave out);
- :func:`key_table` is the section's table for the documentation, from the same fields.

A field's ``kind`` says how it is read: ``number``, ``integer``, ``boolean``, ``string``
(``choices``, ``allow_none``; :func:`choice`), ``vector`` (``n``, ``unit_vector``), ``range`` (a value or
``[lo, hi]``), ``optional`` (a number or null), or a function ``(node, key) -> value``
for a shape of its own (:func:`subsection`: a nested section).  Left out, it follows from
the field's annotation (:data:`KIND_OF_TYPE`), so the type is written once.  Bounds
(``gt``, ``ge``, ``lt``, ``le``) go to the reader.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from .reader import REQUIRED, ConfigError, Node, number_list

_NO_VALUE = dataclasses.MISSING
SAME = object()
"""``key(..., value=SAME)``: the dataclass's default is the file's default, as read."""


def key(default: Any = REQUIRED, *, unit: str = "", doc: str = "", kind: Any = None, value: Any = _NO_VALUE, **opts):
    """A section field: ``default`` as a file would write it (``REQUIRED``: the file must
    give it), ``unit``, ``doc`` (one line), ``kind`` (None: from the annotation) and its
    reader options.  ``value``: the dataclass's own default, for code that builds the
    section directly (``SAME``: the file's default)."""
    md = {"default": default, "unit": unit, "doc": doc, "kind": kind, "opts": opts}
    if value is _NO_VALUE:
        return dataclasses.field(metadata=md)
    if value is SAME:
        value = _as_read(default)
    return dataclasses.field(default=value, metadata=md)


def choice(default: Any = REQUIRED, *, choices: tuple[str, ...], doc: str, **opts):
    """A string field that must be one of ``choices``: :func:`key` with ``kind="string"``
    (a ``None`` default: the file may write null)."""
    if default is None:
        opts.setdefault("allow_none", True)
    return key(default, doc=doc, kind="string", choices=choices, **opts)


def read_range(n: Node, name: str, default: Any = REQUIRED) -> tuple[float, float]:
    """A value ``x`` as ``(x, x)``, or ``[lo, hi]`` with ``lo <= hi``."""
    v = n.raw_value(name, None)
    if v is None and default is not REQUIRED:
        v = default
    p = n.key_path(name)
    if isinstance(v, (list, tuple)):
        lo, hi = number_list(p, v, 2)
        if lo > hi:
            raise ConfigError(p, f"[lo, hi] with lo <= hi, got {list(v)}")
        return (lo, hi)
    x = Node({name: v}, n.path).number(name)
    return (x, x)


def read_optional(n: Node, name: str, **bounds) -> float | None:
    """A number, or None when the key is null or absent."""
    return None if n.raw_value(name, None) is None else n.number(name, **bounds)


def _as_read(default: Any) -> Any:
    """A file's default as the reader takes it (lists as tuples)."""
    return tuple(default) if isinstance(default, list) else default


def subsection(cls):
    """``kind`` of a field that is a section of its own, read as ``cls``."""
    return lambda node, k: read_section(node.section(k), cls)


KIND_OF_TYPE: dict[str, tuple[str, dict]] = {
    "float": ("number", {}),
    "int": ("integer", {}),
    "bool": ("boolean", {}),
    "str": ("string", {}),
    "str | None": ("string", {"allow_none": True}),
    "Vec3": ("vector", {"n": 3}),
    "Vec3 | None": ("vector", {"n": 3}),
    "Range": ("range", {}),
    "float | None": ("optional", {}),
}
"""The kind, and the reader options, a field's annotation implies where ``key`` names no
kind; keyed by the annotation as written (a declaring module has ``from __future__ import
annotations``, so a field's type is its text)."""


def _kind(f: dataclasses.Field) -> tuple[Any, dict]:
    kind, opts = f.metadata["kind"], f.metadata["opts"]
    if kind is not None:
        return kind, opts
    if f.type not in KIND_OF_TYPE:
        raise TypeError(f"{f.name}: the annotation {f.type!r} implies no kind; name one")
    kind, implied = KIND_OF_TYPE[f.type]
    return kind, {**implied, **opts}


_KINDS = {
    "number": lambda n, k, d, o: n.number(k, d, **o),
    "integer": lambda n, k, d, o: n.integer(k, d, **o),
    "boolean": lambda n, k, d, o: n.boolean(k, d),
    "string": lambda n, k, d, o: n.string(k, d, **o),
    "vector": lambda n, k, d, o: n.vector(
        k, o["n"], _as_read(d), unit=o.get("unit_vector", False), ge=o.get("ge"), gt=o.get("gt")
    ),
    "range": lambda n, k, d, o: read_range(n, k, d),
    "optional": lambda n, k, d, o: read_optional(n, k, **o),
}


def _keys(cls) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if "kind" in f.metadata]


def read_section(n: Node, cls):
    """``cls`` from the node's mapping, each absent key at its declared default; ConfigError
    names the key (a missing ``REQUIRED`` one, a bound, an unknown key)."""
    values = {}
    for f in _keys(cls):
        kind, opts = _kind(f)
        default = f.metadata["default"]
        values[f.name] = kind(n, f.name, **opts) if callable(kind) else _KINDS[kind](n, f.name, default, opts)
    n.finish()
    return cls(**values)


def defaults(cls) -> dict[str, Any]:
    """The section's defaults, as a file would write them (required keys left out)."""
    return {f.name: f.metadata["default"] for f in _keys(cls) if f.metadata["default"] is not REQUIRED}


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
        shown = "required" if md["default"] is REQUIRED else f"`{_shown(md['default'])}`"
        doc = md["doc"].replace("|", "\\|")  # a bar would end the cell
        rows.append(f"| `{section}.{f.name}` | {shown} | {md['unit']} | {doc} |")
    return "\n".join(rows)


def tables_markdown(sections: dict[str, type], begin: str, end: str) -> str:
    """Each section's :func:`key_table` under its name, between the marker lines ``begin``
    and ``end`` (where a document holds the generated part)."""
    parts = [begin]
    for name, cls in sections.items():
        parts += [f"`{name}`:", "", key_table(name, cls), ""]
    parts.append(end)
    return "\n".join(parts)


def write_tables(path: str, generated: str, begin: str, end: str) -> None:
    """Replace the part of the document at ``path`` between ``begin`` and ``end``."""
    from pathlib import Path

    text = Path(path).read_text()
    i, j = text.index(begin), text.index(end) + len(end)
    Path(path).write_text(text[:i] + generated + text[j:])
