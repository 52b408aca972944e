"""Design campaigns: Monte-Carlo SITL on Dask, the paper's two conditions tested
against ground-truth outcomes.

    align-hil campaign --spec FILE|NAME [--runs N] [--seed S] [--workers K]
                       [--scheduler tcp://HOST:PORT] [--out DIR] [--resume]

A spec (YAML, validated with key paths like the configs) names a base scenario
and a distribution per parameter (:data:`PARAMETERS`).  Run ``i`` draws its
parameters from ``numpy.random.default_rng([seed, i])``, so a campaign is
reproducible whatever order the runs finish in, and ``--resume`` skips the
indices already in ``results.jsonl``.  With ``--stack full`` each run is one
lockstep ``align-hil run`` (harness and daemon as processes) in a subprocess with
a timeout, one Dask task per run; with ``--stack core`` the worker process flies
``--batch`` runs per task itself, the daemon's objects stepped in its own process
(:mod:`hil.stack`).  On a ``LocalCluster`` started and closed here, or on an
existing scheduler.  A run that fails, hangs or loses its worker is a row with
its reason, never a stopped campaign.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from align_agent import conditions
from align_agent.config import ConfigError, read_yaml
from align_agent.config.reader import Node
from align_agent.html_page import write_page

from .scenario import builtin_dir, builtin_names, deep_merge, load_scenario
from .stack import STACKS

DISTRIBUTIONS = ("uniform", "normal", "choice", "fixed")


def _set(path: str):
    """Apply a value at a dotted scenario key path (``surface.mu_s``)."""

    def apply(raw: dict, value) -> None:
        *head, last = path.split(".")
        node = raw
        for k in head:
            node = node.setdefault(k, {})
        node[last] = value

    return apply


def _mu_s(raw: dict, v: float) -> None:
    _set("surface.mu_s")(raw, v)
    _set("surface.mu_k")(raw, 0.8 * v)
    _set("config_overrides.contact.mu_s")(raw, v)  # the designer knows the surface's friction


# name -> (unit, what it sets, how).  The order is the draw order: never reorder.
PARAMETERS: dict[str, tuple[str, str, Any]] = {
    "tilt_deg": ("deg", "surface.tilt_deg", _set("surface.tilt_deg")),
    "azimuth_deg": ("deg", "surface.tilt_azimuth_deg", _set("surface.tilt_azimuth_deg")),
    "mu_s": ("-", "surface.mu_s (mu_k = 0.8 mu_s; the daemon's contact.mu_s too)", _mu_s),
    "tau_d": ("N m", "disturbance.torque_amplitude", _set("disturbance.torque_amplitude")),
    "f_ref": ("N", "config force.target", _set("config_overrides.force.target")),
    "d_r": ("m", "config end_effector.d_r (daemon and plant)", _set("config_overrides.end_effector.d_r")),
    "mass_error": ("-", "plant.mass_scale = 1 + value", lambda r, v: _set("plant.mass_scale")(r, 1.0 + v)),
    "inertia_error": ("-", "plant.inertia_scale = 1 + value", lambda r, v: _set("plant.inertia_scale")(r, 1.0 + v)),
    "thrust_spread": ("-", "plant.thrust_spread", _set("plant.thrust_spread")),
    "attitude_bias_deg": ("deg", "noise.attitude_bias_deg", _set("noise.attitude_bias_deg")),
}

# What a run's row keeps of the outcome (DESIGN §5.6 keys).
OUTCOME_KEYS = (
    "aligned_truth",
    "aligned",
    "aligned_truth_share",
    "claim_confirmed",
    "pivot_s",
    "slipped",
    "slip_detected",
    "mu_max",
    "aborted",
    "abort_reason",
    "crashed",
    "crash_reason",
    "delta",
    "delta_aligned",
    "max_tilt_deg",
    "final_state",
    "feet_touching_at_free_flight",
    "gap_at_free_flight_m",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
)

CLASSES = ("aligned", "slipped", "aborted", "not-aligned", "crashed", "failed")


@dataclass(frozen=True)
class Distribution:
    kind: str  # uniform | normal | choice | fixed
    args: tuple  # uniform: (lo, hi); normal: (mean, sd[, lo, hi]); choice: values; fixed: (value,)

    def draw(self, rng: np.random.Generator) -> float:
        a = self.args
        if self.kind == "uniform":
            return float(rng.uniform(a[0], a[1]))
        if self.kind == "normal":
            x = float(rng.normal(a[0], a[1]))
            return min(max(x, a[2]), a[3]) if len(a) == 4 else x
        if self.kind == "choice":
            return float(a[int(rng.integers(len(a)))])
        return float(a[0])


@dataclass(frozen=True)
class CampaignSpec:
    name: str
    description: str
    base: str  # scenario name or path
    runs: int
    seed: int
    timeout: float  # s of wall time per run
    duration: float | None  # s of simulation per run (None: the scenario's)
    gm_sigma_deg: float  # attitude-estimate error counted into beta_max (2 sigma)
    parameters: tuple[tuple[str, Distribution], ...]
    mission: tuple | None  # raw mission steps overriding the base scenario's
    source: str
    interlocks: bool = False  # True: the daemon keeps its PUSH interlocks (allow_unsafe false)
    config_overrides: str = "{}"  # JSON of config keys set in every run (e.g. control.foot_balance)

    def digest(self) -> str:
        """What makes two campaigns the same runs (not runs/seed of the command line)."""
        d = asdict(self)
        d.pop("runs")
        d.pop("source")
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _distribution(n: Node, key: str) -> Distribution:
    p = n.key_path(key)
    v = n.raw_value(key)
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return Distribution("fixed", (float(v),))
    if not isinstance(v, dict) or len(v) != 1:
        raise ConfigError(p, f"expected a number or one of {{{', '.join(DISTRIBUTIONS)}: ...}}, got {v!r}")
    kind, args = next(iter(v.items()))
    if kind not in DISTRIBUTIONS:
        raise ConfigError(f"{p}.{kind}", f"unknown distribution (one of {', '.join(DISTRIBUTIONS)})")
    q = f"{p}.{kind}"
    if kind == "fixed":
        args = [args]
    if (
        not isinstance(args, list)
        or not args
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in args)
    ):
        raise ConfigError(q, f"expected a list of finite numbers, got {args!r}")
    args = tuple(float(x) for x in args)
    if kind == "uniform" and (len(args) != 2 or args[0] > args[1]):
        raise ConfigError(q, f"expected [lo, hi] with lo <= hi, got {list(args)}")
    if kind == "normal" and (len(args) not in (2, 4) or args[1] < 0 or (len(args) == 4 and args[2] > args[3])):
        raise ConfigError(q, f"expected [mean, sd] or [mean, sd, lo, hi] with sd >= 0, got {list(args)}")
    return Distribution(kind, args)


def builtin_specs() -> list[str]:
    d = Path(str(resources.files("hil") / "campaigns"))
    return sorted(p.stem for p in d.glob("*.yaml"))


def load_spec(name_or_path: str) -> CampaignSpec:
    """A campaign spec file or built-in name; raises ConfigError naming the key."""
    p = Path(name_or_path)
    if not p.exists():
        if name_or_path not in builtin_specs():
            raise ConfigError(
                "", f"no spec file or built-in campaign named {name_or_path!r} (built-in: {', '.join(builtin_specs())})"
            )
        p = Path(str(resources.files("hil") / "campaigns" / f"{name_or_path}.yaml"))
    raw = read_yaml(p)
    if not isinstance(raw, dict):
        raise ConfigError("", f"{p}: a campaign spec is a mapping")
    top = Node(raw, "")
    pn = top.section("parameters")
    params = []
    for key in pn.raw:
        if key not in PARAMETERS:
            raise ConfigError(pn.key_path(key), f"unknown parameter (one of {', '.join(PARAMETERS)})")
    for key in PARAMETERS:  # the table's order, whatever the file's
        if key in pn.raw:
            params.append((key, _distribution(pn, key)))
    mission = raw.get("mission")
    if mission is not None and not isinstance(mission, list):
        raise ConfigError("mission", "expected a list of steps")
    base = top.string("base")
    if not Path(base).exists() and base not in builtin_names():
        raise ConfigError("base", f"no scenario named {base!r}")
    spec = CampaignSpec(
        name=top.string("name"),
        description=top.string("description", ""),
        base=base,
        runs=top.integer("runs", 100, ge=1),
        seed=top.integer("seed", 1, ge=0),
        timeout=top.number("timeout", 180.0, gt=0.0),
        duration=None if raw.get("duration") is None else top.number("duration", gt=0.0),
        gm_sigma_deg=top.number("gm_sigma_deg", 0.5, ge=0.0),
        parameters=tuple(params),
        mission=tuple(mission) if mission is not None else None,
        source=str(p),
        interlocks=top.boolean("interlocks", False),
        config_overrides=json.dumps(_overrides(raw.get("config_overrides")), sort_keys=True),
    )
    for k in raw:
        if k not in {"name", "description", "base", "runs", "seed", "timeout", "duration", "gm_sigma_deg"} | {
            "parameters",
            "mission",
            "interlocks",
            "config_overrides",
        }:
            raise ConfigError(k, "unknown campaign key")
    # Build the first run's scenario now: a bad combination fails before any worker starts.
    with tempfile.TemporaryDirectory() as d:
        load_scenario(write_scenario(spec, 0, draw_params(spec, 0), Path(d)))
    return spec


def _overrides(v) -> dict:
    """The spec's ``config_overrides``: a mapping of config sections (checked, with the rest
    of the config, when the first run's scenario is built)."""
    if v is None:
        return {}
    if not isinstance(v, dict) or not all(isinstance(x, dict) for x in v.values()):
        raise ConfigError(
            "config_overrides", "expected a mapping of config sections, e.g. {control: {foot_balance: off}}"
        )
    return v


