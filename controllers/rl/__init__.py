"""Reinforcement-learning baseline: stable-baselines3 (SAC default, TD3, PPO) on GearVibration-v0.

``import controllers.rl`` registers the controller ``"rl"`` without importing torch;
``controllers.make("rl", env=env, model_path=None)`` then imports stable-baselines3 and loads
the shipped model (or ``model_path``). Train with the console script ``gear-train``
(:mod:`controllers.rl.train`); the observation pipeline is in :mod:`controllers.rl.wrappers`.

Loading a model file executes pickled code: load only trusted files.
"""

from __future__ import annotations

from typing import Any

from ..registry import register

__all__ = ["make_rl_controller"]


def make_rl_controller(env=None, model_path=None, **kwargs: Any):
    """Factory of ``"rl"``: an :class:`controllers.rl.policy.RLController` (imports torch now)."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as exc:
        raise ImportError("the 'rl' controller needs stable-baselines3 and torch: "
                          "pip install gear-avc[rl]") from exc
    from .policy import RLController

    return RLController(env=env, model_path=model_path, **kwargs)


register("rl", make_rl_controller)
