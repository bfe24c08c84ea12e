"""Adaptive controllers: promises of the update rules on linear test plants, and the policy contract."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import controllers
from controllers.fxlms import FxLMS, FxLMSNotch, NotchFxLMS, VSMFxLMS
from controllers.kernel import versiera_step
from controllers.secondary_path import SecondaryPath, default_force_unit
from gear_env.env import GearVibrationEnv

N = 20  # samples per mesh period of the test env


@pytest.fixture(scope="module")
def env():
    return GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=10)


def path_from_taps(env, s: np.ndarray) -> SecondaryPath:
    return SecondaryPath(s, s, N, env.sample_time, default_force_unit(env), s.shape[2], 0.0)


def obs_vector(e, Phi, H=3):
    o = np.zeros(2 + 2 * H)
    o[:2] = e
    h = np.arange(1, H + 1)
    o[2::2] = np.sin(h * Phi)
    o[3::2] = np.cos(h * Phi)
    return o.astype(np.float32)  # the env's observations are float32


def simulate(ctrl, s, d_fn, n):
    """Linear plant e = d + S * u (taps at delays 1..L); returns errors (n, K)."""
    umax = ctrl._cfg.umax
    L = s.shape[2]
    u_hist = np.zeros((s.shape[1], L))
    E = np.empty((n, s.shape[0]))
    for i in range(n):
        Phi = 2 * np.pi * i / N
        e = d_fn(i, Phi) + np.einsum("kji,ji->k", s, u_hist)
        a, _ = ctrl.predict(obs_vector(e, Phi))
        u_hist[:, 1:] = u_hist[:, :-1]
        u_hist[:, 0] = np.asarray(a, dtype=np.float64) * umax
        E[i] = e
    return E


def test_fxlms_matches_lms_when_secondary_path_is_identity(env):
    # identity path (one-sample delay, no cross terms) and a 'sensor' reference: the update is
    # plain LMS on the reference tap line; compute that LMS here and compare to 1e-12
    s = np.zeros((2, 2, 1))
    s[0, 0, 0] = s[1, 1, 0] = 1.0
    mu, L = 1e-3, 4
    ctrl = FxLMS(env, secondary_path=path_from_taps(env, s), reference="sensor", step_size=mu, filter_length=L)
    ctrl.reset()
    umax = ctrl._cfg.umax
    rng = np.random.default_rng(1)
    e_seq = rng.normal(size=(300, 2)).astype(np.float32).astype(np.float64)
    w = np.zeros((2, 2, L))  # (j, r, t)
    x_taps = np.zeros((2, L))
    fr_taps = np.zeros((2, 2, 2, L))  # (k, j, r, t)
    x_prev = np.zeros(2)
    for i in range(300):
        e = e_seq[i]
        ctrl.predict(obs_vector(e, 2 * np.pi * i / N))
        # reference LMS: filtered reference through identity = previous reference sample
        fr_taps[..., 1:] = fr_taps[..., :-1]
        for k in range(2):
            fr_taps[k, k, :, 0] = x_prev
            fr_taps[k, 1 - k, :, 0] = 0.0
        if i > 0:
            w -= 2 * mu * np.einsum("k,kjrt->jrt", e, fr_taps)
        x_taps[:, 1:] = x_taps[:, :-1]
        x_taps[:, 0] = e
        x_prev = e.copy()
        y = np.einsum("jrt,rt->j", w, x_taps)
        assert np.all(np.abs(y) < umax)
    np.testing.assert_allclose(ctrl.weights["broadband"], w, rtol=0, atol=1e-12)


def test_fxlms_converges_to_the_known_optimum(env):
    # single path, IMC reference with the exact model: x = d. For d = A sin(w n) the optimum
    # 2-tap filter makes S * (w0 x(n) + w1 x(n-1)) = -d; FxLMS must reach zero error and those weights
    s = np.zeros((2, 2, 1))
    s[0, 0, 0] = 0.8
    s[1, 1, 0] = 0.5
    ctrl = FxLMS(env, secondary_path=path_from_taps(env, s), step_size=2e-2, filter_length=2)
    E = simulate(ctrl, s, lambda i, Phi: np.array([np.sin(Phi), np.cos(2 * Phi)]), 20000)
    assert np.sqrt(np.mean(E[-500:] ** 2)) < 1e-3
    # optimum: u(n) = -d(n+1)/S = w0 d(n) + w1 d(n-1): sin(a + w) = 2 cos w sin a - sin(a - w)
    w_ = 2 * np.pi / N
    for j, g, w in ((0, 0.8, w_), (1, 0.5, 2 * w_)):
        np.testing.assert_allclose(ctrl.weights["broadband"][j, j], [-2 * np.cos(w) / g, 1.0 / g], atol=1e-3)
        assert np.all(np.abs(ctrl.weights["broadband"][j, 1 - j]) < 1e-3)


def test_notch_cancels_a_tone_through_a_known_path_by_40_dB(env):
    s = np.zeros((2, 2, 5))
    s[0, 0] = [0.5, -0.3, 0.2, 0.1, 0.05]
    s[1, 1] = [0.4, 0.2, -0.1, 0.0, 0.02]
    s[0, 1] = [0.1, 0.0, 0.05, 0.0, 0.0]
    s[1, 0] = [0.05, 0.1, 0.0, 0.0, 0.0]
    ctrl = NotchFxLMS(
        env,
        secondary_path=path_from_taps(env, s),
        harmonic_model="fir",
        harmonics=3,
        subharmonic_denominator=1,
        step_size=0.1,
        normalised=True,
    )

    def d(i, Phi):
        # small enough that the forces stay inside the force limit (no clipping)
        return 0.1 * np.array([np.sin(Phi + 0.3) + 0.5 * np.cos(2 * Phi), 0.7 * np.sin(3 * Phi)])

    E = simulate(ctrl, s, d, 4000)
    D = np.array([d(i, 2 * np.pi * i / N) for i in range(4000)])
    reduction = 20 * np.log10(np.sqrt(np.mean(E[-500:] ** 2)) / np.sqrt(np.mean(D[-500:] ** 2)))
    assert reduction <= -40.0


def test_combined_structure_converges_on_linear_plant(env):
    s = np.zeros((2, 2, 4))
    s[0, 0] = [0.6, 0.2, 0.1, 0.0]
    s[1, 1] = [0.5, -0.1, 0.05, 0.0]
    for cls, kw in ((FxLMSNotch, {"step_size": 5e-3}), (VSMFxLMS, {"beta": 1e-2, "alpha": 10.0, "momentum": 0.3})):
        ctrl = cls(
            env,
            secondary_path=path_from_taps(env, s),
            harmonic_model="fir",
            harmonics=2,
            subharmonic_denominator=1,
            filter_length=4,
            **kw,
        )
        E = simulate(ctrl, s, lambda i, Phi: np.array([np.sin(Phi), 0.5 * np.cos(2 * Phi + 1.0)]), 4000)
        assert np.sqrt(np.mean(E[-500:] ** 2)) < 0.05 * np.sqrt(np.mean(E[:100] ** 2)), cls.name


def test_momentum_update_obeys_eq22(env):
    s = np.zeros((2, 2, 2))
    s[0, 0] = [0.7, 0.2]
    s[1, 1] = [0.5, 0.1]
    mu, eta = 3e-3, 0.6
    ctrl = NotchFxLMS(
        env,
        secondary_path=path_from_taps(env, s),
        harmonic_model="fir",
        harmonics=2,
        subharmonic_denominator=1,
        step_size=mu,
        momentum=eta,
    )
    rng = np.random.default_rng(3)
    w_prev = np.zeros((2, 2, 2))
    w = np.zeros((2, 2, 2))
    for i in range(50):
        Phi = 2 * np.pi * i / N
        e = rng.normal(size=2).astype(np.float32).astype(np.float64)
        ctrl.predict(obs_vector(e, Phi))
        if i == 0:
            assert np.all(ctrl.weights["notch"] == 0.0)
            continue
        grad = np.einsum("k,kjoc->joc", e, ctrl._rn)  # filtered references used at this sample
        expected = w - 2 * mu * grad + eta * (w - w_prev)
        np.testing.assert_allclose(ctrl.weights["notch"], expected, rtol=0, atol=1e-13)
        w_prev, w = w, expected


def test_versiera_step_is_bounded_and_grows_with_weighted_error_energy():
    beta, alpha, L = 0.01, 5.0, 4
    eh = np.zeros(L)
    prev = -1.0
    for v in (0.0, 0.1, 1.0, 10.0, 1e6):
        eh[:] = v
        mu = versiera_step(beta, alpha, eh, L - 1, L)
        assert 0.0 <= mu < beta
        assert mu > prev or (v == 1e6 and mu >= prev)
        prev = mu
    # weights l / L: the newest sample (head) counts 1, the oldest 1/L (Eq. 15)
    eh[:] = 0.0
    head = 2
    eh[head] = 1.0
    assert versiera_step(beta, alpha, eh, head, L) == pytest.approx(beta * (1 - 1 / (1 + alpha * 1.0)), abs=1e-15)
    eh[:] = 0.0
    eh[(head + 1) % L] = 1.0  # the oldest of the block
    assert versiera_step(beta, alpha, eh, head, L) == pytest.approx(beta * (1 - 1 / (1 + alpha / L)), abs=1e-15)
    # L = 1 is Eq. 14
    assert versiera_step(beta, alpha, np.array([2.0]), 0, 1) == pytest.approx(beta * (1 - 1 / (1 + 2 * alpha)))


def test_diverging_filter_stops_and_never_outputs_nan(env):
    s = np.zeros((2, 2, 1))
    s[0, 0, 0] = s[1, 1, 0] = 1.0
    ctrl = NotchFxLMS(
        env,
        secondary_path=path_from_taps(env, s),
        harmonic_model="fir",
        harmonics=1,
        subharmonic_denominator=1,
        step_size=50.0,
        max_weight=1e6,
    )
    with pytest.warns(RuntimeWarning, match="'notch-fxlms': the divergence guard stopped") as caught:
        E = simulate(ctrl, -s, lambda i, Phi: np.array([np.sin(Phi), 0.0]), 300)  # wrong-sign plant
    assert ctrl.diverged and ctrl.info["diverged"]
    assert np.all(np.isfinite(E))
    a, _ = ctrl.predict(obs_vector([np.nan, 1.0], 0.0))
    assert np.all(a == 0.0)
    ctrl.reset()
    assert not ctrl.diverged and np.all(ctrl.weights["notch"] == 0.0)
    # once per controller: not at every sample, not again after a reset
    assert sum("divergence guard" in str(w.message) for w in caught) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(ctrl, -s, lambda i, Phi: np.array([np.sin(Phi), 0.0]), 300)
    assert ctrl.diverged


def test_same_seed_same_actions_and_reset_clears_state(env):
    s = np.zeros((2, 2, 3))
    s[0, 0] = [0.6, 0.2, 0.1]
    s[1, 1] = [0.5, -0.1, 0.05]
    ctrl = VSMFxLMS(
        env,
        secondary_path=path_from_taps(env, s),
        harmonic_model="fir",
        harmonics=2,
        subharmonic_denominator=2,
        filter_length=4,
        beta=1e-2,
    )

    def actions():
        ctrl.reset()
        rng = np.random.default_rng(7)
        out = []
        for i in range(200):
            a, _ = ctrl.predict(obs_vector(rng.normal(size=2), 2 * np.pi * i / N))
            out.append(a)
        return np.array(out)

    a1 = actions()
    assert np.any(a1 != 0)
    a2 = actions()
    np.testing.assert_array_equal(a1, a2)
    ctrl.reset()
    assert np.all(ctrl.weights["broadband"] == 0) and np.all(ctrl.weights["notch"] == 0)
    assert ctrl.info["samples"] == 0


def test_velocity_feedback_is_minus_gain_times_backward_difference(env):
    g = 2e4
    ctrl = controllers.make("velocity-feedback", env=env, preset=None, gain=g)
    bc, T, fl = env.params.displacement_scale, env.sample_time, env.force_limit
    y = np.array([[0.0, 0.0], [0.01, -0.02], [0.03, -0.01]])
    out = [ctrl.predict(obs_vector(v, 0.0))[0] for v in y]
    assert np.all(out[0] == 0)
    for i in (1, 2):
        expected = np.clip(-g * (y[i] - y[i - 1]) * bc / T / fl, -1, 1)
        np.testing.assert_allclose(out[i], expected, rtol=1e-6)


def test_registry_names_and_bad_input(env):
    for name in ("none", "velocity-feedback", "fxlms", "notch-fxlms", "fxlms+notch", "vsmfxlms", "vsmfxlms+vfb"):
        assert name in controllers.available()
    with pytest.raises(ValueError, match="step_rule"):
        FxLMS(env, secondary_path=path_from_taps(env, np.ones((2, 2, 1))), step_rule="adam")
    with pytest.raises(ValueError, match="momentum"):
        VSMFxLMS(env, secondary_path=path_from_taps(env, np.ones((2, 2, 1))), momentum=1.0)
    with pytest.raises(ValueError, match="reference"):
        FxLMS(env, secondary_path=path_from_taps(env, np.ones((2, 2, 1))), reference="mic")
    with pytest.raises(ValueError, match="env is required"):
        controllers.make("fxlms")
    with pytest.raises(ValueError, match="harmonics >= 1"):
        controllers.make("none", env=GearVibrationEnv(harmonics=0, burn_in_periods=10))


def test_matrix_normalised_notch_with_effort_weight_reaches_the_tikhonov_point(env):
    # ill-conditioned 2x2 path (nearly collinear columns); the steady state must solve
    # (C^T C / 2 + rho I) w = -C^T E / 2 (the minimum of mean(e^2) + rho |w|^2), reached fast
    s = np.zeros((2, 2, 3))
    s[0, 0] = [0.5, 0.2, 0.1]
    s[0, 1] = [0.45, 0.22, 0.08]
    s[1, 0] = [0.3, -0.1, 0.05]
    s[1, 1] = [0.33, -0.12, 0.06]
    rho = 0.01
    ctrl = NotchFxLMS(
        env,
        secondary_path=path_from_taps(env, s),
        harmonic_model="fir",
        harmonics=2,
        subharmonic_denominator=1,
        step_size=0.001,
        notch_normalised="matrix",
        notch_effort=rho,
    )

    def d(i, Phi):
        return 0.1 * np.array([np.sin(Phi + 0.3) + 0.4 * np.cos(2 * Phi), 0.5 * np.sin(2 * Phi - 0.2)])

    simulate(ctrl, s, d, 6000)
    O = 2
    Cm = ctrl._harm.transpose(1, 0, 5, 2, 3, 4).reshape(2 * O * 2, 2 * O * 2)
    E = np.zeros((2, O, 2))  # disturbance on [sin, cos](m Phi), rows (k, m, ab)
    E[0, 0] = 0.1 * np.array([np.cos(0.3), np.sin(0.3)])
    E[0, 1] = [0.0, 0.04]
    E[1, 1] = 0.05 * np.array([np.cos(0.2), -np.sin(0.2)])
    w_opt = -np.linalg.solve(Cm.T @ Cm / 2 + rho * np.eye(8), Cm.T @ E.ravel() / 2)
    np.testing.assert_allclose(ctrl.weights["notch"].ravel(), w_opt, rtol=0, atol=1e-2 * np.abs(w_opt).max())
    # the per-order normalised gradient is far slower in the weak direction: not there yet
    slow = NotchFxLMS(
        env,
        secondary_path=path_from_taps(env, s),
        harmonic_model="fir",
        harmonics=2,
        subharmonic_denominator=1,
        step_size=0.001,
        notch_normalised=True,
        notch_effort=rho,
    )
    simulate(slow, s, d, 6000)
    err_fast = np.abs(ctrl.weights["notch"].ravel() - w_opt).max()
    assert np.abs(slow.weights["notch"].ravel() - w_opt).max() > 10 * err_fast
    with pytest.raises(ValueError, match="notch_normalised"):
        NotchFxLMS(env, secondary_path=path_from_taps(env, s), notch_normalised="newton")


# -- online secondary-path modelling (auxiliary white noise) --------------------------------------------


def _osm_plant():
    s = np.zeros((2, 2, 4))
    s[0, 0] = [0.6, 0.2, 0.1, 0.0]
    s[1, 1] = [0.5, -0.1, 0.05, 0.0]
    s[0, 1] = [0.1, 0.05, 0.0, 0.0]
    s[1, 0] = [0.05, 0.1, 0.0, 0.0]
    return s


def _osm_tone(i, Phi):
    return 0.3 * np.array([np.sin(Phi), np.cos(2 * Phi + 1.0)])


def simulate_switching(ctrl, s_of, d_fn, n):
    """Linear plant whose path ``s_of(i)`` may change during the run; returns errors (n, K)."""
    umax = ctrl._cfg.umax
    s0 = s_of(0)
    u_hist = np.zeros((s0.shape[1], s0.shape[2]))
    E = np.empty((n, s0.shape[0]))
    for i in range(n):
        Phi = 2 * np.pi * i / N
        e = d_fn(i, Phi) + np.einsum("kji,ji->k", s_of(i), u_hist)
        a, _ = ctrl.predict(obs_vector(e, Phi))
        u_hist[:, 1:] = u_hist[:, :-1]
        u_hist[:, 0] = np.asarray(a, dtype=np.float64) * umax
        E[i] = e
    return E


def tone_amplitude(E, orders=(1, 2)):
    """RMS over sensors of the amplitudes of the mesh-order tones in E (the injected noise excluded)."""
    Phi = 2 * np.pi * np.arange(E.shape[0]) / N
    amp = 0.0
    for o in orders:
        for basis in (np.sin(o * Phi), np.cos(o * Phi)):
            amp += np.sum((2 * basis @ E / E.shape[0]) ** 2)
    return np.sqrt(amp)


def _osm_fxlms(env, init, **kw):
    if kw.get("online_modelling"):  # the modelling settings apply only with online modelling on
        kw = {"modelling_noise_rms": 0.2 * default_force_unit(env), "modelling_step_size": 0.02, **kw}
    return FxLMS(env, secondary_path=path_from_taps(env, init), step_size=0.01, normalised=True, filter_length=4, **kw)


@pytest.mark.parametrize("wrong", ["sign-flipped", "zero"])
def test_online_modelling_corrects_a_wrong_model_and_the_filter_then_converges(env, wrong):
    s = _osm_plant()
    init = -s if wrong == "sign-flipped" else np.zeros_like(s)
    n = 12000
    D = np.array([_osm_tone(i, 2 * np.pi * i / N) for i in range(n)])
    q = slice(n - 2000, n)
    ref = tone_amplitude(D[q])
    ctrl = _osm_fxlms(env, init, online_modelling=True)
    E = simulate_switching(ctrl, lambda i: s, _osm_tone, n)
    rel = np.linalg.norm(ctrl.secondary_path_model - s) / np.linalg.norm(s)
    assert rel < 0.05, rel
    assert 20 * np.log10(tone_amplitude(E[q]) / ref) <= -20.0
    assert not ctrl.diverged and ctrl.info["online_modelling"]
    # the same wrong model without online modelling: the filter diverges (flipped) or does nothing (zero)
    off = _osm_fxlms(env, init)
    E_off = simulate_switching(off, lambda i: s, _osm_tone, n)
    assert 20 * np.log10(tone_amplitude(E_off[q]) / ref) > -3.0
    np.testing.assert_array_equal(off.secondary_path_model, init)
    # reset restores the initial (wrong) model: the adaptation starts again from it
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.secondary_path_model, init)


def test_online_modelling_tracks_a_plant_change(env):
    s = _osm_plant()
    s2 = -s.copy()  # actuator polarity reversed half-way (a 180 degree phase change at every frequency)
    s2[0, 0] = [-0.3, -0.4, 0.0, 0.1]
    n, n_switch = 24000, 8000

    def s_of(i):
        return s if i < n_switch else s2

    D = np.array([_osm_tone(i, 2 * np.pi * i / N) for i in range(n)])
    q = slice(n - 2000, n)
    ref = tone_amplitude(D[q])
    ctrl = _osm_fxlms(env, s, online_modelling=True)
    E = simulate_switching(ctrl, s_of, _osm_tone, n)
    assert np.linalg.norm(ctrl.secondary_path_model - s2) / np.linalg.norm(s2) < 0.05
    assert 20 * np.log10(tone_amplitude(E[q]) / ref) <= -20.0
    # before the switch the model stayed at the true path
    fixed = _osm_fxlms(env, s)
    E_fixed = simulate_switching(fixed, s_of, _osm_tone, n)
    assert 20 * np.log10(tone_amplitude(E_fixed[n_switch - 2000 : n_switch]) / ref) <= -20.0
    assert 20 * np.log10(tone_amplitude(E_fixed[q]) / ref) > -3.0  # the fixed model loses the plant


def test_online_modelling_off_is_bit_identical_to_the_kernel_without_it(env):
    # golden values recorded with the kernel before online modelling existed (same scenario)
    s = np.zeros((2, 2, 3))
    s[0, 0] = [0.6, 0.2, 0.1]
    s[1, 1] = [0.5, -0.1, 0.05]
    s[0, 1] = [0.1, 0.05, 0.0]
    golden = [
        (33.11588623166972, 329.7127261546706, -0.32642045617103577, 1.0),
        (0.01503684291110119, 0.001039886434713024, -0.0006827737670391798, -0.001525310450233519),
    ]
    makers = [
        lambda **kw: VSMFxLMS(
            env,
            secondary_path=path_from_taps(env, s),
            harmonic_model="fir",
            harmonics=2,
            subharmonic_denominator=2,
            filter_length=4,
            beta=1e-2,
            **kw,
        ),
        lambda **kw: FxLMS(
            env,
            secondary_path=path_from_taps(env, s),
            reference="sensor",
            step_size=1e-3,
            filter_length=6,
            normalised=True,
            leakage=1e-4,
            **kw,
        ),
    ]
    for make, g in zip(makers, golden, strict=True):
        runs = []
        fir_only = {"online_modelling": True, "modelling_noise_rms": 0.0, "modelling_step_size": 0.0}
        fir_only["modelling_harmonic"] = (
            False  # the FIR's arithmetic alone (the harmonic estimate adapts without noise)
        )
        for kw in ({}, fir_only):
            ctrl = make(**kw)
            ctrl.reset()
            rng = np.random.default_rng(11)
            runs.append(
                np.array(
                    [ctrl.predict(obs_vector(rng.normal(size=2), 2 * np.pi * i / N))[0] for i in range(400)],
                    dtype=np.float64,
                )
            )
        A = runs[0]
        got = (float(A.sum()), float((A**2).sum()), float(A[-1, 0]), float(A[-1, 1]))
        np.testing.assert_allclose(got, g, rtol=1e-12, atol=1e-15)
        # zero noise and zero modelling step: the option's arithmetic changes nothing (up to the
        # float32 rounding of the action: fastmath may reassociate the sum with the zero noise)
        np.testing.assert_allclose(runs[1], A, rtol=0, atol=1e-6)


def test_online_modelling_bad_input(env):
    s = _osm_plant()
    with pytest.raises(ValueError, match="modelling_step_size"):
        _osm_fxlms(env, s, online_modelling=True, modelling_step_size=2.5)
    with pytest.raises(ValueError, match="modelling_noise_rms"):
        FxLMS(env, secondary_path=path_from_taps(env, s), online_modelling=True, modelling_noise_rms=-1.0)
    with pytest.raises(ValueError, match="online_modelling"):
        FxLMS(env, secondary_path=path_from_taps(env, s), online_modelling="yes")


def _osm_notch(env, init, **kw):
    """A two-order notch filter on the FIR's harmonic matrix of ``init``, with online modelling on noise."""
    kw = {"modelling_noise_rms": 0.2 * default_force_unit(env), "modelling_step_size": 0.02, **kw}
    return NotchFxLMS(
        env,
        secondary_path=path_from_taps(env, init),
        harmonic_model="fir",
        harmonics=2,
        subharmonic_denominator=1,
        step_size=0.003,
        notch_normalised="matrix",
        online_modelling=True,
        **kw,
    )


