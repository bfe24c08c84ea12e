"""The filter kernel compiles once: one specialisation of each stage for every controller and path.

The first call pays the compile (issue 9: cold-cache compile time must not grow), so the
closed loop, ``predict`` (replay of one sample) and ``run_updates`` must share one compiled
``run_samples`` and one of each stage; a second type signature (float64 instead of float32
observations, an A-layout or read-only array, an int where a float belongs) compiles it all again.
"""

from __future__ import annotations

import os
from typing import NamedTuple

import numpy as np
import pytest

import controllers
from controllers.kernel import loop, run_updates
from gear_env.env import GearVibrationEnv

STAGES = (loop.sample_references, loop.sample_adaptation, loop.sample_output)


def test_closed_loop_predict_and_replay_share_one_compiled_kernel():
    env = GearVibrationEnv(excitation_frequency=0.52)
    for name, kw in (("vsmfxlms", {}), ("fxlms", {"online_modelling": True}), ("velocity-feedback", {})):
        ctrl = controllers.make(name, env=env, **kw)
        controllers.run_episode(ctrl, env, 40, seed=0)  # compiled closed loop
        obs, _ = env.reset(seed=1)
        ctrl.reset()
        for _ in range(3):
            action, _ = ctrl.predict(obs)  # replay of one sample
            obs, *_ = env.step(action)
        cfg, st = ctrl.kernel_records
        run_updates(np.zeros((5, obs.shape[0]), dtype=np.float64), cfg, st)  # converted to float32
    assert len(loop.run_samples.signatures) == 1, loop.run_samples.signatures
    for fn in STAGES:  # none when run_samples came from the on-disk cache
        assert len(fn.signatures) <= 1, (fn.__name__, fn.signatures)


def test_editing_an_inlined_part_recompiles_the_kernels_that_inline_it(tmp_path):
    """numba keys a cache entry on the kernel's own file; ``gear_env.jit`` stamps the kernels of
    ``gear_env`` and ``controllers.kernel`` with all their modules, so an edit of a part in another
    module is a cache miss (not a stale kernel), and an edit elsewhere is not."""
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    for pkg in ("gear_env", "controllers"):
        shutil.copytree(root / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    probe = (
        "import controllers\n"
        "import numpy as np\n"
        "from controllers.kernel.rules import versiera_step\n"
        "versiera_step(0.1, 0.1, np.ones(4), 0, 2)\n"
        "assert controllers.__file__.startswith(%r)\n"
        "print(sum(versiera_step.stats.cache_hits.values()), sum(versiera_step.stats.cache_misses.values()))\n"
    )
    probe = probe % str(tmp_path)
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "numba")}

    def hits_misses():
        run = subprocess.run
        out = run([sys.executable, "-c", probe], env=env, cwd=tmp_path, capture_output=True, text=True, check=True)
        return tuple(int(v) for v in out.stdout.split()[-2:])

    assert hits_misses() == (0, 1)  # compiled and cached
    assert hits_misses() == (1, 0)  # loaded
    with open(tmp_path / "controllers" / "kernel" / "parts.py", "a") as f:
        f.write("\n# an edit of another kernel module\n")
    assert hits_misses() == (0, 1)  # recompiled
    assert hits_misses() == (1, 0)
    with open(tmp_path / "controllers" / "cli.py", "a") as f:
        f.write("\n# an edit outside the kernels\n")
    assert hits_misses() == (1, 0)


# -- the kernels' lowering (gear_env.jit.KernelCompiler) ------------------------------------------
class _Pair(NamedTuple):
    a: np.ndarray
    b: np.ndarray


def _records_across_blocks(rec, n, flag):
    """A record and its arrays used in blocks after the one that assigns them (loops, branches)."""
    other = rec  # a copy of the record: kept as a value
    a = other.a  # an attribute: kept as a value
    if flag:
        b = rec.b
    else:
        b = other.a  # assigned in two blocks: a stack slot, as numba does it
    total = 0.0
    for i in range(n):
        if i % 2:
            total += a[i] * b[i]
        else:
            total -= other.b[i]
    return total


def test_kernel_lowering_keeps_records_in_registers_and_computes_the_same():
    import numba as nb

    from gear_env import jit

    rec = _Pair(np.arange(6.0), np.arange(6.0) ** 2)
    expected = [_records_across_blocks(rec, 6, f) for f in (True, False)]
    before = jit.LOWERING_STATS["variables"]
    kernel = nb.njit(pipeline_class=jit.KernelCompiler)(_records_across_blocks)
    plain = nb.njit(_records_across_blocks)
    assert [kernel(rec, 6, f) for f in (True, False)] == expected == [plain(rec, 6, f) for f in (True, False)]
    assert jit.LOWERING_STATS["variables"] - before >= 3  # rec, other, a (b is assigned twice)


def test_register_variables_leaves_variables_assigned_twice_on_the_stack():
    import numba as nb
    from numba.core.compiler import run_frontend

    from gear_env import jit

    rec = _Pair(np.arange(6.0), np.arange(6.0) ** 2)
    func_ir = run_frontend(_records_across_blocks)
    typemap = {"rec": nb.typeof(rec), "other": nb.typeof(rec), "a": nb.typeof(rec.a), "b": nb.typeof(rec.a)}
    kept = jit.register_variables(func_ir, typemap)
    assert {"rec", "other", "a"} <= kept
    assert "b" not in kept  # assigned in both branches
    assert not kept - set(typemap) - {n for n in kept if n.startswith("$")}  # only records, arrays, temporaries


# -- kernels that only other kernels call (gear_env.jit.CALLEE) -----------------------------------
def _weighted(a, w):
    total = 0.0
    for i in range(a.shape[0]):
        total += w * a[i]
    if not np.isfinite(total):
        raise ValueError("not finite")
    return total


