"""Compile options shared by the plant's numba kernels.

Every kernel is cached on disk (``cache=True``). A kernel that only other kernels call
(never Python) is compiled with :data:`CALLEE`: numba then builds neither its Python entry
wrapper (unboxing every argument: for the plant record, 25 arrays) nor its C-callable one,
which is a large part of a cold first call's compile time (``benchmarks/cold_compile.py``).
Such a kernel cannot be called from Python; tests reach it through ``.py_func`` or a caller.
"""

from __future__ import annotations

__all__ = ["KERNEL", "CALLEE"]

# ``_nrt=False`` (numba's switch for its reference-counting runtime, underscored but long-standing):
# these kernels allocate nothing, so no reference counting is emitted for the arrays they touch.
KERNEL = {"cache": True, "_nrt": False}
CALLEE = {**KERNEL, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}