def _changed_plant():
    """The test plant and the path a filter was identified on before its bearing changed (sensor 0's direct path)."""
    s = _osm_plant()
    init = s.copy()
    init[0, 0] = [0.2, 0.5, 0.1, 0.0]
    init[1, 1] = [0.8, 0.1, 0.0, 0.0]
    return s, init


def test_online_modelling_from_the_fir_converges_to_the_harmonic_matrix_of_the_changed_plant(env):
    # source "fir": the filter starts on the matrix of the plant before the change; its harmonic matrix converges
    # to the one a filter identified on the plant it runs on has, and the notch then cancels the tones
    s, init = _changed_plant()
    yardstick = NotchFxLMS(
        env, secondary_path=path_from_taps(env, s), harmonic_model="fir", harmonics=2, subharmonic_denominator=1
    )
    target = yardstick.harmonic_matrix_model
    ctrl = _osm_notch(env, init, modelling_harmonic_source="fir")
    start = ctrl.harmonic_matrix_model
    scale = np.abs(target).max()
    assert np.abs(start - target).max() > 0.3 * scale  # the identified matrix of the other plant
    n = 12000
    E = simulate_switching(ctrl, lambda i: s, _osm_tone, n)
    got = ctrl.harmonic_matrix_model
    assert np.abs(got - target).max() < 0.05 * scale, np.abs(got - target).max() / scale
    assert ctrl.info["modelling_harmonic"] and not ctrl.diverged
    D = np.array([_osm_tone(i, 2 * np.pi * i / N) for i in range(n)])
    q = slice(n - 2000, n)
    assert 20 * np.log10(tone_amplitude(E[q]) / tone_amplitude(D[q])) <= -20.0
    # the FIR alone (modelling_harmonic=False) adapts the same way, but the notch's matrix stays the other plant's
    fir_only = _osm_notch(env, init, modelling_harmonic=False)
    simulate_switching(fir_only, lambda i: s, _osm_tone, 2000)
    np.testing.assert_array_equal(fir_only.harmonic_matrix_model, start)
    assert not fir_only.info["modelling_harmonic"]