def draw_params(spec: CampaignSpec, index: int) -> dict[str, float]:
    """Run ``index``'s parameters: a stream of its own, so order of completion does not matter."""
    rng = np.random.default_rng([spec.seed, index])
    return {name: dist.draw(rng) for name, dist in spec.parameters}


def _base_raw(spec: CampaignSpec) -> dict:
    p = Path(spec.base)
    if not p.exists():
        p = builtin_dir() / f"{spec.base}.yaml"
    raw = read_yaml(p)
    if not Path(str(raw.get("config", "paper-hex"))).is_absolute() and (p.parent / str(raw.get("config"))).exists():
        raw["config"] = str((p.parent / raw["config"]).resolve())
    return raw


def write_scenario(spec: CampaignSpec, index: int, params: dict, out_dir: Path) -> Path:
    """The scenario file of run ``index``: the base with its drawn parameters applied."""
    raw = _base_raw(spec)
    # The conditions are under test: the daemon's interlocks are off unless the spec keeps them.
    fixed = json.loads(spec.config_overrides)
    patch: dict = {"config_overrides": deep_merge(fixed, {"interlocks": {"allow_unsafe": not spec.interlocks}})}
    for name, value in params.items():
        PARAMETERS[name][2](patch, value)
    raw = deep_merge(raw, patch)
    raw["name"] = f"{spec.name}-{index}"
    if spec.duration is not None:
        raw["duration"] = spec.duration
    if spec.mission is not None:
        raw["mission"] = list(spec.mission)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "scenario.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def predictions(spec: CampaignSpec, scenario_path: Path) -> dict:
    """The two conditions for the run's true parameters.

    beta_max = the surface tilt + the attitude-estimate bias + 2 sigma of its
    Gauss–Markov error (the paper's beta is the misalignment the vehicle
    believes away); friction, force, d_r and |tau_d| are the run's own.
    """
    scn = load_scenario(scenario_path)
    cfg = scn.config
    beta_deg = scn.surface.tilt_deg[1] + abs(scn.noise.attitude_bias_deg[1]) + 2.0 * spec.gm_sigma_deg
    beta = min(math.radians(beta_deg), 0.999 * conditions.BETA_DOMAIN_RAD)  # mu_lim's domain
    eta = cfg.contact.eta
    mu = scn.surface.mu_s
    f = cfg.force.target
    d_r = cfg.end_effector.d_r
    tau = scn.disturbance.torque_amplitude
    mu_min = conditions.min_mu_s(beta, eta)
    f_min = conditions.min_force(beta, d_r, tau)
    return {
        "beta_max_deg": beta_deg,
        "eta": eta,
        "mu_lim_over_eta": mu_min,
        "f_min_n": f_min,
        "condition1_ok": bool(conditions.condition1(beta, mu, eta)),
        "condition2_ok": bool(conditions.condition2(f, beta, d_r, tau)),
        "condition1_margin": mu / mu_min if mu_min > 0 else math.inf,
        "condition2_margin": f / f_min if f_min > 0 else math.inf,
    }


