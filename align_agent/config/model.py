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

from ..conditions import BETA_DOMAIN_RAD
from .layouts import LAYOUTS, expand_layout
from .reader import REQUIRED, ConfigError, Node
from .sections import SAME, choice, key, read_section, subsection, tables_markdown

Vec3 = tuple[float, float, float]


ALLOCATORS = ("fixed_tilt", "tiltable_arm")


def _spin(n: Node, k: str) -> int:
    spin = n.integer(k, ge=-1, le=1)
    if spin == 0:
        raise ConfigError(n.key_path(k), "must be +1 or -1")
    return spin


def _unit_or_none(n: Node, k: str) -> Vec3 | None:
    return None if n.raw_value(k, None) is None else n.vector(k, 3, unit=True)


@dataclass(frozen=True)
class Rotor:
    """One output channel (``vehicle.rotors[i]``, i the channel): a rotor with a fixed thrust
    axis, or, on a tiltable arm, an axis the arm's servo turns about ``tilt_axis``."""

    position: Vec3 = key(unit="m", doc="in the geometric reference, B")
    axis: Vec3 = key(doc="unit thrust direction, B (at zero tilt on a tiltable arm)", unit_vector=True)
    spin: int = key(
        doc="+1: the reaction torque points along +axis (CW seen from the thrust side); -1: opposite", kind=_spin
    )
    torque_ratio: float = key(unit="m", doc="drag torque / thrust", ge=0.0, le=1.0)
    thrust_min: float = key(
        unit="N", doc="> 0: the idle of a unidirectional ESC; < 0: reversible, and then -thrust_max"
    )
    thrust_max: float = key(unit="N", doc="the largest thrust", gt=0.0)
    tilt_axis: Vec3 | None = key(
        None, doc="unit, B, perpendicular to axis; tiltable arms only (required there)", kind=_unit_or_none, value=None
    )
    tilt_range_deg: float = key(
        180.0, unit="deg", doc="+- range of the tilt servo; tiltable arms only", gt=0.0, le=180.0, value=SAME
    )


@dataclass(frozen=True)
class RotorLayout:
    """``vehicle.rotor_layout``: a generator of the rotor list (:mod:`.layouts`), instead of ``rotors``."""

    type: str = choice(
        doc="hex_alternating: tilted axes, alternating; tiltable_arms: one servo per arm", choices=LAYOUTS
    )
    count: int = key(6, doc="arms, in the B x-y plane (even for hex_alternating)", ge=4, le=16)
    arm_length: float = key(unit="m", doc="from the reference to each rotor", gt=0.0, le=5.0)
    tilt_deg: float | None = key(
        None,
        unit="deg",
        doc="hex_alternating (required there): each axis tilted about its arm, sign alternating",
        gt=0.0,
        lt=90.0,
    )
    height: float = key(0.0, unit="m", doc="the rotors' z in the reference, B")
    first_arm_deg: float = key(30.0, unit="deg", doc="azimuth of arm 0 from x_B")
    spin_first: int = key(
        1,
        doc="spin of rotor 0; the rest alternate",
        kind=lambda n, k: 1 if n.raw_value(k, None) is None else _spin(n, k),
    )
    torque_ratio: float = key(0.016, unit="m", doc="drag torque / thrust", ge=0.0)
    thrust_min: float = key(0.5, unit="N", doc="as in vehicle.rotors[i]")
    thrust_max: float = key(unit="N", doc="as in vehicle.rotors[i]", gt=0.0)
    tilt_range_deg: float = key(180.0, unit="deg", doc="tiltable_arms: +- range of each servo", gt=0.0, le=180.0)


def _rotors(n: Node, k: str) -> tuple[Rotor, ...]:
    """``vehicle.rotors``, or the expansion of ``vehicle.rotor_layout``."""
    tiltable = n.raw_value("allocator", "fixed_tilt") == "tiltable_arm"
    if n.has("rotors") and n.has("rotor_layout"):
        raise ConfigError(n.key_path("rotor_layout"), "give either rotors or rotor_layout, not both")
    if n.has("rotor_layout"):
        layout = n.section("rotor_layout")
        entries = expand_layout(_rotor_layout(layout))
        rotor_nodes = [Node(e, f"{layout.path}(rotor {i})") for i, e in enumerate(entries)]
        n._read.add(k)
    else:
        n._read.add("rotor_layout")
        rotor_nodes = n.sections(k)
    rotors = tuple(_rotor(r, tiltable) for r in rotor_nodes)
    if len(rotors) < (4 if tiltable else 6):
        raise ConfigError(n.key_path(k), f"{len(rotors)} rotors cannot give a 6-DoF wrench")
    return rotors