def test_online_harmonic_estimate_without_noise_follows_a_plant_change(env):
    # source "phasor" (the default), no auxiliary noise: the plant's direct path reverses half-way; the gains at
    # the orders, estimated with the disturbance phasors from the notch's own weights, follow it and the notch
    # cancels the tones again, where the identified matrix alone loses the plant
    s = _osm_plant()
    s2 = s.copy()
    s2[0, 0] = -s[0, 0]
    s2[1, 1] = -s[1, 1]
    n, n_switch = 16000, 4000

    def s_of(i):
        return s if i < n_switch else s2

    D = np.array([_osm_tone(i, 2 * np.pi * i / N) for i in range(n)])
    q = slice(n - 2000, n)
    ref = tone_amplitude(D[q])
    ctrl = _osm_notch(env, s, modelling_noise_rms=0.0)
    start = ctrl.harmonic_matrix_model
    E = simulate_switching(ctrl, s_of, _osm_tone, n)
    assert 20 * np.log10(tone_amplitude(E[q]) / ref) <= -20.0
    assert not ctrl.diverged and ctrl.info["modelling_harmonic"]
    assert not np.array_equal(ctrl.harmonic_matrix_model, start)
    np.testing.assert_array_equal(ctrl.secondary_path_model, s)  # no noise: the FIR has nothing to learn from
    fixed = NotchFxLMS(
        env,
        secondary_path=path_from_taps(env, s),
        harmonic_model="fir",
        harmonics=2,
        subharmonic_denominator=1,
        step_size=0.003,
        notch_normalised="matrix",
    )
    E_fixed = simulate_switching(fixed, s_of, _osm_tone, n)
    assert 20 * np.log10(tone_amplitude(E_fixed[q]) / ref) > -3.0 or fixed.diverged


