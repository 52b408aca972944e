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


# The layers of align_agent, lowest first; a module may import its own layer or a lower one.
LAYERS = (
    {"conditions", "geometry", "wire", "mavlink_ext", "html_page"},
    {"config"},
    {"vehicle", "params", "px4"},
    {"allocation"},
    {"load"},
    {"control", "touchdown"},
    {"daemon", "client", "inspection", "report", "mavproxy_align"},
    {"cli"},
)


def _layer(part: str) -> int:
    return next(i for i, names in enumerate(LAYERS) if part in names)


def _internal_imports(path: Path):
    """(line, imported top-level part of align_agent) for every import in the file,
    relative or absolute, at module level or inside a function."""
    rel = path.relative_to(ROOT / "align_agent").with_suffix("")
    package = list(rel.parts[:-1])  # an __init__ is in its own package too
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            base = package[: len(package) - (node.level - 1)]
            target = base + (node.module.split(".") if node.module else [])
            if not target:  # "from . import x" at the package root
                target = [node.names[0].name]
            yield node.lineno, target[0]
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("align_agent."):
            yield node.lineno, node.module.split(".")[1]


def test_imports_inside_align_agent_run_downwards_only():
    modules = sorted((ROOT / "align_agent").rglob("*.py"))
    parts = {p.relative_to(ROOT / "align_agent").parts[0].removesuffix(".py") for p in modules}
    assert parts - {"__init__", "__main__"} <= set().union(*LAYERS), "a new module needs its layer here"
    bad = []
    for p in modules:
        own = p.relative_to(ROOT / "align_agent").parts[0].removesuffix(".py")
        if own in ("__init__", "__main__"):
            continue
        for line, part in _internal_imports(p):
            if part in parts - {"__init__", "__main__"} and _layer(part) > _layer(own):
                bad.append(f"{p.relative_to(ROOT)}:{line} imports {part} (a higher layer than {own})")
    assert not bad, bad
