"""Long fuzz run (not in CI): 10^6 inputs or more into the daemon's parsers.

1. Foot-frame parser (pure): random bytes, valid frames with random
   payloads, truncations, bit flips, other versions; fed in random chunks.
   Every frame it yields must re-encode to a valid frame.
2. The daemon itself (a real ``Daemon`` in this process, UDP loopback and a
   pty): MAVLink 2 frames of every message with valid CRCs and random
   payloads, sane states with random values, commands with odd parameters,
   truncations, line noise, signed frames; interleaved with foot frames on
   the serial line.  Its receive path and control cycle run on each input.
3. The config loader: random values at random keys.

Any exception is a failure (printed with the input's index and seed); a
watchdog alarm catches a hang.  Prints one JSON object.

    python benchmarks/fuzz_long.py [--n 1000000] [--config-n 100000] [--seed 1] [--json]
"""

from __future__ import annotations

import argparse
import copy
import json
import logging
import os
import signal
import sys
import tempfile
import time
import traceback

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
os.environ.setdefault("MAVLINK20", "1")

from align_agent.config import ConfigError, builtin_path  # noqa: E402
from align_agent.daemon.feet_link import FootFrameParser  # noqa: E402
from align_agent.load import load_mapping  # noqa: E402
from hil.feet_mcu import encode_frame  # noqa: E402
from hil.fuzz import DaemonUnderFuzz, random_foot_input, random_mavlink_input  # noqa: E402

HANG_S = 10  # no single input may take this long


class HangError(Exception):
    pass


def _alarm(*_):
    raise HangError()


def _watchdog(k: int) -> None:
    """Re-armed every 1000 inputs: 1000 inputs taking HANG_S s is a hang."""
    if k % 1000 == 0:
        signal.alarm(HANG_S)


def fuzz_feet(n: int, rng: np.random.Generator) -> dict:
    p = FootFrameParser()
    stream = bytearray()
    worst = 0.0
    t0 = time.perf_counter()
    out_frames = 0
    for k in range(n):
        _watchdog(k)
        stream += random_foot_input(rng, k)
        if len(stream) < 64 and k + 1 < n:
            continue
        # Random chunking, as a UART delivers it.
        while stream:
            c = int(rng.integers(1, 65))
            chunk, stream = bytes(stream[:c]), stream[c:]
            t = time.perf_counter()
            frames = p.feed(chunk)
            worst = max(worst, time.perf_counter() - t)
            for f in frames:
                again = encode_frame(f.seq, f.t_us, list(f.raw), f.status)
                if FootFrameParser().feed(again) != [f]:
                    raise AssertionError(f"parser yielded a frame that does not re-encode: {f}")
            out_frames += len(frames)
        if len(p.buf) >= 24:
            raise AssertionError(f"parser buffer grew to {len(p.buf)} bytes")
    dt = time.perf_counter() - t0
    return {
        "inputs": n,
        "frames_out": out_frames,
        "counters": p.counters(),
        "us_per_input": round(dt / n * 1e6, 2),
        "worst_feed_ms": round(worst * 1e3, 3),
        "wall_s": round(dt, 1),
    }


def fuzz_daemon(n: int, rng: np.random.Generator) -> dict:
    logging.disable(logging.CRITICAL)  # the daemon's warnings about garbage, a million times
    with tempfile.TemporaryDirectory() as tmp:
        d = DaemonUnderFuzz(tmp)
        worst = 0.0
        t0 = time.perf_counter()
        seq = 0
        for k in range(n):
            _watchdog(k)
            t = time.perf_counter()
            if k % 4 == 0:
                # The foot sensors' line: mostly good frames (so the daemon leaves BOOT), some fuzz.
                if rng.random() < 0.995:
                    d.feed_feet(encode_frame(seq, k * 500, [1000, 1000, 1000], 0))
                else:
                    d.feed_feet(random_foot_input(rng, seq))
                seq += 1
            d.feed(random_mavlink_input(rng, k * 2000))
            worst = max(worst, time.perf_counter() - t)
        dt = time.perf_counter() - t0
        status = d.close()
        states = sorted(d.states_seen)
    return {
        "inputs": n,
        "control_cycles": d.cycles,
        "status": {k: status[k] for k in ("state", "bad_state", "bad_commands", "bad_mavlink", "feet", "tlog_errors")},
        "states_seen": states,
        "us_per_input": round(dt / n * 1e6, 1),
        "worst_input_ms": round(worst * 1e3, 2),
        "wall_s": round(dt, 1),
    }


def fuzz_config(n: int, rng: np.random.Generator) -> dict:
    import yaml

    base = yaml.safe_load(builtin_path("paper-hex").read_text())
    paths = []

    def walk(dct, prefix=()):
        for key, v in dct.items():
            if isinstance(v, dict):
                walk(v, prefix + (key,))
            else:
                paths.append(prefix + (key,))

    walk(base)
    pool = [None, True, False, 0, -1, 1, 10**9, -(10**9), 0.5, -0.5, 1e308, float("nan"), float("inf"), "", "x",
            [], [1.0], [1.0, 2.0, 3.0], {"a": 1}, "1.0"]  # fmt: skip
    errors = ok = 0
    t0 = time.perf_counter()
    for k in range(n):
        _watchdog(k)
        raw = copy.deepcopy(base)
        for _ in range(int(rng.integers(1, 5))):
            path = paths[int(rng.integers(len(paths)))]
            dct = raw
            for key in path[:-1]:
                dct = dct[key]
            v = pool[int(rng.integers(len(pool)))]
            if isinstance(v, float) and rng.random() < 0.5:
                v = float(rng.normal(0, 100))
            dct[path[-1]] = v
        try:
            load_mapping(raw)
            ok += 1
        except ConfigError as e:
            if not e.path and not e.reason:
                raise AssertionError("a ConfigError without a key or reason") from None
            errors += 1
    dt = time.perf_counter() - t0
    return {"inputs": n, "accepted": ok, "config_errors": errors, "us_per_input": round(dt / n * 1e6, 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="inputs each for the foot parser and the daemon")
    ap.add_argument("--config-n", type=int, default=100_000, help="config-loader inputs (each is a full load)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true", help="(default) print JSON")
    args = ap.parse_args()
    signal.signal(signal.SIGALRM, _alarm)
    out = {"seed": args.seed}
    for name, fn, n in (("foot_parser", fuzz_feet, args.n), ("daemon", fuzz_daemon, args.n),
                        ("config", fuzz_config, args.config_n)):  # fmt: skip
        rng = np.random.default_rng([args.seed, len(name)])
        try:
            out[name] = fn(n, rng)
        except HangError:
            out[name] = {"failure": "hang"}
        except Exception:
            out[name] = {"failure": traceback.format_exc(limit=6)}
        finally:
            signal.alarm(0)
    out["failures"] = sum(1 for v in out.values() if isinstance(v, dict) and "failure" in v)
    out["total_inputs"] = sum(v.get("inputs", 0) for v in out.values() if isinstance(v, dict))
    print(json.dumps(out, indent=1))
    return 1 if out["failures"] else 0


if __name__ == "__main__":
    sys.exit(main())
