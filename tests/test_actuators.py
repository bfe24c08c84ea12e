"""Actuator dynamics, probe noise and the seeded burn-in jitter."""

from __future__ import annotations

import math

import numpy as np
import pytest

import controllers
from gear_env.actuators import PIEZO_ACTUATOR
from gear_env.config import EnvConfig
from gear_env.env import GearVibrationEnv, starting_state
from gear_env.sensors import PROBE_NOISE_052, PROBE_NOISE_DENSITY, probe_noise

BURN = {"burn_in_periods": 50}
FC = 18000.0


def _forces(env, actions):
    out = []
    for a in actions:
        out.append(env.step(np.asarray(a, dtype=np.float64))[4]["forces"])
    return np.array(out)


def test_first_order_step_response_is_exact_at_the_samples():
    env = GearVibrationEnv(actuator_bandwidth=FC, **BURN)
    env.reset(seed=0)
    n = np.arange(1, 11)
    f = _forces(env, [[1.0, -0.4]] * 10)
    expected = 1.0 - np.exp(-2.0 * math.pi * FC * n * env.sample_time)
    np.testing.assert_allclose(f[:, 0], 5000.0 * expected, rtol=1e-12)
    np.testing.assert_allclose(f[:, 1], -2000.0 * expected, rtol=1e-12)


def test_second_order_step_response_is_critically_damped_with_fc_at_minus_3_db():
    env = GearVibrationEnv(actuator_bandwidth=FC, actuator_order=2, **BURN)
    env.reset(seed=0)
    w = 2.0 * math.pi * FC / math.sqrt(math.sqrt(2.0) - 1.0)
    t = np.arange(1, 11) * env.sample_time
    f = _forces(env, [[1.0, 1.0]] * 10)
    np.testing.assert_allclose(f[:, 0], 5000.0 * (1.0 - (1.0 + w * t) * np.exp(-w * t)), rtol=1e-12)
    assert abs(1.0 / (1.0 + (2.0 * math.pi * FC / w) ** 2)) == pytest.approx(math.sqrt(0.5))  # |H(fc)|^2 = 1/2


@pytest.mark.parametrize("order", [1, 2])
def test_slew_limit_is_respected_and_forces_stay_within_the_limit(order):
    env = GearVibrationEnv(**{**PIEZO_ACTUATOR, "actuator_order": order}, **BURN)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    f = _forces(env, rng.uniform(-1.5, 1.5, (300, 2)))
    step = PIEZO_ACTUATOR["actuator_slew_rate"] * env.sample_time
    df = np.abs(np.diff(np.vstack([np.zeros(2), f]), axis=0))
    assert df.max() <= step * (1 + 1e-12)
    assert df.max() >= 0.999 * step  # the limit was reached: the test can fail
    assert np.abs(f).max() <= 5000.0


def test_bandwidth_zero_is_the_ideal_actuator_bit_for_bit():
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1.2, 1.2, (200, 2))
    a, b = GearVibrationEnv(**BURN), GearVibrationEnv(actuator_bandwidth=0.0, actuator_order=2, **BURN)
    a.reset(seed=3), b.reset(seed=3)
    for u in actions:
        ra, rb = a.step(u), b.step(u)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1]
        np.testing.assert_array_equal(ra[4]["forces"], 5000.0 * np.clip(u, -1, 1))
    # a very fast actuator approaches the ideal one
    c = GearVibrationEnv(actuator_bandwidth=1e9, **BURN)
    c.reset(seed=3)
    np.testing.assert_allclose(_forces(c, actions[:5]), 5000.0 * np.clip(actions[:5], -1, 1), rtol=1e-12)


def test_reset_zeroes_the_actuator_state():
    env = GearVibrationEnv(actuator_bandwidth=2000.0, actuator_order=2, **BURN)
    env.reset(seed=0)
    _forces(env, [[1.0, 1.0]] * 20)
    assert np.all(env.plant.act_state[0] > 0)
    _, info = env.reset(seed=0)
    assert np.all(env.plant.act_state == 0.0) and np.all(info["forces"] == 0.0)
    fresh = GearVibrationEnv(actuator_bandwidth=2000.0, actuator_order=2, **BURN)
    fresh.reset(seed=0)
    np.testing.assert_array_equal(_forces(env, [[0.5, -0.5]] * 3), _forces(fresh, [[0.5, -0.5]] * 3))


def test_the_effort_is_the_applied_force():
    env = GearVibrationEnv(actuator_bandwidth=FC, reward="sensor", reward_weights=(0.0, 1.0), **BURN)
    env.reset(seed=0)
    _, r, *_, info = env.step(np.array([1.0, 1.0]))
    assert r == pytest.approx(-np.mean((info["forces"] / 5000.0) ** 2), rel=1e-12)
    assert r > -1.0


@pytest.mark.filterwarnings("ignore:controller 'vsmfxlms'. the divergence guard:RuntimeWarning")
def test_compiled_closed_loop_equals_python_predict_loop_with_the_actuator_on():
    settings = dict(excitation_frequency=0.52, burn_in_periods=200, actuator_delay=1, **PIEZO_ACTUATOR)
    kw = dict(
        filter_length=8,
        harmonics=2,
        subharmonic_denominator=2,
        identification={"n_samples": 2048, "max_taps": 256, "max_length": 64, "harmonic_samples": 400},
    )
    e = GearVibrationEnv(**settings)
    c = controllers.make("vsmfxlms", env=e, preset=None, **kw)
    slow = controllers.run_episode(c, e, 600, seed=5, fast=False)
    e = GearVibrationEnv(**settings)
    fast = controllers.run_episode(c, e, 600, seed=5, fast=True)
    for f in ("states", "phases", "observations", "forces"):
        np.testing.assert_allclose(getattr(fast, f), getattr(slow, f), rtol=0, atol=1e-12, err_msg=f)
    assert np.abs(np.diff(fast.forces, axis=0)).max() <= PIEZO_ACTUATOR["actuator_slew_rate"] * e.sample_time * 1.000001