def _inertia(node: Node, k: str) -> tuple[Vec3, Vec3, Vec3]:
    raw = node.raw_value(k, REQUIRED)
    p = node.key_path(k)
    if isinstance(raw, list) and len(raw) == 3 and all(isinstance(r, list) for r in raw):
        rows = tuple(Node({"r": r}, p).vector("r", 3) for r in raw)
        for i in range(3):
            for j in range(3):
                if abs(rows[i][j] - rows[j][i]) > 1e-9 * max(1.0, abs(rows[i][j])):
                    raise ConfigError(p, "3x3 inertia must be symmetric")
    else:
        d = Node({k: raw}, node.path).vector(k, 3)
        rows = ((d[0], 0.0, 0.0), (0.0, d[1], 0.0), (0.0, 0.0, d[2]))
    import numpy as np

    eig = np.linalg.eigvalsh(np.array(rows))
    if eig.min() <= 0:
        raise ConfigError(p, f"must be positive definite (smallest eigenvalue {eig.min():.4g})")
    a, b, c = sorted(eig)
    if a + b < c * (1 - 1e-9):
        raise ConfigError(p, "violates the triangle inequality of a rigid body's principal moments")
    return rows  # type: ignore[return-value]


@dataclass(frozen=True)
class VehicleConfig:
    mass: float = key(unit="kg", doc="the whole vehicle, sensor and feet included", gt=0.0, le=500.0)
    inertia: tuple[Vec3, Vec3, Vec3] = key(
        unit="kg m^2", doc="about the CoM, B: three principal moments, or a symmetric 3x3", kind=_inertia
    )
    com_offset: Vec3 = key(
        [0.0, 0.0, 0.0],
        unit="m",
        doc="the CoM in the geometric reference, B (every other position is in that reference)",
    )
    allocator: str = choice(
        "fixed_tilt", doc="fixed_tilt: fixed thrust axes; tiltable_arm: one tilt servo per arm", choices=ALLOCATORS
    )
    rotors: tuple[Rotor, ...] = key(
        doc="one entry per output channel, index = channel (vehicle.rotors[i]); or vehicle.rotor_layout, "
        "whose expansion check --json prints",
        kind=_rotors,
    )
    thrust_curve_k: float = key(0.0, doc="PX4 THR_MDL_FAC: T/T_max = (1-k) u + k u^2", ge=0.0, le=1.0)
    hover_margin: float = key(0.2, doc="share of each rotor's range kept free at hover", ge=0.0, lt=1.0)


@dataclass(frozen=True)
class EndEffectorConfig:
    position: Vec3 = key(unit="m", doc="tip-circle centre CC in the geometric reference, B")
    axis: Vec3 = key(doc="a_B: unit, from the vehicle towards the surface", unit_vector=True)
    x_axis: Vec3 | None = key(None, doc="hint for x_E; null: the body axis least aligned with a_B")
    d_r: float = key(unit="m", doc="radius of the foot circle", gt=0.0, le=1.0)
    first_foot_deg: float = key(0.0, unit="deg", doc="azimuth of foot 1 from x_E about z_E")
    foot_radius: float = key(0.0, unit="m", doc="radius of each spherical foot", ge=0.0)
    face_radius: float | None = key(
        None, unit="m", doc="the EE face's disc behind the feet; null: nothing wider than the feet", gt=0.0, le=1.0
    )
    foot_protrusion: float = key(0.015, unit="m", doc="the foot tips ahead of that face", gt=0.0, le=0.5)


