"""Name -> controller factory registry: ``controllers.make("vsmfxlms", env=env, step_size=1e-3)``.

Registration is one-way: ``controllers/__init__`` registers the adaptive filters, plug-ins call
:func:`register`, and factories whose import is expensive (the RL baseline imports torch when a
model is built) are named in :data:`LAZY_FACTORIES` as ``"module:attribute"`` and imported on the
first :func:`make` of that name. Nothing registered here imports this module back.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__all__ = ["register", "make", "available", "LAZY_FACTORIES"]

_REGISTRY: dict[str, Callable[..., Any]] = {}

LAZY_FACTORIES: dict[str, str] = {
    "rl": "controllers.rl.policy:make_rl_controller",
}


def register(name: str, factory: Callable[..., Any]) -> None:
    """Register ``factory(**kwargs) -> controller`` under ``name`` (a later call replaces it)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"controller name must be a non-empty string, got {name!r}")
    if not callable(factory):
        raise ValueError(f"the factory of {name!r} must be callable, got {type(factory).__name__}")
    _REGISTRY[name] = factory


def available() -> list[str]:
    """Registered controller names (the lazy ones included; nothing is imported)."""
    return sorted(set(_REGISTRY) | set(LAZY_FACTORIES))


def _factory(name: str) -> Callable[..., Any]:
    if name in _REGISTRY:
        return _REGISTRY[name]
    if name not in LAZY_FACTORIES:
        raise ValueError(f"unknown controller {name!r}; registered: {available()}")
    module, attr = LAZY_FACTORIES[name].split(":")
    factory = getattr(importlib.import_module(module), attr)
    _REGISTRY[name] = factory
    return factory


def make(name: str, *, preset: str | None = None, **kwargs: Any) -> Any:
    """Build the controller registered as ``name`` with keyword arguments ``kwargs``.

    ``preset`` (e.g. ``"standard"``, see :mod:`controllers.presets`): start from the settings
    tuned for the excitation frequency of ``kwargs["env"]``; explicit ``kwargs`` override them.
    """
    factory = _factory(name)
    if preset is not None:
        from .presets import preset_kwargs

        env = kwargs.get("env")
        if env is None or not hasattr(env, "unwrapped"):
            raise ValueError("a preset is chosen by the env's excitation frequency: pass env=")
        kwargs = {**preset_kwargs(name, env.unwrapped.excitation_frequency, preset), **kwargs}
    return factory(**kwargs)
