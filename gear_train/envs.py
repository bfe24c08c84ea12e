"""The training view of ``GearVibration-v0``: features, scaled actions, shaped reward, frequency draws.

Reward used for training (documented in the model's metadata)::

    r = reward_scale * (env_reward - effort_weight * mean_j(a_j^2)),   clipped below at -reward_clip

with the env's reward: ``gear-train`` trains on ``reward="normalised"`` (:mod:`gear_env.reward`:
bearing vibration over its uncontrolled level, a penalty on transmission error above its
uncontrolled level, a force cost; the uncontrolled gear scores -1 per step) unless
``env_kwargs`` says otherwise; the clip keeps a diverged step from wrecking the critic. With
``features.reward_sensors`` the vibration term averages those sensors only
(:class:`SensorSubsetReward`): on the realistic rig the housing accelerometers, so the reward
scores the housing acceleration and not the shaft probes the feedback reads.

:class:`GearFeatureWrapper` builds the policy's features with
:class:`controllers.rl.features.FeatureBuilder`, the code the deployed ``rl`` controller runs, so
a policy sees the same inputs in training and in deployment. It takes the feature options as
keywords too, so rl_zoo3 can apply it from a hyperparameter file (``env_wrapper``, see
``gear_train/hyperparams/``).

:class:`MultiFrequencyEnv` trains across frequencies: it holds one env per excitation
frequency (the env's frequency is fixed per instance) and picks one per episode.
:class:`StandardEpisodes` is the evaluation env of fixed ``(frequency, seed)`` episodes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from controllers.rl.features import FeatureBuilder, FeatureConfig, VelocityBase, env_action, tachometer
from controllers.rl.speed import feedback_index
from gear_env.config import check_number
from gear_env.plant import OBS_BOUND

__all__ = [
    "GearFeatureWrapper",
    "MultiFrequencyEnv",
    "StandardEpisodes",
    "SensorSubsetReward",
    "make_env",
    "shaped_reward",
]


def shaped_reward(config: FeatureConfig, env_reward, policy_action: np.ndarray):
    """The training reward (module docstring) of one step, or of a batch (``policy_action`` (N, J))."""
    a = np.asarray(policy_action, dtype=np.float64)
    effort = np.mean(a * a, axis=-1)
    return np.maximum(config.reward_scale * (env_reward - config.effort_weight * effort), -config.reward_clip)


class SensorSubsetReward:
    """The env's normalised reward with its vibration term averaged over ``names`` only::

        r = r_env + w_vib (mean_k v_k - mean_{k in names} v_k),    v_k = (e_k - m_k)^2 / s_k^2

    with ``e_k`` the observed sensors, ``m_k``, ``s_k^2`` the env's uncontrolled levels
    (``GearVibrationEnv.reward_levels``) and ``w_vib`` its first normalised weight: the env's
    transmission-error and force terms are kept as they are, and the vibration term becomes that of
    an env whose sensors are ``names`` (a diverged step: ``v_k = OBS_BOUND^2 / s_k^2``, as the env
    scores it). ``env``: a ``GearVibration-v0`` (any wrapping) whose reward is ``"normalised"``.
    Call :meth:`bind` after each reset with the env's levels (they are computed at the first one).
    """

    def __init__(self, env, names) -> None:
        base = env.unwrapped
        sensors = list(base.sensors)
        if base.config.reward != "normalised":
            raise ValueError(
                f"reward_sensors {list(names)} needs the env's reward 'normalised', not {base.config.reward!r}"
            )
        missing = [n for n in names if n not in sensors]
        if missing:
            raise ValueError(f"reward_sensors {list(names)}: {missing} are not among the env's sensors {sensors}")
        self.names = tuple(names)
        self.index = np.array([sensors.index(n) for n in names], dtype=np.int64)
        self.k = len(sensors)
        self.weight = float(base.config.normalised_reward_weights[0])
        self.mean: np.ndarray | None = None
        self.square: np.ndarray | None = None

    def bind(self, levels: np.ndarray | None) -> None:
        """Take the env's uncontrolled levels (:func:`gear_env.reward.reference_levels`)."""
        if levels is None:
            raise ValueError("the env has no normalised-reward levels yet: reset it first")
        k = self.k
        self.mean, self.square = np.asarray(levels[:k], float), np.asarray(levels[k : 2 * k], float)

    def __call__(self, obs, env_reward, diverged):
        """The reward of one step (``obs`` (n_obs,)) or of a batch (``obs`` (N, n_obs), ``diverged`` (N,))."""
        e = np.asarray(obs, dtype=np.float64)[..., : self.k]
        v = (e - self.mean) ** 2 / self.square
        v = np.where(np.asarray(diverged, dtype=bool)[..., None], OBS_BOUND * OBS_BOUND / self.square, v)
        return env_reward + self.weight * (v.mean(axis=-1) - v[..., self.index].mean(axis=-1))