def _twice(callee):
    def twice_weighted(a, w):
        return 2.0 * callee(a, w)

    return twice_weighted


def test_a_callee_is_compiled_only_into_its_callers_and_computes_the_same():
    """A CALLEE kernel's library has no machine code (its caller's has its code), and it is not
    optimised on its own unless it is OPTIMISED_CALLEE."""
    import numba as nb

    from gear_env import jit

    a = np.linspace(0.0, 1.0, 7)
    for options, optimised in ((jit.CALLEE, False), (jit.OPTIMISED_CALLEE, True)):
        before = jit.LOWERING_STATS["unoptimised_modules"]
        callee = nb.njit(**options)(_weighted)
        caller = nb.njit(**{**jit.KERNEL, "cache": False})(_twice(callee))
        assert caller(a, 0.5) == 2.0 * _weighted(a, 0.5)
        with pytest.raises(ValueError, match="not finite"):
            caller(np.array([np.inf]), 1.0)
        (cres,) = callee.overloads.values()
        library = cres.library
        assert type(library).__name__ == "LinkedOnlyLibrary"
        assert library.get_pointer_to_function(cres.fndesc.llvm_func_name) == 0  # no machine code of its own
        assert jit.LOWERING_STATS["unoptimised_modules"] - before == (0 if optimised else 1)
        assert callee._cache.__class__.__name__ == "NullCache"  # its callers' cache entries hold it
        (caller_cres,) = caller.overloads.values()
        assert caller_cres.library.get_pointer_to_function(caller_cres.fndesc.llvm_func_name) != 0


def test_kernel_flags_compare_as_numbas_flags_do():
    from numba.core.compiler import Flags

    from gear_env import jit

    kernel_flags = jit.KernelFlags
    plain = Flags()
    plain.nrt = True
    same = kernel_flags(plain)
    assert same == plain and plain == same and hash(same) == hash(plain)
    default_set = kernel_flags(plain)
    default_set.boundscheck = Flags().boundscheck  # set to its default: still equal
    assert default_set == same and hash(default_set) == hash(same)
    other = kernel_flags(plain)
    other.fastmath = {"reassoc"}
    assert other != same and other != plain


def _filtered_energy(x, h, out):
    """A small FIR filter and its output energy: loops, no loop-invariant branch."""
    n, m = x.shape[0], h.shape[0]
    energy = 0.0
    for i in range(m - 1, n):
        acc = 0.0
        for k in range(m):
            acc += h[k] * x[i - k]
        out[i] = acc
        energy += acc * acc
    return energy


def _code(dispatcher) -> str:
    """The function's own machine code (its Python wrapper dropped), symbols and labels renamed."""
    import re

    (sig,) = dispatcher.signatures
    asm = dispatcher.inspect_asm(sig)
    body = asm.split(".globl")[1]  # the function itself: the first global symbol
    body = re.sub(r"_ZN\w+", "SYM", body)
    return re.sub(r"\.LBB\d+_\d+|\.LCPI\d+_\d+|\.Ltmp\d+|\.Lfunc_end\d+", "L", body)


def test_a_kernel_without_reference_counting_is_optimised_once_to_the_same_code(monkeypatch):
    """numba optimises a module twice (a cheaper pipeline for its reference-count pruning, then
    the full one); a kernel with ``_nrt=False`` gets the full one only, and the same machine code."""
    import numba as nb
    from numba.core import codegen

    from gear_env import jit

    runs = []
    real = codegen.CPUCodegen._module_pass_manager
    monkeypatch.setattr(
        codegen.CPUCodegen, "_module_pass_manager", lambda self, **kw: (runs.append(kw), real(self, **kw))[1]
    )
    x, h = np.sin(np.arange(64.0)), np.array([0.5, -0.25, 0.125])
    nb.njit(**{**jit.KERNEL, "cache": False})(_filtered_energy)(x, h, np.zeros(64))  # numba's own helpers compiled
    results = []
    library_class = jit._kernel_library
    for forced in (True, False):
        monkeypatch.setattr(jit, "_kernel_library", lambda base, single_pass, f=forced: library_class(base, f))
        kernel = nb.njit(**{**jit.KERNEL, "cache": False})(_filtered_energy)
        out = np.zeros(64)
        runs.clear()
        results.append((kernel(x, h, out), out, len(runs), _code(kernel)))
        (cres,) = kernel.overloads.values()
        assert type(cres.library).__name__ == "KernelLibrary"
    (energy_once, out_once, runs_once, code_once), (energy_twice, out_twice, runs_twice, code_twice) = results
    assert (runs_once, runs_twice) == (1, 2)
    assert energy_once == energy_twice and np.array_equal(out_once, out_twice)
    assert code_once == code_twice


def test_kernel_llvm_options_are_set_for_the_optimisation_and_restored(monkeypatch):
    import llvmlite.binding as ll
    import numba as nb

    from gear_env import jit

    calls = []
    real = ll.set_option
    monkeypatch.setattr(ll, "set_option", lambda name, option: (calls.append(option), real(name, option)))
    kernel = nb.njit(**{**jit.KERNEL, "cache": False})(_filtered_energy)
    kernel(np.ones(8), np.ones(2), np.zeros(8))
    if ll.llvm_version_info[0] not in jit._LLVM_OPTION_VERSIONS:
        assert calls == []
        return
    ((name, (value, default)),) = jit.LLVM_OPTIONS.items()
    assert calls and len(calls) % 2 == 0
    assert calls[0::2] == [f"-{name}={value}"] * (len(calls) // 2)  # set, then restored, each time
    assert calls[1::2] == [f"-{name}={default}"] * (len(calls) // 2)
