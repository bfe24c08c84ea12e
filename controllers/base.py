"""The controller base class: the stable-baselines3 predict protocol for every controller.

Public methods do the bookkeeping, private hooks do the work (as SB3's callbacks):
subclasses implement ``_predict(observation) -> action`` and, if they keep state,
``_reset()``; adaptive filters also ``_prepare(env, seed)`` (secondary-path identification).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["Controller"]


class Controller:
    """Base class of all controllers (adaptive filters, feedback laws, learned policies).

    ``predict(observation, state=None, episode_start=None, deterministic=True)`` returns
    ``(action, state)`` like ``stable_baselines3.common.policies.BasePolicy.predict``;
    ``action`` is a float32 array in ``[-1, 1]^J``. An ``episode_start`` flag that is true
    resets the controller first.
    """

    name = "controller"

    def __init__(self, n_actions: int) -> None:
        if not isinstance(n_actions, (int, np.integer)) or n_actions < 1:
            raise ValueError(f"n_actions = {n_actions!r} is invalid: it must be a positive integer")
        self.n_actions = int(n_actions)
        self.prepared_cost: dict[str, Any] = {}

    # -- public bookkeeping ------------------------------------------------------------------
    def prepare(self, env, seed: int | None = None) -> dict[str, Any]:
        """Work needed before an episode (e.g. secondary-path identification); returns its cost."""
        self.prepared_cost = dict(self._prepare(env, seed) or {})
        return self.prepared_cost

    def reset(self) -> None:
        """Clear all state that depends on the episode (weights, buffers, histories)."""
        self._reset()

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float64)
        if obs.ndim != 1:
            raise ValueError(f"observation must be 1-D (one environment), got shape {obs.shape}")
        if episode_start is not None and bool(np.any(episode_start)) and getattr(self, "_started", False):
            self._reset()
        self._started = True
        action = np.asarray(self._predict(obs), dtype=np.float32)
        if action.shape != (self.n_actions,):
            raise RuntimeError(
                f"{type(self).__name__}._predict returned shape {action.shape}, expected ({self.n_actions},)"
            )
        return np.clip(action, -1.0, 1.0), state

    # -- hooks to override -------------------------------------------------------------------
    def _prepare(self, env, seed: int | None) -> dict[str, Any]:
        return {}

    def _reset(self) -> None:
        self._started = False

    def _predict(self, observation: np.ndarray) -> np.ndarray:
        """Abstract hook: the action for ``observation`` (every concrete controller overrides it)."""
        raise NotImplementedError(f"{type(self).__name__} must implement _predict(observation) -> action")
