"""Compile options shared by the plant's numba kernels.

Every kernel is cached on disk (``cache=True``). A kernel that only other kernels call
(never Python) is compiled with :data:`CALLEE`: numba then builds neither its Python entry
wrapper (unboxing every argument: for the plant record, 25 arrays) nor its C-callable one,
which is a large part of a cold first call's compile time (``benchmarks/cold_compile.py``).
Such a kernel cannot be called from Python; tests reach it through ``.py_func`` or a caller.
"""

from __future__ import annotations

__all__ = ["KERNEL", "CALLEE", "compiled_entry"]

# ``_nrt=False`` (numba's switch for its reference-counting runtime, underscored but long-standing):
# these kernels allocate nothing, so no reference counting is emitted for the arrays they touch.
KERNEL = {"cache": True, "_nrt": False}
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
