"""gear-train --algo ars: the batched candidates equal the single-env path, the banded references,
the configuration checks, and a short training whose model deploys as the rl controller."""

from __future__ import annotations

import json

import numpy as np
import pytest

import controllers
from controllers.rl.features import FeatureBuilder, FeatureConfig, band_weights, env_action, line_columns
from gear_train.envs import GearFeatureWrapper

pytest.importorskip("sb3_contrib")

from gear_env.env import GearVibrationEnv  # noqa: E402
from gear_env.vector import GearVibrationVectorEnv  # noqa: E402
from gear_train.ars import PROGRESS_COLUMNS, BatchFeatures, CandidateRunner, db_return, trim_progress  # noqa: E402
from gear_train.settings import ConfigError, load_config, split_config  # noqa: E402
from gear_train.train import main  # noqa: E402

GAINS = [[0.52, 3e4], [1.05, 2e5], [2.49, 3e5]]
BANDED = {
    "harmonics": 2,
    "error_history": 2,
    "action_history": 1,
    "speed": True,
    "speed_bands": [0.5, 1.0],
    "speed_band_width": 0.2,
    "velocity_gain": GAINS,
    "action_scale": 0.4,
}


def test_banded_references_are_the_references_times_each_band_weight():
    c = FeatureConfig.from_dict(BANDED)
    fb = FeatureBuilder(c, n_sensors=1, n_actions=1)
    assert fb.n_features == 2 * 2 * 2 + 2 + 1 + 1
    phi, omega = 0.3, 0.6
    x = fb.reset(np.array([1.0, np.sin(phi), np.cos(phi), omega]))
    refs = np.array([np.sin(phi), np.cos(phi), np.sin(2 * phi), np.cos(2 * phi)])
    w = np.exp(-0.5 * ((omega - np.array([0.5, 1.0])) / 0.2) ** 2)
    np.testing.assert_allclose(x[:8], np.outer(w, refs).reshape(-1), rtol=1e-6)
    np.testing.assert_allclose(band_weights(c, [omega, 3.0]), [w, [0.0, 0.0]], atol=1e-20)
    assert FeatureConfig.from_dict(c.to_dict()) == c
    for bad in ({"speed_bands": [0.5]}, {**BANDED, "speed_bands": "0.5"}, {**BANDED, "speed_band_width": 0.0}):
        with pytest.raises(ValueError, match="speed_band"):
            FeatureConfig.from_dict(bad)


LINES = {**BANDED, "line_orders": 2, "line_periods": 3.0}  # the tracked lines too (controllers.rl.lines)


@pytest.mark.parametrize("omega, features", [(0.52, BANDED), (1.05, BANDED), (0.52, LINES)])
def test_batch_features_and_actions_equal_the_single_env_wrapper(omega, features):
    c = FeatureConfig.from_dict(features)
    n = 3
    venv = GearVibrationVectorEnv(n, excitation_frequency=omega, max_episode_steps=None, reward="normalised")
    singles = [GearFeatureWrapper(GearVibrationEnv(excitation_frequency=omega), c) for _ in range(n)]
    bf = BatchFeatures(c, venv)
    xb = bf.reset(venv.reset(seed=[4, 5, 6])[0])
    xs = np.stack([s.reset(seed=4 + i)[0] for i, s in enumerate(singles)])
    np.testing.assert_array_equal(xb, xs)
    rng = np.random.default_rng(1)
    for _ in range(30):
        a = rng.uniform(-1.2, 1.2, (n, 1 + 1))
        ab = bf.env_actions(a)
        a_s = np.stack(
            [env_action(c, np.clip(a[i], -1, 1), s.velocity_base(s.features.sensors)) for i, s in enumerate(singles)]
        )
        np.testing.assert_allclose(ab, a_s, atol=1e-7)
        obs = venv.step(ab)[0]
        xb = bf.step(obs, np.clip(a, -1, 1))
        xs = np.stack([s.step(np.clip(a[i], -1, 1))[0] for i, s in enumerate(singles)])
        np.testing.assert_allclose(xb, xs, atol=1e-6)
    if c.line_orders:  # the lines were tracked
        assert np.any(xb[:, line_columns(c, 2, 2, 0)])


def test_candidate_costs_equal_the_single_env_rewards():
    """A candidate's cost is the mean shaped reward of the single env run with the same linear policy."""
    c = FeatureConfig.from_dict({**BANDED, "speed_bands": [1.05]})
    runner = CandidateRunner([1.05], 2, 60, 20, c, {"reward": "normalised"})
    n_f = FeatureBuilder(c, 2, 2).n_features
    w = np.random.default_rng(2).normal(0, 0.3, (2, 2 * n_f)).astype(np.float32)
    costs = runner.costs(w, seed=9)
    for row in range(2):
        env = GearFeatureWrapper(GearVibrationEnv(excitation_frequency=1.05, reward="normalised"), c)
        x, _ = env.reset(seed=9)
        rewards = []
        for _ in range(60):
            a = np.clip(w[row].reshape(2, -1) @ x, -1, 1)
            x, r, *_ = env.step(a)
            rewards.append(r)
        np.testing.assert_allclose(costs[row, 0], -np.mean(rewards[-20:]), rtol=1e-5)
    assert costs[0, 0] != costs[1, 0]
    np.testing.assert_allclose(db_return(np.array([[0.1, 0.01]])), [15.0])


