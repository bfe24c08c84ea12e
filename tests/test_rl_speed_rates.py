"""ARS candidates run with the speed passing through each training frequency at a drive's rate
(gear_train.ars.passing_schedule, ``speed_rates``): the schedule, the tasks, the inertia torque and the checks."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

from controllers.rl.features import FeatureConfig  # noqa: E402
from gear_env.dynamics import P  # noqa: E402
from gear_env.env import GearVibrationEnv  # noqa: E402
from gear_train.ars import CandidateRunner, passing_schedule  # noqa: E402
from gear_train.settings import CONFIG_DIR, ConfigError, apply_rig, load_config, split_config  # noqa: E402

FEATURES = FeatureConfig(harmonics=1, error_history=0, action_history=0, speed=True, speed_bands=[2.3])


def test_passing_schedule_is_centred_on_the_frequency_at_the_rate():
    s = passing_schedule(2.3, -4.4, 1500, 100e3)
    (t0, a), (t1, b) = s["schedule"]["excitation_frequency"]
    assert (t0, t1) == (0.0, 0.015) and s["excitation_frequency"] == a
    assert a == pytest.approx(2.333) and b == pytest.approx(2.267)
    assert (b - a) / (t1 - t0) == pytest.approx(-4.4)
    assert s["schedule_time"] == "seconds" and s["speed_change"] == "driven"


def _realistic_kwargs(f: float = 2.3) -> dict:
    trainer = {"rig": "realistic", "env_kwargs": {"reward": "normalised"}, "features": {}}
    apply_rig(trainer, [f], "test")
    return trainer["env_kwargs"]


def test_each_frequency_runs_once_more_per_rate_with_the_drive_braking():
    """The tasks: the frequencies, then each again per rate; a passing task's speed moves at the rate, driven
    (the drive's inertia torque on the train, as on a run-down), the constant-speed task's does not."""
    runner = CandidateRunner([2.3], 1, 1000, 400, FEATURES, _realistic_kwargs(), score="orders", speed_rates=[-4.4])
    try:
        assert runner.frequencies == [2.3, 2.3] and runner.rates == [0.0, -4.4]
        assert len(runner.envs) == 2 and runner.envs[0].envs[0].config.schedule is None
        costs = runner.costs(np.zeros((1, 2 * 3)), seed=0)
        assert costs.shape == (1, 2) and np.all(np.isfinite(costs))
        speeds = []
        for venv in runner.envs:
            obs, info = venv.reset(seed=[0, 0])
            for _ in range(1000):
                obs, _, _, _, info = venv.step(np.zeros((2, 2), dtype=np.float32))
            speeds.append(float(info["excitation_frequency"][0]))
        assert speeds[0] == pytest.approx(2.3)
        assert speeds[1] == pytest.approx(2.3 - 0.5 * 4.4 * 1000 / 100e3, abs=1e-4)  # to a sample
        config = runner.envs[1].envs[0].config
        assert config.speed_change == "driven" and config.sample_rate == 100e3
        env = GearVibrationEnv(config)  # the drive brakes the train: a negative inertia torque
        env.reset(seed=0)
        env.step(np.zeros(2, dtype=np.float32))
        assert env.compiled_plant().p[P.T_inertia] < 0.0
        assert GearVibrationEnv(runner.envs[0].envs[0].config).compiled_plant().p[P.T_inertia] == 0.0
    finally:
        runner.close()


def test_speed_rates_need_a_fixed_sample_rate():
    with pytest.raises(ValueError, match="speed_rates needs a fixed sample_rate"):
        CandidateRunner([1.05], 1, 200, 100, FEATURES, {"reward": "normalised"}, speed_rates=[-4.4])


def test_speed_rates_configuration_checks():
    cfg = load_config("ars", CONFIG_DIR / "ars_realistic_rates.yaml")
    kw = split_config(cfg, "ars", "ars_realistic_rates.yaml")[1]
    assert kw["speed_rates"] == [-4.4, 4.4]
    for bad in ([0.0], [], [200.0], "-4.4", [True], [[1.0]]):
        with pytest.raises(ConfigError, match="speed_rates"):
            split_config({**cfg, "speed_rates": bad}, "ars", "ars_realistic_rates.yaml")
