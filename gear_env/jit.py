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
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

__all__ = ["KERNEL", "CALLEE", "compiled_entry", "sources_digest"]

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
