"""Typed, immutable configuration objects and the parser that builds them.

Units: SI (kg, m, s, N, N m, rad) unless a key ends in ``_deg`` (degrees) or
``_hz``.  Positions and axes are in the body frame B (FRD).  Positions given
in the file are relative to the vehicle's geometric reference point;
``vehicle.com_offset`` is the CoM in that reference, and :mod:`align_agent.vehicle`
re-expresses everything about the CoM (DESIGN §2: B has its origin at the CoM).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from .layouts import expand_layout
from .reader import REQUIRED, ConfigError, Node

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Rotor:
    """One output channel: a rotor with fixed (or, if ``tilt_axis`` is set, tiltable) thrust axis."""

    position: Vec3  # m, B, geometric reference
    axis: Vec3  # unit thrust direction, B (zero tilt for a tiltable arm)
    spin: int  # +1: reaction torque along +axis (CW seen from the thrust side), -1 opposite
    torque_ratio: float  # m: drag torque / thrust
    thrust_min: float  # N (> 0 idle for unidirectional ESCs, < 0 for reversible)
    thrust_max: float  # N
    tilt_axis: Vec3 | None = None  # unit, B; tiltable arms only
    tilt_range_deg: float = 180.0  # +- range of the tilt servo


@dataclass(frozen=True)
class VehicleConfig:
    mass: float  # kg
    inertia: tuple[Vec3, Vec3, Vec3]  # kg m^2 about the CoM, B
    com_offset: Vec3  # m, CoM in the geometric reference
    rotors: tuple[Rotor, ...]
    thrust_curve_k: float  # PX4 THR_MDL_FAC: T/T_max = (1-k) u + k u^2
    allocator: str  # "fixed_tilt" | "tiltable_arm"
    hover_margin: float  # fraction of each rotor's range kept free at hover


@dataclass(frozen=True)
class EndEffectorConfig:
    position: Vec3  # m, tip-circle centre CC in the geometric reference, B
    axis: Vec3  # a_B: unit, from the vehicle towards the surface
    x_axis: Vec3 | None  # hint for x_E; None = the body axis least aligned with a_B
    d_r: float  # m, radius of the foot circle
    first_foot_deg: float  # azimuth of foot 1 from x_E about z_E
    foot_radius: float  # m, radius of each spherical foot
    face_radius: float | None  # m, the EE face's disc behind the feet; None: nothing wider than the feet
    foot_protrusion: float  # m, the foot tips ahead of that face


@dataclass(frozen=True)
class ContactConfig:
    mu_s: float  # static friction coefficient feet/surface
    eta: float  # safety factor of Condition 1, (0, 1]
    beta_max_deg: float  # largest expected |beta|
    tau_d_max: float  # N m, largest expected disturbance torque
    lateral_force_max: float  # N, largest force across a at the CoM left unopposed in contact
    surface_normal: Vec3 | None  # unit, W, from the surface towards the vehicle; None = learn
    aligned_min_share: float  # ALIGNED needs every foot at this share of f/3 or more (f: the feet's sum)


@dataclass(frozen=True)
class ForceConfig:
    target: float  # N, default push force
    ramp: float  # N/s, default force ramp
    kp: float  # force PI proportional gain (N/N)
    ki: float  # force PI integral gain (1/s)
    integral_limit: float  # N, clamp on ki * integral
    max_ramp: float  # N/s, the largest ramp a PUSH may ask for


@dataclass(frozen=True)
class MotionGains:
    kp_pos: Vec3  # N/m
    kd_pos: Vec3  # N s/m
    ki_pos: Vec3  # N/(m s)
    integral_limit: float  # N, clamp on the integral term per axis
    integral_zone: float  # m: the integral only runs while |position error| is below this
    kp_att: Vec3  # N m/rad
    kd_att: Vec3  # N m s/rad


@dataclass(frozen=True)
class ObserverConfig:
    gain: tuple[float, ...]  # 1/s per wrench channel [fx fy fz tx ty tz]
    max_gap: float  # s: a longer gap between samples re-anchors the observer
    bias_time: float  # s: the free-flight bias is a running mean of about this length


@dataclass(frozen=True)
class ControlConfig:
    state_rate_hz: float
    motion: MotionGains
    observer: ObserverConfig
    contact_lateral: str  # CONTACT: lateral reference "follow"s the vehicle, "hold"s the CoM (paper) or the "tip"
    foot_balance: str | None  # ALIGNED: "on" drives the centre of pressure to the tip centre; None = from fc_output
    foot_balance_max: float  # its torque bound, a share of f d_r / 2 (the three-foot tip-over torque)
    foot_balance_kp: float  # its proportional gain on the contact torque the feet measure (N m / N m)
    foot_balance_ti: float  # s, its integral time
    foot_balance_kd: float  # N m s/rad, rate damping on the released axes while it acts


@dataclass(frozen=True)
class ApproachConfig:
    speed: float  # m/s, commanded approach speed along the EE axis
    max_impact_speed: float  # m/s
    speed_gain: float  # 1/s, speed-loop bandwidth along the EE axis
    max_distance: float  # m travelled along the axis before "nothing to touch"
    impact_window: float  # s before first contact over which the impact speed is taken (its largest)
    touchdown_dwell: float  # s after first contact: force held, axial speed damped (0: off)


@dataclass(frozen=True)
class FeetConfig:
    gain_n_per_count: Vec3
    contact_on_n: float  # N: a foot touches above this
    contact_off_n: float  # N: and leaves below this
    contact_samples: int  # consecutive samples needed to change a foot's state
    stale_after: float  # s
    tare_samples: int
    tare_max_spread_n: float  # N: plausibility of a tare (spread of samples)
    max_force_n: float  # N per foot: the sensor's range; a push aborts (foot-overload) beyond it
    contact_stiffness_n_m: float  # N/m per foot, foot and surface in series: sets the touchdown peak


@dataclass(frozen=True)
class LimitsConfig:
    max_force: float  # N
    max_tilt_deg: float  # from the surface normal
    slip_distance: float  # m of tangential travel of a touching foot ...
    slip_window: float  # s: ... from an anchor that follows the foot with this time constant
    saturation_time: float  # s of continuous allocation saturation
    max_release_rate_deg_s: float  # deg/s about the released (passive) axes: beyond it, abort
    control_margin: float  # share of each rotor's thrust range a steady push must leave free (both sides)
    max_twist_deg: float  # deg of rotation about the EE axis from the free-flight attitude: beyond it, abort
    tilt_margin_deg: float  # deg kept below the tilt at which the feet slide (Condition 1 at eta 1)
    max_tilt_away_deg: float  # deg the EE axis may turn outside a pivot's wedge while the normal is unknown


@dataclass(frozen=True)
class SequenceConfig:
    """Timing of the interaction sequence (s of flight-controller time, m)."""

    tare_time: float  # free-flight window for the foot tare and the observer bias
    handover_time: float  # z_E motion control faded out over this
    release_axes_time: float  # passive axes released over this at first contact
    restore_time: float  # full motion control restored over this (release, abort)
    align_timeout: float  # CONTACT longer than this without full contact: abort
    backoff: float  # m, retreat along -a after a release or an abort
    abort_force_rate: float  # N/s, force ramp-down when aborting
    contact_lost_time: float  # no foot touching this long after ALIGNED: abort; and "clear" at an exit
    handover_timeout: float  # s in HANDOVER without a PUSH: back to FREE_FLIGHT
    release_timeout: float  # s: RELEASING (then ABORTING) must have cleared the surface within this
    realign_timeout: float  # s in CONTACT after losing full contact (ALIGNED -> CONTACT): abort
    max_hold: float  # s, the longest hold a PUSH may ask for
    aligned_dwell: float  # s the feet's load share must hold (or stay lost) before ALIGNED is entered (or left)


@dataclass(frozen=True)
class LinksConfig:
    fc: str
    gcs: str | None
    feet_port: str
    feet_baud: int
    fc_stale_after: float  # s without a state sample: FAULT
    # What the daemon streams to the flight controller (DESIGN §10):
    # actuator_controls = SET_ACTUATOR_CONTROL_TARGET per rotor (PX4 <= 1.13);
    # attitude_thrust = SET_ATTITUDE_TARGET, attitude + 3-D thrust_body (PX4 >= 1.14).
    # Unset: follows firmware.params_file (default_fc_output).
    fc_output: str = "actuator_controls"
    # The state stream asked for at control.state_rate_hz: ODOMETRY (245 B) or the
    # ATTITUDE_QUATERNION + LOCAL_POSITION_NED pair (100 B, for a serial link's budget).
    fc_state: str = "odometry"


FC_OUTPUTS = ("actuator_controls", "attitude_thrust")
FOOT_BALANCE = ("off", "on")
FC_STATES = ("odometry", "quaternion_position")


@dataclass(frozen=True)
class MavlinkConfig:
    system_id: int
    signing_key_file: str | None
    gcs_system_ids: tuple[int, ...]


@dataclass(frozen=True)
class LoggingConfig:
    dir: str
    max_total_mb: float  # tlogs kept in dir, newest first; older ones are deleted at start and rotation
    pause_warn_ms: float  # a loop wake-up busier than this is reported (STATUSTEXT, rate-limited)


@dataclass(frozen=True)
class FirmwareConfig:
    params_file: str | None  # expected flight-controller parameters (.params); None = not checked
    tolerance: float  # relative tolerance for REAL32 values
    timeout: float  # s to wait for the flight controller's answers


MEASURE_TRIGGERS = ("none", "command", "mavlink", "gpio")
MAVLINK_TRIGGERS = ("digicam", "relay")


@dataclass(frozen=True)
class MeasureConfig:
    """The measurement window of a PUSH with the measure flag (docs/inspection.md)."""

    settle_time: float = 0.3  # s the contact must stay settled before the window opens
    force_tol: float = 0.05  # fraction of the target: the feet's sum within +-force_tol
    max_delta: float = 0.5  # the paper's delta over the last second, at most
    max_slip_speed: float = 0.01  # m/s, touching feet's contact-point speed along the surface (50 ms low-pass)
    max_rate: float = 0.05  # rad/s, body angular rate norm
    duration: float = 1.0  # s the window stays open (the push held) at most
    settle_timeout: float = 3.0  # s after ALIGNED to settle, else the measurement fails
    trigger: str = "none"  # none | command | mavlink
    command: tuple[str, ...] = ()  # trigger command: argv, no shell; the record as JSON on stdin
    command_timeout: float = 5.0  # s; also bounded by the window
    mavlink: str = "digicam"  # digicam (MAV_CMD_DO_DIGICAM_CONTROL) | relay (MAV_CMD_DO_SET_RELAY)
    relay: int = 0  # relay instance for mavlink: relay
    gpio_chip: str = "/dev/gpiochip0"  # gpio: the GPIO character device
    gpio_line: int = 17  # gpio: the output line offset pulsed at the window's open
    gpio_pulse_ms: float = 10.0  # gpio: pulse width
    gpio_busy_line: int | None = None  # gpio: an input the instrument holds active while it measures


@dataclass(frozen=True)
class InterlocksConfig:
    allow_unsafe: bool


@dataclass(frozen=True)
class Config:
    vehicle: VehicleConfig
    end_effector: EndEffectorConfig
    contact: ContactConfig
    force: ForceConfig
    control: ControlConfig
    approach: ApproachConfig
    feet: FeetConfig
    limits: LimitsConfig
    sequence: SequenceConfig
    links: LinksConfig
    mavlink: MavlinkConfig
    logging: LoggingConfig
    firmware: FirmwareConfig
    interlocks: InterlocksConfig
    measure: MeasureConfig = field(default_factory=MeasureConfig)
    source: str = field(default="", compare=False)


def parse(raw: object, source: str = "") -> Config:
    """Build a :class:`Config` from a parsed YAML document; raises :class:`ConfigError`."""
    top = Node(raw, "")
    cfg = Config(
        vehicle=_vehicle(top.section("vehicle", required=True)),
        end_effector=_end_effector(top.section("end_effector", required=True)),
        contact=_contact(top.section("contact", required=True)),
        force=_force(top.section("force")),
        control=_control(top.section("control")),
        approach=_approach(top.section("approach")),
        feet=_feet(top.section("feet")),
        limits=_limits(top.section("limits")),
        sequence=_sequence(top.section("sequence")),
        links=_links(top.section("links")),
        mavlink=_mavlink(top.section("mavlink")),
        logging=_finish(
            top.section("logging"),
            lambda n: LoggingConfig(
                dir=n.string("dir", "/var/log/align-agent"),
                max_total_mb=n.number("max_total_mb", 2048.0, gt=0.0),
                pause_warn_ms=n.number("pause_warn_ms", 5.0, gt=0.0),
            ),
        ),
        firmware=_firmware(top.section("firmware")),
        interlocks=InterlocksConfig(
            allow_unsafe=_finish(top.section("interlocks"), lambda n: n.boolean("allow_unsafe", False))
        ),
        measure=_measure(top.section("measure")),
        source=source,
    )
    top.finish()
    if cfg.links.fc_output is None:
        cfg = replace(cfg, links=replace(cfg.links, fc_output=default_fc_output(cfg.firmware.params_file)))
    return _resolve_foot_balance(cfg)


def _resolve_foot_balance(cfg: Config) -> Config:
    """``control.foot_balance`` unset: ``on`` where the daemon makes the torques
    (``actuator_controls``), ``off`` where PX4's attitude loop does (``attitude_thrust``
    carries an attitude, not a torque, so the balance has nothing to act through)."""
    fb, out = cfg.control.foot_balance, cfg.links.fc_output
    if fb == "on" and out == "attitude_thrust":
        raise ConfigError(
            "control.foot_balance", "on needs links.fc_output actuator_controls (attitude_thrust sends no torque)"
        )
    if fb is None:
        fb = "on" if out == "actuator_controls" else "off"
        cfg = replace(cfg, control=replace(cfg.control, foot_balance=fb))
    return cfg


def default_fc_output(params_file: str | None) -> str:
    """``links.fc_output`` when the config does not say: ``attitude_thrust`` when
    ``firmware.params_file`` is a PX4 >= 1.14 set (it has the allocator's ``CA_ROTOR_COUNT``),
    else ``actuator_controls``.  An unreadable file is left to the daemon's parameter check."""
    if params_file:
        try:
            if "CA_ROTOR_COUNT" in Path(params_file).read_text():
                return "attitude_thrust"
        except OSError:
            pass
    return "actuator_controls"


def _finish(node: Node, read):
    value = read(node)
    node.finish()
    return value


def _inertia(node: Node) -> tuple[Vec3, Vec3, Vec3]:
    raw = node.raw_value("inertia", REQUIRED)
    p = node.key_path("inertia")
    if isinstance(raw, list) and len(raw) == 3 and all(isinstance(r, list) for r in raw):
        rows = tuple(Node({"r": r}, p).vector("r", 3) for r in raw)
        for i in range(3):
            for j in range(3):
                if abs(rows[i][j] - rows[j][i]) > 1e-9 * max(1.0, abs(rows[i][j])):
                    raise ConfigError(p, "3x3 inertia must be symmetric")
    else:
        d = Node({"inertia": raw}, node.path).vector("inertia", 3)
        rows = ((d[0], 0.0, 0.0), (0.0, d[1], 0.0), (0.0, 0.0, d[2]))
    import numpy as np

    eig = np.linalg.eigvalsh(np.array(rows))
    if eig.min() <= 0:
        raise ConfigError(p, f"must be positive definite (smallest eigenvalue {eig.min():.4g})")
    a, b, c = sorted(eig)
    if a + b < c * (1 - 1e-9):
        raise ConfigError(p, "violates the triangle inequality of a rigid body's principal moments")
    return rows  # type: ignore[return-value]


def _rotor(n: Node, tiltable: bool) -> Rotor:
    spin = n.integer("spin", ge=-1, le=1)
    if spin == 0:
        raise ConfigError(n.key_path("spin"), "must be +1 or -1")
    r = Rotor(
        position=n.vector("position", 3),
        axis=n.vector("axis", 3, unit=True),
        spin=spin,
        torque_ratio=n.number("torque_ratio", ge=0.0, le=1.0),
        thrust_min=n.number("thrust_min"),
        thrust_max=n.number("thrust_max", gt=0.0),
        tilt_axis=n.vector("tilt_axis", 3, unit=True) if tiltable else None,
        tilt_range_deg=n.number("tilt_range_deg", 180.0, gt=0.0, le=180.0) if tiltable else 180.0,
    )
    if r.thrust_min >= r.thrust_max:
        raise ConfigError(n.key_path("thrust_min"), f"must be below thrust_max ({r.thrust_max})")
    if r.thrust_min < 0 and abs(r.thrust_min + r.thrust_max) > 1e-9:
        raise ConfigError(n.key_path("thrust_min"), "a reversible rotor must be symmetric (thrust_min = -thrust_max)")
    if tiltable and abs(sum(a * b for a, b in zip(r.axis, r.tilt_axis))) > 1e-3:
        raise ConfigError(n.key_path("tilt_axis"), "must be perpendicular to the rotor axis")
    n.finish()
    return r


def _vehicle(n: Node) -> VehicleConfig:
    allocator = n.string("allocator", "fixed_tilt", choices=("fixed_tilt", "tiltable_arm"))
    tiltable = allocator == "tiltable_arm"
    if n.has("rotors") and n.has("rotor_layout"):
        raise ConfigError(n.key_path("rotor_layout"), "give either rotors or rotor_layout, not both")
    if n.has("rotor_layout"):
        layout = n.section("rotor_layout")
        entries = expand_layout(layout)
        rotor_nodes = [Node(e, f"{layout.path}(rotor {i})") for i, e in enumerate(entries)]
        n._read.add("rotors")
    else:
        n._read.add("rotor_layout")
        rotor_nodes = n.sections("rotors")
    rotors = tuple(_rotor(r, tiltable) for r in rotor_nodes)
    if len(rotors) < (4 if tiltable else 6):
        raise ConfigError(n.key_path("rotors"), f"{len(rotors)} rotors cannot give a 6-DoF wrench")
    v = VehicleConfig(
        mass=n.number("mass", gt=0.0, le=500.0),
        inertia=_inertia(n),
        com_offset=n.vector("com_offset", 3, (0.0, 0.0, 0.0)),
        rotors=rotors,
        thrust_curve_k=n.number("thrust_curve_k", 0.0, ge=0.0, le=1.0),
        allocator=allocator,
        hover_margin=n.number("hover_margin", 0.2, ge=0.0, lt=1.0),
    )
    n.finish()
    return v


def _end_effector(n: Node) -> EndEffectorConfig:
    e = EndEffectorConfig(
        position=n.vector("position", 3),
        axis=n.vector("axis", 3, unit=True),
        x_axis=n.vector("x_axis", 3, None),
        d_r=n.number("d_r", gt=0.0, le=1.0),
        first_foot_deg=n.number("first_foot_deg", 0.0),
        foot_radius=n.number("foot_radius", 0.0, ge=0.0),
        face_radius=n.number("face_radius", gt=0.0, le=1.0) if n.has("face_radius") else n.raw_value("face_radius"),
        foot_protrusion=n.number("foot_protrusion", 0.015, gt=0.0, le=0.5),
    )
    if e.foot_radius >= e.d_r:
        raise ConfigError(n.key_path("foot_radius"), f"must be smaller than d_r ({e.d_r})")
    if e.face_radius is not None and e.foot_protrusion < e.foot_radius:
        raise ConfigError(n.key_path("foot_protrusion"), f"must be at least foot_radius ({e.foot_radius})")
    if e.x_axis is not None:
        nx = math.sqrt(sum(c * c for c in e.x_axis))
        dot = abs(sum(a * b for a, b in zip(e.x_axis, e.axis)))
        if nx < 1e-9 or dot / nx > 0.99:
            raise ConfigError(n.key_path("x_axis"), "must not be (nearly) parallel to end_effector.axis")
    n.finish()
    return e


def _contact(n: Node) -> ContactConfig:
    from ..conditions import BETA_DOMAIN_RAD

    c = ContactConfig(
        mu_s=n.number("mu_s", gt=0.0, le=5.0),
        eta=n.number("eta", 0.4, gt=0.0, le=1.0),
        beta_max_deg=n.number("beta_max_deg", ge=0.0, lt=math.degrees(BETA_DOMAIN_RAD)),
        tau_d_max=n.number("tau_d_max", ge=0.0),
        lateral_force_max=n.number("lateral_force_max", 0.0, ge=0.0),
        surface_normal=n.vector("surface_normal", 3, None, unit=True),
        aligned_min_share=n.number("aligned_min_share", 0.2, gt=0.0, le=1.0),
    )
    n.finish()
    return c


def _force(n: Node) -> ForceConfig:
    f = ForceConfig(
        target=n.number("target", 20.0, gt=0.0),
        ramp=n.number("ramp", 40.0, gt=0.0),
        kp=n.number("kp", 0.3, ge=0.0, le=10.0),
        ki=n.number("ki", 2.0, ge=0.0),
        integral_limit=n.number("integral_limit", 10.0, ge=0.0),
        max_ramp=n.number("max_ramp", 200.0, gt=0.0),
    )
    if f.ramp > f.max_ramp:
        raise ConfigError(n.key_path("ramp"), f"must not exceed force.max_ramp ({f.max_ramp})")
    n.finish()
    return f


def _control(n: Node) -> ControlConfig:
    m = n.section("motion")
    motion = MotionGains(
        kp_pos=m.vector("kp_pos", 3, (36.0, 36.0, 36.0), ge=0.0),
        kd_pos=m.vector("kd_pos", 3, (24.0, 24.0, 24.0), ge=0.0),
        ki_pos=m.vector("ki_pos", 3, (10.0, 10.0, 10.0), ge=0.0),
        integral_limit=m.number("integral_limit", 3.0, ge=0.0),
        integral_zone=m.number("integral_zone", 0.25, gt=0.0),
        kp_att=m.vector("kp_att", 3, (8.0, 8.0, 6.0), ge=0.0),
        kd_att=m.vector("kd_att", 3, (1.2, 1.2, 1.0), ge=0.0),
    )
    m.finish()
    rate = n.number("state_rate_hz", 500.0, ge=50.0, le=2000.0)
    o = n.section("observer")
    obs = ObserverConfig(
        gain=o.vector("gain", 6, (25.0, 25.0, 25.0, 25.0, 25.0, 25.0), gt=0.0),
        max_gap=o.number("max_gap", 0.05, gt=0.0),
        bias_time=o.number("bias_time", 2.0, gt=0.0, le=60.0),
    )
    dt = 1.0 / rate
    for i, k in enumerate(obs.gain):
        if not 0.0 < k * dt < 2.0:
            raise ConfigError(
                f"{o.key_path('gain')}[{i}]",
                f"K*dt = {k * dt:.3g} at {rate:g} Hz; the discrete observer needs 0 < K*dt < 2",
            )
    o.finish()
    c = ControlConfig(
        state_rate_hz=rate,
        motion=motion,
        observer=obs,
        contact_lateral=n.string("contact_lateral", "follow", choices=("follow", "hold", "tip")),
        foot_balance=n.string("foot_balance", None, choices=FOOT_BALANCE, allow_none=True),
        foot_balance_max=n.number("foot_balance_max", 0.5, gt=0.0, le=1.0),
        foot_balance_kp=n.number("foot_balance_kp", 0.0, ge=0.0, le=1.0),
        foot_balance_ti=n.number("foot_balance_ti", 0.3, gt=0.0),
        foot_balance_kd=n.number("foot_balance_kd", 5.0, ge=0.0),
    )
    n.finish()
    return c


def _approach(n: Node) -> ApproachConfig:
    a = ApproachConfig(
        speed=n.number("speed", 0.04, gt=0.0),
        max_impact_speed=n.number("max_impact_speed", 0.3, gt=0.0, le=2.0),
        speed_gain=n.number("speed_gain", 15.0, gt=0.0),
        max_distance=n.number("max_distance", 0.5, gt=0.0),
        impact_window=n.number("impact_window", 0.05, gt=0.0, le=1.0),
        touchdown_dwell=n.number("touchdown_dwell", 0.0, ge=0.0, le=1.0),
    )
    if a.speed > a.max_impact_speed:
        raise ConfigError(n.key_path("speed"), f"must not exceed approach.max_impact_speed ({a.max_impact_speed})")
    n.finish()
    return a


def _feet(n: Node) -> FeetConfig:
    f = FeetConfig(
        gain_n_per_count=n.vector("gain_n_per_count", 3, (0.01, 0.01, 0.01)),
        contact_on_n=n.number("contact_on_n", 0.6, gt=0.0),
        contact_off_n=n.number("contact_off_n", 0.3, gt=0.0),
        contact_samples=n.integer("contact_samples", 3, ge=1, le=100),
        stale_after=n.number("stale_after", 0.05, gt=0.0),
        tare_samples=n.integer("tare_samples", 100, ge=1),
        tare_max_spread_n=n.number("tare_max_spread_n", 0.5, gt=0.0),
        max_force_n=n.number("max_force_n", 100.0, gt=0.0),
        contact_stiffness_n_m=n.number("contact_stiffness_n_m", 1.0e5, gt=0.0),
    )
    for i, g in enumerate(f.gain_n_per_count):
        if g == 0.0:
            raise ConfigError(f"{n.key_path('gain_n_per_count')}[{i}]", "must not be zero")
    if f.contact_off_n >= f.contact_on_n:
        raise ConfigError(n.key_path("contact_off_n"), f"must be below feet.contact_on_n ({f.contact_on_n})")
    n.finish()
    return f


def _limits(n: Node) -> LimitsConfig:
    lim = LimitsConfig(
        max_force=n.number("max_force", 40.0, gt=0.0),
        max_tilt_deg=n.number("max_tilt_deg", 15.0, gt=0.0, lt=90.0),
        slip_distance=n.number("slip_distance", 0.005, gt=0.0),
        slip_window=n.number("slip_window", 0.5, gt=0.0),
        saturation_time=n.number("saturation_time", 0.25, gt=0.0),
        max_release_rate_deg_s=n.number("max_release_rate_deg_s", 60.0, gt=0.0),
        control_margin=n.number("control_margin", 0.2, ge=0.0, lt=0.5),
        max_twist_deg=n.number("max_twist_deg", 15.0, gt=0.0, le=180.0),
        tilt_margin_deg=n.number("tilt_margin_deg", 2.0, ge=0.0, lt=30.0),
        max_tilt_away_deg=n.number("max_tilt_away_deg", 4.0, gt=0.0, lt=90.0),
    )
    n.finish()
    return lim


def _sequence(n: Node) -> SequenceConfig:
    q = SequenceConfig(
        tare_time=n.number("tare_time", 0.4, gt=0.0, le=10.0),
        handover_time=n.number("handover_time", 0.5, gt=0.0, le=10.0),
        release_axes_time=n.number("release_axes_time", 0.1, gt=0.0, le=5.0),
        restore_time=n.number("restore_time", 0.3, gt=0.0, le=5.0),
        align_timeout=n.number("align_timeout", 8.0, gt=0.0),
        backoff=n.number("backoff", 0.15, ge=0.0, le=2.0),
        abort_force_rate=n.number("abort_force_rate", 100.0, gt=0.0),
        contact_lost_time=n.number("contact_lost_time", 0.1, gt=0.0),
        handover_timeout=n.number("handover_timeout", 30.0, gt=0.0, le=3600.0),
        release_timeout=n.number("release_timeout", 5.0, gt=0.0, le=60.0),
        realign_timeout=n.number("realign_timeout", 2.0, gt=0.0),
        max_hold=n.number("max_hold", 600.0, gt=0.0),
        aligned_dwell=n.number("aligned_dwell", 0.15, gt=0.0, le=5.0),
    )
    n.finish()
    return q


def _links(n: Node) -> LinksConfig:
    link = LinksConfig(
        fc=n.string("fc", "udpout:127.0.0.1:14540"),
        gcs=n.string("gcs", None, allow_none=True),
        feet_port=n.string("feet_port", "/dev/ttyUSB0"),
        feet_baud=n.integer("feet_baud", 460800, ge=1200),
        fc_stale_after=n.number("fc_stale_after", 0.1, gt=0.0, le=5.0),
        fc_output=n.string("fc_output", None, choices=FC_OUTPUTS, allow_none=True),
        fc_state=n.string("fc_state", "odometry", choices=FC_STATES),
    )
    n.finish()
    return link


def _firmware(n: Node) -> FirmwareConfig:
    f = FirmwareConfig(
        params_file=n.string("params_file", None, allow_none=True),
        tolerance=n.number("tolerance", 1e-4, ge=0.0, le=0.5),
        timeout=n.number("timeout", 5.0, gt=0.0),
    )
    n.finish()
    return f


def _measure(n: Node) -> MeasureConfig:
    cmd = n.raw_value("command", [])
    if cmd is None:
        cmd = []
    if not isinstance(cmd, list) or not all(isinstance(c, str) and c for c in cmd):
        raise ConfigError(n.key_path("command"), "expected a list of strings (argv, no shell)")
    m = MeasureConfig(
        settle_time=n.number("settle_time", 0.3, gt=0.0, le=10.0),
        force_tol=n.number("force_tol", 0.05, gt=0.0, le=1.0),
        max_delta=n.number("max_delta", 0.5, gt=0.0),
        max_slip_speed=n.number("max_slip_speed", 0.01, gt=0.0),
        max_rate=n.number("max_rate", 0.05, gt=0.0),
        duration=n.number("duration", 1.0, gt=0.0, le=600.0),
        settle_timeout=n.number("settle_timeout", 3.0, gt=0.0, le=600.0),
        trigger=n.string("trigger", "none", choices=MEASURE_TRIGGERS),
        command=tuple(cmd),
        command_timeout=n.number("command_timeout", 5.0, gt=0.0, le=600.0),
        mavlink=n.string("mavlink", "digicam", choices=MAVLINK_TRIGGERS),
        relay=n.integer("relay", 0, ge=0, le=255),
        gpio_chip=n.string("gpio_chip", "/dev/gpiochip0"),
        gpio_line=n.integer("gpio_line", 17, ge=0),
        gpio_pulse_ms=n.number("gpio_pulse_ms", 10.0, gt=0.0, le=1000.0),
        gpio_busy_line=None if n.raw_value("gpio_busy_line", None) is None else n.integer("gpio_busy_line", ge=0),
    )
    n.finish()
    if m.trigger == "command" and not m.command:
        raise ConfigError(n.key_path("command"), "measure.trigger is command: give the argv to run")
    if m.settle_time >= m.settle_timeout:
        raise ConfigError(n.key_path("settle_timeout"), "must be longer than measure.settle_time")
    return m


def _mavlink(n: Node) -> MavlinkConfig:
    m = MavlinkConfig(
        system_id=n.integer("system_id", 1, ge=1, le=255),
        signing_key_file=n.string("signing_key_file", None, allow_none=True),
        gcs_system_ids=n.int_list("gcs_system_ids", (255, 245), ge=1, le=255),
    )
    n.finish()
    return m
