"""The tracking filters on the realistic rig: presets, the FIR's harmonic matrix at a fixed rate, the slew bound."""

from __future__ import annotations

import math

import numpy as np
import pytest

import controllers
from controllers.identification import PathOverSpeed, SecondaryPath
from controllers.kernel import loop
from controllers.kernel.path_schedule import harmonic_gains, limit_notch_slew
from controllers.path_tracking import lti_harmonic_matrix, notch_slew, samples_per_mesh_at
from controllers.presets import PRESETS, preset_kwargs
from controllers.settings import ControllerSettings
from gear_env.actuators import PIEZO_ACTUATOR
from gear_env.env import GearVibrationEnv
from gear_env.rig import realistic_rig

QUICK = {"n_samples": 1024, "max_taps": 64, "max_length": 32, "injection_rms": 10.0}  # a cheap identification
# a short speed sweep over mesh periods at the realistic rig's fixed 100 kHz
RAMP = {"excitation_frequency": [(0.0, 0.52), (5.0, 0.52), (45.0, 0.6)]}
SWEEP = {"schedule_time": "mesh_periods", "speed_change": "sweep"}


@pytest.fixture(scope="module")
def ramp():
    return GearVibrationEnv(realistic_rig(0.52, schedule=RAMP, **SWEEP))


def test_the_realistic_presets_of_the_tracking_filters_exist_and_adapt_on_the_accelerometers(ramp):
    for name in ("vsmfxlms-tracking", "vsmfxlms+vfb-tracking"):
        assert name in PRESETS["realistic"]
        ctrl = controllers.make(name, env=ramp)
        assert ctrl.error_sensors == ("ahy1", "ahy2")
        s = ctrl.settings
        assert s.identification.schedule_path and s.notch.harmonic_model == "fir"
        assert s.notch.slew_limit == 3 * PIEZO_ACTUATOR["actuator_slew_rate"]
        assert s.notch.normalisation == "matrix" and np.array_equal(ctrl.orders, [1.0, 2.0, 3.0])
    for f in (0.52, 1.05, 2.49):  # the hybrid's inner loop: the realistic velocity-feedback gains
        vfb = preset_kwargs("vsmfxlms+vfb-tracking", f, "realistic")["velocity_gain"]
        assert vfb == preset_kwargs("velocity-feedback", f, "realistic")["gain"]
    one = preset_kwargs("vsmfxlms-tracking", 0.4, "realistic")  # one setting for every speed
    assert one == preset_kwargs("vsmfxlms-tracking", 2.6, "realistic")


def test_the_lti_harmonic_matrix_reads_the_response_at_a_fractional_samples_per_mesh():
    h = np.zeros((1, 1, 8))
    h[0, 0, 2] = 1.0  # a pure delay of 3 samples
    spm = 100000.0 / 3121.9  # the realistic rig's 100 kHz at Omega = 0.52
    C = lti_harmonic_matrix(h, [1.0, 2.0], spm)
    P, Q = harmonic_gains(C)
    for o, order in enumerate((1.0, 2.0)):
        np.testing.assert_allclose(P[o, 0, 0, o], np.exp(-1j * 2 * math.pi * order * 3 / spm), rtol=1e-12)
    np.testing.assert_allclose(P[0, 0, 0, 1], 0.0)
    np.testing.assert_allclose(Q, 0.0, atol=1e-15)


def test_at_a_fixed_rate_one_fir_serves_the_grid_at_each_speeds_order_frequency(ramp):
    ctrl = controllers.make("vsmfxlms-tracking", env=ramp, identification=QUICK, path_speed_step=0.04)
    ctrl.prepare(ramp, 0)
    over = ctrl.path_over_speed
    assert over.meta["one_fir"] and over.speeds.tolist() == [0.52, 0.56, 0.6]
    assert all(p is over.paths[0] for p in over.paths)  # one identification
    ps = ctrl.kernel_records[0].path_schedule
    h = over.paths[0].impulse_response
    for g, s in enumerate(over.speeds):
        spm = samples_per_mesh_at(ramp, s)
        assert spm == pytest.approx(1e5 / ramp.unwrapped.params.mesh_frequency(s))
        C = lti_harmonic_matrix(h, ctrl.orders, spm)
        from controllers.kernel.build import notch_config

        np.testing.assert_allclose(ps.table[g], notch_config(ctrl.settings, ctrl.orders, C, 2, 2).harmonic)
    assert not np.allclose(ps.table[0], ps.table[-1])  # the orders moved through the response


def _slew_ctrl(ramp, **kw):
    ctrl = controllers.make("vsmfxlms-tracking", env=ramp, identification=QUICK, **kw)
    rng = np.random.default_rng(2)
    fir = rng.normal(size=(2, 2, 16)) * 0.01
    sp = SecondaryPath(fir, fir, 20, 1e-5, ctrl.force_unit, 16, 0.0)
    ctrl.path_over_speed = PathOverSpeed([0.5, 0.6], [sp, sp], {"one_fir": True})
    ctrl._needs_path = False
    ctrl._set_path(sp)
    return ctrl


