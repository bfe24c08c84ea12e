"""Secondary-path identification on a copy of the env, its file, and the compiled closed loop."""

from __future__ import annotations

import numpy as np
import pytest

import controllers
from controllers.secondary_path import SecondaryPath, clear_cache, identify_secondary_path
from gear_env.env import GearVibrationEnv


@pytest.fixture(scope="module")
def env():
    return GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=200)


@pytest.fixture(scope="module")
def path(env):
    return identify_secondary_path(
        env,
        n_samples=4096,
        max_taps=512,
        max_length=128,
        harmonic_orders=[1.0, 2.0],
        harmonic_samples=400,
        harmonic_settle=800,
    )


def test_identified_fir_predicts_a_sine_response(env, path):
    # independent check: a 100 N sine at order 1 on actuator 0, response difference vs the FIR
    n, N = 3000, env.system.samples_per_mesh
    u = 100.0 * np.sin(2 * np.pi * 1.0 * np.arange(n) / N)

    def run(f):
        env.reset(seed=3)
        out = np.empty((n, 2))
        for i in range(n):
            obs, *_ = env.step(np.array([f[i], 0.0]) / env.force_limit)
            out[i] = obs[:2]
        return out

    d = run(u) - run(np.zeros(n))
    # observation i (after the step of u[i]) is e(i + 1) = sum_m fir[m] u[i - m]
    pred = np.stack([np.convolve(u / path.force_unit, path.fir[k, 0])[:n] for k in range(2)], 1)
    q = slice(1500, None)
    for k in range(2):
        assert np.corrcoef(d[q, k], pred[q, k])[0, 1] > 0.95
        assert 0.7 < pred[q, k].std() / d[q, k].std() < 1.3
    # cost: 3 white-noise runs (reference + one per actuator) plus the sine injections
    c = path.cost
    assert c["fir_samples"] == 4096 * 3 and c["fir_injection_rms_N"] == pytest.approx(0.1 * env.force_limit, rel=0.05)
    assert c["harmonic_samples"] > 0 and c["harmonic_injection_rms_N"] == pytest.approx(0.1 * env.force_limit)
    assert c["samples"] == c["fir_samples"] + c["harmonic_samples"]
    assert c["injected_samples"] == c["fir_injected_samples"] + c["harmonic_injected_samples"]


def test_identified_fir_first_taps_are_the_impulse_response_one_and_two_samples_after():
    # the kernel's convention: e(n) = sum_m Sh[m] u(n - 1 - m), tap 0 is the response one sample
    # after the force. Measured directly: a 1 % force impulse on actuator 0 at sample 2 of the
    # zero-force run of the identification's copy (env defaults at 0.52; linear in the probe)
    from controllers.identification.identify import _runner, identification_config
    from controllers.secondary_path import default_force_unit

    env = GearVibrationEnv(excitation_frequency=0.52)
    copy = GearVibrationEnv(identification_config(env))
    run = _runner(copy, None, 12345, [0, 1])
    f, n = 0.01 * copy.force_limit, 8
    inj = np.zeros((n, 2))
    inj[2, 0] = f
    e0 = run(None, n)
    impulse = (run(inj, n) - e0) / (f / default_force_unit(env))  # row i: after the step of inj[i]
    after = impulse[2:4].T  # (K, 2): one and two samples after the force
    assert np.abs(impulse[:2]).max() == 0.0 and after[0, 0] > 0.1  # causal, and y1 moves at once
    sp = identify_secondary_path(env, n_samples=4096, max_taps=512, max_length=128, use_cache=False)
    scale = np.abs(impulse[:, 0]).max()
    np.testing.assert_allclose(sp.fir[0, 0, :2], after[0], rtol=0.08)
    np.testing.assert_allclose(sp.fir[:, 0, :2], after, atol=0.05 * scale)


def test_fir_harmonic_gain_agrees_with_the_measured_harmonic_matrix(path):
    # the sine-injection part aligns its input and output phases on its own; the FIR's gain at
    # order 1 (delays 1..L) must agree with it: a one-sample offset turns the phase by 2 pi / N
    C_fir = path.harmonic_matrix_for(np.array([1.0]))
    C_meas = path.harmonic_matrix[0:1, :, 0:1, 0:1]
    g_fir, g_meas = C_fir[0, :, 0, 0, 0], C_meas[0, :, 0, 0, 0]  # sin input -> (sin, cos) coefficients
    phase = np.angle(g_meas[:, 0] + 1j * g_meas[:, 1]) - np.angle(g_fir[:, 0] + 1j * g_fir[:, 1])
    phase = np.angle(np.exp(1j * phase))
    assert np.abs(phase[0]) < 0.3 * 2 * np.pi / path.samples_per_mesh
    assert 0.8 < np.hypot(*g_fir[0]) / np.hypot(*g_meas[0]) < 1.25


