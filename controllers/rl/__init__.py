"""Reinforcement-learning baseline: stable-baselines3 (SAC default, TD3, PPO) on GearVibration-v0.

The controller ``"rl"`` is listed by :data:`controllers.registry.LAZY_FACTORIES`;
``controllers.make("rl", env=env, model_path=None)`` imports
:func:`controllers.rl.policy.make_rl_controller`, which imports stable-baselines3 and loads the
shipped model (or ``model_path``). Train with the console script ``gear-train``
(:mod:`controllers.rl.train`); the observation pipeline is in :mod:`controllers.rl.wrappers`.

Loading a model file executes pickled code: load only trusted files.
"""

from __future__ import annotations

from .policy import make_rl_controller

__all__ = ["make_rl_controller"]
