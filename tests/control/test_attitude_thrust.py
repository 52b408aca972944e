"""The attitude_thrust output: released axes follow the estimate, the rotation about
the EE axis stays held, and the thrust normalisation is PX4's for the same CA_* set."""

import math
from pathlib import Path

import numpy as np
import pytest

from align_agent.config import ConfigError
from align_agent.config.model import default_fc_output
from align_agent.control.attitude_thrust import TYPE_MASK, AttitudeThrustOutput, attitude_setpoint, swing_twist
from align_agent.geometry import GRAVITY_M_S2, axis_angle_to_rot, quat_to_rot, rot_to_quat
from align_agent.load import load_config
from align_agent.params import read_params
from align_agent.px4 import px4_effectiveness, px4_params
from hil.px4_control import SequentialDesaturation

AXES = {"top": (0.0, 0.0, -1.0), "front": (1.0, 0.0, 0.0), "oblique": (0.3, -0.5, -0.81)}


def _random_rotation(rng, max_angle=0.6):
    axis = rng.normal(size=3)
    return axis_angle_to_rot(axis / np.linalg.norm(axis), rng.uniform(-max_angle, max_angle))


@pytest.mark.parametrize("name", sorted(AXES))
def test_released_setpoint_leaves_only_the_twist_about_the_ee_axis(name):
    a = np.array(AXES[name]) / np.linalg.norm(AXES[name])
    rng = np.random.default_rng(7)
    for _ in range(200):
        R_ref = _random_rotation(rng, 1.0)
        R = R_ref @ _random_rotation(rng)
        R_sp = quat_to_rot(attitude_setpoint(R, R_ref, a, 1.0))
        E = R_sp.T @ R  # the error PX4's attitude loop sees
        # a rotation about a alone: a is its fixed axis
        assert np.allclose(E @ a, a, atol=1e-9)
        # and it is the twist of the full error: the yaw about a stays held
        _, twist = swing_twist(rot_to_quat(R_ref.T @ R), a)
        assert np.allclose(E, quat_to_rot(twist), atol=1e-9)


def test_not_released_is_the_held_attitude_and_half_is_between():
    a = np.array(AXES["top"])
    R_ref = axis_angle_to_rot(np.array((0.0, 0.0, 1.0)), 0.4)
    R = R_ref @ axis_angle_to_rot(np.array((1.0, 0.0, 0.0)), 0.2)
    assert np.allclose(quat_to_rot(attitude_setpoint(R, R_ref, a, 0.0)), R_ref)
    half = quat_to_rot(attitude_setpoint(R, R_ref, a, 0.5))
    angle = math.acos((np.trace(R_ref.T @ half) - 1.0) / 2.0)
    assert angle == pytest.approx(0.1, abs=1e-9)


def test_thrust_body_through_px4s_allocator_is_the_requested_force():
    """The daemon's N -> thrust_body scale and the emulated allocator's normalisation come
    from the same CA_* set: at hover and with a lateral force the rotors make that force."""
    cfg = load_config("paper-hex")
    out = AttitudeThrustOutput(cfg)
    values = {n: v for n, v, _ in px4_params(cfg, "1.15")}
    E = px4_effectiveness(values)
    alloc = SequentialDesaturation(E)
    for f_B in ((0.0, 0.0, -cfg.vehicle.mass * GRAVITY_M_S2), (3.0, -2.0, -40.0)):
        _, tb = out.setpoint(np.eye(3), np.eye(3), np.array((0.0, 0.0, -1.0)), 0.0, f_B)
        rel = alloc.allocate(np.array((0.0, 0.0, 0.0, *tb)))
        assert np.all((rel > 0.0) & (rel < 1.0))
        assert np.allclose(E @ rel, (0.0, 0.0, 0.0, *f_B), atol=1e-6)


def test_hover_needs_more_than_one_normalised_unit_on_paper_hex():
    # The finding docs/px4.md states: clipping thrust_body to [-1, 1] would not hover.
    cfg = load_config("paper-hex")
    out = AttitudeThrustOutput(cfg)
    _, tb = out.setpoint(np.eye(3), np.eye(3), np.array((0.0, 0.0, -1.0)), 0.0, (0, 0, -cfg.vehicle.mass * 9.80665))
    assert tb[2] == pytest.approx(-1.30, abs=0.01)
    assert 1.0 / out.thrust_scale == pytest.approx(31.7, abs=0.1)


def test_type_mask_sets_thrust_body_and_ignores_body_rates():
    assert TYPE_MASK & 32 and TYPE_MASK & 7 == 7 and not TYPE_MASK & 128


def test_fc_output_follows_the_parameter_file_unless_set(tmp_path):
    root = Path(__file__).resolve().parents[2] / "firmware_params"
    assert default_fc_output(str(root / "px4-v1.15-paper-hex.params")) == "attitude_thrust"
    assert default_fc_output(str(root / "px4-v1.13-fixed-tilt-hex.params")) == "actuator_controls"
    assert default_fc_output(None) == "actuator_controls"
    assert "CA_ROTOR_COUNT" in read_params(root / "px4-v1.15-paper-hex.params")


def test_unknown_fc_output_names_the_key(tmp_path):
    from align_agent.config import read_yaml, resolve
    from align_agent.load import load_mapping

    raw = read_yaml(resolve("paper-hex"))
    raw["links"]["fc_output"] = "rates"
    with pytest.raises(ConfigError, match="links.fc_output"):
        load_mapping(raw)
