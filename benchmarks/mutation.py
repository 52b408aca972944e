"""Mutation testing of the safety code with mutmut 3 (docs/testing.md).

Copies the tracked tree into a scratch directory, adds a ``[tool.mutmut]``
table for one module and the tests chosen for it, runs ``mutmut run`` and
prints one JSON line: the counts per status, the score (killed over killed
plus survived) and the surviving mutants' names.  The table stays out of the
checkout's ``pyproject.toml`` because mutmut reruns the selected tests once per
mutant, which no CI budget allows.

Usage::

    python benchmarks/mutation.py align_agent/daemon/interlocks.py --jobs 2
    python benchmarks/mutation.py align_agent/control/contact.py --keep /tmp/mut-contact
    cd /tmp/mut-contact && mutmut show NAME     # read a survivor

Not run by the test suite: one module takes from minutes (``interlocks.py``)
to about an hour (``state_machine.py``) on two cores.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The tests run against each module's mutants: the fast, non-SITL tests that
#: exercise it.  Subprocess tests (``tests/cli``) time out under mutmut's
#: trampolines on a loaded machine, so they stay out.
SELECTIONS: dict[str, tuple[str, ...]] = {
    "align_agent/daemon/interlocks.py": (
        "tests/daemon/test_interlocks.py",
        "tests/daemon/test_state_machine.py",
        "tests/daemon/test_sequence_exits.py",
        "tests/daemon/test_aligned_hold.py",
        "tests/test_conditions.py",
    ),
    "align_agent/daemon/state_machine.py": (
        "tests/daemon/test_state_machine.py",
        "tests/daemon/test_machine_edges.py",
        "tests/daemon/test_sequence_exits.py",
        "tests/daemon/test_aligned_hold.py",
        "tests/daemon/test_interlocks.py",
        "tests/daemon/test_measure.py",
        "tests/daemon/test_sequence_properties.py",
        # 45 s an example set: 75 min more for this module's survivors on two cores.
        # It is run on the survivors afterwards (docs/testing.md).
        "--deselect",
        "tests/daemon/test_sequence_properties.py::test_sequence_invariants_hold_for_any_history",
    ),
    "align_agent/daemon/measure.py": (
        "tests/daemon/test_measure.py",
        "tests/daemon/test_state_machine.py",
        "tests/daemon/test_aligned_hold.py",
    ),
    "align_agent/control/contact.py": (
        "tests/control/test_contact.py",
        "tests/daemon/test_state_machine.py",
        "tests/daemon/test_aligned_hold.py",
    ),
}

#: Directories mutmut copies beside the mutated module, so that the tests import.
ALSO_COPY = ("hil", "align_agent", "tests", "examples", "benchmarks", "systemd", "firmware_params")

_RESULT = re.compile(r"^\s*(\S+):\s*(.+?)\s*$")


def _toml_list(items) -> str:
    return "[" + ", ".join(json.dumps(str(i)) for i in items) + "]"


def prepare(module: str, tests: tuple[str, ...], where: Path) -> None:
    """Copy the tracked tree to *where* and add the mutmut table."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True, capture_output=True).stdout.split(b"\0")
    for name in filter(None, files):
        src = ROOT / name.decode()
        if not src.is_file():
            continue
        dst = where / name.decode()
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)
    table = (
        "\n[tool.mutmut]\n"
        f"source_paths = {_toml_list([module])}\n"
        f"also_copy = {_toml_list(ALSO_COPY)}\n"
        f"pytest_add_cli_args_test_selection = {_toml_list(tests)}\n"
        'pytest_add_cli_args = ["-m", "not sitl", "-p", "no:cacheprovider"]\n'
    )
    with open(where / "pyproject.toml", "a", encoding="utf-8") as f:
        f.write(table)


def results(where: Path) -> dict[str, str]:
    """Every mutant's name and status, as ``mutmut results --all true`` lists them."""
    out = subprocess.run(
        ["mutmut", "results", "--all", "true"], cwd=where, check=True, capture_output=True, text=True
    ).stdout
    found = {}
    for line in out.splitlines():
        m = _RESULT.match(line)
        if m and "__mutmut_" in m.group(1):
            found[m.group(1)] = m.group(2)
    return found


def summarise(module: str, status: dict[str, str], seconds: float) -> dict:
    counts: dict[str, int] = {}
    for s in status.values():
        counts[s] = counts.get(s, 0) + 1
    killed = counts.get("killed", 0)
    survived = counts.get("survived", 0)
    return {
        "module": module,
        "mutants": len(status),
        "counts": counts,
        "score": round(killed / (killed + survived), 4) if killed + survived else None,
        "survived": sorted(n for n, s in status.items() if s == "survived"),
        "wall_s": round(seconds, 1),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("module", choices=sorted(SELECTIONS), help="the module to mutate")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="mutants run at once")
    ap.add_argument("--keep", type=Path, help="work in this directory and keep it (for `mutmut show`)")
    ap.add_argument("--tests", nargs="+", help="override the module's test selection")
    args = ap.parse_args(argv)
    tests = tuple(args.tests) if args.tests else SELECTIONS[args.module]
    if shutil.which("mutmut") is None:
        print("mutmut is not installed: pip install 'mutmut>=3'", file=sys.stderr)
        return 2
    where = args.keep or Path(tempfile.mkdtemp(prefix="align-mutation-"))
    if args.keep and where.exists():
        shutil.rmtree(where)
    where.mkdir(parents=True, exist_ok=True)
    try:
        prepare(args.module, tests, where)
        t0 = time.monotonic()
        run = subprocess.run(
            ["mutmut", "run", "--max-children", str(args.jobs)],
            cwd=where,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        seconds = time.monotonic() - t0
        if run.returncode != 0:
            print(run.stderr[-4000:], file=sys.stderr)
            return 1
        print(json.dumps(summarise(args.module, results(where), seconds)))
    finally:
        if not args.keep:
            shutil.rmtree(where, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
