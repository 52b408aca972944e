"""Scenarios: vehicle config + plant mismatch + surface + disturbances + noise +
initial state + mission, as YAML.  Built-in ones live in ``hil/scenarios/``.

Every key is optional except ``name``; defaults are listed in ``DEFAULTS`` and
in ``hil/README.md``.  ``tilt_deg`` and other ``[lo, hi]`` pairs are drawn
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

from align_agent.config import ConfigError, load_mapping, read_yaml, resolve
from align_agent.config.model import Config
from align_agent.config.reader import Node, number_list

from .fc import FIRMWARES
from .link_budget import LINK_KINDS

ENGINES = ("python", "mujoco")  # plant.engine: the physics that solves the rigid body and the contacts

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
        "motor_tau_down": 0.05,
        "thrust_spread": 0.03,
        "axis_spread_deg": 1.0,
        "ceiling_effect": False,
        "ceiling_k": 0.0625,
        "prop_radius": 0.165,
        "engine": "python",
        "weak_rotor": -1,
        "weak_rotor_max_scale": 1.0,
    },
    "surface": {
        "present": True,
        "gap": 0.12,
        "normal": None,
        "tilt_deg": 0.0,
        "tilt_azimuth_deg": None,
        "mu_s": 0.6,
        "mu_k": None,
        "k_n": 1.0e5,
        "restitution": 0.2,
        "v_ref": 0.15,
        "k_t": 1.0e5,
        "c_t": None,
        "facets": [],
    },
    "disturbance": {
        "torque_amplitude": 0.0,
        "bandwidth_hz": 0.5,
        "oppose_fraction": 0.0,
        "constant_torque_body": [0.0, 0.0, 0.0],
        "constant_torque_start_s": 0.0,
        "force_amplitude": 0.0,
    },
    "noise": {
        "position": 0.0005,
        "velocity": 0.005,
        "attitude_deg": 0.05,
        "rate": 0.002,
        "delay": 0.0,
        "attitude_bias_deg": 0.0,
        "attitude_gm_deg": 0.5,
        "attitude_gm_tau": 5.0,
        "position_gm": 0.001,
        "position_gm_tau": 2.0,
        "feet_noise_n": 0.03,
        "feet_offset_counts": [-2000, 2000],
        "feet_gain_error": 0.02,
        "feet_hysteresis_n": 0.05,
        "feet_drift_n_per_s": 0.002,
        "feet_latency": 0.003,
        "feet_jitter": 0.002,
    },
    "initial": {"position": [0.0, 0.0, -2.0], "yaw_deg": 0.0},
    "fc": {
        "firmware": "px4-1.13",
        "params_file": "px4-v1.13-fixed-tilt-hex.params",
        "param_overrides": {},
        "velocity_frame": "body",
        "link": "auto",
    },
    "mission": [],
}


Range = tuple[float, float]  # [lo, hi], drawn uniformly per seed; (x, x) for a fixed value
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class RatesSpec:
    physics_hz: float  # rigid body and rotors
    state_hz: float  # ODOMETRY to the companion
    feet_hz: float  # foot MCU frames
    contact_substeps: int  # physics sub-steps near the surface


@dataclass(frozen=True)
class PlantSpec:
    """Model mismatch and geometry the daemon's config does not know."""

    mass_scale: float
    inertia_scale: float
    com_error: Vec3  # m, B: true CoM minus the configured one
    thrust_scale: float  # all rotors
    motor_tau: float  # s, first-order rotor lag spinning up
    motor_tau_down: float  # s, spinning down (slower: only drag brakes a propeller)
    thrust_spread: float  # per-rotor thrust error drawn per seed in +-this fraction
    axis_spread_deg: float  # per-rotor axis error drawn per seed, up to this angle
    ceiling_effect: bool  # thrust gain of rotors whose inflow faces the surface
    ceiling_k: float  # gain = 1 / (1 - k (R/z)^2); 1/16 is the mirrored ground-effect form
    prop_radius: float  # m (hull for crash detection)
    engine: str  # python | mujoco: which physics solves the rigid body and the contacts
    weak_rotor: int  # index of a rotor (from 0) that gives less than the config says; -1: none
    weak_rotor_max_scale: float  # that rotor's maximum thrust, as a share of the config's thrust_max