def classify(row: dict) -> str:
    """One outcome class per run, from ground truth (the daemon's own claims are not used)."""
    if row.get("status") != "ok":
        return "failed"
    if row.get("crashed"):
        return "crashed"
    if row.get("slipped"):
        return "slipped"
    if row.get("aligned_truth"):
        return "aligned"
    if row.get("aborted"):
        return "aborted"
    return "not-aligned"


def _timed_out(task: dict) -> dict:
    return {"status": "timeout", "reason": f"no outcome within {task['timeout']:g} s"}


def _in_work_dir(fly, task: dict) -> dict:
    """``fly(scenario_path, out_dir)`` -> the row's outcome part, in a directory of its own
    that is removed after; never raises for a run that went wrong (a broken run is a row,
    not a stopped campaign)."""
    t0 = time.monotonic()
    work = Path(tempfile.mkdtemp(prefix=f"align-campaign-{task['index']}-"))
    row: dict = {"status": "ok", "reason": None, "worker": os.uname().nodename}
    try:
        scn = work / "scenario.yaml"
        scn.write_text(task["scenario"])
        row.update(fly(scn, work / "out"))
    except Exception as e:
        row.update(status="failed", reason=f"{type(e).__name__}: {e}"[:200])
    finally:
        row["run_wall_s"] = round(time.monotonic() - t0, 3)
        shutil.rmtree(work, ignore_errors=True)
    return row


