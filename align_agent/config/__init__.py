"""Configuration: a YAML file read into typed, immutable objects.

``load_config(path)`` is the single entry point; it raises
:class:`ConfigError` (with the key path) for anything it will not accept.
Built-in configurations ship as package data and are found by name.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import yaml

from .checks import check
from .model import Config, parse
from .reader import ConfigError

__all__ = ["Config", "ConfigError", "builtin_names", "builtin_path", "load_config", "load_mapping"]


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


def load_mapping(raw: object, source: str = "") -> Config:
    """Validate an already-parsed mapping (as a harness or test builds it)."""
    cfg = parse(raw, source)
    check(cfg)
    return cfg


def load_config(path_or_name: str | Path) -> Config:
    """Read, parse and validate a config file (or built-in name)."""
    p = resolve(path_or_name)
    return load_mapping(read_yaml(p), str(p))