def test_the_notch_weights_are_scaled_onto_the_slew_rate_at_the_tachometer_speed(ramp):
    ctrl = _slew_ctrl(ramp, notch_slew_limit="actuator")
    cfg, st = ctrl.kernel_records
    S = ramp.unwrapped.config.actuator_slew_rate
    bound = S / (2 * math.pi * ramp.unwrapped.params.mesh_frequency(1.0) * ctrl.force_unit)
    assert cfg.path_schedule.notch_slew == pytest.approx(bound) and notch_slew(ctrl) == pytest.approx(bound)
    st.wn[:] = [[[3.0, 4.0], [0.0, 0.1], [0.0, 0.0]], [[1e-4, 0.0], [0.0, 0.0], [0.0, 0.0]]]
    st.wn_prev[:] = st.wn
    before = st.wn.copy()
    st.speed[0] = 0.55
    limit_notch_slew(cfg, st)
    amp = np.hypot(st.wn[..., 0], st.wn[..., 1])
    slew = (amp * ctrl.orders).sum(axis=1)  # sum_o o A_jo, per actuator
    assert slew[0] == pytest.approx(bound / 0.55)  # actuator 0 was beyond: scaled onto the bound
    slew_before = (np.hypot(before[0, :, 0], before[0, :, 1]) * ctrl.orders).sum()
    np.testing.assert_allclose(st.wn[0], before[0] * (bound / 0.55) / slew_before, rtol=1e-12)  # one factor
    np.testing.assert_array_equal(st.wn[1], before[1])  # actuator 1 within: untouched
    np.testing.assert_array_equal(st.wn_prev, st.wn)
    # the force of one line at the bound: its slew 2 pi f A is the amplifier's
    f_mesh = ramp.unwrapped.params.mesh_frequency(0.55)
    assert 2 * math.pi * f_mesh * (slew[0] * ctrl.force_unit) == pytest.approx(S)


def test_a_filter_run_keeps_the_notch_within_the_slew_bound(ramp):
    ctrl = controllers.make("vsmfxlms-tracking", env=ramp, identification=QUICK, notch_step_size=0.05, notch_effort=0.0)
    ctrl.prepare(ramp, 0)
    controllers.run_episode(ctrl, ramp, 1500, 0)
    cfg, st = ctrl.kernel_records
    slew = (np.hypot(st.wn[..., 0], st.wn[..., 1]) * ctrl.orders).sum(axis=1)
    assert np.all(slew <= cfg.path_schedule.notch_slew / st.speed[0] * (1 + 1e-9))
    plain = controllers.make("vsmfxlms", env=ramp, identification=QUICK)  # no path over speed, no slew bound
    controllers.run_episode(plain, ramp, 50, 0)
    assert len(loop.run_samples.signatures) == 1  # the slew bound's fields keep one compiled kernel for both


def test_bad_slew_settings_are_refused(ramp):
    with pytest.raises(ValueError, match="notch_slew_limit reads the tachometer speed"):
        ControllerSettings.from_flat(notch=True, notch_slew_limit="actuator")
    with pytest.raises(ValueError, match="notch_slew_limit = 'amplifier' is invalid"):
        controllers.make("vsmfxlms-tracking", env=ramp, notch_slew_limit="amplifier")
    with pytest.raises(ValueError, match="notch_slew_limit = -1"):
        controllers.make("vsmfxlms-tracking", env=ramp, notch_slew_limit=-1.0)
    ideal = GearVibrationEnv(excitation_frequency=0.52)  # the paper rig's ideal actuator: no slew rate to read
    ctrl = controllers.make("vsmfxlms-tracking", env=ideal, identification=QUICK, notch_slew_limit="actuator")
    with pytest.raises(ValueError, match="needs an env whose actuator has a slew rate"):
        ctrl.prepare(ideal, 0)


def test_a_plain_notch_reads_the_fir_at_the_fixed_rates_samples_per_mesh():
    """Without schedule_path, harmonic_model='fir' at 100 kHz reads the FIR at rate / f_mesh (32.03 samples per
    mesh period at 0.52), not at the synchronous samples_per_mesh the path was stored with."""
    env = GearVibrationEnv(realistic_rig(0.52))
    ctrl = controllers.make("vsmfxlms", env=env, identification=QUICK, harmonic_model="fir")
    ctrl.prepare(env, 0)
    sp = ctrl.secondary_path
    from controllers.kernel.build import notch_config

    spm = samples_per_mesh_at(env, 0.52)
    assert spm != env.unwrapped.system.samples_per_mesh
    want = notch_config(ctrl.settings, ctrl.orders, lti_harmonic_matrix(sp.impulse_response, ctrl.orders, spm), 2, 2)
    got = ctrl.kernel_records[0].notch.harmonic
    np.testing.assert_allclose(got, want.harmonic, rtol=1e-12)
    stale = notch_config(ctrl.settings, ctrl.orders, sp.harmonic_matrix_for(ctrl.orders), 2, 2).harmonic
    assert not np.allclose(got, stale)
