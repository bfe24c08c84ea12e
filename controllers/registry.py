"""Name -> controller factory registry: ``controllers.make("vsmfxlms", env=env, step_size=1e-3)``."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["register", "make", "available"]

_REGISTRY: dict[str, Callable[..., Any]] = {}


def register(name: str, factory: Callable[..., Any]) -> None:
    """Register ``factory(**kwargs) -> controller`` under ``name`` (a later call replaces it)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"controller name must be a non-empty string, got {name!r}")
    _REGISTRY[name] = factory


def available() -> list[str]:
    """Registered controller names."""
    _load_optional()
    return sorted(_REGISTRY)


def make(name: str, **kwargs: Any) -> Any:
    """Build the controller registered as ``name`` with keyword arguments ``kwargs``."""
    _load_optional()
    if name not in _REGISTRY:
        raise ValueError(f"unknown controller {name!r}; registered: {sorted(_REGISTRY)}")
    return _REGISTRY[name](**kwargs)


def _load_optional() -> None:
    # the RL wrapper registers itself without importing torch; see controllers/rl
    try:
        import controllers.rl  # noqa: F401
    except ImportError:
        pass
