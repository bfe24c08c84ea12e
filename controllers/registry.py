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


def make(name: str, *, preset: str | None = None, **kwargs: Any) -> Any:
    """Build the controller registered as ``name`` with keyword arguments ``kwargs``.

    ``preset`` (e.g. ``"standard"``, see :mod:`controllers.presets`): start from the settings
    tuned for the excitation frequency of ``kwargs["env"]``; explicit ``kwargs`` override them.
    """
    _load_optional()
    if name not in _REGISTRY:
        raise ValueError(f"unknown controller {name!r}; registered: {sorted(_REGISTRY)}")
    if preset is not None:
        from .presets import preset_kwargs

        env = kwargs.get("env")
        if env is None or not hasattr(env, "unwrapped"):
            raise ValueError("a preset is chosen by the env's excitation frequency: pass env=")
        kwargs = {**preset_kwargs(name, env.unwrapped.excitation_frequency, preset), **kwargs}
    return _REGISTRY[name](**kwargs)


def _load_optional() -> None:
    # the RL wrapper registers itself without importing torch; see controllers/rl
    try:
        import controllers.rl  # noqa: F401
    except ImportError:
        pass
