"""Config loading: the shipped config, and one test per validation rule."""

import copy

import pytest
import yaml

from align_agent.config import ConfigError, builtin_names, builtin_path, read_yaml
from align_agent.load import load_config, load_mapping


def base():
    return yaml.safe_load(builtin_path("paper-hex").read_text())


def test_builtin_config_is_found_and_valid():
    assert "paper-hex" in builtin_names()
    cfg = load_config("paper-hex")
    assert cfg.end_effector.d_r == 0.0525
    assert cfg.contact.eta == 0.4
    assert cfg.contact.tau_d_max == 0.5
    assert len(cfg.vehicle.rotors) == 6


def test_config_objects_are_immutable():
    cfg = load_config("paper-hex")
    with pytest.raises(AttributeError):
        cfg.vehicle.mass = 3.0  # type: ignore[misc]


def _set(d, path, value):
    keys = path.split(".")
    for k in keys[:-1]:
        d = d[int(k)] if k.isdigit() else d.setdefault(k, {})
    last = keys[-1]
    if value is _DELETE:
        del d[last]
    elif last.isdigit():
        d[int(last)] = value
    else:
        d[last] = value


_DELETE = object()
HEX = {"type": "hex_alternating", "arm_length": 0.32, "tilt_deg": 30, "thrust_max": 22.0}

# (key path to change, new value, key path the error must name, words in the reason)
RULES = [
    ("vehicle.mass", -3, "vehicle.mass", "> 0"),
    ("vehicle.mass", "heavy", "vehicle.mass", "number"),
    ("vehicle.mass", _DELETE, "vehicle.mass", "missing"),
    ("vehicle.mas", 3.0, "vehicle.mas", "unknown key (did you mean 'mass'?)"),
    ("extra_section", {}, "extra_section", "unknown key"),
    ("vehicle.inertia", [0.1, -0.1, 0.2], "vehicle.inertia", "positive definite"),
    ("vehicle.inertia", [0.01, 0.01, 0.5], "vehicle.inertia", "triangle"),
    ("vehicle.inertia", [[0.1, 0.01, 0], [0, 0.1, 0], [0, 0, 0.2]], "vehicle.inertia", "symmetric"),
    ("vehicle.rotors.3.axis", [0.0, 0.0, -1.3], "vehicle.rotors[3].axis", "not a unit vector (norm 1.3)"),
    ("vehicle.rotors.2.spin", 0, "vehicle.rotors[2].spin", "+1 or -1"),
    ("vehicle.rotors.1.thrust_min", 30.0, "vehicle.rotors[1].thrust_min", "below thrust_max"),
    ("vehicle.rotors.1.thrust_min", -5.0, "vehicle.rotors[1].thrust_min", "symmetric"),
    ("vehicle.rotors.0.position", [0.0, 0.0], "vehicle.rotors[0].position", "list of 3"),
    ("vehicle.rotors.0.colour", "red", "vehicle.rotors[0].colour", "unknown key"),
    ("vehicle.rotors.0.tilt_axis", [1.0, 0.0, 0.0], "vehicle.rotors[0].tilt_axis", "only for vehicle.allocator"),
    ("vehicle.rotors.4.tilt_range_deg", 90.0, "vehicle.rotors[4].tilt_range_deg", "only for vehicle.allocator"),
    ("vehicle.allocator", "tiltable_arm", "vehicle.rotors[0].tilt_axis", "missing"),
    ("vehicle.thrust_curve_k", 1.5, "vehicle.thrust_curve_k", "<= 1"),
    ("vehicle.allocator", "magic", "vehicle.allocator", "one of"),
    ("vehicle.rotor_layout", HEX, "vehicle.rotor_layout", "not both"),
    ("vehicle.mass", 40.0, "vehicle.rotors", "hover needs"),
    ("end_effector.axis", [0.0, 0.5, -0.5], "end_effector.axis", "not a unit vector"),
    ("end_effector.x_axis", [0.0, 0.0, -2.0], "end_effector.x_axis", "parallel"),
    ("end_effector.d_r", 0.0, "end_effector.d_r", "> 0"),
    ("end_effector.foot_radius", 0.06, "end_effector.foot_radius", "smaller than d_r"),
    ("end_effector.position", [0.0, 0.0, 0.1], "end_effector.position", "protrude"),
    ("contact.mu_s", 0.0, "contact.mu_s", "> 0"),
    ("contact.eta", 1.2, "contact.eta", "<= 1"),
    ("contact.beta_max_deg", 40.0, "contact.beta_max_deg", "< 35.2"),
    ("contact.tau_d_max", -1.0, "contact.tau_d_max", ">= 0"),
    ("contact.lateral_force_max", -0.1, "contact.lateral_force_max", ">= 0"),
    ("contact.surface_normal", [0.0, 0.0, 2.0], "contact.surface_normal", "unit"),
    ("force.target", 50.0, "force.target", "limits.max_force"),
    ("force.ramp", 0.0, "force.ramp", "> 0"),
    ("control.observer.gain", [25.0, 25.0, 25.0, 25.0, 25.0, 1500.0], "control.observer.gain[5]", "0 < K*dt < 2"),
    ("control.motion.kp_pos", [1.0, -1.0, 1.0], "control.motion.kp_pos[1]", ">= 0"),
    ("control.state_rate_hz", 10, "control.state_rate_hz", ">= 50"),
    ("approach.speed", 0.5, "approach.speed", "max_impact_speed"),
    ("feet.contact_off_n", 1.0, "feet.contact_off_n", "below feet.contact_on_n"),
    ("feet.gain_n_per_count", [0.01, 0.0, 0.01], "feet.gain_n_per_count[1]", "zero"),
    ("feet.contact_samples", 1.5, "feet.contact_samples", "integer"),
    ("limits.max_tilt_deg", 95.0, "limits.max_tilt_deg", "< 90"),
    ("links.feet_baud", "fast", "links.feet_baud", "integer"),
    ("links.fc", "", "links.fc", "non-empty string"),
    ("mavlink.system_id", 0, "mavlink.system_id", ">= 1"),
    ("mavlink.gcs_system_ids", [255, 300], "mavlink.gcs_system_ids[1]", "<= 255"),
    ("interlocks.allow_unsafe", "yes", "interlocks.allow_unsafe", "true or false"),
    ("logging.dir", 5, "logging.dir", "string"),
    ("contact.aligned_min_share", 1.5, "contact.aligned_min_share", "<= 1"),
    ("contact.aligned_exit_n", 1.2, "contact.aligned_exit_n", "above contact.aligned_min_n 1.0 N"),
    ("contact.aligned_min_n", -0.1, "contact.aligned_min_n", ">= 0"),
    ("sequence.aligned_dwell", 0.0, "sequence.aligned_dwell", "> 0"),
    ("control.foot_balance", "maybe", "control.foot_balance", "one of"),
    ("control.foot_balance_max", 1.5, "control.foot_balance_max", "<= 1"),
    ("control.foot_balance_kd", -1.0, "control.foot_balance_kd", ">= 0"),
    ("control.observer.gain", [25.0, 0.0, 25.0, 25.0, 25.0, 25.0], "control.observer.gain[1]", "> 0"),
    ("control.observer.gain", [25.0] * 3, "control.observer.gain", "list of 6"),
    ("control.motion.kd_att", [1.0, 1.0], "control.motion.kd_att", "list of 3"),
    ("control.contact_lateral", "drift", "control.contact_lateral", "one of"),
    ("mavlink.signing_key_file", 7, "mavlink.signing_key_file", "string"),
    ("firmware.params_file", ["a"], "firmware.params_file", "string"),
    ("logging.tlog", "no", "logging.tlog", "true or false"),
]


