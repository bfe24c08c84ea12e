"""The inner velocity-feedback gain rule (controllers.gain_rule, velocity_gain="auto")."""

from __future__ import annotations

import math

import numpy as np
import pytest

import controllers
from controllers.gain_rule import (
    auto_velocity_gain,
    collocated_impulse_response,
    gain_from_response,
    mass_line_limit,
)
from controllers.settings import DEFAULT_GAIN_MARGIN, ControllerSettings
from gear_env.env import GearVibrationEnv


@pytest.fixture(scope="module")
def env():
    return GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=10)


def _sampled_mass_growth(gain: float, m: float, T: float, delay: int = 0, n: int = 400) -> float:
    """|v| at the end over |v| at the start of a ZOH-sampled free mass under F = -g (x(n) - x(n-1)) / T."""
    x, v = 1e-6, 1e-3
    xs = [x - T * v, x]
    forces = [0.0] * (delay + 1)
    for _ in range(n):
        forces.append(-gain * (xs[-1] - xs[-2]) / T)
        F = forces[-1 - delay]
        x, v = x + T * v + T * T / (2.0 * m) * F, v + T / m * F
        xs.append(x)
    return abs(v) / 1e-3


def test_mass_line_limit_is_the_sampled_damper_limit():
    m, T = 0.584, 1.6e-5
    h1 = T * T / (2.0 * m)
    for delay in (0, 1, 2):
        g_max = mass_line_limit(delay) * T / h1
        assert _sampled_mass_growth(0.95 * g_max, m, T, delay) < 1e-3  # damped
        assert _sampled_mass_growth(1.05 * g_max, m, T, delay) > 1.0  # grows
    assert mass_line_limit(0) == pytest.approx(1.0, abs=1e-9)  # z^2 + (a - 1) z + a
    assert mass_line_limit(1) == pytest.approx(math.sqrt(2.0) - 1.0, abs=1e-6)
    assert mass_line_limit(0, 0.5) <= 1.0 + 1e-9
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="delay"):
            mass_line_limit(bad)


def test_gain_from_response_and_its_checks():
    T = 1e-5
    g = gain_from_response([1e-10, 4e-10], T, gain_margin=8.0)
    np.testing.assert_allclose(g, [T / 1e-10 / 8.0, T / 4e-10 / 8.0])
    np.testing.assert_allclose(gain_from_response(1e-10, T, 4.0), 2.0 * gain_from_response(1e-10, T, 8.0))
    for bad in ([1e-10, -1e-10], [0.0], [math.nan]):
        with pytest.raises(ValueError, match="collocated impulse response"):
            gain_from_response(bad, T)
    for gm in (1.0, 0.5, math.inf):
        with pytest.raises(ValueError, match="velocity_gain_margin"):
            gain_from_response(1e-10, T, gm)


def test_measured_first_sample_is_the_mass_line(env):
    """The measured collocated response one sample after the force: T^2 / (2 m_j) within 10 %."""
    u = env.unwrapped
    geo, T = u.params.geometry, u.sample_time
    h, d = collocated_impulse_response(env, [(0, 0), (1, 1)])
    np.testing.assert_array_equal(d, [0, 0])
    np.testing.assert_allclose(h, [T * T / (2 * geo.mass_pinion), T * T / (2 * geo.mass_gear)], rtol=0.1)
    delayed = GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=10, actuator_delay=2)
    hd, dd = collocated_impulse_response(delayed, [(0, 0), (1, 1)])
    np.testing.assert_array_equal(dd, [2, 2])
    np.testing.assert_allclose(hd, h, rtol=0.05)
    g, gd = auto_velocity_gain(env, [(0, 0), (1, 1)]), auto_velocity_gain(delayed, [(0, 0), (1, 1)])
    np.testing.assert_allclose(gd, g * (hd / h) ** -1 * mass_line_limit(2), rtol=1e-9)


def test_auto_settings_are_checked():
    s = ControllerSettings.from_flat(velocity_gain="auto")
    assert s.feedback.auto and s.feedback.velocity_gain_margin == DEFAULT_GAIN_MARGIN
    with pytest.raises(ValueError, match="velocity_gain = 'fast' is invalid"):
        ControllerSettings.from_flat(velocity_gain="fast")
    with pytest.raises(ValueError, match="velocity_gain_margin = 3.*does not apply"):
        ControllerSettings.from_flat(velocity_gain=3e4, velocity_gain_margin=3.0)
    with pytest.raises(ValueError, match="displacement_gain"):
        ControllerSettings.from_flat(velocity_gain="auto", displacement_gain=1e5)
    with pytest.raises(ValueError, match="velocity_gain_margin"):
        ControllerSettings.from_flat(velocity_gain="auto", velocity_gain_margin=1.0)


def test_vsmfxlms_vfb_auto_end_to_end(env):
    """The preset's velocity_gain='auto': the rule's gains in the kernel, identified with, and run."""
    c = controllers.make("vsmfxlms+vfb", env=env)
    assert c.settings.feedback.auto
    rec = controllers.run_episode(c, env, 400, seed=0)
    u = env.unwrapped
    expected = auto_velocity_gain(env, [(0, 0), (1, 1)], seed=c.settings.identification.seed)
    np.testing.assert_allclose(c.velocity_gain, expected)
    two_m_over_T = 2.0 * np.array([u.params.geometry.mass_pinion, u.params.geometry.mass_gear]) / u.sample_time
    np.testing.assert_allclose(c.velocity_gain / two_m_over_T, 1.0 / DEFAULT_GAIN_MARGIN, rtol=0.1)
    fb = c.kernel_records[0].feedback
    np.testing.assert_allclose(
        fb.velocity_gain, expected * u.params.displacement_scale / u.sample_time / c.force_unit, rtol=1e-12
    )
    assert str(expected[0])[:6] in c.secondary_path.meta["operating_controller"]  # identified with these gains
    assert not c.diverged and np.all(np.isfinite(rec.forces)) and np.any(rec.forces != 0.0)


def test_velocity_feedback_auto_and_margin(env):
    a = controllers.make("velocity-feedback", env=env, preset=None, gain="auto")
    b = controllers.make("velocity-feedback", env=env, preset=None, gain="auto", gain_margin=4.0)
    a.prepare(env)
    b.prepare(env)
    np.testing.assert_allclose(b.velocity_gain, 2.0 * a.velocity_gain)
    assert a.velocity_gain[1] > 3.0 * a.velocity_gain[0]  # the heavier gear bearing gets the larger gain
    with pytest.raises(ValueError, match="velocity_gain_margin"):
        controllers.make("velocity-feedback", env=env, preset=None, gain=3e4, gain_margin=4.0)


def test_auto_needs_collocated_sensors():
    env = GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=10, sensors=("x1", "x2"))
    with pytest.raises(ValueError, match="collocated displacement sensor"):
        controllers.make("velocity-feedback", env=env, preset=None, gain="auto")


def test_standard_presets_use_the_rule():
    from controllers.presets import preset_frequencies, preset_kwargs

    for f in preset_frequencies("vsmfxlms+vfb"):
        assert preset_kwargs("vsmfxlms+vfb", f)["velocity_gain"] == "auto"
