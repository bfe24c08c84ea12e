"""The rl policy with memory: ARS scored on the mesh orders (gear_train.ars ``score="orders"``,
:func:`gear_train.ars.order_power`) and a warm start that lengthens the stacked error and action
histories (gear_train.warm_start: the new lags' columns start at zero, the same policy)."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

from controllers.rl.features import FeatureBuilder, FeatureConfig  # noqa: E402
from controllers.rl.policy import MODELS_DIR, RLController  # noqa: E402
from gear_train.ars import CandidateRunner, GearARS, order_power  # noqa: E402
from gear_train.envs import make_env  # noqa: E402
from gear_train.settings import ConfigError, load_config, split_config  # noqa: E402
from gear_train.warm_start import padded_weights, warm_start  # noqa: E402

START = MODELS_DIR / "ars_realistic"
META = json.loads((START / "metadata.json").read_text())
PLAIN = {"harmonics": 2, "error_history": 0, "action_history": 0, "speed": False, "velocity_gain": 0.0}


def test_order_power_is_the_mesh_order_lines_over_a_window_of_no_whole_period():
    rng = np.random.default_rng(0)
    phase = np.cumsum(np.full((2, 333), 2 * np.pi / 6.7), axis=1) + rng.uniform(0, 1, (2, 1))
    amp = np.array([[0.3, 0.1, 0.05], [1.0, 0.0, 0.2]])
    sig = 0.7 + sum(amp[:, h, None] * np.sin((h + 1) * phase + 0.4 * h) for h in range(3))
    noise = 0.02 * rng.standard_normal((2, 333))  # broadband content outside the lines
    got = order_power(np.stack([sig, sig + noise], axis=-1), phase, 3)
    want = 0.5 * (amp**2).sum(axis=1)
    np.testing.assert_allclose(got[:, 0], want, rtol=1e-9)
    np.testing.assert_allclose(got[:, 1], want, rtol=0.05)
    only_first = 0.7 + amp[:, 0, None] * np.cos(phase)
    np.testing.assert_allclose(order_power(only_first[..., None], phase, 1)[:, 0], 0.5 * amp[:, 0] ** 2, rtol=1e-9)


def test_the_orders_score_counts_the_lines_over_an_uncontrolled_row():
    c = FeatureConfig.from_dict(PLAIN)
    env_kwargs = {"reward": "normalised", "normalised_reward_weights": [1.0, 0.0, 0.001]}  # no TE term
    runner = CandidateRunner([1.05], 2, 80, 40, c, env_kwargs, score="orders")
    assert runner.envs[0].num_envs == 3  # the candidates and the uncontrolled row
    n_f = FeatureBuilder(c, 2, 2).n_features
    w = np.zeros((2, 2 * n_f), dtype=np.float32)
    w[1, 1] = 0.3  # a force cos(phi) on the first actuator: the lines change
    cost = runner.costs(w, seed=5)
    np.testing.assert_allclose(cost[0, 0], 1.0, rtol=1e-12)  # zero force: the lines of the uncontrolled row
    assert cost[1, 0] != pytest.approx(1.0, rel=1e-3)
    total = CandidateRunner([1.05], 2, 80, 40, c, env_kwargs).costs(w, seed=5)
    assert total[1, 0] != pytest.approx(cost[1, 0], rel=1e-3)  # not the total's score


def test_the_orders_score_settings_are_checked():
    c = FeatureConfig.from_dict(PLAIN)
    with pytest.raises(ValueError, match="score = 'lines' is invalid"):
        CandidateRunner([1.05], 2, 80, 40, c, {"reward": "normalised"}, score="lines")
    with pytest.raises(ValueError, match="score_orders = 0 is invalid"):
        CandidateRunner([1.05], 2, 80, 40, c, {"reward": "normalised"}, score_orders=0)
    with pytest.raises(ValueError, match="score_steps must be more"):
        CandidateRunner([1.05], 2, 80, 5, c, {"reward": "normalised"}, score="orders")
    with pytest.raises(ConfigError, match="score: expected one of"):
        split_config({"policy": "LinearPolicy", "score": "lines"}, "ars", "x")
    trainer, kw = split_config(load_config("ars", "ars_realistic_memory.yaml"), "ars", "ars_realistic_memory.yaml")
    assert kw["score"] == "orders" and kw["score_orders"] == 3 and trainer["features"]["error_history"] == 3
    trainer, kw = split_config(load_config("ars", "ars_realistic_orders.yaml"), "ars", "ars_realistic_orders.yaml")
    assert kw["score"] == "orders" and trainer["features"]["error_history"] == 0


def _ars(features: dict) -> GearARS:
    env = make_env(0.52, 50, FeatureConfig.from_dict(features), META["env_kwargs"])
    return GearARS("LinearPolicy", env, n_delta=1, zero_policy=True, seed=0)


def test_a_longer_memory_starts_with_zero_columns_and_acts_the_same():
    new = {**META["features"], "error_history": 3, "action_history": 2}
    model = _ars(new)
    warm_start(model, START, new, META["sensors"], META["actuators"])
    w_old = RLController(model_path=START).model.policy.action_net[0].weight.detach().numpy()
    w_new = model.policy.action_net[0].weight.detach().numpy()
    n_ref, k, j = 2 * 4 * 5, 4, 2
    assert w_new.shape == (2, w_old.shape[1] + k * 3 + j * 2)
    np.testing.assert_array_equal(w_new[:, :n_ref], w_old[:, :n_ref])
    np.testing.assert_array_equal(w_new[:, n_ref:-1], 0.0)
    np.testing.assert_array_equal(w_new[:, -1], w_old[:, -1])
    c_old, c_new = FeatureConfig.from_dict(META["features"]), FeatureConfig.from_dict(new)
    b_old, b_new = FeatureBuilder(c_old, k, j), FeatureBuilder(c_new, k, j)
    rng = np.random.default_rng(1)
    for n in range(6):
        phi, omega = rng.uniform(-np.pi, np.pi), rng.choice([0.4, 0.52, 2.0])
        obs = np.array([*rng.normal(0, 0.5, k), np.sin(phi), np.cos(phi)])
        a = rng.uniform(-1, 1, j)
        x_old = b_old.reset(obs, omega) if n == 0 else b_old.step(obs, a, omega)
        x_new = b_new.reset(obs, omega) if n == 0 else b_new.step(obs, a, omega)
        np.testing.assert_allclose(w_new @ x_new, w_old @ x_old, rtol=1e-6, atol=1e-7)


def test_a_memory_lengthened_again_keeps_its_lags_and_a_shorter_one_raises():
    old = FeatureConfig.from_dict({**PLAIN, "error_history": 1, "action_history": 1})
    new = FeatureConfig.from_dict({**PLAIN, "error_history": 2, "action_history": 2})
    w = np.arange(1, 2 * (4 + 2 + 2) + 1, dtype=float).reshape(2, -1)  # 4 refs, K = 2 sensors x 1, J = 2 x 1
    out = padded_weights(w, old, new)
    np.testing.assert_array_equal(out[:, :6], w[:, :6])  # the references and the first error lag
    np.testing.assert_array_equal(out[:, 6:8], 0.0)  # the new error lag
    np.testing.assert_array_equal(out[:, 8:10], w[:, 6:8])  # the first action lag
    np.testing.assert_array_equal(out[:, 10:], 0.0)
    with pytest.raises(ValueError, match="features.error_history = 1 in this run, shorter than the model's 2"):
        padded_weights(out, new, FeatureConfig.from_dict({**PLAIN, "error_history": 1, "action_history": 2}))
    with pytest.raises(ValueError, match="give n_sensors"):
        padded_weights(np.zeros((2, 4)), FeatureConfig.from_dict(PLAIN), old)


def test_the_memory_model_runs_its_history_on_the_realistic_rig():
    import controllers
    from gear_env.env import GearVibrationEnv
    from gear_env.rig import realistic_rig

    path = MODELS_DIR / "ars_realistic_memory"
    meta = json.loads((path / "metadata.json").read_text())
    assert meta["features"]["error_history"] == 3 and meta["features"]["action_history"] == 2
    env = GearVibrationEnv(realistic_rig(0.52))
    ctrl = controllers.make("rl", env=env, model_path=path)
    w = ctrl.model.policy.action_net[0].weight.detach().numpy()
    n_ref = 2 * 4 * 5
    assert np.any(w[:, n_ref : n_ref + 4 * 3 + 2 * 2])  # the trained memory is used
    obs = env.reset(seed=0)[0]
    for _ in range(5):
        action, _ = ctrl.predict(obs)
        assert action.shape == (2,) and np.all(np.isfinite(action))
        obs = env.step(action)[0]


def test_rl_notch_band_fills_one_band_with_a_controller_s_lines_and_refuses_bad_input(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "rl_notch_band", Path(__file__).parents[1] / "benchmarks" / "rl_notch_band.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "m"
    base = ["--model", str(START), "--out", str(out)]
    for extra, message in (
        (["--band", "1.5"], "not among the model's speed_bands"),
        (["--band", "2.49", "--window", "5"], "--window 5"),
        (["--band", "2.49", "--controller", "nope"], "not a registered controller"),
    ):
        assert module.main([*base, *extra]) == 2
        assert message in capsys.readouterr().err and not out.exists()
    args = ["--band", "2.49", "--controller", "velocity-feedback", "--samples", "300", "--window", "200"]
    assert module.main([*base, *args]) == 0
    w_old = RLController(model_path=START).model.policy.action_net[0].weight.detach().numpy()
    w_new = RLController(model_path=out).model.policy.action_net[0].weight.detach().numpy()
    band = np.arange(4 * 8, 5 * 8)  # the 2.49 band: the fifth of [0.4, 0.52, 1.05, 2.0, 2.49], 2 x 4 harmonics
    np.testing.assert_array_equal(np.delete(w_new, band, axis=1), np.delete(w_old, band, axis=1))
    lines = np.hypot(w_new[:, band][:, 0::2], w_new[:, band][:, 1::2])
    meta = json.loads((out / "metadata.json").read_text())
    np.testing.assert_allclose(lines, meta["notch_band"]["line_amplitudes"], atol=1e-4)
    assert np.any(lines > 1e-4)
    assert module.main([*base, *args]) == 2  # --out exists now
    t = np.linspace(0, 30, 400)
    np.testing.assert_allclose(
        module.fit_lines(np.c_[0.5 + 0.2 * np.cos(t)], t, 2)[:, 0], [0.5, 0.0, 0.0, 0.2, 0.0], atol=1e-12
    )
