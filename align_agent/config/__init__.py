"""Configuration: a YAML file read into typed, immutable objects.

:func:`parse` builds a :class:`Config` and raises :class:`ConfigError` (with the key path)
for anything a section will not accept.  The checks that need the vehicle model sit a layer
up, in :mod:`align_agent.allocation.checks`; :func:`align_agent.load.load_config` runs both
and is every command's entry point.  Built-in configurations ship as package data and are
found by name.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import yaml

from .model import Config, parse
from .reader import ConfigError

__all__ = ["Config", "ConfigError", "builtin_names", "builtin_path", "parse", "read_yaml", "resolve"]


def builtin_names() -> list[str]:
    """Names of the shipped configurations (``paper-hex`` is the default)."""
    root = resources.files(__package__) / "builtin"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def builtin_path(name: str) -> Path:
    root = resources.files(__package__) / "builtin"
    return Path(str(root / f"{name}.yaml"))


def read_yaml(path: str | Path) -> object:
    """Parse a YAML file; syntax errors and missing files become :class:`ConfigError`."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError("", f"cannot read config file {p}: {e.strerror or e}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError("", f"{p} is not valid YAML{where}: {getattr(e, 'problem', e)}") from None


def resolve(path_or_name: str | Path) -> Path:
    """A file path, or the path of a built-in config of that name."""
    p = Path(path_or_name)
    if not p.exists() and str(path_or_name) in builtin_names():
        return builtin_path(str(path_or_name))
    return p