@dataclass(frozen=True)
class ContactConfig:
    mu_s: float = key(doc="static friction coefficient feet/surface", gt=0.0, le=5.0)
    eta: float = key(0.4, doc="safety factor of Condition 1, (0, 1]", gt=0.0, le=1.0)
    beta_max_deg: float = key(unit="deg", doc="largest expected |beta|", ge=0.0, lt=math.degrees(BETA_DOMAIN_RAD))
    tau_d_max: float = key(unit="N m", doc="largest expected disturbance torque", ge=0.0)
    lateral_force_max: float = key(
        0.0,
        unit="N",
        doc="the largest force across the EE axis at the CoM left unopposed in contact; its moment at the CoM's "
        "lever adds to tau_d_max in Condition 2 (docs/mujoco.md)",
        ge=0.0,
    )
    surface_normal: Vec3 | None = key(
        None,
        doc="unit, W, from the surface towards the vehicle; null: learned at the first full contact",
        unit_vector=True,
    )
    aligned_min_share: float = key(
        0.2, doc="ALIGNED needs every foot at this share of f/3 or more (f: the feet's sum)", gt=0.0, le=1.0
    )
    aligned_min_n: float = key(
        1.0, unit="N", doc="ALIGNED is entered only with every foot at this load or more", ge=0.0
    )
    aligned_exit_n: float = key(
        0.8,
        unit="N",
        doc="ALIGNED is left at once when a foot falls under this (and under feet.contact_on_n): above a "
        "touch by what a foot sheds in the feet's latency; at most aligned_min_n (the gap is the hysteresis)",
        ge=0.0,
    )
    aligned_exit_lead: float = key(
        0.008,
        unit="s",
        doc="ALIGNED's exit reads each foot's load this far ahead on its falling rate (fitted over the last "
        "frames): about the feet's sample-to-decision latency; 0: the load as read",
        ge=0.0,
        le=0.1,
    )


@dataclass(frozen=True)
class ForceConfig:
    target: float = key(20.0, unit="N", doc="default push force", gt=0.0)
    ramp: float = key(40.0, unit="N/s", doc="default force ramp", gt=0.0)
    kp: float = key(0.3, unit="N/N", doc="force PI proportional gain", ge=0.0, le=10.0)
    ki: float = key(2.0, unit="1/s", doc="force PI integral gain", ge=0.0)
    integral_limit: float = key(10.0, unit="N", doc="clamp on ki x integral", ge=0.0)
    max_ramp: float = key(200.0, unit="N/s", doc="the largest ramp a PUSH may ask for", gt=0.0)


@dataclass(frozen=True)
class MotionGains:
    kp_pos: Vec3 = key([36.0, 36.0, 36.0], unit="N/m", doc="position gains, B", ge=0.0)
    kd_pos: Vec3 = key([24.0, 24.0, 24.0], unit="N s/m", doc="velocity gains, B", ge=0.0)
    ki_pos: Vec3 = key([10.0, 10.0, 10.0], unit="N/(m s)", doc="position integral gains", ge=0.0)
    integral_limit: float = key(3.0, unit="N", doc="clamp on the integral term per axis", ge=0.0)
    integral_zone: float = key(
        0.25, unit="m", doc="the integral only runs while the position error is below this", gt=0.0
    )
    kp_att: Vec3 = key([8.0, 8.0, 6.0], unit="N m/rad", doc="attitude gains, B", ge=0.0)
    kd_att: Vec3 = key([1.2, 1.2, 1.0], unit="N m s/rad", doc="body-rate gains, B", ge=0.0)


@dataclass(frozen=True)
class ObserverConfig:
    gain: tuple[float, ...] = key(
        [25.0] * 6,
        unit="1/s",
        doc="per wrench channel [fx fy fz tx ty tz]; K dt in (0, 2) at state_rate_hz",
        kind="vector",
        n=6,
        gt=0.0,
    )
    max_gap: float = key(0.05, unit="s", doc="a longer gap between samples re-anchors the observer", gt=0.0)
    bias_time: float = key(
        2.0, unit="s", doc="the free-flight bias is a running mean of about this length", gt=0.0, le=60.0
    )


FOOT_BALANCE = ("off", "on")
CONTACT_LATERAL = ("follow", "hold", "tip")