def test_online_harmonic_matrix_starts_as_identified_with_its_time_varying_parts(env):
    # an identified matrix with cross-order terms (the meshing gear's o -> o +- 1): they are kept, and on the
    # plant it was identified on the matrix stays within the FIR's misadjustment of the identified one
    s = _osm_plant()
    sp = path_from_taps(env, s)
    C = sp.harmonic_matrix_for(np.array([1.0, 2.0]))
    C[1, 0, 0, 0] = [[0.05, 0.02], [-0.02, 0.05]]  # order 1 on actuator 0 answers at order 2 on sensor 0
    sp.harmonic_matrix, sp.harmonic_orders = C, np.array([1.0, 2.0])
    kw = dict(harmonics=2, subharmonic_denominator=1, step_size=0.003, notch_normalised="matrix")
    ident = NotchFxLMS(env, secondary_path=sp, **kw).harmonic_matrix_model
    ctrl = NotchFxLMS(
        env,
        secondary_path=sp,
        online_modelling=True,
        modelling_noise_rms=0.2 * default_force_unit(env),
        modelling_harmonic_source="fir",
        **kw,
    )
    np.testing.assert_array_equal(ctrl.harmonic_matrix_model, ident)
    simulate_switching(ctrl, lambda i: s, _osm_tone, 4000)
    got = ctrl.harmonic_matrix_model
    assert not np.array_equal(got, ident)  # recomputed online
    assert np.abs(got - ident).max() < 0.05 * np.abs(ident).max()
    cross = ((0 * 2 + 0) * 2 + 0) * 2  # table column of (k 0, j 0, o 0), c = 0
    np.testing.assert_array_equal(got[1, :, cross : cross + 2], ident[1, :, cross : cross + 2])


