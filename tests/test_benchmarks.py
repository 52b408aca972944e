"""Smoke runs of the benchmark scripts (they print JSON; nothing here judges speed)."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _run(script, *args, timeout=300):
    r = subprocess.run([sys.executable, str(BENCH / script), *args], capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout)


def test_fuzz_long_smoke():
    out = _run("fuzz_long.py", "--n", "3000", "--config-n", "200")
    assert out["failures"] == 0 and out["total_inputs"] == 6200
    assert out["foot_parser"]["counters"]["bad_crc"] > 0 and out["foot_parser"]["counters"]["bad_version"] > 0
    assert out["daemon"]["status"]["bad_mavlink"]["fc"] > 0 and out["daemon"]["control_cycles"] > 0


@pytest.mark.sitl
def test_bench_vs_mavsdk_smoke():
    out = _run("bench_vs_mavsdk.py", "--seconds", "2", "--rates", "50")
    (row,) = out["runs"]
    # MAVSDK's offboard plugin re-arms its 20 Hz timer on every call: at 50 Hz nothing goes out
    # but the setpoint given before start().
    assert row["mavsdk"]["calls"] > 50 and row["mavsdk"]["setpoints"] <= 3
    assert row["align_agent"]["setpoints"] > 50


@pytest.mark.sitl
def test_soak_smoke():
    out = _run("soak.py", "--minutes", "0.2", "--every", "5", "--probe")
    assert len(out["samples"]) >= 2 and out["rss_max_mb"] > 10
    assert out["probe"]["wakeups"] > 1000  # the sleep-only loop at 500 Hz beside it, 12 s
    assert out["daemon_status"]["cycles"] > 1000


@pytest.mark.sitl
def test_bench_e2e_reports_each_mode_at_the_links_rate():
    out = _run("bench_e2e.py", "--seconds", "2", "--rates", "500", "--modes", "px4-1.15/pty", "--probe")
    (pty,) = out["runs"]
    # the sleep-only loop ran beside it for the run's length at the state rate
    assert pty["probe"]["wakeups"] > 500 and 0.0 <= pty["probe"]["late_over_period_pct"] <= 100.0
    assert (pty["fc"], pty["transport"], pty["link"]["kind"]) == ("px4-1.15", "pty", "serial")
    # the serial link's budget is what the states were sent at; latencies measured on them
    assert pty["link"]["state_hz"] <= 500.0 and pty["states"] > 0 and pty["p50_ms"] is not None


def test_bench_platform_smoke():
    out = _run("bench_platform.py", "--seconds", "0.3", "--rates", "500", "--runs", "300", "--c")
    (row,) = out["wake"]
    assert row["python"]["wakeups"] > 100 and row["python"]["max_ms"] >= row["python"]["p50_ms"]
    if shutil.which("cc") or shutil.which("gcc"):
        assert isinstance(row["c"], dict) and row["c"]["wakeups"] > 100, row["c"]  # a compiler: it must run
    else:
        assert row["c"] == "no C compiler"
    # the longest work (6x the loop of the shortest) takes longer: the lengths are what the
    # figures are read against (neighbouring lengths can swap on a VM whose speed drifts)
    p50s = [w["p50_us"] for w in out["work"]]
    assert len(p50s) == 4 and p50s[-1] > 2 * p50s[0]
