"""Campaign specs, scenario files and inspection missions, fuzzed: any document
either loads (and a spec's first run is built) or raises a ConfigError naming a
key path; nothing else escapes. The CLIs turn that ConfigError into exit 2
(``test_campaign.py::test_bad_spec_names_the_key``, ``tests/cli``)."""

from __future__ import annotations

import copy
import math
import tempfile
from importlib import resources
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from align_agent.config import ConfigError
from align_agent.inspection import parse_mission
from hil.campaign import CampaignSpec, draw_params, load_spec
from hil.scenario import Scenario, load_scenario

SPEC = yaml.safe_load((resources.files("hil") / "campaigns" / "paper-hex-design.yaml").read_text())
SCENARIO = yaml.safe_load((resources.files("hil") / "scenarios" / "paper-group2.yaml").read_text())
MISSION = {
    "points": [
        {"name": "a", "position": [0.0, 0.0, -2.0], "yaw_deg": 0.0, "force": 20.0, "duration": 2.0},
        {"name": "b", "position": [1.0, 0.0, -2.0]},
    ]
}

# What a hand-edited file gets wrong: wrong types, signs, NaN, huge numbers, empty things.
junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=5),
    st.dictionaries(st.text(max_size=6), st.integers(-5, 5), max_size=3),
)


def _paths(doc, prefix=()):
    """Every key path in ``doc`` (dicts and lists), the root included."""
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, (*prefix, i))


def _edit(doc, path, value, delete):
    doc = copy.deepcopy(doc)
    if not path:
        return value
    node = doc
    for k in path[:-1]:
        node = node[k]
    if delete and isinstance(node, dict):
        node.pop(path[-1], None)
    else:
        node[path[-1]] = value
    return doc


def edits(base):
    """Up to three edits of ``base``: a key path set to junk or deleted, or a new key."""
    paths = list(_paths(base))
    one = st.tuples(st.sampled_from(paths), junk, st.booleans(), st.sampled_from(["", "extra", "runz"]))

    def apply(changes):
        doc = base
        for path, value, delete, extra in changes:
            try:
                if extra and isinstance(doc, dict):
                    doc = {**doc, extra: value}
                else:
                    doc = _edit(doc, path, value, delete)
            except (KeyError, IndexError, TypeError):
                pass  # an earlier edit removed the path's parent
        return doc

    return st.lists(one, min_size=1, max_size=3).map(apply)


def _write(doc) -> Path:
    d = Path(tempfile.mkdtemp(prefix="fuzz-"))
    p = d / "doc.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True))
    return p


def _loads_or_names_a_key(load, doc, kind):
    try:
        out = load(_write(doc))
    except ConfigError as e:
        assert isinstance(e.path, str) and str(e), e  # the message carries the key path
        return None
    assert isinstance(out, kind)
    return out


FUZZ = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(edits(SPEC))
def test_a_campaign_spec_loads_or_names_its_key(doc):
    spec = _loads_or_names_a_key(lambda p: load_spec(str(p)), doc, CampaignSpec)
    if spec is not None:  # a spec that loads draws finite parameters for any run
        for i in (0, 7):
            assert all(math.isfinite(v) for v in draw_params(spec, i).values())


@FUZZ
@given(edits(SCENARIO))
def test_a_scenario_loads_or_names_its_key(doc):
    _loads_or_names_a_key(load_scenario, doc, Scenario)


@FUZZ
@given(edits(MISSION))
def test_a_mission_loads_or_names_its_key(doc):
    try:
        points = parse_mission(doc)
    except ConfigError as e:
        assert isinstance(e.path, str) and str(e)
        return
    assert points and all(all(math.isfinite(c) for c in p.position) for p in points)


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=200))
def test_any_text_as_a_file_loads_or_names_its_key(text):
    for load in (lambda p: load_spec(str(p)), load_scenario):
        d = Path(tempfile.mkdtemp(prefix="fuzz-"))
        p = d / "doc.yaml"
        p.write_text(text)
        try:
            load(p)
        except ConfigError:
            pass