@pytest.mark.parametrize(("path", "value", "key", "words"), RULES, ids=[f"{r[0]}-{i}" for i, r in enumerate(RULES)])
def test_validation_rule_names_the_key(path, value, key, words):
    raw = base()
    _set(raw, path, value if value is _DELETE else copy.deepcopy(value))
    with pytest.raises(ConfigError) as e:
        load_mapping(raw)
    assert e.value.path == key
    assert words in e.value.reason


def test_rank_deficient_rotor_set_is_rejected():
    raw = base()
    for r in raw["vehicle"]["rotors"]:  # all rotors vertical: not fully actuated
        r["axis"] = [0.0, 0.0, -1.0]
    with pytest.raises(ConfigError) as e:
        load_mapping(raw)
    assert e.value.path == "vehicle.rotors"
    assert "rank" in e.value.reason


def test_layout_expands_to_the_explicit_list():
    raw = base()
    del raw["vehicle"]["rotors"]
    raw["vehicle"]["rotor_layout"] = dict(HEX, first_arm_deg=30, torque_ratio=0.016, thrust_min=0.6)
    from_layout = load_mapping(raw).vehicle.rotors
    explicit = load_config("paper-hex").vehicle.rotors
    for a, b in zip(from_layout, explicit):
        assert a.position == pytest.approx(b.position, abs=1e-6)
        assert a.axis == pytest.approx(b.axis, abs=1e-6)
        assert a.spin == b.spin


