"""A config read, parsed and checked against the vehicle it describes: the entry point of
every command (docs/architecture.md, "Layers").

:mod:`align_agent.config` parses each section and checks it against the others;
:mod:`align_agent.allocation.checks` then builds the vehicle model and its allocator and
checks what only they can tell (full actuation, hover, the default push).  Either raises
:class:`~align_agent.config.ConfigError` naming the key.
"""

from __future__ import annotations

from pathlib import Path

from .allocation.checks import check
from .config import Config, parse, read_yaml, resolve

__all__ = ["load_config", "load_mapping"]


def load_mapping(raw: object, source: str = "") -> Config:
    """Validate an already-parsed mapping (as a harness or test builds it)."""
    cfg = parse(raw, source)
    check(cfg)
    return cfg


def load_config(path_or_name: str | Path) -> Config:
    """Read, parse and validate a config file (or built-in name)."""
    p = resolve(path_or_name)
    return load_mapping(read_yaml(p), str(p))
