"""The secondary path over speed (controllers.identification.over_speed, controllers.kernel.path_schedule)."""

from __future__ import annotations

import numpy as np
import pytest

import controllers
from controllers.identification import PathOverSpeed, SecondaryPath, identify_path_over_speed, over_speed, speed_grid
from controllers.kernel.path_schedule import follow_speed, harmonic_blocks, harmonic_gains
from controllers.settings import ControllerSettings
from gear_env.env import GearVibrationEnv

# a frequency sweep over mesh periods: a short ramp 0.52 -> 0.56 (no drive limit)
RAMP = {"excitation_frequency": [(0.0, 0.52), (5.0, 0.52), (45.0, 0.56)]}
SWEEP = {"schedule_time": "mesh_periods", "speed_change": "sweep"}
QUICK = {"n_samples": 1024, "max_taps": 64, "max_length": 32}  # a cheap identification


@pytest.fixture(scope="module")
def env():
    return GearVibrationEnv(excitation_frequency=0.52)


def test_at_a_constant_speed_the_path_over_speed_is_the_plain_filter(env):
    plain = controllers.make("vsmfxlms", env=env)
    plain.prepare(env, 0)
    a = controllers.run_episode(plain, env, 1200, 0)
    tracking = controllers.make("vsmfxlms", env=env, schedule_path=True)
    tracking.prepare(env, 0)
    assert tracking.path_over_speed.speeds.tolist() == [0.52] and tracking.kernel_records[0].path_schedule.on
    b = controllers.run_episode(tracking, env, 1200, 0)
    np.testing.assert_array_equal(a.forces, b.forces)
    c = controllers.run_episode(tracking, env, 200, 0, fast=False)  # the predict path
    np.testing.assert_array_equal(c.forces, a.forces[:200])


def test_the_grid_covers_the_schedule_from_the_start_speed():
    ramp = GearVibrationEnv(excitation_frequency=0.52, schedule=RAMP, **SWEEP)
    np.testing.assert_allclose(speed_grid(ramp, 0.05), [0.52, 0.57])
    np.testing.assert_allclose(speed_grid(ramp, 0.02), [0.52, 0.54, 0.56])
    down = GearVibrationEnv(excitation_frequency=0.6, schedule={"excitation_frequency": [(0, 0.6), (9, 0.43)]}, **SWEEP)
    np.testing.assert_allclose(speed_grid(down, 0.1), [0.4, 0.5, 0.6])
    with pytest.raises(ValueError, match="do not cover the env's speed range 0.52 .. 0.56"):
        speed_grid(ramp, speeds=[0.52, 0.55])
    with pytest.raises(ValueError, match="path_speeds"):
        speed_grid(ramp, speeds=[0.6, 0.5])


def _lti_path(fu: float, fir: np.ndarray, P: np.ndarray) -> SecondaryPath:
    """A synthetic path: taps ``fir`` (2, 2, L) and the harmonic matrix of the gains ``P`` (1, 2, 2, 1) at order 1."""
    C = harmonic_blocks(P, np.zeros_like(P))
    return SecondaryPath(fir, fir, 20, 1e-4, fu, 10, 0.0, {}, {}, np.array([1.0]), C)


