"""Scenarios: vehicle config + plant mismatch + surface + disturbances + noise +
initial state + mission, as YAML.  Built-in ones live in ``hil/scenarios/``.

Every key is optional except ``name``; defaults are listed in ``DEFAULTS`` and
in ``hil/README.md``.  ``tilt_deg`` and other ``[lo, hi]`` pairs are drawn
uniformly per seed.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from align_agent.config import ConfigError, load_mapping, read_yaml, resolve
from align_agent.config.model import Config

DEFAULTS: dict[str, Any] = {
    "description": "",
    "config": "paper-hex",
    "config_overrides": {},
    "seed": 1,
    "duration": 60.0,
    "rates": {"physics_hz": 1000.0, "state_hz": 500.0, "feet_hz": 500.0, "contact_substeps": 2},
    "plant": {
        "mass_scale": 1.0,
        "inertia_scale": 1.0,
        "com_error": [0.0, 0.0, 0.0],
        "thrust_scale": 1.0,
        "motor_tau": 0.03,
        "prop_radius": 0.165,
        "foot_protrusion": 0.015,
        "ee_rim_margin": 0.0075,
    },
    "surface": {
        "present": True,
        "gap": 0.25,
        "normal": None,
        "tilt_deg": 0.0,
        "mu_s": 0.6,
        "mu_k": None,
        "k_n": 6000.0,
        "c_n": 60.0,
        "k_t": 20000.0,
        "c_t": 40.0,
    },
    "disturbance": {
        "torque_amplitude": 0.0,
        "bandwidth_hz": 0.5,
        "oppose_fraction": 0.0,
        "constant_torque_body": [0.0, 0.0, 0.0],
    },
    "noise": {
        "position": 0.0005,
        "velocity": 0.005,
        "attitude_deg": 0.05,
        "rate": 0.002,
        "delay": 0.0,
        "attitude_bias_deg": 0.0,
        "feet_noise_n": 0.03,
        "feet_offset_counts": [-2000, 2000],
    },
    "initial": {"position": [0.0, 0.0, -2.0], "yaw_deg": 0.0},
    "fc": {"params_file": "px4-v1.13-fixed-tilt-hex.params", "param_overrides": {}, "velocity_frame": "body"},
    "mission": [],
}


@dataclass
class Scenario:
    name: str
    raw: dict  # merged with DEFAULTS
    config_raw: dict  # the daemon config mapping (overrides applied)
    config: Config
    source: str

    def __getitem__(self, key):
        return self.raw[key]


def builtin_dir() -> Path:
    return Path(str(resources.files("hil") / "scenarios"))


def builtin_names() -> list[str]:
    return sorted(p.stem for p in builtin_dir().glob("*.yaml"))


def deep_merge(base: dict, patch: dict, path: str = "") -> dict:
    """``patch`` over ``base``; mapping values merge, anything else replaces."""
    out = copy.deepcopy(base)
    for k, v in (patch or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v, f"{path}{k}.")
        else:
            out[k] = copy.deepcopy(v)
    return out


def _check_keys(raw: dict, ref: dict, path: str) -> None:
    for k, v in raw.items():
        if k not in ref and k != "name":
            raise ConfigError(f"{path}{k}", "unknown scenario key")
        if isinstance(v, dict) and isinstance(ref.get(k), dict) and ref[k] and k not in ("param_overrides",):
            _check_keys(v, ref[k], f"{path}{k}.")


def load_scenario(name_or_path: str | Path, seed: int | None = None) -> Scenario:
    """A built-in scenario by name, or a scenario file; raises ConfigError naming the key."""
    p = Path(name_or_path)
    if not p.exists():
        if str(name_or_path) not in builtin_names():
            raise ConfigError(
                "",
                f"no scenario file or built-in scenario named {name_or_path!r} "
                f"(built-in: {', '.join(builtin_names())})",
            )
        p = builtin_dir() / f"{name_or_path}.yaml"
    raw = read_yaml(p)
    if not isinstance(raw, dict) or "name" not in raw:
        raise ConfigError("name", f"{p}: a scenario is a mapping with a name")
    _check_keys(raw, DEFAULTS, "")
    merged = deep_merge(DEFAULTS, raw)
    if seed is not None:
        merged["seed"] = int(seed)
    cfg_ref = merged["config"]
    cfg_path = resolve(cfg_ref)
    if not cfg_path.exists():
        cfg_path = (p.parent / cfg_ref).resolve()
    cfg_raw = deep_merge(read_yaml(cfg_path), merged["config_overrides"])
    try:
        cfg = load_mapping(cfg_raw, str(cfg_path))
    except ConfigError as e:
        raise ConfigError(f"config_overrides -> {e.path}", e.reason) from None
    return Scenario(name=str(merged["name"]), raw=merged, config_raw=cfg_raw, config=cfg, source=str(p))


def write_daemon_config(
    scn: Scenario,
    path: Path,
    links: dict,
    log_dir: str | None = None,
    params_file: str | None = None,
    extra: dict | None = None,
) -> Path:
    """The daemon config for this scenario with its links pointed at the harness (and, when
    given, the parameter file the daemon verifies the flight controller against, and
    ``extra`` merged over it)."""
    raw = deep_merge(scn.config_raw, {"links": links})
    if extra:
        raw = deep_merge(raw, extra)
    if params_file is not None:
        raw = deep_merge(raw, {"firmware": {"params_file": params_file}})
    if log_dir is not None:
        raw = deep_merge(raw, {"logging": {"dir": log_dir}})
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path