@dataclass(frozen=True)
class SurfaceSpec:
    present: bool
    gap: float  # m from the initial EE tip along the EE axis
    normal: Vec3 | None  # unit, W, towards the vehicle; None: facing the initial EE axis
    tilt_deg: Range  # about an axis in the nominal plane ...
    tilt_azimuth_deg: float | None  # ... at this azimuth; None: drawn per seed
    mu_s: float
    mu_k: float | None  # None: 0.8 mu_s
    k_n: float  # N/m per foot
    restitution: float  # coefficient of restitution at v_ref (Hunt–Crossley damping)
    v_ref: float  # m/s
    k_t: float  # N/m per foot, tangential bristle
    c_t: float | None  # N s/m per foot; None: critical on a third of the vehicle's mass
    # A faceted surface (inspection-ceiling): (centre x, y in W (m), tilt deg, azimuth deg) per
    # facet; the facet under the EE tip is the plane the feet meet (chosen while none touches).
    facets: tuple[tuple[float, float, float, float], ...] = ()


@dataclass(frozen=True)
class DisturbanceSpec:
    torque_amplitude: float  # N m, bounded band-limited torque
    bandwidth_hz: float
    oppose_fraction: float  # of windows in which the torque opposes alignment
    constant_torque_body: Vec3  # N m, B, fixed in the body
    force_amplitude: float  # N, bounded band-limited force (W), same bandwidth
    constant_torque_start_s: float = 0.0  # s of sim time it starts at (0: a model error from the start)


@dataclass(frozen=True)
class NoiseSpec:
    position: float  # m, white
    velocity: float  # m/s
    attitude_deg: float
    rate: float  # rad/s
    delay: float  # s, estimate latency
    attitude_bias_deg: Range  # constant over a run, random roll/pitch direction per seed
    attitude_gm_deg: float  # Gauss–Markov roll/pitch error, stationary sigma
    attitude_gm_tau: float  # s, its correlation time
    position_gm: float  # m, Gauss–Markov position error sigma per axis
    position_gm_tau: float  # s
    feet_noise_n: float  # N per load cell, white
    feet_offset_counts: Range  # ADC offsets drawn per foot
    feet_gain_error: float  # per-foot gain error drawn in +-this fraction
    feet_hysteresis_n: float  # N, width of the play
    feet_drift_n_per_s: float  # N/sqrt(s), random-walk drift
    feet_latency: float  # s, sample to arrival at the daemon
    feet_jitter: float  # s, extra latency drawn per frame in [0, jitter]


@dataclass(frozen=True)
class InitialSpec:
    position: Vec3  # m, NED, the config's CoM
    yaw_deg: Range  # drawn per seed: a value or [lo, hi]


@dataclass(frozen=True)
class FcSpec:
    params_file: str  # in firmware_params/ (px4-1.15: a file without CA_* is replaced by one generated)
    param_overrides: tuple[tuple[str, float], ...]
    velocity_frame: str  # body | local
    firmware: str = "px4-1.13"  # px4-1.13 (actuator controls) | px4-1.15 (attitude + thrust_body)
    # The companion link whose byte budget the fake keeps (hil.link_budget): udp | serial,
    # auto = serial over a pty, udp over UDP.  Baud and cap: the served SER_TEL2_BAUD, MAV_1_RATE.
    link: str = "auto"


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


def _range(n: Node, key: str, default) -> Range:
    v = n.raw_value(key, default)
    p = n.key_path(key)
    if isinstance(v, (list, tuple)):
        lo, hi = number_list(p, v, 2)
        if lo > hi:
            raise ConfigError(p, f"[lo, hi] with lo <= hi, got {list(v)}")
        return (lo, hi)
    x = Node({key: v}, n.path).number(key)
    return (x, x)


def _optional_number(n: Node, key: str, **bounds) -> float | None:
    return None if n.raw_value(key, None) is None else n.number(key, **bounds)