def test_identification_does_not_touch_the_episode_env(env):
    env.reset(seed=0)
    x = env.state.copy()
    identify_secondary_path(env, n_samples=1024, max_taps=128, max_length=32, use_cache=False)
    np.testing.assert_array_equal(env.state, x)


def test_save_load_round_trip(tmp_path, path):
    f = path.save(tmp_path / "s.npz")
    back = SecondaryPath.load(f)
    np.testing.assert_array_equal(back.fir, path.fir)
    np.testing.assert_array_equal(back.harmonic_matrix, path.harmonic_matrix)
    assert back.cost == path.cost
    with pytest.raises(ValueError, match="does not exist"):
        SecondaryPath.load(tmp_path / "missing.npz")


def test_cache_returns_the_same_result(env):
    clear_cache()
    a = identify_secondary_path(env, n_samples=1024, max_taps=128, max_length=32)
    b = identify_secondary_path(env, n_samples=1024, max_taps=128, max_length=32)
    assert b.fir is a.fir and b.cost == a.cost  # the same arrays, cost of the one identification
    assert not a.meta["reused"] and b.meta["reused"] and b.meta["reused_from"] == "memory"


@pytest.mark.parametrize(
    "name,kw",
    [
        ("vsmfxlms", {"filter_length": 8, "harmonics": 2, "subharmonic_denominator": 2}),
        (
            "vsmfxlms",
            {
                "filter_length": 8,
                "harmonics": 2,
                "subharmonic_denominator": 2,
                "online_modelling": True,
                "modelling_noise_rms": 100.0,
                "modelling_step_size": 0.05,
            },
        ),
        ("velocity-feedback", {"gain": 3e4}),
    ],
)
@pytest.mark.parametrize("noise,delay", [(0.0, 0), (0.05, 2)])
@pytest.mark.filterwarnings("ignore:controller 'vsmfxlms'. the divergence guard:RuntimeWarning")  # class defaults
def test_compiled_rollout_equals_python_predict_loop(path, name, kw, noise, delay):
    def new_env():  # fresh env per path: reset's first observation reuses the last noise sample
        return GearVibrationEnv(
            excitation_frequency=0.52, burn_in_periods=200, sensor_noise=noise, actuator_delay=delay
        )

    e = new_env()
    if name == "vsmfxlms":
        kw = dict(
            kw,
            secondary_path=path if delay == 0 else None,
            identification={
                "n_samples": 2048,
                "max_taps": 256,
                "max_length": 64,
                "harmonic_samples": 400,
                "harmonic_settle": 400,
            },
        )
        if delay == 0:
            kw["harmonic_model"] = "fir"
    c = controllers.make(name, env=e, preset=None, **kw)
    slow = controllers.run_episode(c, e, 600, seed=5, fast=False)
    state_slow, count_slow = e.state.copy(), e.step_count
    e = new_env()
    fast = controllers.run_episode(c, e, 600, seed=5, fast=True)
    for f in ("states", "phases", "observations", "forces"):
        np.testing.assert_allclose(getattr(fast, f), getattr(slow, f), rtol=0, atol=1e-12, err_msg=f)
    assert fast.diverged == slow.diverged
    if kw.get("online_modelling"):  # the auxiliary noise was injected and the model adapted
        assert c.info["modelling_noise_rms_N"] == 100.0
        assert not np.array_equal(c.secondary_path_model, c._sh0)
    np.testing.assert_allclose(e.state, state_slow, rtol=0, atol=1e-12)
    assert e.step_count == count_slow and e.sample_index == 600
    # the env goes on consistently after the compiled rollout
    obs, *_ = e.step(np.zeros(2))
    assert np.all(np.isfinite(obs))


