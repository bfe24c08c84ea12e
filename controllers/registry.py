"""Name -> controller factory registry: ``controllers.make("vsmfxlms", env=env, beta=1e-3)``.

Registration is one-way: ``controllers/__init__`` registers the adaptive filters, plug-ins call
:func:`register`, and factories whose import is expensive (the RL baseline imports torch when a
model is built) are named in :data:`LAZY_FACTORIES` as ``"module:attribute"`` and imported on the
first :func:`make` of that name. Nothing registered here imports this module back.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable
from typing import Any

from .presets import PRESETS, TUNED_TOLERANCE, nearest_preset_kwargs, preset_frequencies, rig_preset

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


_DEFAULT_PRESET = "standard"
_UNSET: Any = object()


def make(name: str, *, preset: str | None = _UNSET, **kwargs: Any) -> Any:
    """Build the controller registered as ``name`` with keyword arguments ``kwargs``.

    ``preset`` (see :mod:`controllers.presets`): start from the settings of that preset at the
    tuned frequency nearest to the excitation frequency of ``kwargs["env"]`` (a ``UserWarning``
    when it is farther than ``presets.TUNED_TOLERANCE``). Default: ``"standard"`` when an
    ``env`` is given (``"realistic"`` when it is the realistic rig, :func:`gear_env.rig.rig_of`), for the
    controllers it covers (the others, e.g. ``none`` and ``rl``,
    are built as before); ``"paper"``: the paper's literal step sizes; ``None``: the bare
    class defaults. A preset's keys act as class defaults under ``kwargs``: a keyword overrides
    a preset key, a preset key that no longer applies is dropped, and a keyword that does
    not apply raises (:meth:`controllers.settings.ControllerSettings.from_flat`).

    A controller built with ``env`` is bound to it (:meth:`controllers.base.Controller.bind`):
    it resets its state when that env resets.
    """
    controller = _make(name, preset, kwargs)
    bind = getattr(controller, "bind", None)
    if kwargs.get("env") is not None and callable(bind):  # reset with its env (controllers.base)
        bind(kwargs["env"])
    return controller


def _make(name: str, preset: Any, kwargs: dict[str, Any]) -> Any:
    """The controller of :func:`make` (the preset rule), not yet bound to its env."""
    factory = _factory(name)
    env = kwargs.get("env")
    if preset is _UNSET:
        preset = _env_preset(env) if env is not None else None
        if preset is not None and name not in PRESETS[preset]:
            preset = None
    if preset is None:
        return factory(**kwargs)
    if env is None or not hasattr(env, "unwrapped"):
        raise ValueError("a preset is chosen by the env's excitation frequency: pass env= (or preset=None)")
    tuned = _preset_settings(name, env.unwrapped.excitation_frequency, preset)
    layered = getattr(factory, "from_preset", None)
    if layered is None:  # a plain factory: its keywords always apply
        return factory(**{**tuned, **kwargs})
    return layered(tuned, **kwargs)


def _env_preset(env: Any) -> str:
    """The default preset of ``env``: ``"realistic"`` on the realistic rig (:func:`gear_env.rig.rig_of`), else
    ``"standard"``."""
    config = getattr(getattr(env, "unwrapped", None), "config", None)
    if config is None:
        return _DEFAULT_PRESET
    from gear_env.rig import rig_of

    return rig_preset(rig_of(config))


def _preset_settings(name: str, frequency: float, preset: str) -> dict[str, Any]:
    """The preset's settings of ``name`` nearest to ``frequency``; warns when off the tuned grid."""
    tuned, at = nearest_preset_kwargs(name, frequency, preset)
    if at is not None and abs(at - frequency) > TUNED_TOLERANCE:
        warnings.warn(
            f"controllers.make({name!r}): preset {preset!r} is tuned at Omega = "
            f"{list(preset_frequencies(name, preset))}; the env's excitation_frequency = {frequency:g} is "
            f"{abs(at - frequency):.3g} from the nearest ({at:g}), whose settings are used. Tune them "
            "for this frequency (benchmarks/tune_controllers.py) or pass your own (preset=None: class defaults).",
            UserWarning,
            stacklevel=4,
        )
    return tuned
