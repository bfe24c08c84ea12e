"""Load a script of ``benchmarks/`` as a module, for the tests of its functions."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


def load_script(name: str) -> ModuleType:
    """``benchmarks/<name>.py`` imported under the name ``<name>_under_test``."""
    spec = importlib.util.spec_from_file_location(f"{name}_under_test", BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def assert_usage_error(name: str, args: list[str], tmp_path: Path) -> None:
    """``benchmarks/<name>.py args --out tmp_path/out`` exits 2 naming ``args[0]``, and writes nothing."""
    out = tmp_path / "out"
    cmd = [sys.executable, str(BENCHMARKS / f"{name}.py"), *args, "--out", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert args[0] in p.stderr
    assert not out.exists()