def test_online_harmonic_modelling_bad_input(env):
    s = _osm_plant()
    with pytest.raises(ValueError, match="modelling_harmonic = 'yes' is invalid"):
        _osm_notch(env, s, modelling_harmonic="yes")
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="modelling_harmonic_interval = .* is invalid: it must be an integer"):
            _osm_notch(env, s, modelling_harmonic_interval=bad)
    for key, bad in (
        ("modelling_harmonic_source", "fourier"),
        ("modelling_harmonic_step", 2.0),
        ("modelling_harmonic_bound", 0.0),
    ):
        with pytest.raises(ValueError, match=f"{key} = .* is invalid"):
            _osm_notch(env, s, **{key: bad})
    with pytest.raises(ValueError, match="modelling_harmonic.*online_modelling=False"):
        NotchFxLMS(env, secondary_path=path_from_taps(env, s), harmonic_model="fir", modelling_harmonic=False)


# -- configuration: what each controller accepts ----------------------------------------------------


@pytest.mark.parametrize(
    "name,kw,why",
    [
        ("vsmfxlms", {"step_size": 1e-3}, "step_rule='versiera'"),
        ("vsmfxlms", {"notch_step_size": 1e-3}, "step_rule='versiera'"),
        ("fxlms", {"alpha": 2.0}, "versiera"),
        ("fxlms+notch", {"beta": 1e-3}, "versiera"),
        ("fxlms", {"notch_beta": 1e-3}, "notch=False"),
        ("fxlms", {"harmonics": 3}, "notch=False"),
        ("fxlms", {"notch_normalised": "matrix"}, "notch=False"),
        ("notch-fxlms", {"filter_length": 8}, "broadband=False"),
        ("notch-fxlms", {"reference": "sensor"}, "broadband=False"),
        ("fxlms", {"modelling_step_size": 0.1}, "online_modelling=False"),
        ("none", {}, None),
    ],
)
def test_keywords_that_do_not_apply_raise_and_say_why(env, name, kw, why):
    if why is None:
        controllers.make(name, env=env)
        with pytest.raises(ValueError, match="takes no options"):
            controllers.make(name, env=env, step_size=1e-3)
        return
    key = next(iter(kw))
    with pytest.raises(ValueError, match=f"{key} = .* does not apply: .*{why}".replace("(", r"\(").replace(")", r"\)")):
        controllers.make(name, env=env, **kw)


