"""The size rules of the layout: no function over 100 lines, no module over 500 (docstrings count)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("gear_env", "controllers", "gear_bench", "gear_train")
MAX_FUNCTION, MAX_MODULE = 100, 500


def _modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def oversized(source: str) -> list[str]:
    """What in ``source`` breaks a size rule (empty when nothing does)."""
    found = []
    n = source.count("\n")
    if n > MAX_MODULE:
        found.append(f"module: {n} lines")
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = node.end_lineno - node.lineno + 1
            if length > MAX_FUNCTION:
                found.append(f"{node.name} (line {node.lineno}): {length} lines")
    return found


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_function_over_100_lines_and_no_module_over_500(path):
    assert not oversized(path.read_text()), oversized(path.read_text())


def test_the_size_check_finds_long_functions_and_modules():
    body = "\n".join(f"    x{i} = {i}" for i in range(101))
    assert oversized(f"def f():\n{body}\n") == ["f (line 1): 102 lines"]
    assert oversized("x = 1\n" * 501)[0] == "module: 501 lines"