def run_task(task: dict) -> dict:
    """One campaign run on a worker: ``align-hil run`` in a subprocess with a timeout.

    ``task``: ``index``, ``seed``, ``scenario`` (the file's text), ``timeout`` (s).
    Returns the row's outcome part; never raises for a run that went wrong.
    """

    def fly(scn: Path, out: Path) -> dict:
        argv = [sys.executable, "-m", "hil.cli", "run", "--scenario", str(scn), "--seed", str(task["seed"])]
        argv += ["--out", str(out), "--json"]
        if task.get("plant"):
            argv += ["--plant", task["plant"]]
        env = dict(os.environ, ALIGN_HIL_SPIN_S=str(task.get("spin_s", 0.002)))
        try:
            p = subprocess.run(argv, capture_output=True, text=True, timeout=task["timeout"], env=env)
        except subprocess.TimeoutExpired:
            return _timed_out(task)
        if p.returncode != 0:
            tail = (p.stderr.strip().splitlines() or ["(no output)"])[-1]
            return {"status": "failed", "reason": f"exit {p.returncode}: {tail[:200]}"}
        o = json.loads((out / "outcome.json").read_text())
        return {k: o.get(k) for k in OUTCOME_KEYS}

    return _in_work_dir(fly, task)


def run_core_batch(tasks: list[dict]) -> list[dict]:
    """``tasks`` flown one after another in this worker's process on the core stack
    (:func:`hil.run.run` with ``stack="core"``, and no tlog or ``truth.npz``: the run's
    directory is deleted after); one row part per task, as :func:`run_task`. A run that
    raises is a ``failed`` row; one past its ``timeout`` (s of wall time) is stopped there
    and is a ``timeout`` row."""
    from .run import run

    def fly(task: dict):
        def one(scn: Path, out: Path) -> dict:
            t0 = time.monotonic()
            o = run(
                str(scn),
                task["seed"],
                out,
                plant=task.get("plant"),
                stack="core",
                wall_limit_s=task["timeout"],
                keep_logs=False,
            )
            if time.monotonic() - t0 >= task["timeout"]:
                return _timed_out(task)
            return {k: o.get(k) for k in OUTCOME_KEYS}

        return one

    return [_in_work_dir(fly(task), task) for task in tasks]


def _full_batch(tasks: list[dict]) -> list[dict]:
    return [run_task(t) for t in tasks]


# ---------------------------------------------------------------- the runner
class Progress:
    """Runs done, failures and ETA: a bar rewritten in place on a terminal, plain lines otherwise."""

    def __init__(self, total: int, stream=None):
        self.total = total
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.t0 = time.monotonic()
        self.done = self.failed = 0

    def update(self, row: dict) -> None:
        self.done += 1
        self.failed += row.get("status") != "ok"
        el = time.monotonic() - self.t0
        eta = el / self.done * (self.total - self.done)
        text = (
            f"{self.done}/{self.total} runs, {self.failed} failed, "
            f"ETA {int(eta // 60)}m{int(eta % 60):02d}s (run {row['index']}: {row.get('class')})"
        )
        if self.tty:
            n = 30 * self.done // max(self.total, 1)
            self.stream.write(f"\r[{'#' * n}{'.' * (30 - n)}] {text}\033[K")
            if self.done == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