@dataclass(frozen=True)
class ControlConfig:
    state_rate_hz: float = key(500.0, unit="Hz", doc="the flight controller's state stream", ge=50.0, le=2000.0)
    motion: MotionGains = key({}, doc="the motion gains (control.motion)", kind=subsection(MotionGains))
    observer: ObserverConfig = key({}, doc="the wrench observer (control.observer)", kind=subsection(ObserverConfig))
    contact_lateral: str = choice(
        "follow",
        doc="CONTACT: the lateral reference follows the vehicle, holds the CoM (the paper's law) or holds the "
        "tip-circle centre (docs/margin_sweep.md)",
        choices=CONTACT_LATERAL,
    )
    foot_balance: str | None = choice(
        None,
        doc="ALIGNED: on drives the centre of pressure to the tip-circle centre; null: on with actuator_controls, "
        "off with attitude_thrust",
        choices=FOOT_BALANCE,
    )
    foot_balance_max: float = key(
        0.5, doc="the balance PI's torque bound, a share of f d_r / 2 (the three-foot tip-over torque)", gt=0.0, le=1.0
    )
    foot_balance_kp: float = key(
        0.0, unit="N m/N m", doc="its proportional gain on the contact torque the feet measure", ge=0.0, le=1.0
    )
    foot_balance_ti: float = key(0.1, unit="s", doc="its integral time", gt=0.0)
    foot_balance_kd: float = key(
        40.0,
        unit="N m s/rad",
        doc="rate damping on the released axes while it acts (with the PI, at most 0.8 f d_r / 2)",
        ge=0.0,
    )


@dataclass(frozen=True)
class ApproachConfig:
    speed: float = key(0.04, unit="m/s", doc="commanded approach speed along the EE axis", gt=0.0)
    max_impact_speed: float = key(0.3, unit="m/s", doc="the approach speed may not exceed it", gt=0.0, le=2.0)
    speed_gain: float = key(15.0, unit="1/s", doc="speed-loop bandwidth along the EE axis", gt=0.0)
    max_distance: float = key(
        0.5, unit="m", doc="travelled along the axis before nothing to touch (no-contact)", gt=0.0
    )
    impact_window: float = key(
        0.05,
        unit="s",
        doc="the impact speed is the largest approach speed this long before the contact was detected",
        gt=0.0,
        le=1.0,
    )
    touchdown_dwell: float = key(
        0.0,
        unit="s",
        doc="force held and axial speed damped this long after first contact (0: off; measured not to lower the "
        "peak, docs/touchdown.md)",
        ge=0.0,
        le=1.0,
    )


@dataclass(frozen=True)
class FeetConfig:
    gain_n_per_count: Vec3 = key([0.01, 0.01, 0.01], unit="N/count", doc="per foot, none zero")
    contact_on_n: float = key(0.6, unit="N", doc="a foot touches above this", gt=0.0)
    contact_off_n: float = key(0.3, unit="N", doc="and leaves below this (under contact_on_n)", gt=0.0)
    contact_samples: int = key(3, doc="consecutive samples needed to change a foot's state", ge=1, le=100)
    stale_after: float = key(0.05, unit="s", doc="no valid foot frame this long: stale (feet-stale)", gt=0.0)
    tare_samples: int = key(100, doc="samples of a tare", ge=1)
    tare_max_spread_n: float = key(0.5, unit="N", doc="plausibility of a tare: the spread of its samples", gt=0.0)
    max_force_n: float = key(
        100.0, unit="N", doc="per foot: the sensor's range; a push aborts (foot-overload) beyond it", gt=0.0
    )
    contact_stiffness_n_m: float = key(
        1.0e5, unit="N/m", doc="per foot, foot and surface in series: sets the touchdown peak", gt=0.0
    )