def test_burn_in_jitter_zero_is_todays_reset_and_seeds_pick_the_start():
    base = GearVibrationEnv(**BURN)
    zero = GearVibrationEnv(burn_in_jitter_periods=0, **BURN)
    for s in (0, 1):
        np.testing.assert_array_equal(base.reset(seed=s)[0], zero.reset(seed=s)[0])
        assert zero.step_count == starting_state(zero.system, 50)[1]
    j = GearVibrationEnv(burn_in_jitter_periods=20, **BURN)
    start = starting_state(j.system, 50)[1]
    counts, obs = [], []
    for s in (0, 1, 2, 0):
        o, _ = j.reset(seed=s)
        counts.append(j.step_count - start)
        obs.append(o)
    assert all(0 <= c < 20 * 20 * j.system.substeps for c in counts)
    assert len(set(counts[:3])) == 3  # seeds give different starts
    assert counts[3] == counts[0] and np.array_equal(obs[3], obs[0])  # the same seed reproduces
    assert not np.array_equal(obs[0][:2], obs[1][:2])
    # an explicit initial state is not jittered
    j.reset(seed=1, options={"initial_state": base.state.copy()})
    assert j.step_count == 0


def test_new_settings_are_validated():
    for bad in ({"actuator_order": 3}, {"actuator_bandwidth": -1.0}, {"actuator_slew_rate": float("nan")}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            EnvConfig(**bad)
    with pytest.raises(ValueError, match="burn_in_jitter_periods"):
        EnvConfig(burn_in_jitter_periods=-1)


def test_probe_noise_value():
    cfg = EnvConfig(excitation_frequency=0.52)
    env = GearVibrationEnv(cfg)
    nyquist = 0.5 / env.sample_time
    expected = PROBE_NOISE_DENSITY * math.sqrt(nyquist) / 1e-6
    assert probe_noise(cfg) == pytest.approx(expected, rel=1e-12)
    assert probe_noise(cfg) == pytest.approx(0.01325, rel=1e-3)
    assert PROBE_NOISE_052 == pytest.approx(probe_noise(cfg), rel=5e-3)
    assert probe_noise(cfg, bandwidth=1e4) == pytest.approx(75e-12 * 100 / 1e-6)
    assert probe_noise(cfg.replace(excitation_frequency=2.49)) > probe_noise(cfg)
    with pytest.raises(ValueError, match="bandwidth"):
        probe_noise(cfg, bandwidth=0.0)


def test_piezo_actuator_follows_from_its_datasheet_numbers():
    from gear_env import actuators

    assert actuators.STACK_CAPACITANCE == pytest.approx(3.5e-6)
    assert PIEZO_ACTUATOR["actuator_bandwidth"] == 18000.0  # 63 kHz uF / 3.5 uF
    slew = math.sqrt(2) * 0.9 / 3.5e-6 * 5000 / 150
    assert PIEZO_ACTUATOR["actuator_slew_rate"] == pytest.approx(slew, rel=0.02)
    EnvConfig(**PIEZO_ACTUATOR)  # valid settings


def test_standard_episode_seeds_its_start_and_identification():
    from gear_bench.core.episodes import STANDARD, STANDARD_JITTER_PERIODS, EpisodeSpec, identification_seed
    from gear_bench.core.runner import make_controller

    spec = STANDARD.spec
    assert spec.env.burn_in_jitter_periods == STANDARD_JITTER_PERIODS == 20 and spec.seeded_identification
    assert [identification_seed(spec, s) for s in (0, 1, 2)] == [12345, 12346, 12347]
    assert identification_seed(EpisodeSpec(), 2) is None
    # settings at their defaults stay out of the result keys (earlier results keep their keys)
    plain = EpisodeSpec().to_dict()
    for k in ("actuator_bandwidth", "actuator_order", "actuator_slew_rate", "burn_in_jitter_periods"):
        assert k not in plain and k in EpisodeSpec().to_dict(complete=True)
    assert "seeded_identification" not in plain
    assert EpisodeSpec.from_dict(spec.to_dict()) == spec
    env = GearVibrationEnv(burn_in_periods=50)
    vsm = make_controller(controllers, "vsmfxlms", env, {}, 12347)
    assert vsm.settings.identification.seed == 12347
    seven = make_controller(controllers, "vsmfxlms", env, {"identification_seed": 7}, 12347)
    assert seven.settings.identification.seed == 7
    assert make_controller(controllers, "vsmfxlms", env, {}, None).settings.identification.seed == 12345
    make_controller(controllers, "velocity-feedback", env, {}, 12347)  # no identification: nothing passed


def test_summary_interval_is_the_t_interval_over_seeds():
    from gear_bench.standard.tables import aggregate, interval95, summary_table

    vals = [-10.0, -12.0, -11.0]
    hw = interval95(vals)
    assert hw == pytest.approx(4.302653 * 1.0 / math.sqrt(3), rel=1e-6)
    assert math.isnan(interval95([1.0]))
    rows = [
        dict(label="x", controller="x", group="standard", frequency=0.52, status="ok", message="",
             rms_reduction_db=v, dte_rms_change_db=0.5)
        for v in vals
    ]  # fmt: skip
    a = aggregate(rows)[("x", 0.52)]
    assert a["rms_reduction_db"] == pytest.approx(-11.0) and a["rms_reduction_db_ci95"] == pytest.approx(hw)
    assert a["dte_rms_change_db_ci95"] == 0.0
    assert "-11.0 ± 2.5" in summary_table(rows)
