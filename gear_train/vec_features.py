"""The training view of the batched env: ``gear-train --vec-env batched --n-envs N``.

:func:`batched_venv` builds :class:`gear_train.vec_env.GearVecEnv` (all N gears in one
compiled call, ``TimeLimit`` at ``max_episode_steps`` inside it) and wraps it in
:class:`FeatureVecEnv`, which does for every row what
:class:`gear_train.envs.GearFeatureWrapper` does for one env (the same
:class:`~controllers.rl.features.FeatureBuilder`, action scaling, velocity-feedback base and
shaped reward), then ``VecMonitor`` for the episode statistics. Seed for seed it gives the
observations and rewards of the ``DummyVecEnv`` path (``make_vec_env`` over
:func:`gear_train.envs.make_env`; ``tests/test_rl_batched.py``). One excitation
frequency: the rows of a batch share the env's settings (no ``speed_range``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor

from controllers.rl.features import FeatureBuilder, FeatureConfig, VelocityBase, env_action, tachometer

from .envs import shaped_reward
from .vec_env import GearVecEnv

__all__ = ["FeatureVecEnv", "batched_venv"]


class FeatureVecEnv(VecEnvWrapper):
    """Features, scaled actions and shaped rewards of every row of a :class:`GearVecEnv`."""

    def __init__(self, venv: GearVecEnv, config: FeatureConfig) -> None:
        base = venv.envs[0]
        k, j = len(base.sensors), len(base.actuators)
        self.config = config
        self.builders = [FeatureBuilder(config, k, j, base.sensors) for _ in range(venv.num_envs)]
        obs_space = self.builders[0].observation_space()
        act_space = spaces.Box(-1.0, 1.0, (j,), dtype=np.float32)
        super().__init__(venv, observation_space=obs_space, action_space=act_space)
        self.velocity_base = VelocityBase(base, config) if config.residual else None
        self.speed = tachometer(base)
        self._policy_actions = np.zeros((venv.num_envs, j))

    def reset(self) -> np.ndarray:
        raw = self.venv.reset()
        return np.stack([fb.reset(r, self.speed) for fb, r in zip(self.builders, raw, strict=True)])

    def step_async(self, actions: np.ndarray) -> None:
        a = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1), -1.0, 1.0)
        self._policy_actions = a
        vb = self.velocity_base
        env_actions = [env_action(self.config, a[i], None if vb is None else vb(fb.sensors)) for i, fb in self._rows()]
        self.venv.step_async(np.stack(env_actions))

    def _rows(self):
        return enumerate(self.builders)

    def step_wait(self):
        raw, env_rewards, dones, infos = self.venv.step_wait()
        a = self._policy_actions
        rewards = shaped_reward(self.config, env_rewards.astype(np.float64), a).astype(np.float32)
        obs = np.empty((self.num_envs, *self.observation_space.shape), dtype=np.float32)
        for i, fb in self._rows():
            info: dict[str, Any] = infos[i]
            info["env_reward"] = float(env_rewards[i])
            if dones[i]:  # the last observation through the ended episode's history, then a fresh one
                last = info["terminal_observation"]
                info["raw_obs"] = last
                info["terminal_observation"] = fb.step(last, a[i])
                obs[i] = fb.reset(raw[i], self.speed)
            else:
                info["raw_obs"] = raw[i]
                obs[i] = fb.step(raw[i], a[i])
        return obs, rewards, dones, infos


def batched_venv(
    frequencies: list[float],
    n_envs: int,
    trainer: dict[str, Any],
    seed: int,
    monitor_dir: str | Path | None = None,
) -> VecMonitor:
    """The batched training ``VecEnv`` of ``gear-train`` (module docstring), seeded like ``make_vec_env``."""
    if len(frequencies) != 1 or trainer.get("speed_range") is not None:
        raise ValueError(
            "--vec-env batched runs one excitation frequency (the rows share the env's settings): "
            "give one --frequencies value and no speed_range"
        )
    venv = GearVecEnv(
        n_envs,
        excitation_frequency=float(frequencies[0]),
        max_episode_steps=int(trainer["max_episode_steps"]),
        **trainer["env_kwargs"],
    )
    venv.seed(seed)
    wrapped = FeatureVecEnv(venv, FeatureConfig.from_dict(trainer["features"]))
    filename = None
    if monitor_dir is not None:
        filename = str(Path(monitor_dir) / "batched")
    return VecMonitor(wrapped, filename=filename)
