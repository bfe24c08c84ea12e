"""The env's defaults as an RL library's user meets them: reward scale, episode length, specs, resets.

``gym.make("GearVibration-v0")`` with no settings must suit SB3 / rl_zoo3 / CleanRL: returns
of order -1 per step, episodes that end within a few thousand steps, a spec that survives
``to_json``, and a controller that starts fresh when its env resets. The benchmark keeps
its own reward and episode length (its results and cache keys do not move).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec

import controllers
import gear_env
from gear_env.config import EnvConfig

FAST = {"burn_in_periods": 20}


def test_defaults_are_the_normalised_reward_and_1000_step_episodes():
    assert EnvConfig().reward == "normalised"
    assert gym.spec("GearVibration-v0").max_episode_steps == gear_env.MAX_EPISODE_STEPS == 1000
    env = gym.make("GearVibration-v0", excitation_frequency=0.52)
    assert env.spec.max_episode_steps == 1000
    obs, _ = env.reset(seed=0)
    rewards = [env.step(np.zeros(2, dtype=np.float32))[1] for _ in range(200)]
    assert -2.0 < float(np.mean(rewards)) < -0.5  # about -1 per step uncontrolled


def test_benchmark_episodes_keep_their_reward_length_and_keys():
    from gear_bench.core.episodes import QUICK, STANDARD, EpisodeSpec
    from gear_bench.core.runner import Task
    from gear_bench.scenarios.catalog import SCENARIOS

    for spec in (STANDARD.spec, QUICK.spec, EpisodeSpec(), EpisodeSpec.from_dict({"frequency": 1.05})):
        assert spec.env.reward == "sensor" and "reward" not in spec.to_dict()
    assert STANDARD.spec.n_samples == gear_env.STANDARD_EPISODE_STEPS
    assert EpisodeSpec.from_dict(STANDARD.spec.to_dict()) == STANDARD.spec
    for _, spec in SCENARIOS["load-step"].cases():
        assert spec.env.reward == "sensor"
    # the key of a standard task: the env's reward default is not part of it (the model version and the
    # results format are part of every key)
    task = Task("none", STANDARD.spec.with_(frequency=0.52), 0)
    assert task.key == KEY_NONE_052_SEED0


KEY_NONE_052_SEED0 = "a102ec6f0ae644e2c3eac328"  # results format 3 (the housing and demand stats)


def test_spec_to_json_round_trip_with_a_config():
    env = gym.make("GearVibration-v0", config=EnvConfig(excitation_frequency=1.05, force_limit=2000.0, **FAST))
    again = gym.make(EnvSpec.from_json(env.spec.to_json()))
    assert again.unwrapped.config == env.unwrapped.config
    with pytest.raises(ValueError, match="config must be an EnvConfig"):
        gear_env.env.GearVibrationEnv(config=3)


def _episode(env, ctrl, n=60, seed=0):
    obs, _ = env.reset(seed=seed)
    actions = []
    for _ in range(n):
        action, _ = ctrl.predict(obs, deterministic=True)
        actions.append(action)
        obs, *_ = env.step(action)
    return np.array(actions)


def test_bound_controller_resets_with_its_env():
    env = gym.make("GearVibration-v0", excitation_frequency=0.52, **FAST)
    ctrl = controllers.make("fxlms", env=env)
    first = _episode(env, ctrl)
    second = _episode(env, ctrl)  # no ctrl.reset(): the env's reset resets it
    np.testing.assert_array_equal(first, second)
    fresh = controllers.make("fxlms", env=env)
    np.testing.assert_array_equal(_episode(env, fresh), first)
    # unbound, the filter goes on warm (the user's choice)
    ctrl.bind(None)
    assert not np.array_equal(_episode(env, ctrl), first)


def test_batched_predict_follows_episode_start_alone():
    env = gym.make("GearVibration-v0", excitation_frequency=0.52, **FAST)
    ctrl = controllers.make("fxlms", env=env)
    obs, _ = env.reset(seed=0)
    batch = np.stack([obs, obs])
    ctrl.predict(batch, episode_start=np.ones(2, dtype=bool))
    warm, _ = ctrl.predict(batch, episode_start=np.zeros(2, dtype=bool))
    env.reset(seed=0)  # the bound env resets, the batch's episodes go on
    ctrl2 = controllers.make("fxlms", env=env)
    ctrl2.predict(batch, episode_start=np.ones(2, dtype=bool))
    same, _ = ctrl2.predict(batch, episode_start=np.zeros(2, dtype=bool))
    np.testing.assert_array_equal(warm, same)
    after, _ = ctrl.predict(batch, episode_start=np.zeros(2, dtype=bool))
    again, _ = ctrl2.predict(batch, episode_start=np.zeros(2, dtype=bool))
    np.testing.assert_array_equal(after, again)


def test_sb3_ppo_with_default_settings_logs_episodes():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    env = gym.make("GearVibration-v0")
    model = PPO("MlpPolicy", env, seed=0, device="cpu")
    model.learn(total_timesteps=2000)
    assert len(model.ep_info_buffer) >= 1
    assert all(np.isfinite([ep["r"] for ep in model.ep_info_buffer]))
    assert all(ep["l"] <= gear_env.MAX_EPISODE_STEPS for ep in model.ep_info_buffer)
