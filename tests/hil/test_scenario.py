"""Typed scenarios: every built-in parses into frozen dataclasses; a broken file names its key."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from align_agent.config import ConfigError
from align_agent.config.reader import Node
from align_agent.config.sections import defaults, read_section
from hil.scenario import SECTIONS, MissionStep, builtin_names, keys_markdown, load_scenario


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_scenarios_parse_into_frozen_sections(name):
    s = load_scenario(name)
    assert s.name == name and s.mission and all(isinstance(m, MissionStep) for m in s.mission)
    lo, hi = s.surface.tilt_deg
    assert lo <= hi
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.surface.mu_s = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("patch", "path"),
    [
        ({"surface": {"mu_s": -1.0}}, "surface.mu_s"),
        ({"surface": {"tilt_deg": [5.0, 1.0]}}, "surface.tilt_deg"),
        ({"surface": {"normal": [0.0, 0.0, 2.0]}}, "surface.normal"),
        ({"noise": {"delay": "soon"}}, "noise.delay"),
        ({"disturbance": {"oppose_fraction": 2.0}}, "disturbance.oppose_fraction"),
        ({"fc": {"velocity_frame": "sideways"}}, "fc.velocity_frame"),
        ({"mission": [{"do": "arm"}, {"do": "jump"}]}, "mission[1].do"),
        ({"mission": [{"do": "wait_state"}]}, "mission[0].state"),
        ({"mission": [{"do": "push", "forse": 3}]}, "mission[0].forse"),
    ],
)
def test_a_broken_scenario_names_the_key(tmp_path, patch, path):
    raw = {"name": "broken", **patch}
    f = tmp_path / "broken.yaml"
    f.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError) as e:
        load_scenario(f)
    assert e.value.path == path, str(e.value)


def test_the_cli_exits_2_naming_the_key(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text(yaml.safe_dump({"name": "broken", "surface": {"gap": -0.1}}))
    r = subprocess.run(
        [sys.executable, "-m", "hil.cli", "run", "--scenario", str(f)], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and "surface.gap" in r.stderr and "Traceback" not in r.stderr


def test_the_readmes_key_tables_are_the_sections_fields():
    """The tables in hil/README.md are generated from the section dataclasses
    (``python -m hil.scenario``): a key added, removed or re-documented there and not
    regenerated fails here."""
    readme = (Path(__file__).resolve().parents[2] / "hil" / "README.md").read_text()
    assert keys_markdown() in readme


@pytest.mark.parametrize("name", sorted(SECTIONS))
def test_each_sections_defaults_read_back_into_it_and_every_key_is_documented(name):
    cls = SECTIONS[name]
    spec = read_section(Node(defaults(cls), name), cls)
    assert isinstance(spec, cls)
    for f in dataclasses.fields(cls):
        assert f.metadata.get("doc"), f"{name}.{f.name} has no meaning in its declaration"


def test_a_key_out_of_its_declared_bounds_is_named():
    cls = SECTIONS["plant"]
    raw = dict(defaults(cls), thrust_spread=0.6)  # declared lt=0.5
    with pytest.raises(ConfigError) as e:
        read_section(Node(raw, "plant"), cls)
    assert e.value.path == "plant.thrust_spread"
    raw = dict(defaults(cls), wings=2)
    with pytest.raises(ConfigError) as e:
        read_section(Node(raw, "plant"), cls)
    assert e.value.path == "plant.wings"