def test_identification_happens_once_in_prepare_and_is_reused(env, tmp_path, monkeypatch):
    import controllers.identification.identify as spm

    calls = []
    real = spm._runner

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(spm, "_runner", counting)
    clear_cache()
    ident = {"n_samples": 1024, "max_taps": 128, "max_length": 32, "harmonic_samples": 200, "harmonic_settle": 200}
    c = controllers.make(
        "vsmfxlms",
        env=env,
        preset=None,
        harmonics=1,
        subharmonic_denominator=2,
        identification=ident,
        identification_cache=str(tmp_path),
    )
    assert calls == []  # building does not identify
    cost = c.prepare(env, 7)
    assert len(calls) == 1 and not cost["reused"]
    assert cost["samples"] == cost["fir_samples"] + cost["harmonic_samples"] > 0
    assert cost["harmonic_runs"] == 2 * 2  # multi-sine: orders 0.5 and 1 in one run per (actuator, sin/cos)
    assert cost["injection_rms_N"] > 0 and cost["harmonic_injection_rms_N"] > 0
    # another episode seed, another controller of the same operating point: no new identification
    c2 = controllers.make(
        "vsmfxlms",
        env=env,
        preset=None,
        harmonics=1,
        subharmonic_denominator=2,
        identification=ident,
        identification_cache=str(tmp_path),
        beta=1e-3,
    )
    cost2 = c2.prepare(env, 8)
    assert len(calls) == 1 and cost2["reused"] and cost2["samples"] == cost["samples"]
    controllers.run_episode(c2, env, 50, seed=8)
    assert len(calls) == 1
    # a fresh process (in-process cache cleared) reads the disk cache
    clear_cache()
    c3 = controllers.make(
        "vsmfxlms",
        env=env,
        preset=None,
        harmonics=1,
        subharmonic_denominator=2,
        identification=ident,
        identification_cache=str(tmp_path),
    )
    cost3 = c3.prepare(env, 0)
    assert len(calls) == 1 and cost3["reused"]
    np.testing.assert_array_equal(c3._sh, c._sh)
    np.testing.assert_array_equal(c3._harm, c._harm)
    # another identification seed is another identification
    c4 = controllers.make(
        "vsmfxlms",
        env=env,
        preset=None,
        harmonics=1,
        subharmonic_denominator=2,
        identification=ident,
        identification_seed=99,
    )
    c4.prepare(env, 0)
    assert len(calls) == 2


def test_lazy_identification_when_prepare_is_skipped(env):
    clear_cache()
    c = controllers.make(
        "fxlms", env=env, preset=None, identification={"n_samples": 1024, "max_taps": 128, "max_length": 32}
    )
    assert c.secondary_path is None
    controllers.run_episode(c, env, 20, seed=0)
    assert c.secondary_path is not None and c.prepared_cost["fir_samples"] == 3 * 1024


def test_multisine_matches_single_sine_harmonic_matrix(env):
    # period-1 orbit at 0.52: the linearisation is periodic with the mesh period, so orders with
    # different fractional parts do not couple and the multi-sine design measures the same entries
    kw = dict(
        n_samples=1024,
        max_taps=128,
        max_length=32,
        harmonic_orders=[0.5, 1.0, 1.5, 2.0],
        harmonic_samples=400,
        harmonic_settle=400,
        use_cache=False,
    )
    single = identify_secondary_path(env, harmonic_design="single", **kw)
    multi = identify_secondary_path(env, harmonic_design="multisine", **kw)
    assert multi.cost["harmonic_runs"] * 2 == single.cost["harmonic_runs"]
    Cs, Cm = single.harmonic_matrix, multi.harmonic_matrix
    same = np.zeros(Cs.shape, dtype=bool)
    for m, o in np.ndindex(4, 4):
        same[m, :, :, o] = (m - o) % 2 == 0  # orders an integer apart
    scale = np.abs(Cs[same]).max()
    assert np.abs(Cm[same] - Cs[same]).max() < 0.05 * scale
    assert np.all(Cm[~same] == 0.0) and np.abs(Cs[~same]).max() < 0.05 * scale


