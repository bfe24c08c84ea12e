"""The features of every row of a vector env at once, for the batched ARS (:mod:`gear_train.ars`).

:class:`BatchFeatures` is :class:`controllers.rl.features.FeatureBuilder`'s arithmetic vectorised over the
rows (``tests/test_rl_ars.py`` checks them equal), the tracked lines included (the same
:class:`controllers.rl.lines.LineTracker`, one row per candidate).
"""

from __future__ import annotations

import numpy as np

from controllers.rl.features import (
    SPEED_CENTRE,
    SPEED_HALF_RANGE,
    FeatureConfig,
    VelocityBase,
    band_weights,
    line_scale,
    line_sensor_index,
)
from controllers.rl.lines import LineTracker
from gear_env.vector import GearVibrationVectorEnv

__all__ = ["BatchFeatures"]


class BatchFeatures:
    """``FeatureBuilder``'s features of every row of a vector env: at its fixed speed, or, after
    :meth:`set_speed`, at the tachometer's speed now (a scheduled speed, as ``RLController`` reads it)."""

    def __init__(self, config: FeatureConfig, venv: GearVibrationVectorEnv) -> None:
        base = venv.envs[0]
        self.config, self.n = config, venv.num_envs
        self.k, self.j = len(base.sensors), len(base.actuators)
        self.observe_speed = bool(base.config.observe_speed)
        self.omega = np.full(self.n, float(base.excitation_frequency))
        self.h = np.arange(1, config.harmonics + 1, dtype=np.float64)
        self.velocity_base = VelocityBase(base, config) if config.residual else None
        self.coefficient = None if self.velocity_base is None else np.full(self.n, self.velocity_base.coefficient)
        self.errors = np.zeros((self.n, config.error_history, self.k))
        self.actions = np.zeros((self.n, config.action_history, self.j))
        self.sensors = np.zeros((2, self.n, self.k))  # raw sensor values at n and n - 1
        self.line_index = line_sensor_index(config, self.k, base.sensors)
        self.lines = LineTracker(self.n, self.line_index.size, config.line_orders, config.line_periods)

    def set_speed(self, speed: np.ndarray, sample_time: np.ndarray) -> None:
        """Every row's tachometer speed now and last sample time (s): the speed feature and the base's gain."""
        self.omega = np.asarray(speed, dtype=np.float64).copy()
        vb = self.velocity_base
        if vb is not None:
            self.coefficient = vb.coefficient_at(self.config.gain_at(self.omega), np.asarray(sample_time, float))

    def _scaled(self, obs: np.ndarray) -> np.ndarray:
        c = self.config
        return np.clip(obs[:, : self.k] / c.error_scale, -c.error_clip, c.error_clip)

    def reset(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        self.errors[:] = self._scaled(obs)[:, None, :]
        self.actions[:] = 0.0
        self.sensors[:] = obs[None, :, : self.k]
        self.lines.reset()
        self._track(obs)
        return self._features(obs)

    def step(self, obs: np.ndarray, policy_actions: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        self.sensors[1] = self.sensors[0]
        self.sensors[0] = obs[:, : self.k]
        if self.config.error_history:
            self.errors[:, 1:] = self.errors[:, :-1]
            self.errors[:, 0] = self._scaled(obs)
        if self.config.action_history:
            self.actions[:, 1:] = self.actions[:, :-1]
            self.actions[:, 0] = np.clip(policy_actions, -1.0, 1.0)
        self._track(obs)
        return self._features(obs)

    def _phase(self, obs: np.ndarray) -> np.ndarray:
        return np.arctan2(obs[:, self.k], obs[:, self.k + 1])

    def _track(self, obs: np.ndarray) -> None:
        if self.config.line_orders:
            self.lines.update(obs[:, self.line_index] / line_scale(self.config), self._phase(obs))

    def _features(self, obs: np.ndarray) -> np.ndarray:
        c = self.config
        phase = self._phase(obs)
        phi = phase[:, None] * self.h
        refs = np.empty((self.n, 2 * c.harmonics))
        refs[:, 0::2], refs[:, 1::2] = np.sin(phi), np.cos(phi)
        omega = obs[:, -1] if self.observe_speed else self.omega
        if c.speed_bands:
            refs = (band_weights(c, omega)[:, :, None] * refs[:, None, :]).reshape(self.n, -1)
        parts = [refs, self.errors.reshape(self.n, -1), self.actions.reshape(self.n, -1)]
        if c.line_orders:
            lines = np.clip(self.lines.features(phase), -c.error_clip, c.error_clip)
            if c.speed_bands:
                lines = (band_weights(c, omega)[:, :, None] * lines[:, None, :]).reshape(self.n, -1)
            parts.append(lines)
        if c.speed:
            parts.append(((omega - SPEED_CENTRE) / SPEED_HALF_RANGE)[:, None])
        return np.concatenate(parts, axis=1).astype(np.float32)

    def env_actions(self, policy_actions: np.ndarray) -> np.ndarray:
        """``controllers.rl.features.env_action`` of every row (the velocity-feedback base from the last two
        samples)."""
        a = self.config.action_scale * np.clip(np.asarray(policy_actions, dtype=np.float64), -1.0, 1.0)
        vb = self.velocity_base
        if vb is not None:
            c = self.coefficient[:, None]
            a = np.clip(a - c * (self.sensors[0][:, vb.index] - self.sensors[1][:, vb.index]), -1.0, 1.0)
        return a.astype(np.float32)