def read_rows(path: Path) -> dict[int, dict]:
    """Rows of ``results.jsonl`` by index; a torn last line (a killed campaign) is skipped."""
    rows: dict[int, dict] = {}
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        rows[int(row["index"])] = row  # a later line for the same run replaces the earlier
    return rows


class SchedulerUnreachableError(Exception):
    pass


def _client(scheduler: str | None, workers: int):
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as e:
            raise SchedulerUnreachableError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    # One thread per worker process: each run is already two busy processes.
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    return Client(cluster), cluster


def run_campaign(
    spec: CampaignSpec,
    out: Path,
    runs: int | None = None,
    seed: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress_stream=None,
    plant: str | None = None,
    stack: str | None = None,
    batch: int | None = None,
) -> dict:
    """Run (or finish) a campaign into ``out``; returns the summary figures.

    ``plant``: the physics engine every run flies on (None: each scenario's ``plant.engine``);
    ``stack``: ``full`` or ``core`` (None: the base scenario's ``companion.stack``);
    ``batch``: runs per Dask task on the core stack (default 1; the full stack takes 1).
    """
    if seed is not None:
        spec = _replace(spec, seed=seed)
    n = runs if runs is not None else spec.runs
    spec = _replace(spec, runs=n)
    out.mkdir(parents=True, exist_ok=True)
    rows_path = out / "results.jsonl"
    stack, batch = _open_campaign(spec, out, resume, plant, stack, batch)
    rows = read_rows(rows_path) if resume else {}
    todo = [i for i in range(n) if i not in rows]
    n_workers = workers or os.cpu_count() or 1
    client, cluster = _client(scheduler, n_workers)
    # One run alone may spin its harness while it waits for the daemon (faster); several
    # runs on a machine must not, or each harness holds a core the other run's daemon needs.
    spin_s = 0.002 if scheduler is None and n_workers == 1 else 0.0
    prog = Progress(len(todo), progress_stream)
    t0 = time.monotonic()
    try:
        futures = {}
        work = [_task(spec, i, spin_s, plant) for i in todo]
        fly = run_core_batch if stack == "core" else _full_batch
        for k in range(0, len(work), batch):
            group = work[k : k + batch]
            key = f"align-run-{spec.digest()}-{stack}-{group[0][0]}-{len(group)}"
            futures[client.submit(fly, [t for _, _, t in group], key=key, retries=1, pure=False)] = group
        _collect(spec, futures, rows_path, rows, prog)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    wall = time.monotonic() - t0
    ordered = [rows[i] for i in sorted(rows) if i < n]
    write_parquet(ordered, out / "results.parquet")
    summary = summarise(ordered)
    summary.update(campaign=spec.name, runs=len(ordered), wall_s=round(wall, 1), new_runs=len(todo), stack=stack)
    summary["runs_per_hour"] = round(3600 * len(todo) / wall, 1) if todo and wall > 0 else None
    write_summary(spec, ordered, summary, out)
    return summary


def _collect(spec: CampaignSpec, futures: dict, rows_path: Path, rows: dict, prog: Progress) -> None:
    """Each task's rows into ``results.jsonl`` (flushed per row) and ``rows``, as tasks finish."""
    from dask.distributed import as_completed

    with rows_path.open("a") as f:
        for fut in as_completed(futures):
            group = futures[fut]
            try:
                results = fut.result()
            except Exception as e:  # KilledWorker after retries, a lost scheduler...
                results = [{"status": "worker-lost", "reason": f"{type(e).__name__}: {e}"[:200]}] * len(group)
            for (i, params, task), res in zip(group, results):
                row = _row(spec, i, task, params, res)
                f.write(json.dumps(row, default=_json_default) + "\n")
                f.flush()
                rows[i] = row
                prog.update(row)


