"""The RL features' tracked lines (``features.line_orders``, controllers.rl.lines).

The tracker settles at the error's line and its quadrature at a fixed sample rate whatever the speed (the
batched features equal the single env's with lines too: tests/test_rl_ars.py), per-band credit groups the
lines with their band, a warm start adds them as zero columns, and a bad option is refused by name.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.rl.features import FeatureBuilder, FeatureConfig, band_columns, line_columns
from controllers.rl.lines import LineTracker

LINES = {
    "harmonics": 2,
    "error_history": 1,
    "action_history": 1,
    "speed": True,
    "speed_bands": [0.5, 1.0],
    "speed_band_width": 0.2,
    "line_orders": 2,
    "line_periods": 3.0,
}


@pytest.mark.parametrize("samples_per_mesh", [6.4, 32.0])  # the realistic rig's 100 kHz at Omega 2.6 and 0.52
def test_tracker_settles_at_each_line_and_its_quadrature(samples_per_mesh):
    t = LineTracker(n_rows=2, n_sensors=1, orders=3, periods=10.0)
    n = int(150 * samples_per_mesh)
    phase = 2 * np.pi * np.arange(n) / samples_per_mesh
    amp = np.array([[0.8, 0.0, 0.3], [0.0, 1.5, 0.0]])  # row 0: orders 1 and 3; row 1: order 2
    theta = np.array([[0.4, 0.0, -1.0], [0.0, 2.0, 0.0]])
    for p in phase:
        phi = np.full(2, np.angle(np.exp(1j * p)))  # wrapped, as atan2 of the references gives it
        e = np.sum(amp * np.cos(np.arange(1, 4) * p + theta), axis=1)
        t.update(e[:, None], phi)
    got = t.features(phi).reshape(2, 3, 2)  # rows, orders, (Re, Im)
    h = np.arange(1, 4)
    want = np.stack([amp * np.cos(h * phase[-1] + theta), amp * np.sin(h * phase[-1] + theta)], axis=-1)
    np.testing.assert_allclose(got, want, atol=0.05)  # the ripple of the other orders, 1 / (2 pi 10) per order
    t.reset()
    assert not np.any(t.p) and not t.started


def test_features_layout_and_the_lines_columns():
    c = FeatureConfig.from_dict(LINES)
    fb = FeatureBuilder(c, n_sensors=2, n_actions=1)
    # refs 2 H B = 8, errors 2, actions 1, lines 2 K O B = 16, speed 1
    assert (fb.n_references, fb.n_lines, fb.n_features) == (8, 16, 28)
    assert line_columns(c, 2, 1, 0) == slice(11, 19) and line_columns(c, 2, 1, 1) == slice(19, 27)
    assert band_columns(c.harmonics, 1) == slice(4, 8)
    assert fb.observation_space().shape == (28,)
    x = fb.reset(np.array([0.5, -0.2, 0.0, 1.0, 0.5]))
    np.testing.assert_array_equal(x[11:27], 0.0)  # no line before a phase step
    rng = np.random.default_rng(0)
    for i in range(1, 200):
        phi = 2 * np.pi * i / 16
        raw = np.array([np.cos(phi), 0.3 * np.sin(2 * phi), np.sin(phi), np.cos(phi), 0.5])
        x = fb.step(raw, rng.uniform(-1, 1, 1))
    lines = x[11:19].reshape(2, 2, 2)  # band 0.5 (weight 1): sensor, order, (Re, Im)
    assert abs(lines[0, 0, 0] - np.cos(phi) / c.error_scale) < 0.05
    assert abs(lines[1, 1, 1] - 0.3 * np.sin(2 * phi - np.pi / 2) / c.error_scale) < 0.05
    w1 = np.exp(-0.5 * ((0.5 - 1.0) / 0.2) ** 2)
    np.testing.assert_allclose(x[19:27], w1 * x[11:19], rtol=1e-5)  # band 1.0 at its weight


@pytest.mark.parametrize("bad", [{"line_orders": -1}, {"line_orders": 1.5}, {"line_periods": 0.1}])
def test_bad_line_options_are_refused_by_name(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        FeatureConfig.from_dict({**LINES, **bad})
    assert FeatureConfig.from_dict({"harmonics": 0, "error_history": 0, "line_orders": 1}).line_orders == 1


def test_band_credit_groups_the_lines_with_their_band():
    pytest.importorskip("sb3_contrib")
    from gear_train.band_credit import column_groups

    c = FeatureConfig.from_dict(LINES)
    groups = column_groups(c, 28, n_sensors=2, n_actions=1)
    assert groups[0:4].tolist() == [0] * 4 and groups[4:8].tolist() == [1] * 4
    assert groups[11:19].tolist() == [0] * 8 and groups[19:27].tolist() == [1] * 8
    assert groups[8:11].tolist() == [2] * 3 and groups[27] == 2  # errors, actions, speed: shared
    with pytest.raises(ValueError, match="n_sensors"):
        column_groups(c, 28)


def test_warm_start_adds_the_lines_as_zero_columns_and_acts_the_same():
    pytest.importorskip("sb3_contrib")
    from gear_train.warm_start import padded_weights

    old = FeatureConfig.from_dict({k: v for k, v in LINES.items() if not k.startswith("line_")})
    new = FeatureConfig.from_dict(LINES)
    n_old = FeatureBuilder(old, 2, 1).n_features
    w = np.random.default_rng(2).normal(size=(1, n_old))
    w_new = padded_weights(w, old, new, n_sensors=2)
    assert w_new.shape == (1, 28)
    np.testing.assert_array_equal(w_new[:, 11:27], 0.0)
    np.testing.assert_array_equal(np.delete(w_new, np.s_[11:27], axis=1), w)
    np.testing.assert_array_equal(padded_weights(w_new, new, new, n_sensors=2), w_new)  # same lines: copied
    with pytest.raises(ValueError, match="line_periods"):
        padded_weights(w_new, new, FeatureConfig.from_dict({**LINES, "line_periods": 5.0}), n_sensors=2)


def test_named_line_sensors_and_their_scale():
    c = FeatureConfig.from_dict({**LINES, "line_sensors": ["ahy2"], "line_scale": 0.5})
    fb = FeatureBuilder(c, n_sensors=3, n_actions=1, sensor_names=["ahy1", "ahy2", "y1"])
    assert fb.line_index.tolist() == [1] and fb.n_lines == 2 * 1 * 2 * 2
    assert line_columns(c, 3, 1, 1) == slice(8 + 3 + 1 + 4, 8 + 3 + 1 + 8)
    fb.reset(np.array([0.0, 1.0, 0.0, 0.0, 1.0, 0.5]))
    fb.step(np.array([0.0, 1.0, 0.0, np.sin(0.4), np.cos(0.4), 0.5]), np.zeros(1))
    assert fb.lines.p[0, 0, 0] == pytest.approx((1 - np.exp(-0.4 / (2 * np.pi) / 3.0)) * 2.0 * np.exp(-0.4j))
    with pytest.raises(ValueError, match="sensor names"):
        FeatureBuilder(c, n_sensors=3, n_actions=1)
    with pytest.raises(ValueError, match=r"\['ahy2'\] are not among"):
        FeatureBuilder(c, n_sensors=1, n_actions=1, sensor_names=["y1"])
    with pytest.raises(ValueError, match="line_scale"):
        FeatureConfig.from_dict({**LINES, "line_scale": 0.0})
    assert FeatureConfig.from_dict(c.to_dict()) == c


def test_a_model_with_lines_trains_and_deploys_as_the_rl_controller(tmp_path):
    pytest.importorskip("sb3_contrib")
    import controllers
    from controllers.evaluation import run_episode
    from gear_env.env import GearVibrationEnv
    from gear_train.train import main

    out = tmp_path / "ars"
    argv = ["--algo", "ars", "--frequencies", "0.52", "--timesteps", "9600", "--no-final-eval", "--no-progress"]
    argv += ["--no-tensorboard", "--eval-freq", "1000000", "--output", str(out), "--hyperparams"]
    argv += ["max_episode_steps=600", "score_steps=300", "n_delta=4", "features.speed_bands=[0.52]"]
    argv += ["features.line_orders=2", "features.line_periods=3.0", "credit=bands"]
    assert main(argv) == 0
    env = GearVibrationEnv(excitation_frequency=0.52)
    ctrl = controllers.make("rl", env=env, model_path=out / "final", fast_eval=True)
    assert ctrl.features.n_lines == 2 * 2 * 2  # both probes, 2 orders, 1 band
    w = ctrl.model.policy.action_net[0].weight.detach().numpy()
    assert np.any(w[:, line_columns(ctrl.feature_config, 2, 2, 0)])  # the lines' columns were trained
    rec = run_episode(ctrl, env, 400, seed=0)
    assert not rec.diverged and np.all(np.isfinite(rec.forces)) and np.any(rec.forces)
