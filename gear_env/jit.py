"""Compile options shared by the plant's numba kernels.

Every kernel is cached on disk (``cache=True``). A kernel that only other kernels call
(never Python) is compiled with :data:`CALLEE`: numba then builds neither its Python entry
wrapper (unboxing every argument: for the plant record, 25 arrays) nor its C-callable one,
which is a large part of a cold first call's compile time (``benchmarks/cold_compile.py``).
Such a kernel cannot be called from Python; tests reach it through ``.py_func`` or a caller.

:func:`compiled_entry` gives a kernel's compiled entry for fixed argument types, which
``env.step``, the batched env and ``predict`` call without numba's per-call type dispatch.
Importing this module (``gear_env`` does, first) makes numba stamp the cache entries of the
kernels of ``gear_env`` and ``controllers.kernel`` with the contents of all their modules
(:func:`sources_digest`): editing a part that another module's kernel inlines recompiles it.

The kernels compile through :class:`KernelCompiler` (``pipeline_class`` in :data:`KERNEL`), numba's
own pipeline with one change to its lowering: a record or array variable that is assigned once,
in a block that dominates all its uses, is kept as an LLVM value instead of a stack slot
(:func:`register_variables`). numba itself does that only for variables used in the block that
assigns them; the records (named tuples of up to 45 arrays) that every inlined part receives
are used across blocks, and each stack slot holding one cost LLVM's scalar replacement
(SROA) time in proportion to the record's size: about 2 s of a cold first call. The code and
the results are the same (``tests/test_kernel_compile.py``).
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

__all__ = ["COMPILED", "KERNEL", "CALLEE", "KernelCompiler", "register_variables", "compiled_entry", "sources_digest"]


def register_variables(func_ir, typemap) -> set[str]:
    """The record (tuple) and array variables of ``func_ir`` that can live in LLVM registers.

    A variable qualifies when it is assigned exactly once, from an argument, another variable,
    an attribute or a constant index of a tuple (code without branches, so the value is defined
    where the statement is lowered), and every block that uses it comes after the assigning
    block in numba's lowering order and is dominated by it (so the value is defined on every
    path to the use), and it is not used in its own block before the assignment.
    """
    from numba.core import ir, types
    from numba.core.analysis import compute_cfg_from_blocks, compute_use_defs, must_use_alloca

    blocks = func_ir.blocks
    assigned: dict[str, list[int]] = {}
    simple = set()
    deleted: dict[str, set[int]] = {}
    for label, block in blocks.items():
        for stmt in block.body:
            if isinstance(stmt, ir.Del):
                deleted.setdefault(stmt.value, set()).add(label)
            if not isinstance(stmt, ir.Assign):
                continue
            name, value = stmt.target.name, stmt.value
            assigned.setdefault(name, []).append(label)
            if not isinstance(typemap.get(name), (types.BaseTuple, types.Array)):
                continue
            if isinstance(value, (ir.Arg, ir.Var)) or (
                isinstance(value, ir.Expr)
                and (
                    value.op == "getattr"
                    or (value.op == "static_getitem" and isinstance(typemap.get(value.value.name), types.BaseTuple))
                )
            ):
                simple.add(name)
    if not simple:
        return set()
    used_in: dict[str, set[int]] = {}
    for label, names in compute_use_defs(blocks).usemap.items():
        for name in names:
            used_in.setdefault(name, set()).add(label)
    dominators = compute_cfg_from_blocks(blocks).dominators()
    on_stack = must_use_alloca(blocks)
    kept = set()
    for name in simple - on_stack:
        if len(assigned[name]) != 1:
            continue
        a = assigned[name][0]
        uses = used_in.get(name, set())
        if a in uses:
            continue
        if all(b > a and a in dominators[b] for b in uses) and all(b >= a for b in deleted.get(name, ())):
            kept.add(name)
    return kept


def _kernel_compiler():
    """:class:`KernelCompiler`, or numba's own compiler where its internals differ from those known here."""
    from numba.core import compiler, lowering, typed_passes
    from numba.core.compiler_machinery import register_pass

    base_lower = getattr(lowering, "Lower", None)
    native = getattr(typed_passes, "NativeLowering", None)
    if base_lower is None or native is None or not hasattr(base_lower, "_find_singly_assigned_variable"):
        return compiler.Compiler

    class KernelLower(base_lower):
        """numba's lowering; also keeps :func:`register_variables` out of stack slots."""

        def _find_singly_assigned_variable(self):
            super()._find_singly_assigned_variable()
            if self.func_ir.func_id.is_generator or self._disable_sroa_like_opt:
                return
            kept = register_variables(self.func_ir, self.fndesc.typemap)
            self._singly_assigned_vars |= kept
            LOWERING_STATS["variables"] += len(kept)

    @register_pass(mutates_CFG=True, analysis_only=False)
    class KernelLowering(native):
        _name = "gear_kernel_lowering"

        @property
        def lowering_class(self):
            return KernelLower

    class KernelCompiler(compiler.CompilerBase):
        """numba's nopython pipeline with :class:`KernelLowering` in place of its native lowering."""

        def define_pipelines(self):
            pm = compiler.DefaultPassBuilder.define_nopython_pipeline(self.state)
            pm.passes = [(KernelLowering if p is native else p, d) for p, d in pm.passes]
            pm.finalize()
            return [pm]

    return KernelCompiler


