"""The packages stay ruff-clean, ruff-formatted and mypy --strict clean."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["asterisk_logs", "recorder", "replay", "sim"]


@pytest.mark.parametrize(
    "cmd",
    [
        ["ruff", "check", *PACKAGES, "tests", "benchmarks", "notebooks"],
        ["ruff", "format", "--check", *PACKAGES, "tests", "benchmarks", "notebooks"],
        [sys.executable, "-m", "mypy", "--strict", *(f"-p{p}" for p in PACKAGES)],
    ],
    ids=["ruff-check", "ruff-format", "mypy-strict"],
)
def test_tool_is_clean(cmd: list[str]) -> None:
    if cmd[0] == "ruff":
        exe = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
        cmd = [exe, *cmd[1:]]
    result = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout + result.stderr


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The modules of ``modules`` that ``path`` imports when it runs (any depth, lazy imports
    included; imports under ``if TYPE_CHECKING:`` are for the type checker only)."""
    tree = ast.parse(path.read_text())
    typing_only = {
        id(n)
        for block in ast.walk(tree)
        if isinstance(block, ast.If) and "TYPE_CHECKING" in ast.unparse(block.test)
        for n in ast.walk(block)
    }
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        # Importing a.b.c runs the package a.b first (its __init__), unless a.b is a package
        # of the importing module (then it is running already); the top packages' __init__
        # modules only name what they offer.
        parents = {".".join(n.split(".")[:k]) for n in names for k in range(2, n.count(".") + 1)}
        out.update(n for n in names if n in modules)
        out.update(n for n in parents - set(_packages_of(path)) if n in modules)
    return out


def _packages_of(path: Path) -> list[str]:
    """The packages a module file is in (a.b.c.py: a, a.b; a/b/__init__.py: a, a.b)."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    return [".".join(parts[:k]) for k in range(1, len(parts))] + (
        [".".join(parts[:-1])] if parts[-1] == "__init__" else []
    )


def test_no_module_imports_itself_through_others() -> None:
    files = {
        ".".join(f.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__"): f
        for p in PACKAGES
        for f in (ROOT / p).rglob("*.py")
    }
    graph = {m: _imports(f, set(files)) - {m} for m, f in files.items()}
    cycles: list[str] = []
    for start, imported in graph.items():  # a path from its imports back to it: a cycle
        seen: set[str] = set()
        todo = list(imported)
        while todo:
            m = todo.pop()
            if m == start:
                cycles.append(start)
                break
            if m not in seen:
                seen.add(m)
                todo.extend(graph[m])
    assert cycles == [], cycles
