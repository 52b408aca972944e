"""Typed scenarios: every built-in parses into frozen dataclasses; a broken file names its key."""

import dataclasses
import subprocess
import sys

import pytest
import yaml

from align_agent.config import ConfigError
from hil.scenario import MissionStep, builtin_names, load_scenario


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