def test_ars_configuration_checks():
    trainer, kw = split_config(load_config("ars"), "ars", "ars.yaml")
    assert (
        trainer["policy"] == "LinearPolicy" and kw["n_delta"] > 0 and kw["score_steps"] <= trainer["max_episode_steps"]
    )
    with pytest.raises(ConfigError, match="ARS runs LinearPolicy"):
        split_config({"policy": "MlpPolicy"}, "ars", "x")
    with pytest.raises(ConfigError, match="ARS runs LinearPolicy"):
        split_config({"policy": "LinearPolicy"}, "sac", "x")
    with pytest.raises(ConfigError, match="score_steps: expected at most"):
        split_config({"policy": "LinearPolicy", "max_episode_steps": 100, "score_steps": 200}, "ars", "x")
    with pytest.raises(ConfigError, match="delta_std: expected"):
        split_config({"policy": "LinearPolicy", "delta_std": 0}, "ars", "x")
    with pytest.raises(ConfigError, match="action noise"):
        split_config({"policy": "LinearPolicy", "noise_type": "normal"}, "ars", "x")


def test_ars_training_improves_and_deploys_as_the_rl_controller(tmp_path):
    out = tmp_path / "ars"
    argv = ["--algo", "ars", "--frequencies", "0.52", "--timesteps", "96000", "--eval-freq", "48000"]
    argv += ["--eval-steps", "600", "--eval-episodes", "1", "--keep", "best", "--no-progress", "--no-tensorboard"]
    argv += ["--output", str(out), "--hyperparams", "max_episode_steps=600", "score_steps=300", "n_delta=4"]
    argv += ["features.speed_bands=[0.52]", "learning_rate=0.05"]
    assert main(argv) == 0
    meta = json.loads((out / "final" / "metadata.json").read_text())
    assert meta["algorithm"] == "ars" and meta["features"]["speed_bands"] == [0.52]
    curve = np.genfromtxt(out / "progress.csv", delimiter=",", names=True)  # one row per update
    assert curve.dtype.names == PROGRESS_COLUMNS and curve.size == 96000 // (2 * 4 * 600)
    assert np.all(np.diff(curve["timesteps"]) == 2 * 4 * 600) and np.all(np.isfinite(curve["mean_db"]))
    assert np.all(curve["best_db"] <= curve["mean_db"]) and curve["mean_db"][-1] < curve["mean_db"][0]
    trim_progress(out / "progress.csv", int(curve["timesteps"][4]))  # a resume from the fifth update's step
    assert np.genfromtxt(out / "progress.csv", delimiter=",", names=True).size == 5
    with np.load(out / "eval" / "evaluations.npz") as d:
        assert len(d["timesteps"]) == 3  # steps 0, 48000, 96000
    kept = meta["kept"]
    assert kept["timesteps"] > 0 and kept["eval_db"][0] < kept["eval_db_at_step_0"][0] - 0.3  # it learned
    ctrl = controllers.make("rl", model_path=out / "final", fast_eval=True)
    assert ctrl.fast_actor is not None and ctrl.algorithm == "ars"
    x = np.random.default_rng(3).normal(0, 1, (5, ctrl.features.n_features)).astype(np.float32)
    np.testing.assert_allclose(ctrl.fast_actor(x), ctrl.model.predict(x, deterministic=True)[0], atol=1e-6)
    r = meta["evaluation"]["results"][0]
    assert r["reduction_db"] < -5.9  # better than velocity feedback alone at 0.52 (-5.9 to -6.0 dB)


def test_the_learning_curve_script_draws_each_runs_training_curve(tmp_path):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "rl_learning_curves", Path(__file__).parents[1] / "benchmarks" / "rl_learning_curves.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    runs = []
    for s, scores in ((0, (-1.0, -2.0, -2.5)), (1, (-0.5, -1.5))):
        run = tmp_path / f"seed{s}"
        run.mkdir()
        rows = [",".join(PROGRESS_COLUMNS)]
        rows += [f"{u + 1},{(u + 1) * 100},{u * 10.0},{v},{v - 0.5}," for u, v in enumerate(scores)]
        (run / "progress.csv").write_text("\n".join(rows) + "\n")
        runs.append(run)
    runs.append(tmp_path / "no_curve")  # a run without progress.csv is left out
    lines = module.write_training(runs, ["a", "b", "c"], tmp_path / "out", "title")
    assert lines[0].startswith("a: 3 updates, 300 steps") and "-1.00 -> -2.50 dB" in lines[0] and len(lines) == 2
    assert (tmp_path / "out" / "training_curves.png").stat().st_size > 0
    table = (tmp_path / "out" / "training_curves.csv").read_text().splitlines()
    assert table[0] == "run,update,timesteps,wall_s,mean_db,best_db,ramp_db" and len(table) == 6
