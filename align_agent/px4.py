"""PX4 parameter sets generated from the vehicle config (``align-agent px4-params``).

PX4 ≥ 1.14 allocates with its own control allocator. It builds the
effectiveness from ``CA_ROTORn_*`` (``ActuatorEffectivenessRotors.cpp``), one
column per rotor and rows ``[moment; thrust]``::

    thrust = CT * axis
    moment = CT * (position x axis) - CT * KM * axis

``position`` is relative to the centre of mass, in FRD (m). ``axis`` is the
thrust direction (normalised by PX4). ``CT`` is the thrust at full output.
PX4's allocation is linear in its normalised motor output, and the output
stage maps that through the ``THR_MDL_FAC`` thrust curve, so ``CT`` is
``thrust_max`` (N). ``KM`` is the reaction-torque ratio, positive for a
counter-clockwise rotor.

The daemon's column per newton of thrust is ``[u; r x u + s c u]``
(DESIGN §4). Matching the two gives ``KM = -s c``. So the config's
``spin: -1`` (torque reaction along +u) is PX4's CCW, ``KM > 0``.
:func:`px4_effectiveness` rebuilds PX4's matrix from a parameter set, and
the tests compare it with the daemon's model.

PX4 ≤ 1.13 flies per-motor commands with ``SYS_CTRL_ALLOC 0`` and a
pass-through mixer (``firmware_params/mixers/align-hex-passthrough.main.mix``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .config.model import Config
from .params import INT32, REAL32

VERSIONS = ("1.13", "1.14", "1.15", "1.16")
MAX_ROTORS = 8  # PX4's CA_ROTORn_* instances

# The companion link and the offboard-loss failsafe, common to every version.
_LINK = (
    ("COM_OBL_RC_ACT", 5, INT32),  # offboard lost with RC: Hold
    ("COM_RCL_EXCEPT", 4, INT32),  # RC loss alone does not end an offboard push
    ("MAV_1_CONFIG", 102, INT32),  # TELEM 2
    ("MAV_1_MODE", 2, INT32),  # Onboard stream set
    ("MAV_1_FORWARD", 1, INT32),
    ("SER_TEL2_BAUD", 921600, INT32),
)


# PX4's multicopter attitude and rate loops and its allocator, at PX4's defaults
# (mc_att_control_params.c, mc_rate_control_params.c, ControlAllocator params).
# Written into the >= 1.14 file so the gains the setpoints assume are stated (DESIGN
# §9: one unit of roll torque is ~18.8 N m on paper-hex), and read back by the
# harness's PX4 emulation, which falls back to these same values.
MC_DEFAULTS = (
    ("CA_METHOD", 2, INT32),  # automatic: sequential desaturation for a multirotor
    ("MC_AIRMODE", 0, INT32),
    ("MC_BAT_SCALE_EN", 0, INT32),  # no battery scaling of thrust (DESIGN §9)
    ("MC_ROLL_P", 6.5, REAL32),  # 1/s
    ("MC_PITCH_P", 6.5, REAL32),
    ("MC_YAW_P", 2.8, REAL32),
    ("MC_YAW_WEIGHT", 0.4, REAL32),
    ("MC_ROLLRATE_MAX", 220.0, REAL32),  # deg/s
    ("MC_PITCHRATE_MAX", 220.0, REAL32),
    ("MC_YAWRATE_MAX", 200.0, REAL32),
    ("MC_ROLLRATE_P", 0.15, REAL32),  # normalised torque per rad/s
    ("MC_ROLLRATE_I", 0.2, REAL32),
    ("MC_ROLLRATE_D", 0.003, REAL32),
    ("MC_ROLLRATE_FF", 0.0, REAL32),
    ("MC_ROLLRATE_K", 1.0, REAL32),
    ("MC_RR_INT_LIM", 0.3, REAL32),
    ("MC_PITCHRATE_P", 0.15, REAL32),
    ("MC_PITCHRATE_I", 0.2, REAL32),
    ("MC_PITCHRATE_D", 0.003, REAL32),
    ("MC_PITCHRATE_FF", 0.0, REAL32),
    ("MC_PITCHRATE_K", 1.0, REAL32),
    ("MC_PR_INT_LIM", 0.3, REAL32),
    ("MC_YAWRATE_P", 0.2, REAL32),
    ("MC_YAWRATE_I", 0.1, REAL32),
    ("MC_YAWRATE_D", 0.0, REAL32),
    ("MC_YAWRATE_FF", 0.0, REAL32),
    ("MC_YAWRATE_K", 1.0, REAL32),
    ("MC_YR_INT_LIM", 0.3, REAL32),
)


# MAV_1_RATE is PX4's cap in B/s for the companion instance; 0 means baud/20 (46,080 B/s at
# 921600), not unlimited.  80 % of the 8N1 line rate (92,160 B/s) fits the state pair at
# 500 Hz (50 kB/s) with room for the rest; ODOMETRY at 500 Hz (122 kB/s) fits no 921600
# link (docs/px4.md, "Link budget").
COMPANION_RATE_B_S = 73728


# COM_OF_LOSS_T: s the FC flies on the last setpoint after the stream stops.  On PX4 <= 1.13
# the last setpoint is six rotor commands held open loop: a companion killed mid-abort left
# a turning command for 0.5 s, the vehicle reached 25 deg before the failsafe's hold, and the
# hold could not catch it (SITL, sigkill-restart under load).  0.1 s is 50 state periods.
# On >= 1.14 the last setpoint is an attitude PX4 keeps closed loop: 0.5 s.
OFFBOARD_LOSS_S = {"1.13": 0.1, "1.14": 0.5, "1.15": 0.5, "1.16": 0.5}


def _link(version: str, rate_bytes_s: int = COMPANION_RATE_B_S) -> list[tuple[str, float, int]]:
    return [*_LINK, ("COM_OF_LOSS_T", OFFBOARD_LOSS_S[version], REAL32), ("MAV_1_RATE", rate_bytes_s, INT32)]


def km_of(spin: float, torque_ratio: float) -> float:
    """PX4's ``CA_ROTORn_KM`` for the config's spin sign and torque-to-thrust ratio (m)."""
    return -float(spin) * float(torque_ratio)


def px4_params(cfg: Config, version: str = "1.15") -> list[tuple[str, float, int]]:
    """``(name, value, type)`` for ``version``, sorted by name."""
    if version not in VERSIONS:
        raise ValueError(f"PX4 version must be one of {', '.join(VERSIONS)}, got {version!r}")
    v = cfg.vehicle
    if version == "1.13":
        out = [*_link(version), ("COM_OBL_ACT", 1, INT32), ("SYS_CTRL_ALLOC", 0, INT32)]
        return sorted(out)
    if len(v.rotors) > MAX_ROTORS:
        raise ValueError(f"PX4 allocates at most {MAX_ROTORS} rotors, the config has {len(v.rotors)}")
    if v.allocator != "fixed_tilt":
        raise ValueError("PX4's CA_ROTOR geometry describes fixed rotors; tiltable arms are not generated")
    com = np.asarray(v.com_offset, dtype=float)
    out = [
        *_link(version),
        ("CA_AIRFRAME", 0, INT32),  # Multirotor
        ("CA_ROTOR_COUNT", len(v.rotors), INT32),
        ("THR_MDL_FAC", float(v.thrust_curve_k), REAL32),
        *MC_DEFAULTS,
    ]
    for i, r in enumerate(v.rotors):
        p = np.asarray(r.position, dtype=float) - com
        a = np.asarray(r.axis, dtype=float)
        a = a / np.linalg.norm(a)
        for k, c in zip("XYZ", p):
            out.append((f"CA_ROTOR{i}_P{k}", float(c), REAL32))
        for k, c in zip("XYZ", a):
            out.append((f"CA_ROTOR{i}_A{k}", float(c), REAL32))
        out.append((f"CA_ROTOR{i}_CT", float(r.thrust_max), REAL32))
        out.append((f"CA_ROTOR{i}_KM", km_of(r.spin, r.torque_ratio), REAL32))
    return sorted(out)


def px4_effectiveness(params: dict[str, float]) -> np.ndarray:
    """PX4's effectiveness (6 x n, rows ``[moment; thrust]``) from ``CA_*`` values, by
    ``ActuatorEffectivenessRotors::computeEffectivenessMatrix``'s formula."""
    n = int(params["CA_ROTOR_COUNT"])
    E = np.zeros((6, n))
    for i in range(n):
        pos = np.array([params[f"CA_ROTOR{i}_P{k}"] for k in "XYZ"])
        axis = np.array([params[f"CA_ROTOR{i}_A{k}"] for k in "XYZ"])
        axis = axis / np.linalg.norm(axis)
        ct, km = params[f"CA_ROTOR{i}_CT"], params[f"CA_ROTOR{i}_KM"]
        E[:3, i] = ct * np.cross(pos, axis) - ct * km * axis
        E[3:, i] = ct * axis
    return E