def _open_campaign(
    spec: CampaignSpec, out: Path, resume: bool, plant: str | None, stack: str | None, batch: int | None
) -> tuple[str, int]:
    """Check ``out`` (a new campaign, or the same one resumed), resolve the stack and the
    batch size, and write ``campaign.json``."""
    meta_path, rows_path = out / "campaign.json", out / "results.jsonl"
    if meta_path.exists() and not resume and rows_path.exists() and rows_path.stat().st_size:
        raise ConfigError("--out", f"{out} holds a campaign already: --resume to finish it, or another --out")
    if resume and meta_path.exists():
        old = json.loads(meta_path.read_text())
        if old["digest"] != spec.digest() or old.get("plant") != plant or old.get("stack", "full") != stack:
            raise ConfigError("--resume", f"{out} holds another campaign (spec, seed, plant or stack differ)")
    if stack is None:
        stack = (_base_raw(spec).get("companion") or {}).get("stack", "full")
    if stack not in STACKS:
        raise ConfigError("--stack", f"expected one of {', '.join(STACKS)}, got {stack!r}")
    batch = 1 if stack == "full" else int(batch or 1)
    if batch < 1:
        raise ConfigError("--batch", "expected at least 1 run per task")
    meta = {"digest": spec.digest(), "plant": plant, "stack": stack, "spec": asdict(spec)}
    meta_path.write_text(json.dumps(meta, indent=1, default=str))
    return stack, batch


def _task(spec: CampaignSpec, i: int, spin_s: float, plant: str | None) -> tuple[int, dict, dict]:
    """Run ``i``'s drawn parameters and its Dask task (the scenario as text, its seed)."""
    params = draw_params(spec, i)
    with tempfile.TemporaryDirectory() as d:
        text = write_scenario(spec, i, params, Path(d)).read_text()
    task = {"index": i, "seed": spec.seed * 100_000 + i, "scenario": text, "timeout": spec.timeout}
    task["spin_s"] = spin_s
    task["plant"] = plant
    return i, params, task


def _replace(spec: CampaignSpec, **kw) -> CampaignSpec:
    import dataclasses

    return dataclasses.replace(spec, **kw)


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return str(x)


def _row(spec: CampaignSpec, index: int, task: dict, params: dict, res: dict) -> dict:
    with tempfile.TemporaryDirectory() as d:
        pred = predictions(spec, write_scenario(spec, index, params, Path(d)))
    row = {"index": index, "seed": task["seed"], **params, **pred, **res}
    for k in OUTCOME_KEYS:
        row.setdefault(k, None)
    row["class"] = classify(row)
    return row


def write_parquet(rows: list[dict], path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    clean = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()} for r in rows]
    pq.write_table(pa.Table.from_pylist(clean), path)


# ---------------------------------------------------------------- the summary
def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k/n."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, mid - half), min(1.0, mid + half))


HOLD_SHARE = 0.9  # of the runs at or above a margin that must hold for it to count


def held(row: dict) -> bool:
    """Three feet kept loaded, by ground truth: aligned (1 s of three loaded feet, no slip)
    and, whenever the daemon said ALIGNED, three feet truly loaded (``claim_confirmed``)."""
    return row.get("class") == "aligned" and bool(row.get("claim_confirmed"))


def hold_margin(rows: list[dict], share: float = HOLD_SHARE) -> dict | None:
    """The empirical figure beside Condition 2: the smallest Condition-2 margin
    (``f_ref / f_min``) above which at least ``share`` of the runs with Condition 1 holding
    :func:`held` (None when no margin does).  ``runs`` is how many runs are at or above it."""
    c1 = sorted(
        (r for r in rows if r.get("condition1_ok") and r.get("status") == "ok"), key=lambda r: r["condition2_margin"]
    )
    best = None
    for k in range(len(c1) - 1, -1, -1):  # from the largest margin down: the lowest that still holds
        above = c1[k:]
        n_held = sum(held(r) for r in above)
        if len(above) >= 10 and n_held >= share * len(above):
            best = {"margin": float(c1[k]["condition2_margin"]), "runs": len(above), "held": n_held}
    return best


