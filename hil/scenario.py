"""Scenarios: vehicle config + plant mismatch + surface + disturbances + noise +
initial state + mission, as YAML.  Built-in ones live in ``hil/scenarios/``.

Every key is optional except ``name``.  Each section is declared once, as a dataclass
whose fields carry their default, unit, bounds and meaning
(:mod:`align_agent.config.sections`); ``DEFAULTS`` and the key tables of
``hil/README.md`` come from them.  ``tilt_deg`` and other ``[lo, hi]`` pairs are drawn
uniformly per seed.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from align_agent.config import ConfigError, read_yaml, resolve
from align_agent.config.model import Config
from align_agent.config.reader import Node
from align_agent.config.sections import (
    SAME,
    choice,
    defaults,
    key,
    read_optional,
    read_section,
    tables_markdown,
    write_tables,
)
from align_agent.load import load_mapping

from .fc import FIRMWARES
from .link_budget import LINK_KINDS
from .stack import STACKS

COMPANION_LINKS = ("auto", *LINK_KINDS)  # fc.link: the companion link
ENGINES = ("python", "mujoco")  # plant.engine: the physics that solves the rigid body and the contacts

Range = tuple[float, float]  # [lo, hi], drawn uniformly per seed; (x, x) for a fixed value
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class RatesSpec:
    physics_hz: float = key(1000.0, unit="Hz", doc="rigid body and rotors", gt=0.0)
    state_hz: float = key(500.0, unit="Hz", doc="ODOMETRY to the companion", gt=0.0)
    feet_hz: float = key(500.0, unit="Hz", doc="foot MCU frames", gt=0.0)
    contact_substeps: int = key(2, doc="physics sub-steps near the surface", ge=1, le=100)


@dataclass(frozen=True)
class PlantSpec:
    """Model mismatch the daemon's config does not know (its geometry is the config's)."""

    mass_scale: float = key(1.0, doc="true mass over the config's", gt=0.0)
    inertia_scale: float = key(1.0, doc="true inertia over the config's", gt=0.0)
    com_error: Vec3 = key([0.0, 0.0, 0.0], unit="m, B", doc="true CoM minus the configured one")
    thrust_scale: float = key(1.0, doc="all rotors' thrust over the config's", gt=0.0)
    motor_tau: float = key(0.03, unit="s", doc="first-order rotor lag spinning up", gt=0.0)
    motor_tau_down: float = key(0.05, unit="s", doc="spinning down (slower: only drag brakes a propeller)", gt=0.0)
    thrust_spread: float = key(0.03, doc="per-rotor thrust error, drawn per seed in +- this share", ge=0.0, lt=0.5)
    axis_spread_deg: float = key(
        1.0, unit="deg", doc="per-rotor axis error, drawn per seed up to this angle", ge=0.0, le=20.0
    )
    ceiling_effect: bool = key(False, doc="thrust gain of rotors whose inflow faces the surface")
    ceiling_k: float = key(
        0.0625, doc="gain 1 / (1 - k (R/z)^2); 1/16 is the mirrored ground-effect form", ge=0.0, le=1.0
    )
    prop_radius: float = key(0.165, unit="m", doc="propeller radius (hull for crash detection)", ge=0.0)
    engine: str = choice(
        "python", doc="the physics that solves the rigid body and the contacts (docs/mujoco.md)", choices=ENGINES
    )
    weak_rotor: int = key(-1, doc="a rotor (index from 0) that gives less than the config says; -1: none", ge=-1)
    weak_rotor_max_scale: float = key(
        1.0, doc="that rotor's maximum thrust, a share of its thrust_max (the daemon does not know)", gt=0.0, le=1.0
    )


def _facets(su: Node, name: str) -> tuple:
    raw = su.raw_value(name, []) or []
    if not isinstance(raw, list):
        raise ConfigError(su.key_path(name), "expected a list of {center: [x, y], tilt_deg, azimuth_deg}")
    out = []
    for i, f in enumerate(raw):
        n = Node(f, f"{su.key_path(name)}[{i}]")
        c = n.vector("center", 2)
        out.append((c[0], c[1], n.number("tilt_deg", 0.0, ge=0.0, le=45.0), n.number("azimuth_deg", 0.0)))
        n.finish()
    return tuple(out)


@dataclass(frozen=True)
class SurfaceSpec:
    present: bool = key(True, doc="false: nothing to push (free flight only)")
    gap: float = key(0.12, unit="m", doc="from the initial EE tip along the EE axis", gt=0.0)
    normal: Vec3 | None = key(
        None, doc="unit, W, towards the vehicle; null: facing the initial EE axis", unit_vector=True
    )
    tilt_deg: Range = key(0.0, unit="deg", doc="about an axis in the nominal plane: a value or [lo, hi]")
    tilt_azimuth_deg: float | None = key(None, unit="deg", doc="that axis's azimuth; null: drawn per seed")
    mu_s: float = key(0.6, doc="static friction", gt=0.0)
    mu_k: float | None = key(None, doc="kinetic friction; null: 0.8 mu_s", gt=0.0)
    k_n: float = key(1.0e5, unit="N/m", doc="normal stiffness per foot", gt=0.0)
    restitution: float = key(0.2, doc="coefficient of restitution at v_ref (Hunt-Crossley damping)", gt=0.0, le=1.0)
    v_ref: float = key(0.15, unit="m/s", doc="impact speed of that restitution", gt=0.0)
    k_t: float = key(1.0e5, unit="N/m", doc="tangential bristle per foot", gt=0.0)
    c_t: float | None = key(
        None, unit="N s/m", doc="its damping per foot; null: critical on a third of the vehicle's mass", ge=0.0
    )
    # The facet under the EE tip is the plane the feet meet (chosen while none touches).
    facets: tuple[tuple[float, float, float, float], ...] = key(
        [], doc="a faceted surface: {center: [x, y] m in W, tilt_deg, azimuth_deg} per facet", kind=_facets, value=()
    )


@dataclass(frozen=True)
class DisturbanceSpec:
    torque_amplitude: float = key(0.0, unit="N m", doc="bounded band-limited torque", ge=0.0)
    bandwidth_hz: float = key(0.5, unit="Hz", doc="its bandwidth (and the force's)", gt=0.0)
    oppose_fraction: float = key(0.0, doc="share of windows in which the torque opposes alignment", ge=0.0, le=1.0)
    constant_torque_body: Vec3 = key(
        [0.0, 0.0, 0.0], unit="N m, B", doc="a torque fixed in the body (a CoM offset, a steady moment)"
    )
    force_amplitude: float = key(0.0, unit="N", doc="bounded band-limited force in W", ge=0.0)
    constant_torque_start_s: float = key(
        0.0,
        unit="s",
        doc="sim time the constant torque starts: 0, a model error the free-flight bias learns and cancels on "
        "the released axes; after the tare, a disturbance the push must hold against",
        value=SAME,
        ge=0.0,
    )


@dataclass(frozen=True)
class NoiseSpec:
    position: float = key(0.0005, unit="m", doc="white", ge=0.0)
    velocity: float = key(0.005, unit="m/s", doc="white", ge=0.0)
    attitude_deg: float = key(0.05, unit="deg", doc="white", ge=0.0)
    rate: float = key(0.002, unit="rad/s", doc="white", ge=0.0)
    delay: float = key(0.0, unit="s", doc="estimate latency", ge=0.0)
    attitude_bias_deg: Range = key(
        0.0, unit="deg", doc="constant over a run, random roll/pitch direction per seed; a value or [lo, hi]"
    )
    attitude_gm_deg: float = key(0.5, unit="deg", doc="Gauss-Markov roll/pitch error, stationary sigma", ge=0.0)
    attitude_gm_tau: float = key(5.0, unit="s", doc="its correlation time", gt=0.0)
    position_gm: float = key(0.001, unit="m", doc="Gauss-Markov position error sigma per axis", ge=0.0)
    position_gm_tau: float = key(2.0, unit="s", doc="its correlation time", gt=0.0)
    feet_noise_n: float = key(0.03, unit="N", doc="per load cell, white", ge=0.0)
    feet_offset_counts: Range = key([-2000, 2000], unit="counts", doc="ADC offsets drawn per foot")
    feet_gain_error: float = key(0.02, doc="per-foot gain error drawn in +- this share", ge=0.0, lt=0.5)
    feet_hysteresis_n: float = key(0.05, unit="N", doc="width of the play", ge=0.0)
    feet_drift_n_per_s: float = key(0.002, unit="N/sqrt(s)", doc="random-walk drift", ge=0.0)
    feet_latency: float = key(0.003, unit="s", doc="sample to arrival at the daemon", ge=0.0, le=1.0)
    feet_jitter: float = key(0.002, unit="s", doc="extra latency drawn per frame in [0, jitter]", ge=0.0, le=1.0)


@dataclass(frozen=True)
class InitialSpec:
    position: Vec3 = key([0.0, 0.0, -2.0], unit="m, NED", doc="the config's CoM")
    yaw_deg: Range = key(0.0, unit="deg", doc="a value or [lo, hi], drawn per seed")


def _param_overrides(f: Node, name: str) -> tuple[tuple[str, float], ...]:
    overrides = f.raw_value(name, {}) or {}
    if not isinstance(overrides, dict):
        raise ConfigError(f.key_path(name), "expected a mapping of parameter names to numbers")
    ov = Node(overrides, f.key_path(name))
    return tuple((k, ov.number(k)) for k in overrides)


@dataclass(frozen=True)
class FcSpec:
    params_file: str = key(
        "px4-v1.13-fixed-tilt-hex.params",
        doc="in firmware_params/ (px4-1.15: a file without CA_* is replaced by one generated)",
    )
    param_overrides: tuple[tuple[str, float], ...] = key({}, doc="parameter name: value", kind=_param_overrides)
    velocity_frame: str = choice("body", doc="body or local", choices=("body", "local"))
    firmware: str = choice(
        "px4-1.13",
        doc="px4-1.13 (actuator controls) or px4-1.15 (attitude + thrust_body)",
        value=SAME,
        choices=FIRMWARES,
    )
    # The byte budget the fake keeps (hil.link_budget); baud and cap: the served SER_TEL2_BAUD, MAV_1_RATE.
    link: str = choice(
        "auto",
        doc="the companion link's budget: auto (serial over a pty, udp over UDP), udp or serial",
        value=SAME,
        choices=COMPANION_LINKS,
    )


@dataclass(frozen=True)
class CompanionSpec:
    stack: str = choice(
        "full",
        doc="full: the daemon as a process over MAVLink; core: its objects in the harness's process (hil.stack)",
        value=SAME,
        choices=STACKS,
    )


SECTIONS = {
    "rates": RatesSpec,
    "plant": PlantSpec,
    "surface": SurfaceSpec,
    "disturbance": DisturbanceSpec,
    "noise": NoiseSpec,
    "initial": InitialSpec,
    "fc": FcSpec,
    "companion": CompanionSpec,
}
"""The typed sections of a scenario file, in the order the documentation lists them."""

DEFAULTS: dict[str, Any] = {
    "description": "",
    "config": "paper-hex",
    "config_overrides": {},
    "seed": 1,
    "duration": 60.0,
    **{name: defaults(cls) for name, cls in SECTIONS.items()},
    "mission": [],
}


MISSION_STEPS = (
    "arm",
    "offboard",
    "enable",
    "disable",
    "push",
    "release",
    "abort",
    "wait_state",
    "hold",
    "setpoint",
    "wait_measure",
)


@dataclass(frozen=True)
class MissionStep:
    """One step of the scripted ground station (``hil.run``)."""

    do: str
    at: float | None = None  # s after the daemon streams; None: right after the previous step
    state: str | None = None  # wait_state
    timeout: float = 30.0  # s, wait_state
    duration: float = 0.0  # s, hold
    force: float = 0.0  # push: N (0 = default)
    ramp: float = 0.0  # push: N/s
    hold: float = 0.0  # push: s
    measure: bool = False  # push: with a measurement window (PUSH p4 = 1)
    measure_duration: float = 0.0  # push: s the window stays open (PUSH p5; 0 = measure.duration)
    xyz: tuple[float, float, float] | None = None  # setpoint: NED m
    yaw_deg: float | None = None  # setpoint: heading (None keeps)


@dataclass(frozen=True)
class Scenario:
    """A parsed, validated scenario (every key of the file, defaults filled in)."""

    name: str
    description: str
    seed: int
    duration: float  # s of simulation at most
    rates: RatesSpec
    plant: PlantSpec
    surface: SurfaceSpec
    disturbance: DisturbanceSpec
    noise: NoiseSpec
    initial: InitialSpec
    fc: FcSpec
    companion: CompanionSpec
    mission: tuple[MissionStep, ...]
    config_raw: dict  # the daemon config mapping (overrides applied)
    config: Config
    source: str
    raw: dict  # the merged mapping it was parsed from (for reference; read the fields)


def draw(rng, r: Range, size=None):
    """A value (or ``size`` values) from ``r``: uniform when lo < hi, else the constant
    (without a draw, so a fixed value leaves the seed's stream as it was)."""
    lo, hi = r
    if lo < hi:
        return rng.uniform(lo, hi, size) if size is not None else float(rng.uniform(lo, hi))
    return np.full(size, lo) if size is not None else lo


def parse_mission(steps) -> tuple[MissionStep, ...]:
    """Mission steps (a list of mappings) as :class:`MissionStep` s; ConfigError names the key."""
    if not isinstance(steps, list):
        raise ConfigError("mission", "expected a list of steps")
    out = []
    for i, raw in enumerate(steps):
        st = Node(raw, f"mission[{i}]")
        step = MissionStep(
            do=st.string("do", choices=MISSION_STEPS),
            at=read_optional(st, "at", ge=0.0),
            state=st.string("state", None, allow_none=True),
            timeout=st.number("timeout", 30.0, gt=0.0),
            duration=st.number("duration", 0.0, ge=0.0),
            force=st.number("force", 0.0),
            ramp=st.number("ramp", 0.0),
            hold=st.number("hold", 0.0),
            measure=st.boolean("measure", False),
            measure_duration=st.number("measure_duration", 0.0, ge=0.0),
            xyz=st.vector("xyz", 3, None),
            yaw_deg=read_optional(st, "yaw_deg"),
        )
        st.finish()
        if step.do == "wait_state" and step.state is None:
            raise ConfigError(f"mission[{i}].state", "wait_state needs a state")
        if step.do == "setpoint" and step.xyz is None:
            raise ConfigError(f"mission[{i}].xyz", "setpoint needs xyz (NED m)")
        out.append(step)
    return tuple(out)


def _parse(m: dict) -> dict:
    """Typed sections of the merged mapping ``m``; raises ConfigError naming the key."""
    top = Node(m, "")
    sections = {name: read_section(top.section(name), cls) for name, cls in SECTIONS.items()}
    return {
        "description": str(m.get("description", "")),
        "seed": top.integer("seed", ge=0),
        "duration": top.number("duration", gt=0.0, le=3600.0),
        **sections,
        "mission": parse_mission(m.get("mission") or []),
    }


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


def _with(scn: Scenario, section: str, key: str, value: str | None, choices: tuple[str, ...]) -> Scenario:
    """``scn`` with ``section.key`` set to ``value`` (a command-line override); None keeps it."""
    spec = getattr(scn, section)
    if value is None or value == getattr(spec, key):
        return scn
    if value not in choices:
        raise ConfigError(f"{section}.{key}", f"expected one of {', '.join(choices)}, got {value!r}")
    return dataclasses.replace(scn, **{section: dataclasses.replace(spec, **{key: value})})


def with_firmware(scn: Scenario, firmware: str | None) -> Scenario:
    """``scn`` flown against another fake firmware (``align-hil --fc``); None keeps its own."""
    return _with(scn, "fc", "firmware", firmware, FIRMWARES)


def with_plant(scn: Scenario, engine: str | None) -> Scenario:
    """``scn`` flown on another physics engine (``--plant``); None keeps its own ``plant.engine``."""
    return _with(scn, "plant", "engine", engine, ENGINES)


def with_stack(scn: Scenario, stack: str | None) -> Scenario:
    """``scn`` flown against another companion stack (``--stack``); None keeps ``companion.stack``."""
    return _with(scn, "companion", "stack", stack, STACKS)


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
    if not isinstance(cfg_ref, str) or not cfg_ref:
        raise ConfigError("config", "expected a built-in config name or a config file path")
    cfg_path = resolve(cfg_ref)
    if not cfg_path.exists():
        cfg_path = (p.parent / cfg_ref).resolve()
    overrides = merged["config_overrides"]
    if not isinstance(overrides, dict):
        raise ConfigError("config_overrides", "expected a mapping of config sections")
    cfg_raw = deep_merge(read_yaml(cfg_path), overrides)
    try:
        cfg = load_mapping(cfg_raw, str(cfg_path))
    except ConfigError as e:
        raise ConfigError(f"config_overrides -> {e.path}", e.reason) from None
    fields = _parse(merged)
    n_rotors = len(cfg.vehicle.rotors)
    if fields["plant"].weak_rotor >= n_rotors:
        raise ConfigError("plant.weak_rotor", f"{fields['plant'].weak_rotor} is not a rotor (0..{n_rotors - 1})")
    return Scenario(name=str(merged["name"]), config_raw=cfg_raw, config=cfg, source=str(p), raw=merged, **fields)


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


KEYS_BEGIN = "<!-- scenario keys: generated by python -m hil.scenario; do not edit -->"
KEYS_END = "<!-- end of scenario keys -->"


def keys_markdown() -> str:
    """The README's scenario key tables, one per section, from the sections' fields."""
    return tables_markdown(SECTIONS, KEYS_BEGIN, KEYS_END)


if __name__ == "__main__":  # python -m hil.scenario [--write hil/README.md]
    import sys

    if len(sys.argv) == 3 and sys.argv[1] == "--write":
        write_tables(sys.argv[2], keys_markdown(), KEYS_BEGIN, KEYS_END)
    else:
        print(keys_markdown())