class GearFeatureWrapper(gym.Wrapper):
    """Training view of ``GearVibration-v0``: features, scaled actions, shaped reward.

    ``config`` (a :class:`FeatureConfig`), or the feature options as keywords (``harmonics=4,
    velocity_gain=30000.0``, as a hyperparameter file gives them), or neither (the defaults).
    ``info["env_reward"]`` keeps the env's own reward; ``info["raw_obs"]`` the raw observation.
    """

    def __init__(self, env: gym.Env, config: FeatureConfig | None = None, **options: Any) -> None:
        super().__init__(env)
        base = env.unwrapped
        if not hasattr(base, "sensors") or not hasattr(base, "actuators"):
            raise ValueError("GearFeatureWrapper needs a GearVibration-v0 env (unwrapped has sensors/actuators)")
        if getattr(base, "harmonics", 0) < 1:
            raise ValueError("the env must have harmonics >= 1: the mesh phase is read from sin/cos(phi)")
        if config is not None and options:
            raise ValueError(f"give a FeatureConfig or feature options, not both (options {sorted(options)})")
        self.config = config if config is not None else FeatureConfig.from_dict(options)
        self.features = FeatureBuilder(self.config, len(base.sensors), len(base.actuators), base.sensors)
        self.observation_space = self.features.observation_space()
        self.action_space = spaces.Box(-1.0, 1.0, (len(base.actuators),), dtype=np.float32)
        self.velocity_base: VelocityBase | None = None
        self.sensor_reward: SensorSubsetReward | None = None
        if self.config.reward_sensors is not None:
            self.sensor_reward = SensorSubsetReward(env, self.config.reward_sensors)
        if self.config.residual:  # the feedback sensors checked now (the base is built at each reset)
            feedback_index(self.config, base.sensors, base.actuators)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        raw, info = self.env.reset(seed=seed, options=options)
        if self.config.residual:  # after the reset: the env of this episode (its speed, sample time)
            self.velocity_base = VelocityBase(self.env, self.config)
        if self.sensor_reward is not None:  # the levels of this episode's env
            self.sensor_reward.bind(self.env.unwrapped.reward_levels)
        info = dict(info)
        info["raw_obs"] = raw
        return self.features.reset(raw, tachometer(self.env)), info

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)
        vb = self.velocity_base
        b = None if vb is None else vb(self.features.sensors)
        raw, env_reward, terminated, truncated, info = self.env.step(env_action(self.config, a, b))
        r = env_reward if self.sensor_reward is None else self.sensor_reward(raw, env_reward, terminated)
        reward = shaped_reward(self.config, r, a)
        info = dict(info)
        info["env_reward"] = env_reward
        info["raw_obs"] = raw
        return self.features.step(raw, a), float(reward), terminated, truncated, info