def summarise(rows: list[dict]) -> dict:
    """Predicted safe (both conditions) / unsafe against the outcome classes."""
    table: dict[str, dict[str, int]] = {"safe": dict.fromkeys(CLASSES, 0), "unsafe": dict.fromkeys(CLASSES, 0)}
    for r in rows:
        pred = "safe" if r.get("condition1_ok") and r.get("condition2_ok") else "unsafe"
        table[pred][r["class"]] += 1
    out: dict = {"confusion": table}
    for pred, counts in table.items():
        total = sum(counts.values())
        good = counts["aligned"]
        out[f"{pred}_runs"] = total
        out[f"{pred}_aligned_rate"] = good / total if total else None
        out[f"{pred}_aligned_wilson95"] = wilson(good, total) if total else None
    out["failed_runs"] = sum(1 for r in rows if r["class"] == "failed")
    # The daemon's own claim beside ground truth: runs it reported ALIGNED whose feet
    # did not stay loaded for 1 s (one of them dipping under 0.5 N).
    out["daemon_aligned_not_truth"] = sum(1 for r in rows if r.get("aligned") and r["class"] == "not-aligned")
    # Of the runs the daemon called ALIGNED, those whose claim ground truth confirms
    # (three true loads >= 0.5 N over >= 98 % of its ALIGNED time).
    said = [r for r in rows if r.get("claim_confirmed") is not None]
    out["daemon_aligned_runs"] = len(said)
    out["claim_confirmed_runs"] = sum(1 for r in said if r["claim_confirmed"])
    out["claim_confirmed_rate"] = out["claim_confirmed_runs"] / len(said) if said else None
    deltas = sorted(r["delta"] for r in rows if r["class"] == "aligned" and r.get("delta") is not None)
    out["aligned_delta_median"] = float(np.median(deltas)) if deltas else None
    held_d = [r["delta_aligned"] for r in rows if r["class"] == "aligned" and r.get("delta_aligned") is not None]
    out["aligned_hold_delta_median"] = float(np.median(held_d)) if held_d else None
    out["hold_margin"] = hold_margin(rows)
    return out


def write_summary(spec: CampaignSpec, rows: list[dict], summary: dict, out: Path) -> None:
    figs = _figures(rows, out)
    t = summary["confusion"]
    lines = [
        f"# Campaign {spec.name}",
        "",
        f"{spec.description}".strip(),
        "",
        f"{summary['runs']} runs of `{spec.base}`, seed {spec.seed} (`align-hil campaign --spec {spec.name}`). "
        "Outcomes from ground truth: `aligned` = three feet loaded 1 s without a break and no slip of 5 mm "
        "while pivoting or aligned; `slipped`; `aborted` (by the daemon, not aligned); `not-aligned` (ran out "
        "of time); `crashed`; `failed` (the run itself: timeout, exit, lost worker).",
        "",
        "Predicted safe = Condition 1 (mu_S >= mu_lim(beta_max)/eta) and Condition 2 "
        "(f_ref >= f_min(beta_max, d_r, |tau_d|)), with beta_max = surface tilt + attitude bias + "
        f"2 x {spec.gm_sigma_deg:g} deg (the estimate's correlated error).",
        "",
        "| predicted | runs | " + " | ".join(CLASSES) + " | aligned rate (95 % Wilson) |",
        "|---|---|" + "---|" * len(CLASSES) + "---|",
    ]
    for pred in ("safe", "unsafe"):
        n = summary[f"{pred}_runs"]
        rate = summary[f"{pred}_aligned_rate"]
        ci = summary[f"{pred}_aligned_wilson95"]
        cells = " | ".join(str(t[pred][c]) for c in CLASSES)
        rate_s = "-" if rate is None else f"{rate:.2f} [{ci[0]:.2f}, {ci[1]:.2f}]"
        lines.append(f"| {pred} | {n} | {cells} | {rate_s} |")
    lines += _claim_lines(summary)
    lines += ["", *[f"![{f.stem}]({f.name})" for f in figs], ""]
    lines += _safe_not_aligned_lines(rows)
    md = "\n".join(lines) + "\n"
    (out / "summary.md").write_text(md)
    write_page(out, md, f"Campaign {spec.name}")
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=_json_default))


def _claim_lines(summary: dict) -> list[str]:
    """The daemon's ALIGNED against ground truth, the hold's delta and the hold margin."""
    return [
        "",
        f"`not-aligned` runs the daemon reported ALIGNED (a foot dipped under 0.5 N within every second of "
        f"the hold): {summary['daemon_aligned_not_truth']}.",
        "",
        f"The daemon said ALIGNED in {summary['daemon_aligned_runs']} runs; ground truth confirms the claim "
        f"(three feet >= 0.5 N over >= 98 % of its ALIGNED time) in {summary['claim_confirmed_runs']}"
        + (f" ({summary['claim_confirmed_rate']:.2f})." if summary["claim_confirmed_rate"] is not None else ".")
        + (
            f" Median delta of the aligned runs: {summary['aligned_delta_median']:.3f} over CONTACT and ALIGNED,"
            f" {summary['aligned_hold_delta_median']:.3f} over ALIGNED alone (the hold)."
            if summary["aligned_delta_median"] is not None and summary["aligned_hold_delta_median"] is not None
            else ""
        ),
        "",
        _hold_text(summary["hold_margin"]),
    ]