def test_preset_lookup(env):
    from controllers.presets import preset_kwargs

    kw = preset_kwargs("vsmfxlms", 0.52)
    c = controllers.make("vsmfxlms", env=env, preset="standard", secondary_path=None)
    for k, v in kw.items():
        if k == "harmonics":
            assert len(c.orders) == v * kw.get("subharmonic_denominator", 1)
        elif hasattr(c, k):
            assert getattr(c, k) == v, k
    # explicit keywords override the preset
    c = controllers.make("velocity-feedback", env=env, preset="standard", gain=123.0)
    assert c.velocity_gain[0] == 123.0
    # off the tuned grid: the nearest tuned frequency's settings (1.05), with a warning
    with pytest.warns(UserWarning, match=r"excitation_frequency = 0.8 is 0.25 from the nearest \(1.05\)"):
        c = controllers.make(
            "vsmfxlms", env=GearVibrationEnv(excitation_frequency=0.8, burn_in_periods=10), preset="standard"
        )
    assert c.settings.step.beta == preset_kwargs("vsmfxlms", 1.05)["beta"]
    with pytest.raises(ValueError, match="unknown preset"):
        controllers.make("vsmfxlms", env=env, preset="fancy")


def test_the_copy_is_built_from_the_env_config_with_one_harmonic_at_least():
    from controllers.identification import identification_config
    from gear_env.config import EnvConfig

    cfg = EnvConfig(
        excitation_frequency=1.05,
        force_limit=3000.0,
        sensor_noise=0.01,
        harmonics=0,
        actuator_delay=2,
        burn_in_periods=50,
    )
    # the copy's reward is the sensor one whatever the env's: it is never read, and it costs nothing at reset
    assert identification_config(GearVibrationEnv(cfg)) == cfg.replace(harmonics=1, reward="sensor")
    assert identification_config(GearVibrationEnv(cfg.replace(harmonics=4))).harmonics == 4


def test_equal_configs_share_the_cached_identification():
    clear_cache()
    kw = {"n_samples": 1024, "max_taps": 128, "max_length": 32}
    a = identify_secondary_path(GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=100), **kw)
    b = identify_secondary_path(
        GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=100, reward_weights=(1.0, 0.5)), **kw
    )  # the reward is not the plant
    c = identify_secondary_path(
        GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=100, force_limit=4000.0), **kw
    )
    assert not a.meta["reused"] and b.meta["reused"] and not c.meta["reused"]
    assert a.meta["key"] == b.meta["key"] != c.meta["key"]


def test_a_damaged_disk_cache_entry_is_recomputed(tmp_path):
    clear_cache()
    kw = {"n_samples": 1024, "max_taps": 128, "max_length": 32, "cache_dir": tmp_path}
    env = GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=100)
    first = identify_secondary_path(env, **kw)
    (f,) = tmp_path.glob("secondary_path_*.npz")
    f.write_bytes(f.read_bytes()[:100])
    with pytest.raises(ValueError, match="damaged"):
        SecondaryPath.load(f)
    clear_cache()
    with pytest.warns(RuntimeWarning, match="damaged identification cache file"):  # reported, kept aside
        again = identify_secondary_path(env, **kw)
    assert not again.meta["reused"]
    np.testing.assert_array_equal(again.fir, first.fir)
    assert SecondaryPath.load(f).meta["key"] == first.meta["key"]  # rewritten intact


def test_gear_identify_defaults_are_the_env_config_defaults():
    from controllers.cli import ENV_OPTIONS, build_parser
    from gear_env.config import EnvConfig

    args = build_parser().parse_args(["out.npz"])
    for name in ENV_OPTIONS:
        assert getattr(args, name) == getattr(EnvConfig(), name), name
    assert args.force_limit == 5000.0


