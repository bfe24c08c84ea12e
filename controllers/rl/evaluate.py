"""Error-RMS reduction of a controller on a standard episode, through ``controllers.run_episode``.

``reduction_db = 20 log10(rms_controlled / rms_uncontrolled)`` of the AC part (mean removed
per sensor) of the sensor signals over the final ``window`` samples of an ``n_samples``
episode; "uncontrolled" is the same episode (same frequency and seed) with zero action.
Negative is better. ``reduction_db`` pools all error sensors (the quantity the env's reward
penalises); ``reduction_db_per_sensor`` gives each (``y1`` is the paper's ``q2``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..base import Controller
from ..evaluation import EpisodeRecord, run_episode

__all__ = ["ZeroAction", "error_rms_reduction", "rms_reduction_db"]


class ZeroAction(Controller):
    """No control: action 0 (the uncontrolled reference episode)."""

    name = "zero"

    def _predict(self, observation: np.ndarray) -> np.ndarray:
        return np.zeros(self.n_actions)


def _ac_window(rec: EpisodeRecord, window: int) -> np.ndarray:
    e = rec.observations[-window:].astype(np.float64)
    return e - e.mean(axis=0)


def rms_reduction_db(controlled: EpisodeRecord, uncontrolled: EpisodeRecord, window: int) -> dict[str, Any]:
    """Compare two records of the same episode over their final ``window`` samples."""
    if not isinstance(window, (int, np.integer)) or window < 2:
        raise ValueError(f"window = {window!r} is invalid: it must be an integer >= 2")
    if uncontrolled.n_done < window:
        raise ValueError(f"the uncontrolled record has {uncontrolled.n_done} samples < window {window}")
    eu = _ac_window(uncontrolled, window)
    rms_u = float(np.sqrt(np.mean(eu**2)))
    rms_u_k = np.sqrt(np.mean(eu**2, axis=0))
    out: dict[str, Any] = {"window": int(window), "rms_uncontrolled": rms_u,
                           "rms_uncontrolled_per_sensor": rms_u_k.tolist(), "diverged": bool(controlled.diverged),
                           "n_done": controlled.n_done}
    if controlled.diverged or controlled.n_done < window:
        out.update(rms_controlled=math.nan, rms_controlled_per_sensor=[math.nan] * len(rms_u_k),
                   reduction_db=math.nan, reduction_db_per_sensor=[math.nan] * len(rms_u_k),
                   force_rms_N=math.nan)
        return out
    ec = _ac_window(controlled, window)
    rms_c = float(np.sqrt(np.mean(ec**2)))
    rms_c_k = np.sqrt(np.mean(ec**2, axis=0))
    f = controlled.forces[-window:]
    out.update(rms_controlled=rms_c, rms_controlled_per_sensor=rms_c_k.tolist(),
               reduction_db=float(20 * np.log10(rms_c / rms_u)),
               reduction_db_per_sensor=(20 * np.log10(rms_c_k / rms_u_k)).tolist(),
               force_rms_N=np.sqrt(np.mean(f**2, axis=0)).tolist())
    return out


def error_rms_reduction(policy, frequency: float, seed: int = 0, n_samples: int = 8000, window: int = 2000,
                        env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run ``policy`` and the zero action on the episode ``(frequency, seed)``; compare the final window."""
    import gymnasium as gym

    import gear_env  # noqa: F401

    env = gym.make("GearVibration-v0", excitation_frequency=float(frequency), max_episode_steps=int(n_samples),
                   **(env_kwargs or {}))
    try:
        ctrl = run_episode(policy, env, int(n_samples), seed)
        unctrl = run_episode(ZeroAction(len(env.unwrapped.actuators)), env, int(n_samples), seed)
    finally:
        env.close()
    out = {"frequency": float(frequency), "seed": seed, "n_samples": int(n_samples), "wall_s": ctrl.wall_s}
    out.update(rms_reduction_db(ctrl, unctrl, int(window)))
    return out