def _safe_not_aligned_lines(rows: list[dict]) -> list[str]:
    """Predicted-safe runs that did not align, counted by class and reason."""
    lines: list[str] = []
    by_class_reason: dict[str, int] = {}
    for r in rows:
        if (
            r["class"] in ("aborted", "failed", "slipped", "not-aligned")
            and r.get("condition1_ok")
            and r.get("condition2_ok")
        ):
            key = f"{r['class']}: {r.get('abort_reason') or r.get('reason') or '-'}"
            by_class_reason[key] = by_class_reason.get(key, 0) + 1
    if by_class_reason:
        lines += ["Predicted safe but not aligned, by reason:", ""]
        lines += [f"- {k}: {v}" for k, v in sorted(by_class_reason.items(), key=lambda kv: -kv[1])]
        lines.append("")
    return lines


def _hold_text(h: dict | None) -> str:
    if h is None:
        return f"No Condition-2 margin kept three feet loaded in {HOLD_SHARE:.0%} of the runs above it."
    return (
        f"Empirical hold margin: of the {h['runs']} runs with Condition 1 holding and a Condition-2 margin "
        f"(f_ref / f_min) of at least {h['margin']:.2f}, {h['held']} kept three feet loaded by ground truth "
        f"(aligned, and the daemon's ALIGNED confirmed): at least {HOLD_SHARE:.0%}."
    )


_STYLE = {
    "aligned": ("o", "tab:green"),
    "slipped": ("x", "tab:red"),
    "aborted": ("s", "tab:orange"),
    "not-aligned": ("^", "tab:gray"),
    "crashed": ("X", "black"),
    "failed": ("d", "tab:purple"),
}


def _figures(rows: list[dict], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    eta = next((r["eta"] for r in rows if r.get("eta")), 0.4)
    fig, ax = plt.subplots(figsize=(6, 4))
    for c, (m, col) in _STYLE.items():
        xs = [r["beta_max_deg"] for r in rows if r["class"] == c]
        ys = [r.get("mu_s") for r in rows if r["class"] == c]
        if xs and all(y is not None for y in ys):
            ax.scatter(xs, ys, marker=m, color=col, label=c, s=18)
    b = np.linspace(0.0, max([r["beta_max_deg"] for r in rows] + [12.0]), 200)
    ax.plot(
        b, [conditions.mu_lim(math.radians(x)) / eta for x in b], "k--", label=f"mu_lim/eta, eta {eta:g} (Condition 1)"
    )
    ax.plot(b, [conditions.mu_lim(math.radians(x)) for x in b], "k:", label="mu_lim (eta 1)")
    paths.append(
        _finish(plt, fig, ax, ("beta_max (deg)", "mu_S", "Outcomes over (beta_max, mu_S)"), out / "condition1.png")
    )
    fig, ax = plt.subplots(figsize=(6, 4))
    for c, (m, col) in _STYLE.items():
        sel = [r for r in rows if r["class"] == c and r.get("tau_d") is not None and r.get("f_ref") is not None]
        if sel:
            ax.scatter([r["tau_d"] for r in sel], [r["f_ref"] for r in sel], marker=m, color=col, label=c, s=18)
    sel = [r for r in rows if r.get("tau_d") and r.get("f_min_n")]
    if sel:  # f_min = 2 |tau_d| / (d_r cos theta_max): a line per run's own beta and d_r, so a band
        k = sorted(r["f_min_n"] / r["tau_d"] for r in sel)
        tau = np.linspace(0.0, max(r["tau_d"] for r in sel), 50)
        ax.fill_between(tau, k[0] * tau, k[-1] * tau, color="k", alpha=0.12, label="Condition 2 boundary (range)")
        ax.plot(tau, k[len(k) // 2] * tau, "k--", label="Condition 2 boundary (median)")
    paths.append(
        _finish(plt, fig, ax, ("|tau_d| (N m)", "f_ref (N)", "Outcomes over (|tau_d|, f_ref)"), out / "condition2.png")
    )
    return paths


def _finish(plt, fig, ax, labels: tuple[str, str, str], path: Path) -> Path:
    """Axis labels, legend and title; the figure saved to ``path`` and closed."""
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.legend(fontsize=7)
    ax.set_title(labels[2])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
