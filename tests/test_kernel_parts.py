"""Kernel parts against their equations, on the state of a real episode (standard presets)."""

from __future__ import annotations

import numpy as np
import pytest

import controllers
from controllers.kernel import versiera_step
from gear_env.env import GearVibrationEnv


@pytest.fixture(scope="module")
def hybrid_at_105():
    env = GearVibrationEnv(excitation_frequency=1.05)
    ctrl = controllers.make("vsmfxlms+vfb", env=env, preset="standard")
    controllers.run_episode(ctrl, env, 300, seed=0)
    return ctrl


def test_notch_filtered_references_are_eq13_through_the_harmonic_matrix(hybrid_at_105):
    """``rn`` of the last sample = sum_m,ab C[m,k,j,o,c,ab] trig[m,ab], entries below the tolerance dropped."""
    ctrl = hybrid_at_105
    cfg, st = ctrl.kernel_records
    harm = ctrl._harm  # (m, k, j, o, c, ab)
    keep = np.abs(harm) > ctrl.settings.notch.harmonic_tolerance * np.abs(harm).max()
    assert 0 < keep.sum() < keep.size  # the tolerance drops some entries here
    expected = np.einsum("mkjocb,mb->kjoc", np.where(keep, harm, 0.0), st.trig).ravel()
    np.testing.assert_allclose(st.rn, expected, rtol=1e-13, atol=1e-15 * np.abs(expected).max())
    assert ctrl.info["notch_table_entries"] == int(keep.sum())


def test_both_weight_sets_take_eq15_of_the_same_weighted_energy(hybrid_at_105):
    """Under the versiera rule the broadband and notch steps come from one weighted error energy."""
    cfg, st = hybrid_at_105.kernel_records
    assert cfg.broadband.rule.versiera and cfg.notch.rule.versiera
    L = cfg.block_length
    head = (int(st.n[0]) - 1) % st.energy.shape[0]  # the last sample's entry
    mu_notch = versiera_step(cfg.notch.rule.beta, cfg.notch.rule.alpha, st.energy, head, L)
    assert st.mu[1] == mu_notch  # bit for bit: the same sum, in the same order
    mu_b = versiera_step(cfg.broadband.rule.beta, cfg.broadband.rule.alpha, st.energy, head, L)
    if cfg.broadband.normalised:  # NLMS: over the filtered-reference power of the sample
        fr = st.r.buf[..., st.r.head[0] : st.r.head[0] + cfg.broadband.length]
        mu_b = mu_b / (cfg.eps + float(np.sum(fr * fr)))
    assert st.mu[0] == pytest.approx(mu_b, rel=1e-12)