@dataclass(frozen=True)
class LimitsConfig:
    max_force: float = key(40.0, unit="N", doc="estimated force beyond it: over-force", gt=0.0)
    max_tilt_deg: float = key(15.0, unit="deg", doc="from the surface normal: the tilt abort's cap", gt=0.0, lt=90.0)
    slip_distance: float = key(0.005, unit="m", doc="tangential travel of a touching foot: slip ...", gt=0.0)
    slip_window: float = key(
        0.5,
        unit="s",
        doc="... from an anchor that follows the foot with this time constant (a slow estimate drift is not slip)",
        gt=0.0,
    )
    saturation_time: float = key(0.25, unit="s", doc="continuous allocation saturation: saturation", gt=0.0)
    max_release_rate_deg_s: float = key(
        60.0,
        unit="deg/s",
        doc="rate about the released axes beyond it: tilt-rate (2.7 x the largest pivot rate seen in the paper "
        "scenarios, 22 deg/s)",
        gt=0.0,
    )
    control_margin: float = key(
        0.2,
        doc="share of each rotor's thrust range, on both sides, a steady push must leave free (wall-hex 0.12)",
        ge=0.0,
        lt=0.5,
    )
    max_twist_deg: float = key(
        15.0, unit="deg", doc="rotation about the EE axis from the free-flight attitude: twist", gt=0.0, le=180.0
    )
    tilt_margin_deg: float = key(
        2.0,
        unit="deg",
        doc="the tilt abort's distance below where the feet slide (Condition 1 at eta 1)",
        ge=0.0,
        lt=30.0,
    )
    max_tilt_away_deg: float = key(
        4.0,
        unit="deg",
        doc="while the normal is unknown, the EE axis turned this far outside a pivot's wedge: tilt-away",
        gt=0.0,
        lt=90.0,
    )


@dataclass(frozen=True)
class SequenceConfig:
    """Timing of the interaction sequence (s of flight-controller time, m)."""

    tare_time: float = key(
        0.4, unit="s", doc="free-flight window for the foot tare and the observer bias", gt=0.0, le=10.0
    )
    handover_time: float = key(0.5, unit="s", doc="z_E motion control faded out over this", gt=0.0, le=10.0)
    release_axes_time: float = key(
        0.1, unit="s", doc="passive axes released over this at first contact", gt=0.0, le=5.0
    )
    restore_time: float = key(
        0.3, unit="s", doc="full motion control restored over this (release, abort)", gt=0.0, le=5.0
    )
    align_timeout: float = key(
        8.0, unit="s", doc="CONTACT longer than this without full contact: align-timeout", gt=0.0
    )
    backoff: float = key(0.15, unit="m", doc="retreat along -a after a release or an abort", ge=0.0, le=2.0)
    abort_force_rate: float = key(100.0, unit="N/s", doc="force ramp-down when aborting", gt=0.0)
    contact_lost_time: float = key(
        0.1, unit="s", doc="no foot this long after ALIGNED: contact-lost; and clear at an exit", gt=0.0
    )
    handover_timeout: float = key(
        30.0, unit="s", doc="in HANDOVER without a PUSH this long: back to FREE_FLIGHT", gt=0.0, le=3600.0
    )
    release_timeout: float = key(
        5.0, unit="s", doc="RELEASING (then ABORTING) must have cleared the surface within this", gt=0.0, le=60.0
    )
    realign_timeout: float = key(
        2.0, unit="s", doc="in CONTACT after losing full contact (ALIGNED -> CONTACT): realign-timeout", gt=0.0
    )
    max_hold: float = key(600.0, unit="s", doc="the longest hold a PUSH may ask for", gt=0.0)
    aligned_dwell: float = key(
        0.15,
        unit="s",
        doc="the feet's shares must hold this long to enter ALIGNED (a loaded foot's low share, to leave it)",
        gt=0.0,
        le=5.0,
    )


FC_OUTPUTS = ("actuator_controls", "attitude_thrust")
FC_STATES = ("odometry", "quaternion_position")


