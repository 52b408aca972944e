"""Inspection missions: a list of points, a measurement at each (``align-agent gcs inspect``).

A mission file (YAML)::

    points:
      - name: p1                  # optional
        position: [0.0, 0.0, -2.0]  # m, NED: the stand-off the vehicle flies to (SETPOINT)
        yaw_deg: 0.0              # heading there (default: keep)
        force: 20.0               # N (0: the daemon's force.target)
        duration: 1.0             # s of the measurement window (0: measure.duration)

Each point is flown in order: SETPOINT to its stand-off, wait there, ENABLE, PUSH
with the measure flag, wait for the daemon's measurement, wait for FREE_FLIGHT
(the daemon releases by itself once the window closes), next.  A point that
fails (denied, aborted, not settled, the instrument's failure) is recorded and
the mission goes on, unless ``stop_on_failure``.  If the ground-station link
drops, the daemon does not need it: the window closes, it releases and ends in
FREE_FLIGHT (``tests/hil/test_inspect_client.py``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from .config import ConfigError
from .config.reader import Node
from .daemon.state_machine import SETPOINT_MAX_M
from .wire import S

POSITION_TOLERANCE_M = 0.05  # at the stand-off before ENABLE
ARRIVE_TIMEOUT_S = 15.0
MEASURE_TIMEOUT_S = 45.0  # PUSH to the measurement: approach, align, settle, window
RELEASE_TIMEOUT_S = 20.0


@dataclass(frozen=True)
class Point:
    name: str
    position: tuple[float, float, float]  # m, NED
    yaw_deg: float | None
    force: float  # N, 0 = default
    duration: float  # s, 0 = default


def parse_mission(raw) -> list[Point]:
    """Points from a parsed mission document; ConfigError names the key."""
    top = Node(raw, "")
    items = top.raw_value("points", None)
    if not isinstance(items, list) or not items:
        raise ConfigError("points", "expected a non-empty list of points")
    out = []
    for i, item in enumerate(items):
        n = Node(item, f"points[{i}]")
        pos = n.vector("position", 3)
        yaw = n.raw_value("yaw_deg", None)
        if yaw is not None:
            yaw = n.number("yaw_deg")
        p = Point(
            name=n.string("name", f"p{i + 1}"),
            position=tuple(float(c) for c in pos),
            yaw_deg=yaw,
            force=n.number("force", 0.0, ge=0.0),
            duration=n.number("duration", 0.0, ge=0.0, le=600.0),
        )
        n.finish()
        if out and math.dist(out[-1].position, p.position) > SETPOINT_MAX_M:
            raise ConfigError(
                f"points[{i}].position",
                f"{math.dist(out[-1].position, p.position):.2f} m from the previous point: a SETPOINT "
                f"goes at most {SETPOINT_MAX_M:g} m",
            )
        out.append(p)
    top.finish()
    return out


def load_mission(path: str | Path) -> list[Point]:
    import yaml

    try:
        raw = yaml.safe_load(Path(path).read_text())
    except OSError as e:
        raise ConfigError("points", f"cannot read {path}: {e}") from None
    except yaml.YAMLError as e:
        raise ConfigError("points", f"not YAML: {e}") from None
    return parse_mission(raw)


def _fail(result: dict, why: str) -> dict:
    result.update(measured=False, reason=why)
    return result


def fly_point(gs, p: Point, progress=lambda s: None) -> dict:
    """One point; returns its record (``measured``, ``reason``, the daemon's figures)."""
    r = {"name": p.name, "position": list(p.position), "measured": False, "reason": None}
    yaw = math.radians(p.yaw_deg) if p.yaw_deg is not None else math.nan
    sp = gs.until_not_busy(lambda: gs.setpoint(*p.position, yaw), timeout=RELEASE_TIMEOUT_S)
    if not sp.answered:
        r["link"] = "no answer"
        return _fail(r, "no answer to SETPOINT")
    if not sp.accepted:
        return _fail(r, f"SETPOINT {sp.result_name}: {'; '.join(sp.reasons)}")
    if not gs.wait_position(p.position, POSITION_TOLERANCE_M, ARRIVE_TIMEOUT_S):
        return _fail(r, f"not at the stand-off within {ARRIVE_TIMEOUT_S:g} s")
    en = gs.enable()
    if not en.accepted:
        return _fail(r, f"ENABLE {en.result_name}: {'; '.join(en.reasons)}")
    seen = len(gs.measurements)
    push = gs.until_not_busy(lambda: gs.push(p.force, measure=True, duration=p.duration), timeout=5.0)
    if not push.accepted:
        gs.release()
        return _fail(r, f"PUSH {push.result_name}: {'; '.join(push.reasons)}")
    progress(f"{p.name}: pushing")
    m = gs.wait_measurement(MEASURE_TIMEOUT_S, after=seen)
    if m is None:
        gs.release()
        _fail(r, f"no measurement within {MEASURE_TIMEOUT_S:g} s")
    else:
        r.update(m.__dict__)
    if gs.wait_state(S.FREE_FLIGHT, timeout=RELEASE_TIMEOUT_S) is None:
        r["reason"] = r["reason"] or f"not back in FREE_FLIGHT within {RELEASE_TIMEOUT_S:g} s"
        r["measured"] = False
    return r


def run_mission(gs, points: list[Point], stop_on_failure: bool = False, progress=lambda s: None) -> list[dict]:
    """Fly ``points`` with ``gs`` (a :class:`align_agent.client.GroundStation`); arms and
    enters OFFBOARD first when the daemon is IDLE."""
    gs.wait_state(S.IDLE, S.FREE_FLIGHT, timeout=10.0)
    if gs.state == S.IDLE:
        gs.arm()
        gs.offboard()
    if gs.wait_state(S.FREE_FLIGHT, timeout=10.0) is None:
        progress(f"not in FREE_FLIGHT (daemon state {gs.state}): nothing flown")
        return [
            {"name": p.name, "measured": False, "reason": "never in FREE_FLIGHT", "link": "no answer"} for p in points
        ]
    results = []
    for i, p in enumerate(points):
        r = fly_point(gs, p, progress)
        r["index_in_mission"] = i + 1
        results.append(r)
        if r["measured"]:
            progress(f"{p.name}: measured, {r['force_mean_n']:.1f} N, settled in {r['settle_s']:.2f} s")
        else:
            progress(f"{p.name}: not measured: {r['reason']}")
            if stop_on_failure:
                break
    return results


def write_report(results: list[dict], out: str | Path) -> Path:
    """``points.json`` and a Markdown table ``points.md`` in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "points.json").write_text(json.dumps(results, indent=1))

    def f(x, spec="{:.3g}"):
        return "-" if x is None else spec.format(x)

    lines = [
        "| point | measured | reason | force N (mean ± std) | delta | settle s |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        force = "-" if r.get("force_mean_n") is None else f"{r['force_mean_n']:.1f} ± {r.get('force_std_n') or 0:.2f}"
        lines.append(
            f"| {r['name']} | {'yes' if r['measured'] else 'no'} | {r.get('reason') or '-'} | {force}"
            f" | {f(r.get('delta'))} | {f(r.get('settle_s'))} |"
        )
    (out / "points.md").write_text("\n".join(lines) + "\n")
    return out