def allocation_scales(E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PX4's normalised mix and its per-axis scale for effectiveness ``E`` (6 x n).

    As ``ControlAllocationPseudoInverse`` with ``normalize_rpy`` (a multirotor):
    ``mix = pinv(E)``; roll and pitch share ``sqrt(max(|mix_r|^2, |mix_p|^2) / (n/2))``,
    yaw is scaled by its largest entry, and the three thrust axes by the mean row
    norm of the thrust columns; the mix's columns are divided by their scale and
    entries below 1e-3 are set to 0.  Returns ``(mix_normalised (n x 6), scale (6,))``.
    """
    n = E.shape[1]
    mix = np.linalg.pinv(E)
    scale = np.ones(6)
    scale[0] = scale[1] = math.sqrt(max(mix[:, 0] @ mix[:, 0], mix[:, 1] @ mix[:, 1]) / (n / 2.0))
    scale[2] = float(mix[:, 2].max())
    norms = np.linalg.norm(mix[:, 3:6], axis=1)
    nz = norms > np.finfo(np.float32).eps
    scale[3:] = norms[nz].mean() if nz.any() else 1.0
    out = mix.copy()
    for j in range(6):
        if scale[j] > np.finfo(np.float32).eps:
            out[:, j] /= scale[j]
    out[np.abs(out) < 1e-3] = 0.0
    return out, scale


def thrust_scale(params: dict[str, float]) -> float:
    """PX4's thrust normalisation (1/N) for a ``CA_*`` parameter set: a body force ``F``
    (N) is ``thrust_body = F * thrust_scale`` in SET_ATTITUDE_TARGET (docs/px4.md)."""
    return float(allocation_scales(px4_effectiveness(params))[1][3])


def write_params(rows: list[tuple[str, float, int]], path: str | Path | None, version: str, vehicle: str) -> str:
    """QGroundControl's ``.params`` text (header comment, tab-separated rows); written to
    ``path`` when given."""
    lines = [
        "# Onboard parameters for Vehicle 1",
        "#",
        "# Stack: PX4 Pro",
        f"# Vehicle: {vehicle}",
        f"# Version: {version}",
        "# Generated by align-agent px4-params from the vehicle config",
        "#",
        "# Vehicle-Id Component-Id Name Value Type",
    ]
    for name, value, ptype in rows:
        text = str(int(value)) if ptype == INT32 else f"{float(value):.18f}"
        lines.append(f"1\t1\t{name}\t{text}\t{ptype}")
    text = "\n".join(lines) + "\n"
    if path is not None:
        Path(path).write_text(text)
    return text