LOWERING_STATS = {"variables": 0}  # variables kept out of stack slots (for the tests)
KernelCompiler = _kernel_compiler()
COMPILED = {"cache": True, "pipeline_class": KernelCompiler}  # every kernel of gear_env and controllers.kernel
# ``_nrt=False`` (numba's switch for its reference-counting runtime, underscored but long-standing):
# these kernels allocate nothing, so no reference counting is emitted for the arrays they touch.
KERNEL = {**COMPILED, "_nrt": False}
CALLEE = {**KERNEL, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}


def compiled_entry(dispatcher, *args):
    """The compiled entry of ``dispatcher`` for the numba types of ``args`` (compiled, or loaded from
    the cache, now if needed).

    Calling it skips numba's type dispatch on every call, which for a record of many arrays (the
    plant's: 24) is most of a Python call's cost (``env.step``: 4.0 of 7.0 us). The caller must pass
    arguments of exactly these types: for arrays the same dtype (native byte order), dimensions
    and layout, writeable.
    """
    import numba

    return dispatcher.compile(tuple(numba.typeof(a) for a in args))


# -- cache freshness ---------------------------------------------------------------------------
# numba keys a cached kernel on its own source file only. The kernels here inline functions and
# constants of other modules (the filter kernel's parts, the plant's parameter layout), so an edit
# of such a module would leave the kernels that inline it stale in the cache, silently. Their
# locator therefore stamps a cache entry with the contents of every module of the kernels' packages.
_KERNEL_PACKAGES = (Path(__file__).resolve().parent, Path(__file__).resolve().parent.parent / "controllers" / "kernel")


def _in_kernel_packages(py_file: str) -> bool:
    return Path(py_file).resolve().parent in _KERNEL_PACKAGES


@functools.lru_cache(maxsize=8)
def _digest(stats: tuple) -> bytes:
    h = hashlib.sha256()
    for path, _, _ in stats:
        h.update(path.encode())
        h.update(Path(path).read_bytes())
    return h.digest()


def sources_digest() -> bytes:
    """SHA-256 over the modules of the kernels' packages (``gear_env``, ``controllers/kernel``)."""
    files = sorted(str(f) for d in _KERNEL_PACKAGES for f in d.glob("*.py"))
    return _digest(tuple((f, (s := os.stat(f)).st_mtime_ns, s.st_size) for f in files))


def _install_locator() -> None:
    """Put :class:`KernelCacheLocator` first among numba's cache locators (no-op on a numba without them)."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    base = getattr(caching, "_CacheLocator", None)
    if impl is None or base is None or not isinstance(getattr(impl, "_locator_classes", None), list):
        return  # another numba's internals: its own per-file stamps

    class KernelCacheLocator(base):
        """numba's own locator for a kernel of these packages, stamped also with :func:`sources_digest`."""

        def __init__(self, inner) -> None:
            self._inner = inner

        def ensure_cache_path(self):
            return self._inner.ensure_cache_path()

        def get_cache_path(self):
            return self._inner.get_cache_path()

        def get_source_stamp(self):
            return (self._inner.get_source_stamp(), sources_digest())

        def get_disambiguator(self):
            return self._inner.get_disambiguator()

        @classmethod
        def from_function(cls, py_func, py_file):
            if not _in_kernel_packages(py_file):
                return None
            for other in impl._locator_classes:
                inner = None if other is cls else other.from_function(py_func, py_file)
                if inner is not None:
                    return cls(inner)
            return None

    if not any(c.__name__ == "KernelCacheLocator" for c in impl._locator_classes):
        impl._locator_classes.insert(0, KernelCacheLocator)


_install_locator()