def _table_gains(table: np.ndarray, K: int = 2, J: int = 2, No: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """``(P, Q)`` of a kernel notch table ``table[m, ab, ((k J + j) No + o) 2 + c] = C[m, k, j, o, c, ab]``."""
    C = table.reshape(No, 2, K, J, No, 2).transpose(0, 2, 3, 4, 5, 1)
    return harmonic_gains(C)


def test_interpolation_is_exact_at_grid_speeds_and_phase_continuous_across_pi(env):
    rng = np.random.default_rng(0)
    ctrl = controllers.make(
        "fxlms+notch", env=env, preset=None, harmonics=1, subharmonic_denominator=1, schedule_path=True
    )
    firs = [rng.normal(size=(2, 2, 8)), rng.normal(size=(2, 2, 8))]
    mag = np.array([0.5, 1.0, 2.0, 4.0]).reshape(1, 2, 2, 1)
    ph0 = np.array([3.0, -1.0, 0.5, 2.0]).reshape(1, 2, 2, 1)
    ph1 = np.array([-3.0, -0.8, 0.3, 2.5]).reshape(1, 2, 2, 1)  # entry 0 crosses +-pi: 3.0 -> -3.0 (+0.28 rad)
    paths = [_lti_path(ctrl.force_unit, f, mag * np.exp(1j * p)) for f, p in zip(firs, (ph0, ph1), strict=True)]
    ctrl.path_over_speed = PathOverSpeed([0.5, 0.6], paths)
    ctrl._needs_path = False
    ctrl._set_path(paths[0])
    cfg, st = ctrl.kernel_records
    for g, s in enumerate((0.5, 0.6)):
        st.speed[0] = s
        follow_speed(cfg, st)
        np.testing.assert_array_equal(st.sh, firs[g])
        np.testing.assert_array_equal(st.harmonic, cfg.path_schedule.table[g])
    st.speed[0] = 0.55
    follow_speed(cfg, st)
    np.testing.assert_allclose(st.sh, 0.5 * (firs[0] + firs[1]), rtol=1e-12)
    P, Q = _table_gains(st.harmonic)
    np.testing.assert_allclose(np.abs(P), mag, rtol=1e-12)  # the magnitude is kept, not averaged through zero
    mid = np.angle(P).ravel()
    assert abs(abs(mid[0]) - np.pi) < 1e-12  # 3.0 and -3.0 meet at pi: the short way round
    np.testing.assert_allclose(mid[1:], [-0.9, 0.4, 2.25], atol=1e-12)
    np.testing.assert_allclose(Q, 0.0, atol=1e-12)
    phases = []
    for s in np.linspace(0.5, 0.6, 41):  # continuous: small steps of the phase between the grid speeds
        st.speed[0] = s
        follow_speed(cfg, st)
        phases.append(np.angle(_table_gains(st.harmonic)[0].ravel()[0] * np.exp(-1j * 3.0)))
    assert np.max(np.abs(np.diff(phases))) < 0.02


def test_harmonic_gains_and_blocks_are_inverse():
    rng = np.random.default_rng(1)
    C = rng.normal(size=(3, 2, 2, 3, 2, 2))
    np.testing.assert_allclose(harmonic_blocks(*harmonic_gains(C)), C, rtol=1e-12, atol=1e-15)


def test_the_path_over_speed_is_cached_in_memory_and_on_disk(tmp_path):
    ramp = GearVibrationEnv(excitation_frequency=0.52, schedule=RAMP, **SWEEP)
    first = identify_path_over_speed(ramp, speed_step=0.05, cache_dir=tmp_path, **QUICK)
    assert first.speeds.tolist() == [0.52, 0.57] and not first.meta["reused"]
    assert first.paths[0].meta["excitation_frequency"] == 0.52 and first.paths[1].meta["excitation_frequency"] == 0.57
    assert list(tmp_path.glob("path_over_speed_*.npz"))
    again = identify_path_over_speed(ramp, speed_step=0.05, cache_dir=tmp_path, **QUICK)
    assert again.meta["reused"]
    over_speed._CACHE.clear()
    loaded = identify_path_over_speed(ramp, speed_step=0.05, cache_dir=tmp_path, **QUICK)
    assert loaded.meta["reused"]
    for a, b in zip(first.paths, loaded.paths, strict=True):
        np.testing.assert_array_equal(a.fir, b.fir)
    other = identify_path_over_speed(ramp, speed_step=0.02, cache_dir=tmp_path, **QUICK)  # another grid: another key
    assert not other.meta["reused"] and other.speeds.size == 3


def test_a_filter_follows_the_ramp_the_same_in_predict_and_the_compiled_loop():
    ramp = GearVibrationEnv(excitation_frequency=0.52, schedule=RAMP, **SWEEP)
    ctrl = controllers.make("fxlms-tracking", env=ramp, identification=QUICK)
    ctrl.prepare(ramp, 0)
    a = controllers.run_episode(ctrl, ramp, 1000, 0)
    b = controllers.run_episode(ctrl, ramp, 1000, 0, fast=False)
    np.testing.assert_array_equal(a.forces, b.forces)
    st = ctrl.kernel_records[1]
    assert 0.52 < st.path_speed[0] <= 0.56  # the path model moved with the speed
    np.testing.assert_array_equal(st.sh.shape[2], ctrl.kernel_records[0].path_schedule.fir.shape[3])


def test_bad_settings_are_refused(env):
    with pytest.raises(ValueError, match="schedule_path .* this controller has none"):
        ControllerSettings.from_flat(schedule_path=True)
    with pytest.raises(ValueError, match="schedule_path and online_modelling"):
        controllers.make("fxlms", env=env, schedule_path=True, online_modelling=True)
    with pytest.raises(ValueError, match="cannot follow a given secondary_path"):
        ControllerSettings.from_flat(broadband=True, schedule_path=True, secondary_path="path.npz")
    with pytest.raises(ValueError, match="path_speeds"):
        controllers.make("fxlms", env=env, schedule_path=True, path_speeds=[0.6, 0.5])
    with pytest.raises(ValueError, match="path_speed_step"):
        controllers.make("fxlms", env=env, schedule_path=True, path_speed_step=0.0)
    with pytest.raises(ValueError, match="schedule_path = 'yes' is invalid"):
        controllers.make("fxlms", env=env, schedule_path="yes")
    ctrl = controllers.make("fxlms", env=env, schedule_path=True, path_speeds=[0.3, 0.5])
    with pytest.raises(ValueError, match="do not cover the env's speed range 0.52 .. 0.52"):
        ctrl.prepare(env, 0)
