"""PX4 parameter files generated from the config, PX4's own effectiveness formula
rebuilt from them against the daemon's model, and the PX4 <= 1.13 pass-through mixer."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from align_agent.config import read_yaml, resolve
from align_agent.load import load_config, load_mapping
from align_agent.params import read_params
from align_agent.px4 import km_of, px4_effectiveness, px4_params, write_params
from align_agent.vehicle import build, effectiveness

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = {
    "px4-v1.13-fixed-tilt-hex.params": ("paper-hex", "1.13"),
    "px4-v1.15-paper-hex.params": ("paper-hex", "1.15"),
}


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_files_are_what_the_command_writes(name, tmp_path):
    config, version = SHIPPED[name]
    out = tmp_path / name
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "align_agent.cli",
            "px4-params",
            "--config",
            config,
            "--px4",
            version,
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    shipped = (ROOT / "firmware_params" / name).read_text()
    assert out.read_text() == shipped


def test_qgc_format_header_and_tab_separated_rows():
    text = (ROOT / "firmware_params" / "px4-v1.15-paper-hex.params").read_text().splitlines()
    assert text[0].startswith("# Onboard parameters for Vehicle") and "# Stack: PX4 Pro" in text
    rows = [line for line in text if not line.startswith("#")]
    for line in rows:
        vid, cid, name, value, ptype = line.split("\t")
        assert (vid, cid) == ("1", "1") and ptype in ("6", "9")
        float(value)


def _cfg_with_com(offset):
    raw = read_yaml(resolve("paper-hex"))
    raw["vehicle"]["com_offset"] = list(offset)
    return load_mapping(raw, "paper-hex with a CoM offset")


@pytest.mark.parametrize("com", [(0.0, 0.0, 0.0), (0.012, -0.02, 0.035)])
def test_px4_formula_on_the_written_file_equals_the_daemons_model(com, tmp_path):
    """Rows (PX4: moment then thrust), KM's sign and the CoM offset, from the file itself."""
    cfg = load_config("paper-hex") if not any(com) else _cfg_with_com(com)
    path = tmp_path / "p.params"
    write_params(px4_params(cfg, "1.15"), path, "1.15", "test")
    values = {k: p.value for k, p in read_params(path).items()}
    E = px4_effectiveness(values)  # per unit of PX4's normalised motor output
    m = build(cfg)
    r = m.rotors
    A = effectiveness(np.asarray(r.r_B), np.asarray(r.u_B), np.asarray(r.spin), np.asarray(r.c))  # per newton
    t_max = np.asarray(r.t_max)
    np.testing.assert_allclose(E[:3], A[3:] * t_max, atol=1e-9)  # moments
    np.testing.assert_allclose(E[3:], A[:3] * t_max, atol=1e-9)  # thrusts
    for i, rotor in enumerate(cfg.vehicle.rotors):
        assert values[f"CA_ROTOR{i}_KM"] == pytest.approx(km_of(rotor.spin, rotor.torque_ratio))


def test_round_trips_through_check_params(tmp_path):
    gen = ROOT / "firmware_params" / "px4-v1.15-paper-hex.params"
    raw = read_yaml(resolve("paper-hex"))
    raw["firmware"]["params_file"] = str(gen)
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    same = subprocess.run(
        [sys.executable, "-m", "align_agent.cli", "check", "--config", str(cfg), "--params", str(gen), "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    import json

    assert json.loads(same.stdout)["params_differences"] == []
    wrong = tmp_path / "wrong.params"
    wrong.write_text(gen.read_text().replace("CA_ROTOR2_KM\t-0.016", "CA_ROTOR2_KM\t0.016"))
    r = subprocess.run(
        [sys.executable, "-m", "align_agent.cli", "check", "--config", str(cfg), "--params", str(wrong), "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert any(d.startswith("CA_ROTOR2_KM") for d in json.loads(r.stdout)["params_differences"])


def test_unsupported_versions_and_geometries_are_refused():
    with pytest.raises(ValueError):
        px4_params(load_config("paper-hex"), "1.12")


def _mixers(path):
    """PX4 simple mixers: [(output scaler, [(group, index, scaler)])]; scalers are
    (neg, pos, offset, lo, hi), values / 10000, as PX4's mixer_simple reads them."""
    out = []
    for line in Path(path).read_text().splitlines():
        if len(line) < 2 or not line[0].isupper() or line[1] != ":":
            continue  # PX4 ignores every other line
        tag, rest = line[0], [int(x) for x in line[2:].split()]
        if tag == "M":
            out.append([None, [], rest[0]])
        elif tag == "O":
            out[-1][0] = tuple(x / 10000 for x in rest)
        elif tag == "S":
            out[-1][1].append((rest[0], rest[1], tuple(x / 10000 for x in rest[2:])))
    return out


def _scale(s, x):
    neg, pos, off, lo, hi = s
    return min(max(x * (neg if x < 0 else pos) + off, lo), hi)


def test_passthrough_mixer_maps_channel_i_to_output_i_from_min_to_max():
    mixers = _mixers(ROOT / "firmware_params" / "mixers" / "align-hex.main.mix")
    assert len(mixers) == 6
    for i, (out_s, inputs, n) in enumerate(mixers):
        assert n == 1 and len(inputs) == 1 and inputs[0][:2] == (0, i)  # group 0, channel i
        for u, want in ((0.0, -1.0), (0.5, 0.0), (1.0, 1.0)):
            assert _scale(out_s, _scale(inputs[0][2], u)) == pytest.approx(want)