def test_settings_dataclasses_map_the_flat_keywords():
    from controllers.settings import ControllerSettings

    s = ControllerSettings.from_flat(
        {"broadband": True, "notch": True, "step_rule": "versiera", "beta": 2e-3},
        notch_beta=1e-3,
        momentum=0.5,
        filter_length=8,
        harmonics=2,
    )
    assert s.broadband.filter_length == 8 and s.notch.harmonics == 2
    assert (s.step.rule, s.step.beta, s.step.notch_beta, s.step.momentum) == ("versiera", 2e-3, 1e-3, 0.5)
    assert s.feedback.velocity_gain == 0.0 and s.modelling is None
    # a default that does not apply is dropped: the fixed rule of FxLMS under an explicit versiera rule
    c = FxLMS(GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=10), step_rule="versiera", beta=1e-3)
    assert c.settings.step.rule == "versiera" and c.settings.step.step_size == 0.0
    with pytest.raises(ValueError, match="unknown controller setting"):
        ControllerSettings.from_flat(step_sise=1.0)


def test_every_standard_preset_builds():
    from controllers.presets import PRESETS

    for name, table in PRESETS["standard"].items():
        for f in table:
            e = GearVibrationEnv(excitation_frequency=f, burn_in_periods=10)
            c = controllers.make(name, env=e, preset="standard")
            assert c.n_actions == 2, (name, f)


def test_no_module_outside_gear_env_touches_env_privates():
    import pathlib
    import re

    root = pathlib.Path(__file__).resolve().parents[1]
    private = re.compile(
        r"\.(_obs|_u4|_delay_buf|_te|_act_idx|_codes|_zero|_scale|_work|_sensors|_noise|_diverged"
        r"|_fill_observation|_env_step)\b"
    )
    hits = []
    for pkg in ("controllers", "gear_bench", "benchmarks"):
        for f in (root / pkg).rglob("*.py"):
            for i, line in enumerate(f.read_text().splitlines(), 1):
                if private.search(line):
                    hits.append(f"{f.relative_to(root)}:{i}: {line.strip()}")
    assert not hits, "\n".join(hits)