@dataclass(frozen=True)
class LinksConfig:
    fc: str = key("udpout:127.0.0.1:14540", doc="the flight controller's pymavlink URL")
    gcs: str | None = key(None, doc="the ground station's pymavlink URL; null: none")
    feet_port: str = key("/dev/ttyUSB0", doc="the foot MCU's serial port")
    feet_baud: int = key(460800, unit="baud", doc="its speed", ge=1200)
    fc_stale_after: float = key(0.1, unit="s", doc="without a state sample this long: FAULT", gt=0.0, le=5.0)
    fc_output: str = choice(
        None,
        doc="what the daemon streams (docs/px4.md): actuator_controls (PX4 <= 1.13) or attitude_thrust "
        "(PX4 >= 1.14); null: attitude_thrust when firmware.params_file is a PX4 >= 1.14 set",
        value="actuator_controls",
        choices=FC_OUTPUTS,
    )
    fc_state: str = choice(
        "odometry",
        doc="the state stream asked for at control.state_rate_hz: odometry (ODOMETRY, 245 B) or "
        "quaternion_position (ATTITUDE_QUATERNION + LOCAL_POSITION_NED, 100 B, for a serial link's budget)",
        value=SAME,
        choices=FC_STATES,
    )


def _id_list(n: Node, name: str) -> tuple[int, ...]:
    return n.int_list(name, (255, 245), ge=1, le=255)


@dataclass(frozen=True)
class MavlinkConfig:
    system_id: int = key(1, doc="the daemon's MAVLink system id", ge=1, le=255)
    signing_key_file: str | None = key(None, doc="MAVLink 2 signing key (docs/signing.md); null: no signing")
    gcs_system_ids: tuple[int, ...] = key(
        [255, 245], doc="ground stations allowed to command: QGroundControl and MAVProxy, MAVSDK", kind=_id_list
    )


@dataclass(frozen=True)
class LoggingConfig:
    dir: str = key("/var/log/align-agent", doc="where logs go")
    max_total_mb: float = key(
        2048.0, unit="MB", doc="tlogs kept in dir, newest first; older ones deleted at start and rotation", gt=0.0
    )
    pause_warn_ms: float = key(
        5.0, unit="ms", doc="a loop wake-up busier than this is reported (STATUSTEXT, rate-limited)", gt=0.0
    )
    tlog: bool = key(True, doc="write the tlog; off only where the run's files are thrown away")


@dataclass(frozen=True)
class FirmwareConfig:
    params_file: str | None = key(None, doc="expected flight-controller parameters (.params); null: not checked")
    tolerance: float = key(1e-4, doc="relative tolerance for REAL32 values", ge=0.0, le=0.5)
    timeout: float = key(5.0, unit="s", doc="to wait for the flight controller's answers", gt=0.0)


MEASURE_TRIGGERS = ("none", "command", "mavlink", "gpio")
MAVLINK_TRIGGERS = ("digicam", "relay")


def _argv(n: Node, name: str) -> tuple[str, ...]:
    cmd = n.raw_value(name, [])
    if cmd is None:
        cmd = []
    if not isinstance(cmd, list) or not all(isinstance(c, str) and c for c in cmd):
        raise ConfigError(n.key_path(name), "expected a list of strings (argv, no shell)")
    return tuple(cmd)


def _optional_line(n: Node, name: str) -> int | None:
    return None if n.raw_value(name, None) is None else n.integer(name, ge=0)


@dataclass(frozen=True)
class MeasureConfig:
    """The measurement window of a PUSH with the measure flag (docs/inspection.md)."""

    settle_time: float = key(
        0.3,
        unit="s",
        doc="the contact must stay settled this long before the window opens",
        value=SAME,
        gt=0.0,
        le=10.0,
    )
    force_tol: float = key(0.05, doc="share of the target: the feet's sum within +- this", value=SAME, gt=0.0, le=1.0)
    max_delta: float = key(0.5, doc="the paper's delta over the last second, at most", value=SAME, gt=0.0)
    max_slip_speed: float = key(
        0.01,
        unit="m/s",
        doc="touching feet's contact-point speed along the surface (50 ms low-pass)",
        value=SAME,
        gt=0.0,
    )
    max_rate: float = key(0.05, unit="rad/s", doc="body angular rate norm", value=SAME, gt=0.0)
    duration: float = key(
        1.0, unit="s", doc="the window stays open (the push held) at most this", value=SAME, gt=0.0, le=600.0
    )
    settle_timeout: float = key(
        3.0, unit="s", doc="after ALIGNED to settle, else the measurement fails", value=SAME, gt=0.0, le=600.0
    )
    trigger: str = choice("none", doc="none, command, mavlink or gpio", value=SAME, choices=MEASURE_TRIGGERS)
    command: tuple[str, ...] = key(
        [], doc="the trigger command: argv, no shell; the record as JSON on stdin", kind=_argv, value=()
    )
    command_timeout: float = key(5.0, unit="s", doc="also bounded by the window", value=SAME, gt=0.0, le=600.0)
    mavlink: str = choice(
        "digicam",
        doc="digicam (MAV_CMD_DO_DIGICAM_CONTROL) or relay (MAV_CMD_DO_SET_RELAY)",
        value=SAME,
        choices=MAVLINK_TRIGGERS,
    )
    relay: int = key(0, doc="relay instance for mavlink: relay", value=SAME, ge=0, le=255)
    gpio_chip: str = key("/dev/gpiochip0", doc="gpio: the GPIO character device", value=SAME)
    gpio_line: int = key(17, doc="gpio: the output line offset pulsed at the window's open", value=SAME, ge=0)
    gpio_pulse_ms: float = key(10.0, unit="ms", doc="gpio: pulse width", value=SAME, gt=0.0, le=1000.0)
    gpio_busy_line: int | None = key(
        None, doc="gpio: an input the instrument holds active while it measures", kind=_optional_line, value=None
    )