@pytest.mark.parametrize(
    ("change", "key", "words"),
    [
        ({"tilt_deg": 0}, "tilt_deg", "> 0"),
        ({"tilt_deg": None}, "tilt_deg", "missing"),
        ({"tilt_range_deg": 90.0}, "tilt_range_deg", "only for rotor_layout.type tiltable_arms"),
        ({"count": 7}, "count", "even"),
        ({"spin_first": 0}, "spin_first", "+1 or -1"),
        ({"type": "tiltable_arms"}, "tilt_deg", "only for rotor_layout.type hex_alternating"),
        ({"arms": 6}, "arms", "unknown key"),
    ],
)
def test_bad_layout_key_is_named(change, key, words):
    raw = base()
    del raw["vehicle"]["rotors"]
    raw["vehicle"]["rotor_layout"] = {k: v for k, v in dict(HEX, **change).items() if v is not None}
    with pytest.raises(ConfigError) as e:
        load_mapping(raw)
    assert e.value.path == f"vehicle.rotor_layout.{key}"
    assert words in e.value.reason


def test_yaml_syntax_error_and_missing_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML at line"):
        load_config(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")


def test_top_level_must_be_a_mapping():
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_mapping([1, 2, 3])


def test_tiltable_arm_config_loads():
    raw = base()
    del raw["vehicle"]["rotors"]
    raw["vehicle"]["allocator"] = "tiltable_arm"
    raw["vehicle"]["rotor_layout"] = {"type": "tiltable_arms", "arm_length": 0.3, "thrust_max": 22.0}
    cfg = load_mapping(raw)
    assert all(r.tilt_axis is not None for r in cfg.vehicle.rotors)


@pytest.mark.parametrize(
    ("output", "given", "resolved"),
    [
        ("actuator_controls", None, "on"),
        ("attitude_thrust", None, "off"),
        ("attitude_thrust", "off", "off"),
        ("actuator_controls", "off", "off"),
    ],
)
def test_foot_balance_follows_the_output_mode_unless_set(output, given, resolved):
    raw = base()
    _set(raw, "links.fc_output", output)
    if given is not None:
        _set(raw, "control.foot_balance", given)
    assert load_mapping(raw).control.foot_balance == resolved


def test_foot_balance_on_needs_torques_to_act_through():
    raw = base()
    _set(raw, "links.fc_output", "attitude_thrust")
    _set(raw, "control.foot_balance", "on")
    with pytest.raises(ConfigError) as e:
        load_mapping(raw)
    assert e.value.path == "control.foot_balance" and "attitude_thrust" in e.value.reason


def test_the_readmes_config_key_tables_are_the_sections_fields():
    """The README's generated tables come from the declared sections
    (``python -m align_agent.config``): a key added, removed or re-documented in its
    declaration and not regenerated fails here."""
    from pathlib import Path

    from align_agent.config.model import keys_markdown

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert keys_markdown() in readme


def test_every_declared_key_has_a_meaning_and_its_defaults_load():
    import dataclasses

    from align_agent.config.model import DECLARED
    from align_agent.config.reader import Node
    from align_agent.config.sections import read_section

    vehicle = read_yaml(builtin_path("paper-hex"))["vehicle"]
    for name, cls in DECLARED.items():
        for f in dataclasses.fields(cls):
            assert f.metadata.get("doc"), f"{name}.{f.name} has no meaning in its declaration"
        required = {  # the sections' required keys
            "contact": {"mu_s": 0.6, "beta_max_deg": 6.0, "tau_d_max": 0.5},
            "end_effector": {"position": [0.0, 0.0, -0.3], "axis": [0.0, 0.0, -1.0], "d_r": 0.05},
            "vehicle": vehicle,
            "vehicle.rotors[i]": vehicle["rotors"][0],
            "vehicle.rotor_layout": {"type": "tiltable_arms", "arm_length": 0.3, "thrust_max": 22.0},
        }
        raw = required.get(name, {})
        assert isinstance(read_section(Node(raw, name), cls), cls)


@pytest.mark.parametrize(
    ("path", "value", "attr", "want"),
    [
        ("mavlink.signing_key_file", None, ("mavlink", "signing_key_file"), None),
        ("links.fc_output", None, ("links", "fc_output"), "actuator_controls"),
        ("control.foot_balance", None, ("control", "foot_balance"), "on"),
        ("feet.contact_samples", 5, ("feet", "contact_samples"), 5),
        ("control.motion.kp_pos", [1, 2, 3], ("control", "motion", "kp_pos"), (1.0, 2.0, 3.0)),
    ],
)
def test_a_key_is_read_as_its_annotation_says(path, value, attr, want):
    raw = base()
    _set(raw, path, value)
    got = load_mapping(raw)
    for a in attr:
        got = getattr(got, a)
    assert got == want and type(got) is type(want)


def test_an_annotation_that_implies_no_kind_is_refused_at_the_field():
    from dataclasses import dataclass

    from align_agent.config.reader import Node
    from align_agent.config.sections import key, read_section

    @dataclass(frozen=True)
    class Odd:
        pair: tuple[int, int] = key((1, 2), doc="no kind follows from this")

    with pytest.raises(TypeError, match="pair: the annotation"):
        read_section(Node({}, "odd"), Odd)