def test_controllers_package_has_no_import_cycles():
    import ast
    from pathlib import Path

    root = Path(controllers.__file__).parent
    graph: dict[str, set[str]] = {}
    for f in root.rglob("*.py"):
        rel = f.relative_to(root.parent).with_suffix("")
        mod = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        pkg = mod if rel.name == "__init__" else mod.rpartition(".")[0]
        deps = graph.setdefault(mod, set())
        for node in ast.walk(ast.parse(f.read_text())):  # function-level imports count too
            if isinstance(node, ast.ImportFrom):
                base = pkg
                for _ in range(node.level - 1):
                    base = base.rpartition(".")[0]
                target = (base + "." + node.module if node.module else base) if node.level else node.module
                deps.add(target)
                deps.update(f"{target}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
    graph = {m: {d for d in ds if d in graph and d != m} for m, ds in graph.items()}
    for start in (
        "controllers.registry",
        "controllers.rl.policy",
        "controllers.identification.identify",
        "controllers.secondary_path",
    ):
        seen, todo = set(), [start]
        while todo:  # nothing reachable from start leads back to it (the package __init__ files excepted)
            for d in graph[todo.pop()]:
                if d not in seen and not d.endswith(("controllers", ".rl", ".identification")):
                    seen.add(d)
                    todo.append(d)
        assert start not in seen, f"{start} imports itself back"


@pytest.mark.parametrize("rate", [None, 23000.0])
@pytest.mark.parametrize("name", ["vsmfxlms", "velocity-feedback"])
def test_compiled_rollout_equals_python_predict_loop_with_a_schedule(path, name, rate):
    schedule = {
        "excitation_frequency": [(0.0, 0.52), (10.0, 0.52), (20.0, 0.535)],  # driven: 96 N m of inertia torque
        "load_factor": [(5.0, 1.0), (6.0, 1.5)],
        "bearing1_stiffness_factor": [(12.0, 1.0), (14.0, 0.8)],
        "crack_depth": [(0.0, 0.0), (15.0, 0.3)],
    }

    def new_env():
        return GearVibrationEnv(
            excitation_frequency=0.52,
            burn_in_periods=200,
            sensor_noise=0.05,
            schedule=schedule,
            schedule_time="mesh_periods",
            sample_rate=rate,
        )

    e = new_env()
    kw = {"gain": 3e4}
    if name == "vsmfxlms":
        kw = {"filter_length": 8, "harmonics": 2, "secondary_path": path, "harmonic_model": "fir", "beta": 1e-6}
    c = controllers.make(name, env=e, preset=None, **kw)
    slow = controllers.run_episode(c, e, 600, seed=5, fast=False)
    values = e.schedule_values()
    e = new_env()
    fast = controllers.run_episode(c, e, 600, seed=5, fast=True)
    for f in ("states", "phases", "observations", "forces"):
        np.testing.assert_allclose(getattr(fast, f), getattr(slow, f), rtol=0, atol=1e-12, err_msg=f)
    assert e.schedule_values() == values and values["excitation_frequency"] == pytest.approx(0.535)


def test_harmonic_matrix_at_a_fixed_sample_rate_follows_the_mesh_phase():
    # at a fixed sample rate a mesh period is a fraction of samples (32.03 at 100 kHz and 0.52): the
    # injected sines and the analysis must advance by the samples' phase, not by samples_per_mesh; the
    # measured order-1 gain then agrees with the FIR's gain at the mesh frequency
    env = GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=200, sample_rate=100e3)
    sp = identify_secondary_path(
        env,
        n_samples=4096,
        max_taps=512,
        max_length=128,
        harmonic_orders=[1.0],
        harmonic_samples=400,
        harmonic_settle=800,
        use_cache=False,
    )
    n_mesh = 100e3 / env.mesh_frequency
    h = sp.impulse_response[:, 0, :]
    g_fir = h @ np.exp(-1j * 2 * np.pi / n_mesh * np.arange(1, h.shape[1] + 1))  # (K,)
    sin_in = sp.harmonic_matrix[0, :, 0, 0, 0]  # sin input -> (sin, cos) = (Re G, Im G)
    g_meas = sin_in[:, 0] + 1j * sin_in[:, 1]
    phase = np.angle(g_meas[0] / g_fir[0])
    assert abs(phase) < 0.1
    assert 0.8 < abs(g_meas[0]) / abs(g_fir[0]) < 1.25
    env.close()


def test_a_feedback_loop_built_at_another_speed_is_another_cache_entry():
    """The feedback's velocity coefficient is the gain over the sample time of the speed it was built at, and
    the kernel keeps it at any other speed: the same gains built at 0.4 and at 2.6 close different loops on a
    plant at 1.0, so neither identification may be served from the other's cache entry."""
    from controllers.adaptive import VelocityFeedback

    clear_cache()
    plant = GearVibrationEnv(excitation_frequency=1.0)
    ops = [VelocityFeedback(GearVibrationEnv(excitation_frequency=f), gain=[2e4, 2e4]) for f in (0.4, 2.6)]
    assert ops[0].config_key() != ops[1].config_key()
    paths = [identify_secondary_path(plant, operating_controller=op, n_samples=4096) for op in ops]
    assert not paths[1].meta["reused"]
    assert not np.allclose(paths[0].fir, paths[1].fir, rtol=1e-3, atol=0.0)
    again = identify_secondary_path(plant, operating_controller=VelocityFeedback(
        GearVibrationEnv(excitation_frequency=2.6), gain=[2e4, 2e4]), n_samples=4096)  # fmt: skip
    assert again.meta["reused"] and np.array_equal(again.fir, paths[1].fir)
    clear_cache()