def parse_mission(steps) -> tuple[MissionStep, ...]:
    """Mission steps (a list of mappings) as :class:`MissionStep` s; ConfigError names the key."""
    if not isinstance(steps, list):
        raise ConfigError("mission", "expected a list of steps")
    out = []
    for i, raw in enumerate(steps):
        st = Node(raw, f"mission[{i}]")
        step = MissionStep(
            do=st.string("do", choices=MISSION_STEPS),
            at=_optional_number(st, "at", ge=0.0),
            state=st.string("state", None, allow_none=True),
            timeout=st.number("timeout", 30.0, gt=0.0),
            duration=st.number("duration", 0.0, ge=0.0),
            force=st.number("force", 0.0),
            ramp=st.number("ramp", 0.0),
            hold=st.number("hold", 0.0),
            measure=st.boolean("measure", False),
            measure_duration=st.number("measure_duration", 0.0, ge=0.0),
            xyz=st.vector("xyz", 3, None),
            yaw_deg=_optional_number(st, "yaw_deg"),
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
    r = top.section("rates")
    rates = RatesSpec(
        r.number("physics_hz", gt=0.0),
        r.number("state_hz", gt=0.0),
        r.number("feet_hz", gt=0.0),
        r.integer("contact_substeps", ge=1, le=100),
    )
    r.finish()
    pl = top.section("plant")
    plant = PlantSpec(
        pl.number("mass_scale", gt=0.0),
        pl.number("inertia_scale", gt=0.0),
        pl.vector("com_error", 3),
        pl.number("thrust_scale", gt=0.0),
        pl.number("motor_tau", gt=0.0),
        pl.number("motor_tau_down", gt=0.0),
        pl.number("thrust_spread", ge=0.0, lt=0.5),
        pl.number("axis_spread_deg", ge=0.0, le=20.0),
        pl.boolean("ceiling_effect"),
        pl.number("ceiling_k", ge=0.0, le=1.0),
        pl.number("prop_radius", ge=0.0),
        pl.string("engine", choices=ENGINES),
        pl.integer("weak_rotor", ge=-1),
        pl.number("weak_rotor_max_scale", gt=0.0, le=1.0),
    )
    pl.finish()
    su = top.section("surface")
    surface = SurfaceSpec(
        su.boolean("present"),
        su.number("gap", gt=0.0),
        su.vector("normal", 3, None, unit=True),
        _range(su, "tilt_deg", 0.0),
        _optional_number(su, "tilt_azimuth_deg"),
        su.number("mu_s", gt=0.0),
        _optional_number(su, "mu_k", gt=0.0),
        su.number("k_n", gt=0.0),
        su.number("restitution", gt=0.0, le=1.0),
        su.number("v_ref", gt=0.0),
        su.number("k_t", gt=0.0),
        _optional_number(su, "c_t", ge=0.0),
        _facets(su),
    )
    su.finish()
    di = top.section("disturbance")
    disturbance = DisturbanceSpec(
        di.number("torque_amplitude", ge=0.0),
        di.number("bandwidth_hz", gt=0.0),
        di.number("oppose_fraction", ge=0.0, le=1.0),
        di.vector("constant_torque_body", 3),
        di.number("force_amplitude", ge=0.0),
        di.number("constant_torque_start_s", ge=0.0),
    )
    di.finish()
    no = top.section("noise")
    noise = NoiseSpec(
        no.number("position", ge=0.0),
        no.number("velocity", ge=0.0),
        no.number("attitude_deg", ge=0.0),
        no.number("rate", ge=0.0),
        no.number("delay", ge=0.0),
        _range(no, "attitude_bias_deg", 0.0),
        no.number("attitude_gm_deg", ge=0.0),
        no.number("attitude_gm_tau", gt=0.0),
        no.number("position_gm", ge=0.0),
        no.number("position_gm_tau", gt=0.0),
        no.number("feet_noise_n", ge=0.0),
        _range(no, "feet_offset_counts", (0.0, 0.0)),
        no.number("feet_gain_error", ge=0.0, lt=0.5),
        no.number("feet_hysteresis_n", ge=0.0),
        no.number("feet_drift_n_per_s", ge=0.0),
        no.number("feet_latency", ge=0.0, le=1.0),
        no.number("feet_jitter", ge=0.0, le=1.0),
    )
    no.finish()
    ini = top.section("initial")
    initial = InitialSpec(ini.vector("position", 3), _range(ini, "yaw_deg", 0.0))
    ini.finish()
    f = top.section("fc")
    overrides = f.raw_value("param_overrides", {}) or {}
    if not isinstance(overrides, dict):
        raise ConfigError(f.key_path("param_overrides"), "expected a mapping of parameter names to numbers")
    ov = Node(overrides, f.key_path("param_overrides"))
    fc = FcSpec(
        f.string("params_file"),
        tuple((k, ov.number(k)) for k in overrides),
        f.string("velocity_frame", choices=("body", "local")),
        f.string("firmware", choices=FIRMWARES),
        f.string("link", choices=("auto", *LINK_KINDS)),
    )
    f.finish()
    return {
        "description": str(m.get("description", "")),
        "seed": top.integer("seed", ge=0),
        "duration": top.number("duration", gt=0.0, le=3600.0),
        "rates": rates,
        "plant": plant,
        "surface": surface,
        "disturbance": disturbance,
        "noise": noise,
        "initial": initial,
        "fc": fc,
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


def _facets(su: Node) -> tuple:
    raw = su.raw_value("facets", []) or []
    if not isinstance(raw, list):
        raise ConfigError(su.key_path("facets"), "expected a list of {center: [x, y], tilt_deg, azimuth_deg}")
    out = []
    for i, f in enumerate(raw):
        n = Node(f, f"{su.key_path('facets')}[{i}]")
        c = n.vector("center", 2)
        out.append((c[0], c[1], n.number("tilt_deg", 0.0, ge=0.0, le=45.0), n.number("azimuth_deg", 0.0)))
        n.finish()
    return tuple(out)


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
