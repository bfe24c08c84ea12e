"""credit: bands (gear_train.band_credit): ARS's step per column group with the group's own return."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.rl.features import FeatureConfig

th = pytest.importorskip("torch")
pytest.importorskip("sb3_contrib")

from gear_train.band_credit import band_credit_step, column_groups, task_weights  # noqa: E402
from gear_train.settings import ConfigError, split_config  # noqa: E402

CONFIG = FeatureConfig.from_dict(
    {"harmonics": 1, "error_history": 1, "action_history": 0, "speed": True, "speed_bands": [0.5, 1.5]}
)
# features: band 0.5 (sin, cos), band 1.5 (sin, cos), one error, the speed -> groups 0 0 1 1 2 2
N_FEATURES = 6


def test_groups_and_task_weights():
    np.testing.assert_array_equal(column_groups(CONFIG, N_FEATURES), [0, 0, 1, 1, 2, 2])
    m = task_weights(CONFIG, [0.5, 1.5], [(0.4, 1.6)])
    assert m.shape == (3, 3)
    assert m[0, 0] == 1.0 and m[1, 1] == 1.0 and m[0, 1] < 1e-80 and m[1, 0] < 1e-80
    # a ramp 0.4 -> 1.6 spends about sqrt(2 pi) width / span of its speeds in each band (less 2 % for the
    # Gaussian tails past the ramp's ends, 2 widths from the band centres)
    np.testing.assert_allclose(m[:2, 2], np.sqrt(2 * np.pi) * 0.05 / 1.2 * 0.977, rtol=0.005)
    np.testing.assert_array_equal(m[2], 1.0)  # the shared columns count every task


def _separable_returns(w: np.ndarray, targets: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """Task t's return depends on its band's columns and the shared ones: -(squared miss)."""
    shared = groups == 2
    out = np.empty((w.shape[0], len(targets)))
    for t, target in enumerate(targets):
        cols = (groups == t) | shared
        out[:, t] = -((w[:, cols] - target[cols]) ** 2).sum(axis=1)
    return out


def test_one_step_is_ars_step_on_each_groups_own_return():
    groups = column_groups(CONFIG, N_FEATURES)
    m = task_weights(CONFIG, [0.5, 1.5], [])
    rng = np.random.default_rng(0)
    deltas = th.as_tensor(rng.normal(size=(4, N_FEATURES)))
    weights = th.zeros(N_FEATURES, dtype=th.float64)
    r = rng.normal(size=(8, 2))
    new, _ = band_credit_step(weights, deltas, r, m, groups, 1, 4, 0.1)
    d = deltas.numpy()
    for g, cols in ((0, [0, 1]), (1, [2, 3]), (2, [4, 5])):
        ret = r @ m[g] / m[g].sum()
        plus, minus = ret[:4], ret[4:]
        size = 0.1 / (4 * np.concatenate([plus, minus]).std(ddof=1) + 1e-6)
        np.testing.assert_allclose(new.numpy()[cols], size * (plus - minus) @ d[:, cols], rtol=1e-12)
    with pytest.raises(ValueError, match="task returns of shape"):
        band_credit_step(weights, deltas, r[:, :1], m, groups, 1, 4, 0.1)


def test_a_separable_problem_converges_and_an_untrained_band_stays():
    """Two bands with their own optima: per-band credit reaches both; a band no task reaches is not stepped."""
    config = FeatureConfig.from_dict({**CONFIG.to_dict(), "speed_bands": [0.5, 1.5, 2.5]})
    groups = column_groups(config, 8)  # bands 0.5 / 1.5 / 2.5, one error, the speed
    m = task_weights(config, [0.5, 1.5], [])
    targets = np.zeros((2, 8))
    targets[0, :2], targets[1, 2:4] = (0.8, -0.5), (-0.3, 0.6)
    rng = np.random.default_rng(1)
    w = th.zeros(8, dtype=th.float64)
    start = -_separable_returns(w.numpy()[None], targets, groups).sum()
    for _ in range(300):
        deltas = th.as_tensor(rng.normal(size=(8, 8)))
        cand = np.concatenate([w.numpy() + 0.02 * deltas.numpy(), w.numpy() - 0.02 * deltas.numpy()])
        w, _ = band_credit_step(w, deltas, _separable_returns(cand, targets, groups), m, groups, 1, 8, 0.02)
    miss = -_separable_returns(w.numpy()[None], targets, groups).sum()
    assert miss < 0.01 * start
    np.testing.assert_array_equal(w.numpy()[4:6], 0.0)  # band 2.5: no training frequency reaches it


def test_credit_is_checked():
    with pytest.raises(ConfigError, match="credit"):
        split_config({"policy": "LinearPolicy", "credit": "per-band"}, "ars", "x")
    from gear_train.ars import GearARS

    with pytest.raises(ValueError, match="credit = 'x' is invalid"):
        GearARS("LinearPolicy", "Pendulum-v1", credit="x")


def test_orders_and_total_score_is_the_geometric_mean_of_the_two():
    """score orders+total: its dB is the mean of the orders score's and the total score's (the same candidates)."""
    from controllers.rl.features import FeatureBuilder
    from gear_train.ars import CandidateRunner

    c = FeatureConfig.from_dict({**CONFIG.to_dict(), "speed_bands": [1.05], "velocity_gain": 0.0})
    n_f = FeatureBuilder(c, 2, 2).n_features
    w = np.random.default_rng(4).normal(0, 0.3, (2, 2 * n_f)).astype(np.float32)
    costs = {}
    for score in ("total", "orders", "orders+total"):
        runner = CandidateRunner([1.05], 2, 80, 40, c, {"reward": "normalised"}, score=score)
        costs[score] = runner.costs(w, seed=3)
        runner.close()
    np.testing.assert_allclose(costs["orders+total"], np.sqrt(costs["orders"] * costs["total"]), rtol=1e-12)
    assert not np.allclose(costs["orders"], costs["total"])
