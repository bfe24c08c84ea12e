"""The realistic rig's configuration (gear_env/rig.py) and sensor noise given per sensor."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import controllers
import gear_env  # noqa: F401  (registers the env)
from gear_env.actuators import PIEZO_ACTUATOR, STACK_CAPACITANCE
from gear_env.config import EnvConfig
from gear_env.env import GearVibrationEnv
from gear_env.rig import CONTROLLER_SAMPLE_RATE, RIG_LIMITS, paper_rig, realistic_rig, rig_sensor_noise
from gear_env.sensors import ACCELEROMETER_NOISE_DENSITY, accelerometer_noise, probe_noise

FAST = {"burn_in_periods": 30}


# -- per-sensor noise ------------------------------------------------------------------------------
def _observations(config, steps=40, seed=3):
    env = GearVibrationEnv(config)
    obs = [env.reset(seed=seed)[0]]
    for _ in range(steps):
        obs.append(env.step(np.zeros(2, dtype=np.float32))[0])
    return np.array(obs)


def test_one_std_per_sensor_is_stored_as_a_tuple_and_round_trips():
    cfg = EnvConfig(sensor_noise=[0.0, 0.02])
    assert cfg.sensor_noise == (0.0, 0.02) and cfg.has_sensor_noise
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg
    assert isinstance(EnvConfig(sensor_noise=0.02).noise_std(), float)
    assert not EnvConfig(sensor_noise=(0.0, 0.0)).has_sensor_noise


def test_per_sensor_noise_of_the_wrong_length_or_value_is_refused():
    with pytest.raises(ValueError, match=r"one per sensor \(2 values\)"):
        EnvConfig(sensor_noise=(0.01, 0.01, 0.01))
    with pytest.raises(ValueError, match=r"sensor_noise\[1\] = -1"):
        EnvConfig(sensor_noise=(0.01, -1))


def test_equal_stds_per_sensor_draw_the_same_noise_as_one_std():
    one = _observations(EnvConfig(sensor_noise=0.03, **FAST))
    per = _observations(EnvConfig(sensor_noise=(0.03, 0.03), **FAST))
    np.testing.assert_array_equal(one, per)


def test_a_sensor_without_noise_reads_the_clean_signal_and_the_other_its_own_std():
    clean = _observations(EnvConfig(**FAST), steps=400)
    noisy = _observations(EnvConfig(sensor_noise=(0.0, 0.05), **FAST), steps=400)
    np.testing.assert_array_equal(noisy[:, 0], clean[:, 0])  # zero actions: the plant is the same
    diff = (noisy[:, 1] - clean[:, 1]).astype(np.float64)
    assert np.std(diff) == pytest.approx(0.05, rel=0.15)


def test_the_batched_env_draws_per_sensor_noise_as_the_single_env():
    settings = {**FAST, "sensor_noise": (0.0, 0.05), "max_episode_steps": 20}
    batched = gym.make_vec("GearVibration-v0", num_envs=2, vectorization_mode="vector_entry_point", **settings)
    sync = gym.make_vec("GearVibration-v0", num_envs=2, vectorization_mode="sync", **settings)
    np.testing.assert_array_equal(batched.reset(seed=1)[0], sync.reset(seed=1)[0])
    for _ in range(10):
        a = np.zeros(batched.action_space.shape, dtype=np.float32)
        np.testing.assert_array_equal(batched.step(a)[0], sync.step(a)[0])


def test_the_compiled_closed_loop_draws_per_sensor_noise():
    cfg = EnvConfig(sensor_noise=(0.0, 0.05), **FAST)
    env, clean_env = GearVibrationEnv(cfg), GearVibrationEnv(cfg.replace(sensor_noise=0.0))
    rec = controllers.run_episode(controllers.make("none", env=env), env, 300, seed=2)
    ref = controllers.run_episode(controllers.make("none", env=clean_env), clean_env, 300, seed=2)
    np.testing.assert_array_equal(rec.observations[:, 0], ref.observations[:, 0])
    assert np.std(rec.observations[:, 1] - ref.observations[:, 1]) == pytest.approx(0.05, rel=0.15)


# -- the rigs --------------------------------------------------------------------------------------
def test_paper_rig_is_the_env_defaults():
    assert paper_rig(1.05) == EnvConfig(excitation_frequency=1.05)
    assert paper_rig(0.52, force_limit=2000.0).force_limit == 2000.0


@pytest.mark.parametrize("omega", [0.52, 1.05, 2.49])
def test_realistic_rig_settings(omega):
    cfg = realistic_rig(omega)
    assert cfg.housing is not None
    assert cfg.sensors == ("ahy1", "ahy2", "y1", "y2") and cfg.actuators == ("y1", "y2")
    assert cfg.sample_rate == CONTROLLER_SAMPLE_RATE and cfg.actuator_delay == 1
    for k, v in PIEZO_ACTUATOR.items():
        assert getattr(cfg, k) == v
    acc, probe = accelerometer_noise(cfg), probe_noise(cfg)
    assert cfg.sensor_noise == (acc, acc, probe, probe)


def test_realistic_noise_in_the_env_units():
    cfg = realistic_rig(0.52)
    p = cfg.params
    expected_acc = ACCELEROMETER_NOISE_DENSITY * math.sqrt(50e3) / (p.displacement_scale * p.natural_frequency**2)
    assert cfg.sensor_noise[0] == pytest.approx(expected_acc, rel=1e-12)
    assert ACCELEROMETER_NOISE_DENSITY == pytest.approx(4.9e-5, rel=0.01)  # 0.0005 g rms over 10 kHz
    assert cfg.sensor_noise[2] == pytest.approx(75e-12 * math.sqrt(50e3) / 1e-6, rel=1e-12)


def test_realistic_rig_overrides_and_noise_follow_the_sensors():
    cfg = realistic_rig(0.52, sensors=("ahy1", "y1", "te"), sample_rate=200e3)
    assert cfg.sensor_noise == rig_sensor_noise(cfg) and cfg.sensor_noise[2] == 0.0
    assert cfg.sensor_noise[1] == pytest.approx(probe_noise(cfg))
    assert realistic_rig(0.52, sensor_noise=0.0).sensor_noise == 0.0
    with pytest.raises(ValueError, match="unknown environment setting"):
        realistic_rig(0.52, no_such_setting=1)


def test_rig_limits_are_the_stack_and_amplifier_datasheet_values():
    assert RIG_LIMITS["force"] == 5000.0 and RIG_LIMITS["slew_rate"] == pytest.approx(1.2e7)
    assert RIG_LIMITS["free_stroke"] == pytest.approx(14e-6) and RIG_LIMITS["capacitance"] == STACK_CAPACITANCE
    assert RIG_LIMITS["amplifier_power"] == 60.0


def test_the_realistic_rig_runs_in_the_env():
    env = GearVibrationEnv(realistic_rig(0.52, **FAST))
    obs, info = env.reset(seed=0)
    for _ in range(20):
        obs, _, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert not terminated and np.all(np.isfinite(obs))
    assert info["sample_time"] == pytest.approx(1e-5)
