"""Design campaigns (hil.campaign): spec validation, reproducible draws, the
statistics, and real campaigns on a Dask LocalCluster and on a scheduler and
workers started as separate processes."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from align_agent.config import ConfigError
from hil.campaign import CLASSES, PARAMETERS, classify, draw_params, load_spec, read_rows, summarise, wilson
from tests.browser import assert_page_complete

SPEC = "paper-hex-design"


def _spec_file(tmp_path, **patch):
    raw = yaml.safe_load((Path(__file__).parents[2] / "hil" / "campaigns" / f"{SPEC}.yaml").read_text())
    for k, v in patch.items():
        if k.startswith("parameters."):
            raw["parameters"][k.split(".", 1)[1]] = v
        else:
            raw[k] = v
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


@pytest.mark.parametrize(
    ("patch", "key"),
    [
        ({"parameters.mu_s": {"uniform": [1.0, 0.2]}}, "parameters.mu_s.uniform"),
        ({"parameters.mu_s": {"lognormal": [0, 1]}}, "parameters.mu_s.lognormal"),
        ({"parameters.friction": 0.5}, "parameters.friction"),
        ({"parameters.tau_d": {"normal": [0.2, -1.0]}}, "parameters.tau_d.normal"),
        ({"base": "no-such-scenario"}, "base"),
        ({"runs": 0}, "runs"),
        ({"timeot": 5}, "timeot"),
    ],
)
def test_bad_spec_names_the_key(tmp_path, patch, key):
    p = _spec_file(tmp_path, **patch)
    with pytest.raises(ConfigError) as e:
        load_spec(str(p))
    assert e.value.path == key
    r = subprocess.run(
        [sys.executable, "-m", "hil.cli", "campaign", "--spec", str(p), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and key in r.stderr
    assert not (tmp_path / "o").exists()  # nothing started


def test_draws_are_reproducible_per_index_and_seed():
    spec = load_spec(SPEC)
    a = [draw_params(spec, i) for i in range(5)]
    b = [draw_params(spec, i) for i in reversed(range(5))][::-1]  # any order of asking
    assert a == b
    assert list(a[0]) == [k for k in PARAMETERS if k in a[0]]
    import dataclasses

    other = dataclasses.replace(spec, seed=spec.seed + 1)
    assert draw_params(other, 0) != a[0]
    for p in a:
        assert 0.0 <= p["tilt_deg"] <= 12.0 and 0.1 <= p["mu_s"] <= 1.2 and p["d_r"] == 0.0525
        assert -0.1 <= p["mass_error"] <= 0.1  # the normal's clip


def test_wilson_interval_known_values():
    lo, hi = wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson(5, 10)
    assert (lo, hi) == (pytest.approx(0.2366, abs=1e-4), pytest.approx(0.7634, abs=1e-4))
    assert all(math.isnan(x) for x in wilson(0, 0))


def test_classes_come_from_ground_truth():
    ok = {"status": "ok"}
    assert classify({**ok, "aligned_truth": True, "aligned": False}) == "aligned"
    assert classify({**ok, "aligned_truth": False, "aligned": True, "aborted": True}) == "aborted"
    assert classify({**ok, "aligned_truth": True, "slipped": True}) == "slipped"
    assert classify({**ok, "crashed": True, "aligned_truth": True}) == "crashed"
    assert classify({"status": "timeout"}) == "failed"
    assert set(CLASSES) >= {"aligned", "slipped", "aborted", "crashed", "failed"}


def test_the_hold_delta_is_the_median_of_the_aligned_runs_alone():
    """``aligned_hold_delta_median`` over the aligned runs' ``delta_aligned``, beside the
    interaction's ``delta``: a run that did not align does not count."""

    def row(cls, delta, hold):
        return {"class": cls, "delta": delta, "delta_aligned": hold, "condition1_ok": True, "condition2_ok": True}

    rows = [row("aligned", 0.7, 0.1), row("aligned", 0.8, 0.3), row("aligned", 0.6, 0.2), row("not-aligned", 0.9, 0.9)]
    s = summarise(rows)
    assert s["aligned_delta_median"] == pytest.approx(0.7)
    assert s["aligned_hold_delta_median"] == pytest.approx(0.2)
    assert summarise([row("aligned", 0.7, None)])["aligned_hold_delta_median"] is None


def _campaign(out, *extra, runs=4, workers=2):
    argv = [sys.executable, "-m", "hil.cli", "campaign", "--spec", SPEC, "--runs", str(runs), "--out", str(out)]
    return [*argv, "--workers", str(workers), *extra]


def _wait_rows(path, n, proc, timeout=300):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists() and len(read_rows(path)) >= n:
            return
        assert proc.poll() is None, "the campaign ended early"
        time.sleep(0.2)
    raise AssertionError(f"fewer than {n} rows in {timeout} s")


