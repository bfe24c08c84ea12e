"""``benchmarks/reconvergence.py``: the split of ``y1`` into its mesh-order part and its slow part, the fit of
the slow mode, the controller names its plug-in registers; usage errors exit 2 before anything runs.

The script's runs are benchmark runs (20 s); here its arithmetic is checked on synthetic signals.
"""

from __future__ import annotations

import numpy as np
import pytest
from scripts import assert_usage_error, load_script  # noqa: E402


@pytest.fixture(scope="module")
def rc():
    return load_script("reconvergence")


SPM = 20


def _signal(n_periods: int = 400, start: float = 100.0):
    t = np.arange(n_periods * SPM) / SPM  # mesh periods
    lines = 0.4 * np.sin(2 * np.pi * t) + 0.1 * np.cos(2 * np.pi * 3 * t)
    after = t >= start
    slow = np.where(after, 1.5 * np.exp(-(t - start) / 30.0) * np.cos(2 * np.pi * (t - start) / 10.0 + 0.3), 0.0)
    return t, lines, slow


def test_split_takes_the_mesh_orders_out_of_the_slow_part(rc):
    t, lines, slow = _signal()
    got_lines, got_slow = rc.split_slow(lines + slow, SPM)
    inner = slice(SPM, -SPM)  # the moving average's edges
    assert np.max(np.abs(rc.split_slow(lines, SPM)[1][inner])) < 1e-12  # whole periods of every order: zero
    # a 10-period motion passes with a gain of sin(pi / 10) / (pi / 10) = 0.984 (away from its onset at 100)
    away = (t > 101.0) & (t < t[-1] - 1.0)
    assert np.max(np.abs(got_slow[away] - slow[away])) < 0.035
    np.testing.assert_allclose(got_lines + got_slow, lines + slow)


def test_slow_mode_fit_recovers_period_and_decay(rc):
    _, lines, slow = _signal()
    _, got_slow = rc.split_slow(lines + slow, SPM)
    period, tau = rc.slow_mode(got_slow, SPM, 100.0, 380.0)
    assert period == pytest.approx(10.0, rel=0.01)
    assert tau == pytest.approx(30.0, rel=0.05)


def test_controller_names_are_registered_by_the_plugin(rc):
    import controllers
    from controllers.registry import available

    names = rc.controller_names()
    assert names[:3] == list(rc.BASE)
    assert "notch-fxlms@0.003" in names and "notch-fxlms+vfb@0.006" in names
    assert set(names) <= set(available())  # controller_names imported the plug-in, which registered them
    import gymnasium as gym

    env = gym.make("GearVibration-v0")
    try:
        assert controllers.make("notch-fxlms@0.004", env=env).settings.step.step_size == 0.004
        assert controllers.make("notch-fxlms+vfb@0.002", env=env).settings.feedback.velocity_gain == "auto"
    finally:
        env.close()


@pytest.mark.parametrize("args", [["--seeds", "0"], ["--jobs", "0"]])
def test_usage_errors_exit_2(args, tmp_path):
    assert_usage_error("reconvergence", args, tmp_path)