class MultiFrequencyEnv(gym.Env):
    """One ``GearVibration-v0`` per excitation frequency; each episode runs on one drawn at reset.

    The draw uses this env's ``np_random`` (seeded by ``reset(seed=...)``), so a seeded run is
    reproducible; ``reset(options={"excitation_frequency": f})`` picks ``f`` explicitly. With
    ``speed_range = (lo, hi)`` an episode runs, with probability ``1 - standard_fraction``, at a
    speed drawn uniformly from ``[lo, hi]`` (an env made for it), else on one of ``frequencies``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        frequencies: Sequence[float],
        max_episode_steps: int,
        speed_range: Sequence[float] | None = None,
        standard_fraction: float = 0.5,
        **env_kwargs: Any,
    ) -> None:
        freqs = [float(f) for f in frequencies]
        if not freqs:
            raise ValueError("frequencies is empty: give at least one excitation frequency")
        self.frequencies = tuple(freqs)
        self.max_episode_steps = int(max_episode_steps)
        self.env_kwargs = env_kwargs
        self.envs = [self._make(f) for f in freqs]
        self.speed_range = None if speed_range is None else (float(speed_range[0]), float(speed_range[1]))
        self.standard_fraction = check_number("standard_fraction", standard_fraction, 0.0, 1.0)
        self.observation_space = self.envs[0].observation_space
        self.action_space = self.envs[0].action_space
        self._current = 0
        self._drawn: gym.Env | None = None  # the env of a drawn speed (this episode's, else None)

    def _make(self, f: float) -> gym.Env:
        return gym.make(
            "GearVibration-v0", excitation_frequency=f, max_episode_steps=self.max_episode_steps, **self.env_kwargs
        )

    @property
    def current(self) -> gym.Env:
        return self._drawn if self._drawn is not None else self.envs[self._current]

    @property
    def unwrapped(self):  # the active GearVibrationEnv (sensors, actuators, mesh phase ...)
        return self.current.unwrapped

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        if self._drawn is not None:
            self._drawn.close()
            self._drawn = None
        if "excitation_frequency" in options:
            f = float(options.pop("excitation_frequency"))
            if f not in self.frequencies:
                raise ValueError(f"excitation_frequency {f} is not one of {self.frequencies}")
            self._current = self.frequencies.index(f)
        elif self.speed_range is not None and self.np_random.random() >= self.standard_fraction:
            self._drawn = self._make(float(self.np_random.uniform(*self.speed_range)))
        else:
            self._current = int(self.np_random.integers(len(self.envs)))
        sub_seed = int(self.np_random.integers(2**31 - 1))
        obs, info = self.current.reset(seed=sub_seed, options=options or None)
        info = dict(info)
        info["excitation_frequency"] = self.current.unwrapped.excitation_frequency
        return obs, info

    def step(self, action):
        return self.current.step(action)

    def close(self) -> None:
        for e in [*self.envs, self._drawn]:
            if e is not None:
                e.close()


class StandardEpisodes(GearFeatureWrapper):
    """Evaluation env: cycles through fixed ``(frequency, seed)`` episodes.

    ``restart()`` goes back to the first episode, so every evaluation runs the same episodes.
    """

    def __init__(
        self,
        frequencies: list[float],
        seeds: list[int],
        max_episode_steps: int,
        config: FeatureConfig,
        env_kwargs: dict[str, Any],
    ) -> None:
        super().__init__(MultiFrequencyEnv(frequencies, max_episode_steps, **env_kwargs), config)
        self.episodes = [(float(f), int(s)) for f in frequencies for s in seeds]
        self._next = 0

    def restart(self) -> None:
        self._next = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        f, s = self.episodes[self._next % len(self.episodes)]
        self._next += 1
        return super().reset(seed=s, options={"excitation_frequency": f})


def make_env(
    frequencies: Sequence[float] | float,
    max_episode_steps: int,
    config: FeatureConfig,
    env_kwargs: dict[str, Any] | None = None,
    **draw: Any,
) -> gym.Env:
    """Training env: ``GearVibration-v0`` (or :class:`MultiFrequencyEnv`) + :class:`GearFeatureWrapper`.

    ``draw``: :class:`MultiFrequencyEnv`'s ``speed_range`` and ``standard_fraction``.
    """
    import gear_env  # noqa: F401  (registers GearVibration-v0)

    env_kwargs = {} if env_kwargs is None else dict(env_kwargs)
    if isinstance(frequencies, (int, float)):
        frequencies = [frequencies]
    frequencies = [float(f) for f in frequencies]
    if len(frequencies) == 1 and draw.get("speed_range") is None:
        env = gym.make(
            "GearVibration-v0",
            excitation_frequency=frequencies[0],
            max_episode_steps=int(max_episode_steps),
            **env_kwargs,
        )
    else:
        draw = {k: v for k, v in draw.items() if v is not None}
        env = MultiFrequencyEnv(frequencies, int(max_episode_steps), **draw, **env_kwargs)
    return GearFeatureWrapper(env, config)