def test_local_cluster_campaign_killed_and_resumed(tmp_path):
    """A campaign on the core stack (its runs flown in the workers' processes) killed after
    its first run, resumed: every run once, none redone; resuming it on the other stack is
    refused. (The full stack's runs, each a process, are the scheduler test's.)"""
    out = tmp_path / "c"
    rows_path = out / "results.jsonl"
    core = ("--stack", "core")
    p = subprocess.Popen(_campaign(out, *core), stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        _wait_rows(rows_path, 1, p)
    finally:
        os.killpg(p.pid, signal.SIGKILL)  # the command, its cluster and its runs
        p.wait(timeout=30)
    first = read_rows(rows_path)
    assert 1 <= len(first) < 4
    r = subprocess.run(_campaign(out, "--resume"), capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "stack differ" in r.stderr, r.stderr
    r = subprocess.run(_campaign(out, "--resume", *core), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    lines = [json.loads(x) for x in rows_path.read_text().splitlines() if x.strip()]
    assert sorted(x["index"] for x in lines) == [0, 1, 2, 3]  # no duplicate rows
    after = read_rows(rows_path)
    for i, row in first.items():
        assert after[i] == row  # finished runs were not redone
    assert summary["new_runs"] == 4 - len(first) and summary["runs"] == 4
    assert all(x["status"] == "ok" for x in lines), [x.get("reason") for x in lines]
    assert all(x["sim_time_s"] > 5.0 and x["final_state"] for x in lines)  # flown, not a stub
    assert json.loads((out / "campaign.json").read_text())["stack"] == "core" and summary["stack"] == "core"
    import pyarrow.parquet as pq

    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 4 and {"condition1_ok", "condition2_ok", "aligned_truth", "class"} <= set(
        table.column_names
    )
    assert (out / "summary.md").read_text().count("| safe |") == 1 and (out / "condition1.png").exists()
    # The summary as one page, in Chromium: the confusion table has its two rows, both plots load.
    seen = assert_page_complete(out / "index.html", min_images=2, min_tables=1)
    assert seen["tables"][0] == 2 and seen["title"] == "Campaign paper-hex-design"
    # A second campaign with the same seed draws the same parameters per run: that is
    # test_draws_are_reproducible_per_index_and_seed's, without flying again. A SITL run is
    # reproducible in distribution, not bit for bit (the daemon is a separate process).


def test_unreachable_scheduler_exits_2_with_the_address(tmp_path):
    addr = "tcp://127.0.0.1:9"  # discard port: nothing listens
    r = subprocess.run(_campaign(tmp_path / "o", "--scheduler", addr), capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and addr in r.stderr


@pytest.mark.sitl
def test_scheduler_and_workers_as_processes_with_a_worker_lost(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes; one worker is killed while it is
    seen flying a run (its ``align-hil run`` process is observed first): that run is retried
    on the other worker and every run ends ``ok`` with a flown outcome.

    Must fail: a ``run_task`` that never flies (its rows are not ``ok``, or have no sim time),
    or no retry of a lost worker's task."""
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [subprocess.Popen([*dask, "--port", str(port), "--no-dashboard"], stderr=subprocess.DEVNULL)]
    worker = [sys.executable, "-m", "distributed.cli.dask_worker", addr, "--nthreads", "1", "--no-dashboard"]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(worker, stderr=subprocess.DEVNULL, start_new_session=True))
        out = tmp_path / "c"
        p = subprocess.Popen(
            _campaign(out, "--scheduler", addr, runs=2), stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        killed = _wait_for_run_in_session(procs[1].pid, p)
        os.killpg(procs[1].pid, signal.SIGKILL)  # the worker and the run it is flying
        stdout, stderr = p.communicate(timeout=600)
        assert p.returncode == 0, stderr
        lines = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines() if x.strip()]
        assert sorted(x["index"] for x in lines) == [0, 1]
        for x in lines:
            assert x["status"] == "ok", x  # the killed run too: retried on the other worker
            assert x["sim_time_s"] > 5.0 and x["final_state"], x  # flown, not a stub
        assert killed in (0, 1)
    finally:
        for q in procs[::-1]:
            if q.poll() is None:
                q.terminate()
        for q in procs:
            try:
                q.wait(timeout=20)
            except subprocess.TimeoutExpired:
                q.kill()


def _wait_for_run_in_session(sid: int, campaign, timeout: float = 120.0) -> int:
    """The index of a campaign run (``align-hil run`` on ``align-campaign-INDEX-...``) that
    a process in session ``sid`` is flying, once one is seen."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        assert campaign.poll() is None, "the campaign ended before a run was seen"
        for d in Path("/proc").iterdir():
            if not d.name.isdigit():
                continue
            try:
                stat = (d / "stat").read_text()
                cmd = (d / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            session = int(stat.rsplit(")", 1)[1].split()[3])
            if session != sid or b"run" not in cmd or b"hil.cli" not in cmd:
                continue
            scenario = next((c.decode() for c in cmd if b"align-campaign-" in c), "")
            if scenario:
                return int(scenario.split("align-campaign-", 1)[1].split("-", 1)[0])
        time.sleep(0.1)
    raise AssertionError(f"no run seen in the worker's session within {timeout:g} s")


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
