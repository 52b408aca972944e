"""``align-agent design`` and ``check``: keys, numbers, exit codes."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from align_agent.cli import main
from align_agent.config import ConfigError, builtin_path
from align_agent.load import load_config

PAPER = ["--d-r", "0.0525", "--beta-max-deg", "6", "--tau-d-max", "0.5", "--eta", "0.4"]
KEYS = {"mu_lim", "min_mu_s", "min_force_n", "min_d_r_m", "condition1_ok", "condition2_ok"}


def run_json(capsys, argv):
    code = main(argv)
    return code, json.loads(capsys.readouterr().out)


def test_design_paper_numbers(capsys):
    code, out = run_json(capsys, ["design", *PAPER, "--json"])
    assert code == 0
    assert out.keys() >= KEYS
    assert out["mu_lim"] == pytest.approx(0.213, abs=1e-3)
    assert out["min_mu_s"] == pytest.approx(0.532, abs=1e-3)
    assert out["min_force_n"] == pytest.approx(19.37, abs=0.01)
    assert out["condition1_ok"] is None and out["condition2_ok"] is None and out["min_d_r_m"] is None


def test_design_11_deg(capsys):
    _, out = run_json(capsys, ["design", "--beta-max-deg", "11", "--json"])
    assert out["mu_lim"] == pytest.approx(0.406, abs=1e-3)


def test_design_group1_friction_fails_force_holds(capsys):
    _, out = run_json(capsys, ["design", *PAPER, "--mu-s", "0.1", "--force", "20", "--json"])
    assert out["condition1_ok"] is False
    assert out["condition2_ok"] is True
    assert out["min_d_r_m"] == pytest.approx(2 * 0.5 / (20 * 0.98347), rel=1e-3)


def test_design_from_config_with_override(capsys):
    _, out = run_json(capsys, ["design", "--config", "paper-hex", "--force", "5", "--json"])
    assert out["condition1_ok"] is True
    assert out["condition2_ok"] is False


def test_design_and_check_count_the_lateral_force_at_the_coms_lever(capsys, tmp_path):
    _, bare = run_json(capsys, ["design", *PAPER, "--force", "20", "--json"])
    _, wide = run_json(capsys, ["design", *PAPER, "--force", "20", "--lateral-force", "1", "--lever", "0.3", "--json"])
    assert bare["condition2_torque_nm"] == pytest.approx(0.5) and bare["condition2_ok"] is True
    assert wide["condition2_torque_nm"] == pytest.approx(0.8) and wide["condition2_ok"] is False
    assert wide["min_force_n"] == pytest.approx(bare["min_force_n"] * 0.8 / 0.5)
    assert wide["inputs"]["tau_d_max_nm"] == 0.5  # the paper's term, as given
    # From a config: the lever is the CoM's distance from the tip circle along a.
    raw = yaml.safe_load(builtin_path("paper-hex").read_text())
    raw["contact"]["lateral_force_max"] = 1.0
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(raw))
    _, out = run_json(capsys, ["design", "--config", str(p), "--json"])
    assert out["inputs"]["lever_m"] == pytest.approx(0.3) and out["condition2_torque_nm"] == pytest.approx(0.8)
    assert main(["check", "--config", str(p)]) == 1
    assert "against 0.800 N m" in capsys.readouterr().out


def test_design_out_of_domain_exits_2(capsys):
    assert main(["design", "--beta-max-deg", "40"]) == 2
    assert "outside the domain" in capsys.readouterr().err


def test_check_ok_and_condition_failure(tmp_path, capsys):
    assert main(["check", "--config", "paper-hex"]) == 0
    raw = yaml.safe_load(builtin_path("paper-hex").read_text())
    raw["contact"]["mu_s"] = 0.1
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(raw))
    capsys.readouterr()
    code, out = run_json(capsys, ["check", "--config", str(p), "--json"])
    assert code == 1
    assert out["condition1_ok"] is False and out["condition2_ok"] is True
    assert len(out["rotors"]) == 6 and {"position", "axis", "spin"} <= out["rotors"][0].keys()


@pytest.mark.parametrize(
    ("patch", "key"),
    [({"vehicle": {"mass": -3}}, "vehicle.mass"), ({"vehicle": {"wings": 2}}, "vehicle.wings")],
)
def test_check_invalid_config_exits_2_naming_the_key(tmp_path, patch, key):
    raw = yaml.safe_load(builtin_path("paper-hex").read_text())
    for sec, kv in patch.items():
        raw[sec].update(kv)
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(raw))
    # As a user runs it: the console script in a fresh process, no traceback.
    r = subprocess.run(
        [sys.executable, "-m", "align_agent.cli", "check", "--config", str(p)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert key in r.stderr
    assert "Traceback" not in r.stderr


def test_usage_error_exits_2():
    with pytest.raises(SystemExit) as e:
        main(["check"])
    assert e.value.code == 2


def test_allocate_hover_and_saturation(capsys):
    code, out = run_json(
        capsys, ["allocate", "--config", "paper-hex", "--wrench", "0", "0", "-41.2", "0", "0", "0", "--json"]
    )
    assert code == 0
    assert {"thrust_n", "command", "achieved_wrench", "saturated"} <= out.keys()
    assert out["saturated"] is False and len(out["thrust_n"]) == 6
    assert out["achieved_wrench"][2] == pytest.approx(-41.2, abs=1e-6)
    _, out = run_json(
        capsys, ["allocate", "--config", "paper-hex", "--wrench", "200", "0", "-41.2", "0", "0", "0", "--json"]
    )
    assert out["saturated"] is True


def test_allocate_text_lists_every_rotor(capsys):
    assert main(["allocate", "--config", "paper-hex", "--wrench", "0", "0", "-41.2", "0", "0", "0.5"]) == 0
    text = capsys.readouterr().out
    assert "achieved wrench" in text and text.count("spin") == 6


def test_check_params_offline(tmp_path, capsys):
    from align_agent.params import read_params

    expected = str(Path(__file__).resolve().parents[2] / "firmware_params" / "px4-v1.13-fixed-tilt-hex.params")
    raw = yaml.safe_load(builtin_path("paper-hex").read_text())
    raw["firmware"]["params_file"] = expected
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    assert main(["check", "--config", str(cfg), "--params", expected]) == 0
    text = open(expected).read().replace("COM_OF_LOSS_T\t0.100000000000000006", "COM_OF_LOSS_T\t1.0")
    exported = tmp_path / "fc.params"
    exported.write_text(text)
    assert read_params(exported)["COM_OF_LOSS_T"].value == 1.0
    capsys.readouterr()
    code, out = run_json(capsys, ["check", "--config", str(cfg), "--params", str(exported), "--json"])
    assert code == 1 and out["params_differences"] == ["COM_OF_LOSS_T 1 != 0.1"]


def test_check_fails_when_the_default_push_leaves_no_rotor_headroom(tmp_path, capsys):
    """wall-hex with its old default push of 15 N: inside both conditions, outside the push
    envelope (14.3 N at control_margin 0.12): exit 1, the envelope named.  limits.max_force
    (21 N, the over-force abort) above the envelope is reported, not a failure."""
    raw = yaml.safe_load(builtin_path("wall-hex").read_text())
    raw["force"]["target"] = 15.0
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(raw))
    code, out = run_json(capsys, ["check", "--config", str(p), "--json"])
    assert code == 1
    assert out["condition1_ok"] and out["condition2_ok"] and out["envelope_ok"] is False
    assert out["push_envelope_n"] == pytest.approx(14.28, abs=0.01) and out["control_margin"] == 0.12
    assert out["max_force_inside_envelope"] is False
    code, out = run_json(capsys, ["design", "--config", str(p), "--json"])
    assert code == 0 and out["envelope_ok"] is False and out["push_envelope_n"] == pytest.approx(14.28, abs=0.01)
    assert main(["check", "--config", "wall-hex"]) == 0


def test_the_empirical_hold_figure_comes_from_the_matching_campaign():
    from align_agent.cli.design import hold_figure

    cfg = load_config("paper-hex")  # foot_balance on (actuator_controls)
    entries = [
        {"campaign": "a", "config": "paper-hex", "foot_balance": "off", "margin": 3.0, "runs": 200},
        {"campaign": "b", "config": "paper-hex", "foot_balance": "on", "margin": 1.5, "runs": 200},
        {"campaign": "c", "config": "wall-hex", "foot_balance": "on", "margin": 9.0, "runs": 10},
    ]
    h = hold_figure(cfg, 19.37, entries)
    assert h["hold_margin"]["campaign"] == "b" and h["min_force_hold_n"] == pytest.approx(1.5 * 19.37)
    none = hold_figure(cfg, 19.37, [{**entries[1], "margin": None}])
    assert none["min_force_hold_n"] is None and none["hold_margin"]["campaign"] == "b"
    assert hold_figure(cfg, 19.37, entries[2:]) == {"min_force_hold_n": None, "hold_margin": None}
    # Two plants: the larger margin; a plant that found none at all is the most demanding.
    other = {**entries[1], "campaign": "d", "plant": "mujoco", "margin": 1.8}
    assert hold_figure(cfg, 19.37, [entries[1], other])["hold_margin"]["campaign"] == "d"
    assert hold_figure(cfg, 19.37, [other, entries[1]])["min_force_hold_n"] == pytest.approx(1.8 * 19.37)
    found_none = {**other, "margin": None}
    assert hold_figure(cfg, 19.37, [found_none, entries[1]])["hold_margin"]["campaign"] == "d"


def test_hold_margin_is_the_lowest_margin_above_which_nine_in_ten_hold():
    from hil.campaign import hold_margin

    def row(m, ok, c1=True):
        return {
            "status": "ok",
            "condition1_ok": c1,
            "condition2_margin": m,
            "class": "aligned" if ok else "aborted",
            "claim_confirmed": ok,
        }

    rows = [row(0.5 + 0.1 * k, ok=k >= 10) for k in range(30)]  # margins 0.5..3.4; held from 1.5 up
    rows += [row(5.0, ok=False, c1=False)]  # Condition 1 failing: not counted
    h = hold_margin(rows)
    assert h["margin"] == pytest.approx(1.3) and h["runs"] == 22 and h["held"] == 20  # 20/22 >= 0.9 > 20/23
    assert hold_margin([row(1.0 + k, ok=False) for k in range(20)]) is None


@pytest.mark.parametrize(
    "patch, failing",
    [
        ({"approach": {"speed": 0.1}}, "touchdown_ok"),  # 0.1 m/s: 65 N elastic, x2 over 100 N
        ({"feet": {"max_force_n": 50.0}}, "touchdown_ok"),  # 0.04 m/s allows 50 N / (2 x 648) = 0.039
        ({"feet": {"max_force_n": 39.0}, "approach": {"speed": 0.02}}, "foot_range_ok"),  # max_force 40 N
    ],
)
def test_check_fails_when_the_touchdown_can_exceed_a_foots_range(tmp_path, capsys, patch, failing):
    """The touchdown's elastic peak v sqrt(k m), with TOUCHDOWN_MARGIN, must fit feet.max_force_n,
    and so must the whole push on one foot; check exits 1 naming it, design reports the speed."""
    raw = yaml.safe_load(builtin_path("paper-hex").read_text())
    for section, keys in patch.items():
        raw[section].update(keys)
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(raw))
    cfg = load_config(str(p))
    code, out = run_json(capsys, ["check", "--config", str(p), "--json"])
    assert code == 1 and out["ok"] is False and out[failing] is False
    mass, k = cfg.vehicle.mass, cfg.feet.contact_stiffness_n_m
    assert out["touchdown_peak_n"] == pytest.approx(cfg.approach.speed * (k * mass) ** 0.5)
    assert out["max_approach_speed_m_s"] == pytest.approx(cfg.feet.max_force_n / (2.0 * (k * mass) ** 0.5))
    assert main(["check", "--config", str(p)]) == 1
    assert "touchdown" in capsys.readouterr().out
    _, d = run_json(capsys, ["design", "--config", str(p), "--json"])
    assert d["max_approach_speed_m_s"] == pytest.approx(out["max_approach_speed_m_s"])


@pytest.mark.parametrize(
    "end_effector, face_ok",
    [
        ({}, True),  # paper-hex: 24.8 deg against the 13.3 deg tilt abort
        ({"foot_protrusion": 0.007}, False),  # the face 7 mm behind the tips meets it at 11.9 deg
        ({"face_radius": None}, True),  # no face beyond the feet
    ],
)
def test_check_fails_when_the_ee_face_meets_the_surface_before_the_tilt_abort(tmp_path, capsys, end_effector, face_ok):
    raw = yaml.safe_load(builtin_path("paper-hex").read_text())
    raw["end_effector"].update(end_effector)
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(raw))
    code, out = run_json(capsys, ["check", "--config", str(p), "--json"])
    assert out["face_ok"] is face_ok and code == (0 if face_ok else 1)
    assert (out["face_clearance_deg"] > out["tilt_limit_deg"]) is face_ok
    if not end_effector:
        assert out["face_clearance_deg"] == pytest.approx(24.82, abs=0.01)


def test_a_face_without_room_for_its_feet_is_a_config_error_naming_the_key(tmp_path):
    raw = yaml.safe_load(builtin_path("paper-hex").read_text())
    raw["end_effector"]["foot_protrusion"] = 0.004  # under the 6 mm feet
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=r"end_effector\.foot_protrusion"):
        load_config(str(p))
