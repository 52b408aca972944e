"""Imports run one way: the harness (``hil``) may import ``align_agent``, never the reverse
(the SITL demo reaches ``align-agent`` as a plugin, docs/architecture.md)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imported_modules(path: Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):  # function-level imports too
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module


def test_align_agent_never_imports_the_harness():
    bad = [
        f"{p.relative_to(ROOT)}: {m}"
        for p in sorted((ROOT / "align_agent").rglob("*.py"))
        for m in _imported_modules(p)
        if m == "hil" or m.startswith("hil.")
    ]
    assert not bad, bad


def test_the_demo_is_an_align_agent_command_through_its_entry_point():
    from align_agent.cli import build_parser

    args = build_parser().parse_args(["demo", "--seed", "3"])
    assert args.func.__module__ == "hil.demo" and args.seed == 3