@dataclass(frozen=True)
class InterlocksConfig:
    allow_unsafe: bool = key(False, doc="permit pushes that fail a design condition")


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


DECLARED = {
    "vehicle": VehicleConfig,
    "vehicle.rotors[i]": Rotor,
    "vehicle.rotor_layout": RotorLayout,
    "end_effector": EndEffectorConfig,
    "control": ControlConfig,
    "control.motion": MotionGains,
    "control.observer": ObserverConfig,
    "contact": ContactConfig,
    "force": ForceConfig,
    "approach": ApproachConfig,
    "feet": FeetConfig,
    "limits": LimitsConfig,
    "sequence": SequenceConfig,
    "links": LinksConfig,
    "mavlink": MavlinkConfig,
    "logging": LoggingConfig,
    "firmware": FirmwareConfig,
    "measure": MeasureConfig,
    "interlocks": InterlocksConfig,
}
"""The sections declared once, as :func:`~.sections.key` fields (the README's generated tables)."""

KEYS_BEGIN = "<!-- config keys: generated by python -m align_agent.config; do not edit -->"
KEYS_END = "<!-- end of config keys -->"


def keys_markdown() -> str:
    """The README's tables of the declared sections' keys."""
    return tables_markdown(DECLARED, KEYS_BEGIN, KEYS_END)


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
        logging=read_section(top.section("logging"), LoggingConfig),
        firmware=_firmware(top.section("firmware")),
        interlocks=read_section(top.section("interlocks"), InterlocksConfig),
        measure=_measure(top.section("measure")),
        source=source,
    )
    top.finish()
    if cfg.links.fc_output is None:
        cfg = replace(cfg, links=replace(cfg.links, fc_output=default_fc_output(cfg.firmware.params_file)))
    c = cfg.contact
    if c.aligned_exit_n > c.aligned_min_n:
        raise ConfigError(
            "contact.aligned_exit_n", f"{c.aligned_exit_n} N is above contact.aligned_min_n {c.aligned_min_n} N"
        )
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


def _rotor(n: Node, tiltable: bool) -> Rotor:
    r = read_section(n, Rotor)
    if tiltable and r.tilt_axis is None:
        raise ConfigError(n.key_path("tilt_axis"), "required key is missing (vehicle.allocator is tiltable_arm)")
    for k in ("tilt_axis", "tilt_range_deg"):
        if not tiltable and n.has(k):
            raise ConfigError(n.key_path(k), "only for vehicle.allocator tiltable_arm")
    if r.thrust_min >= r.thrust_max:
        raise ConfigError(n.key_path("thrust_min"), f"must be below thrust_max ({r.thrust_max})")
    if r.thrust_min < 0 and abs(r.thrust_min + r.thrust_max) > 1e-9:
        raise ConfigError(n.key_path("thrust_min"), "a reversible rotor must be symmetric (thrust_min = -thrust_max)")
    if tiltable and abs(sum(a * b for a, b in zip(r.axis, r.tilt_axis))) > 1e-3:
        raise ConfigError(n.key_path("tilt_axis"), "must be perpendicular to the rotor axis")
    return r


