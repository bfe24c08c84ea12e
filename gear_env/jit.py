"""Compile options and the compiler of the numba kernels of ``gear_env`` and ``controllers.kernel``.

Every kernel that Python calls is cached on disk (``cache=True``). A kernel that only other
kernels call (never Python) is compiled with :data:`CALLEE`: numba then builds neither its
Python entry wrapper (unboxing every argument: for the plant record, 25 arrays) nor its
C-callable one, and its code goes only into its callers' (:class:`CalleeCompiler`): numba
otherwise optimises and translates to machine code every kernel's module on its own and then
again inside each caller's module, which links it in. Such a kernel is not cached either (its
callers' cache entries hold its code) and cannot be called from Python; tests reach it through
``.py_func`` or a caller. :data:`OPTIMISED_CALLEE` is the same except that its module is
optimised on its own first, as numba does, and then again inside its callers': slower to
compile, and for some code (the filter's adaptation stage) faster to run. Both are a large part
of a cold first call's compile time (``benchmarks/cold_compile.py``). Code compiled with
fast-math flags rounds according to the order in which LLVM optimises it, so moving a kernel
between the two changes its results at round-off level.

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
the results are the same (``tests/test_kernel_compile.py``). Its flags compare faster than
numba's (:class:`KernelFlags`). LLVM optimises the kernels' IR as numba has it except in two
ways (:func:`_kernel_library`): non-trivial loop unswitching is off (:data:`LLVM_OPTIONS`, set
only while a kernel is optimised, then restored), and a kernel without reference counting
(``_nrt=False``) gets numba's full module pipeline once, without the cheaper run before it.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
from pathlib import Path

__all__ = [
    "COMPILED",
    "KERNEL",
    "CALLEE",
    "OPTIMISED_CALLEE",
    "KernelCompiler",
    "CalleeCompiler",
    "KernelFlags",
    "LLVM_OPTIONS",
    "kernel_llvm_options",
    "register_variables",
    "compiled_entry",
    "sources_digest",
]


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
        return compiler.Compiler, compiler.Compiler, compiler.Compiler, compiler.Flags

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

        def run_pass(self, state):
            if state.library is None and _scopes_options(state.targetctx.codegen()):
                single_pass = not state.flags.nrt
                state.library = _new_library(state, functools.partial(_kernel_library, single_pass=single_pass))
            return super().run_pass(state)

    class KernelFlags(compiler.Flags):
        """numba's compile flags, compared fast: typing an ``@overload``-ed call (an array ``getitem``,
        about 20 000 of a cold first call) looks its implementation up under the compile's flags,
        and numba's own ``__hash__`` / ``__eq__`` evaluate all 40 options each time."""

        __slots__ = ()

        def __hash__(self):
            return _FLAGS_HASH  # numba's own: the options' names only

        def __eq__(self, other):  # numba's (all options' values equal), over the options set in either
            if self is other:
                return True
            if type(other) not in (compiler.Flags, KernelFlags):
                return super().__eq__(other)
            mine, theirs, options = self._values, other._values, self.options
            if mine == theirs:
                return True
            default = {k: options[k].default for k in mine.keys() | theirs}
            return all(mine.get(k, d) == theirs.get(k, d) for k, d in default.items())

    _FLAGS_HASH = hash(tuple(sorted(compiler.Flags.options)))

    class KernelCompiler(compiler.CompilerBase):
        """numba's nopython pipeline with :class:`KernelLowering` in place of its native lowering."""

        lowering_pass = KernelLowering

        def __init__(self, typingctx, targetctx, library, args, return_type, flags, locals):
            super().__init__(typingctx, targetctx, library, args, return_type, KernelFlags(flags), locals)

        def define_pipelines(self):
            pm = compiler.DefaultPassBuilder.define_nopython_pipeline(self.state)
            pm.passes = [(self.lowering_pass if p is native else p, d) for p, d in pm.passes]
            pm.finalize()
            return [pm]

    def callee_compiler(optimise: bool):
        @register_pass(mutates_CFG=True, analysis_only=False)
        class CalleeLowering(KernelLowering):
            _name = "gear_callee_lowering" + ("_optimised" if optimise else "")

            def run_pass(self, state):
                if state.library is None and _links_only(state.targetctx.codegen()):
                    state.library = _new_library(state, functools.partial(_linked_only_library, optimise=optimise))
                return super().run_pass(state)

        class CalleeCompiler(KernelCompiler):
            """:class:`KernelCompiler` for a kernel that only other kernels call (:data:`CALLEE`)."""

            lowering_pass = CalleeLowering

        return CalleeCompiler

    return KernelCompiler, callee_compiler(False), callee_compiler(True), KernelFlags


def _new_library(state, library_class):
    """A code library for the kernel being lowered, as numba's lowering makes one, of class
    ``library_class(numba's class)``."""
    library = state.targetctx.codegen().create_library(state.func_id.func_qualname)
    library.enable_object_caching()
    library.__class__ = library_class(type(library))
    return library


# LLVM options set while a kernel's IR is optimised, with the values to restore after (LLVM's
# defaults). Non-trivial loop unswitching (threshold 1: off) clones a loop for a loop-invariant
# condition: in the closed loop (one loop over every stage's inner loops, whose branches on the
# configuration's switches are all loop-invariant) it multiplied the code that LLVM then
# optimises and translates: 10 % of a cold first call's instructions (callgrind: 74.1 -> 66.9 G,
# benchmarks/cold_compile.py); without it the closed loop runs as fast (benchmarks/controller_speed.py,
# the same ratios to the plant within this machine's noise). Only for LLVM versions
# that have the option with this default: an unknown option would end the process.
# llvmlite cannot read an option back, so a value a user set for it is replaced by the default.
LLVM_OPTIONS = {"unswitch-threshold": ("1", "50")}
_LLVM_OPTION_VERSIONS = range(14, 23)