def _rotor_layout(n: Node) -> RotorLayout:
    lay = read_section(n, RotorLayout)
    only = {"tilt_deg": "hex_alternating", "tilt_range_deg": "tiltable_arms"}
    for k, kind in only.items():
        if lay.type != kind and n.has(k):
            raise ConfigError(n.key_path(k), f"only for rotor_layout.type {kind}")
    if lay.type == "hex_alternating":
        if lay.tilt_deg is None:
            raise ConfigError(n.key_path("tilt_deg"), "required key is missing")
        if lay.count % 2:
            raise ConfigError(n.key_path("count"), "alternating tilt needs an even rotor count")
    return lay


def _vehicle(n: Node) -> VehicleConfig:
    return read_section(n, VehicleConfig)


def _end_effector(n: Node) -> EndEffectorConfig:
    e = read_section(n, EndEffectorConfig)
    if e.foot_radius >= e.d_r:
        raise ConfigError(n.key_path("foot_radius"), f"must be smaller than d_r ({e.d_r})")
    if e.face_radius is not None and e.foot_protrusion < e.foot_radius:
        raise ConfigError(n.key_path("foot_protrusion"), f"must be at least foot_radius ({e.foot_radius})")
    if e.x_axis is not None:
        nx = math.sqrt(sum(c * c for c in e.x_axis))
        dot = abs(sum(a * b for a, b in zip(e.x_axis, e.axis)))
        if nx < 1e-9 or dot / nx > 0.99:
            raise ConfigError(n.key_path("x_axis"), "must not be (nearly) parallel to end_effector.axis")
    return e


def _contact(n: Node) -> ContactConfig:
    return read_section(n, ContactConfig)


def _force(n: Node) -> ForceConfig:
    f = read_section(n, ForceConfig)
    if f.ramp > f.max_ramp:
        raise ConfigError(n.key_path("ramp"), f"must not exceed force.max_ramp ({f.max_ramp})")
    return f


def _control(n: Node) -> ControlConfig:
    c = read_section(n, ControlConfig)
    dt = 1.0 / c.state_rate_hz
    for i, k in enumerate(c.observer.gain):
        if not 0.0 < k * dt < 2.0:
            raise ConfigError(
                f"{n.key_path('observer')}.gain[{i}]",
                f"K*dt = {k * dt:.3g} at {c.state_rate_hz:g} Hz; the discrete observer needs 0 < K*dt < 2",
            )
    return c


def _approach(n: Node) -> ApproachConfig:
    a = read_section(n, ApproachConfig)
    if a.speed > a.max_impact_speed:
        raise ConfigError(n.key_path("speed"), f"must not exceed approach.max_impact_speed ({a.max_impact_speed})")
    return a


def _feet(n: Node) -> FeetConfig:
    f = read_section(n, FeetConfig)
    for i, g in enumerate(f.gain_n_per_count):
        if g == 0.0:
            raise ConfigError(f"{n.key_path('gain_n_per_count')}[{i}]", "must not be zero")
    if f.contact_off_n >= f.contact_on_n:
        raise ConfigError(n.key_path("contact_off_n"), f"must be below feet.contact_on_n ({f.contact_on_n})")
    return f


def _limits(n: Node) -> LimitsConfig:
    return read_section(n, LimitsConfig)


def _sequence(n: Node) -> SequenceConfig:
    return read_section(n, SequenceConfig)


def _links(n: Node) -> LinksConfig:
    return read_section(n, LinksConfig)


def _firmware(n: Node) -> FirmwareConfig:
    return read_section(n, FirmwareConfig)


def _measure(n: Node) -> MeasureConfig:
    m = read_section(n, MeasureConfig)
    if m.trigger == "command" and not m.command:
        raise ConfigError(n.key_path("command"), "measure.trigger is command: give the argv to run")
    if m.settle_time >= m.settle_timeout:
        raise ConfigError(n.key_path("settle_timeout"), "must be longer than measure.settle_time")
    return m


def _mavlink(n: Node) -> MavlinkConfig:
    return read_section(n, MavlinkConfig)