@contextlib.contextmanager
def kernel_llvm_options():
    """:data:`LLVM_OPTIONS` in force (numba's compiler lock makes this the only compile running)."""
    import llvmlite.binding as ll

    if ll.llvm_version_info[0] not in _LLVM_OPTION_VERSIONS:
        yield
        return
    for name, (value, _) in LLVM_OPTIONS.items():
        ll.set_option("gear_env", f"-{name}={value}")
    try:
        yield
    finally:
        for name, (_, default) in LLVM_OPTIONS.items():
            ll.set_option("gear_env", f"-{name}={default}")


def _has_internals(codegen, library_methods, codegen_methods) -> bool:
    """Whether numba's ``codegen`` and its library class have the internals named (this module
    replaces them; on a numba without them the kernels compile numba's own way)."""
    base = getattr(codegen, "_library_class", None)
    return (
        base is not None
        and all(hasattr(base, n) for n in library_methods)
        and all(hasattr(codegen, n) for n in codegen_methods)
    )


def _scopes_options(codegen) -> bool:
    """Whether :func:`_kernel_library` can wrap ``codegen``'s libraries."""
    return _has_internals(codegen, ("_optimize_final_module", "_optimize_functions"), ("_module_pass_manager",))


@functools.lru_cache(maxsize=8)
def _kernel_library(base, single_pass: bool):
    """``base`` (numba's code library class), optimising under :func:`kernel_llvm_options`.

    numba optimises a module twice: a cheaper pipeline first, so that inlining brings the
    reference-count operations into one function for its pruning, then the full one. With
    ``single_pass`` (a kernel without reference counting, ``_nrt=False``) only the full one
    runs: the first changes nothing then (the same machine code, ``tests/test_kernel_compile.py``).
    """

    class KernelLibrary(base):
        """numba's library; its IR optimised with :data:`LLVM_OPTIONS` (and, for kernels without
        reference counting, by numba's full pipeline only)."""

        def _optimize_functions(self, ll_module):
            with kernel_llvm_options():
                super()._optimize_functions(ll_module)

        def _optimize_final_module(self):
            with kernel_llvm_options():
                if not single_pass:
                    super()._optimize_final_module()
                    return
                mpm, mpb = self._codegen._module_pass_manager()
                timings = getattr(self, "_recorded_timings", None)  # NUMBA_LLVM_PASS_TIMINGS's record
                with contextlib.nullcontext() if timings is None else timings.record("Module passes", mpb):
                    mpm.run(self._final_module, mpb)

    return KernelLibrary


def _links_only(codegen) -> bool:
    """Whether :func:`_linked_only_library` can replace ``codegen``'s libraries' finalisation."""
    need = ("_finalize_final_module", "_finalize_dynamic_globals", "_verify_declare_only_symbols")
    return _scopes_options(codegen) and _has_internals(codegen, need, ("_add_module",))


@functools.lru_cache(maxsize=8)
def _linked_only_library(base, optimise: bool):
    """``base`` (numba's code library class), for a kernel whose code is only linked into callers'.

    Its final module gets no machine code (the callers' modules, which link it in, do) and, unless
    ``optimise``, no module optimisation (the callers' optimise it, after inlining it).
    """
    import llvmlite.binding as ll

    class LinkedOnlyLibrary(_kernel_library(base, single_pass=True)):  # CALLEE: no reference counting
        """numba's library, finalised without machine code (and, unless ``optimise``, unoptimised)."""

        def _optimize_final_module(self):
            if optimise:
                super()._optimize_final_module()
            else:
                LOWERING_STATS["unoptimised_modules"] += 1

        def _finalize_final_module(self):
            self._finalize_dynamic_globals()
            self._verify_declare_only_symbols()
            # numba stores the function's environment in its global (set_env): that global alone
            env = [g.name for g in self._final_module.global_variables if g.name.startswith("_ZN08NumbaEnv")]
            self._codegen._add_module(ll.parse_assembly("".join(f'@"{n}" = common global i8* null\n' for n in env)))
            self._finalized = True

    return LinkedOnlyLibrary


# for the tests: variables kept out of stack slots; callee modules finalised without optimisation
LOWERING_STATS = {"variables": 0, "unoptimised_modules": 0}
KernelCompiler, CalleeCompiler, OptimisedCalleeCompiler, KernelFlags = _kernel_compiler()
COMPILED = {"cache": True, "pipeline_class": KernelCompiler}  # every kernel of gear_env and controllers.kernel
# ``_nrt=False`` (numba's switch for its reference-counting runtime, underscored but long-standing):
# these kernels allocate nothing, so no reference counting is emitted for the arrays they touch.
KERNEL = {**COMPILED, "_nrt": False}
CALLEE = {
    **KERNEL,
    "cache": False,  # its callers' cache entries hold its code
    "pipeline_class": CalleeCompiler,
    "no_cpython_wrapper": True,
    "no_cfunc_wrapper": True,
}
OPTIMISED_CALLEE = {**CALLEE, "pipeline_class": OptimisedCalleeCompiler}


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
