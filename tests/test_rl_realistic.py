"""The rl controller on the realistic rig: its own model, refused on a mismatched env, the feedback on the
shaft probes, the reward on the housing accelerometers, and ``gear-train --rig`` on bad input."""

from __future__ import annotations

import numpy as np
import pytest

import controllers
from controllers.rl.features import FeatureConfig, VelocityBase
from controllers.rl.policy import DEFAULT_MODEL, REALISTIC_MODEL, RLController, default_model
from gear_env.config import EnvConfig
from gear_env.env import GearVibrationEnv
from gear_env.rig import REALISTIC_ERROR_SENSORS, realistic_rig, rig_of
from gear_train.settings import ConfigError, apply_rig

pytest.importorskip("stable_baselines3")

from gear_train.ars import FIXED_RATE_RAMP_SETTINGS, ramp_schedule  # noqa: E402
from gear_train.envs import GearFeatureWrapper, SensorSubsetReward  # noqa: E402
from gear_train.train import main  # noqa: E402

FIVE_BANDS = REALISTIC_MODEL.parent / "ars_realistic"  # the shipped model before ars_realistic_dense (docs/rl.md)


@pytest.fixture(scope="module")
def realistic_env():
    env = GearVibrationEnv(realistic_rig(0.52))
    yield env
    env.close()


def test_rig_of_and_default_model():
    assert rig_of(realistic_rig(1.05)) == "realistic"
    assert rig_of(EnvConfig()) == "paper"
    assert rig_of(EnvConfig(housing="flexible")) == "paper"  # a housing, but no accelerometers among the sensors
    assert default_model("paper") == DEFAULT_MODEL
    assert default_model("realistic") == REALISTIC_MODEL
    with pytest.raises(ValueError, match="rig 'lab' is unknown"):
        default_model("lab")


def test_make_loads_the_realistic_model_on_the_realistic_rig(realistic_env):
    ctrl = controllers.make("rl", env=realistic_env)
    assert ctrl.path == REALISTIC_MODEL
    assert ctrl.sensors == tuple(realistic_env.sensors) and ctrl.actuators == ("y1", "y2")
    assert ctrl.metadata["rig"] == "realistic"
    action, _ = ctrl.predict(realistic_env.reset(seed=0)[0])
    assert action.shape == (2,) and np.all(np.isfinite(action))
    paper = GearVibrationEnv(EnvConfig(excitation_frequency=0.52))
    assert controllers.make("rl", env=paper).path == DEFAULT_MODEL  # the paper rig keeps its model


def test_the_realistic_model_s_base_is_the_realistic_velocity_feedback_preset(realistic_env):
    from controllers.presets import PRESETS

    preset = PRESETS["realistic"]["velocity-feedback"]
    ctrl = controllers.make("rl", env=realistic_env)
    assert ctrl.feature_config.velocity_gain == tuple((f, preset[f]["gain"]) for f in (0.52, 1.05, 2.49))


@pytest.mark.parametrize(("realistic", "recipe"), [("ars_realistic", "ars"), ("ars_realistic_bands", "ars_warm_bands")])
def test_the_realistic_configs_are_the_recipe_s_on_the_realistic_preset(realistic, recipe):
    from controllers.presets import PRESETS
    from gear_train.settings import CONFIG_DIR, load_config

    preset = PRESETS["realistic"]["velocity-feedback"]
    mine, theirs = (load_config("ars", CONFIG_DIR / f"{name}.yaml") for name in (realistic, recipe))
    assert mine["features"].pop("velocity_gain") == [[f, preset[f]["gain"]] for f in (0.52, 1.05, 2.49)]
    theirs["features"].pop("velocity_gain")
    assert mine == theirs


@pytest.mark.parametrize(("omega", "is_base"), [(0.52, False), (1.05, True), (2.49, True)])
def test_the_five_band_realistic_model_is_its_base_at_1_05_and_2_49(omega, is_base):
    env = GearVibrationEnv(realistic_rig(omega))
    ctrl = controllers.make("rl", env=env, model_path=FIVE_BANDS)
    ctrl.prepare(env, 0)
    obs, _ = env.reset(seed=0)
    residual = []
    for _ in range(40):
        residual.append(np.abs(ctrl.policy_action(ctrl.policy_features(obs), True)).max())
        obs, *_ = env.step(np.zeros(2, dtype=np.float32))
    env.close()
    if is_base:  # the bands there and the tachometer's weight are zero: the policy adds only the other bands'
        assert max(residual) < 1e-20  # Gaussian tails, exp(-(0.53 / 0.05)^2 / 2) of their weights
    else:  # 0.52's band holds the trained feedforward
        assert max(residual) > 1e-3


def test_rl_zero_bands_zeroes_the_given_bands_and_refuses_bad_input(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "rl_zero_bands.py"
    spec = importlib.util.spec_from_file_location("rl_zero_bands", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "model"
    base = ["--model", str(FIVE_BANDS), "--out", str(out)]
    assert module.main([*base, "--bands", "1.1"]) == 2
    assert "--bands [1.1]: not among the model's speed_bands" in capsys.readouterr().err
    assert module.main(["--model", str(tmp_path), "--out", str(out), "--bands", "0.52"]) == 2
    assert "no metadata.json and model.zip there" in capsys.readouterr().err
    assert not out.exists()
    assert module.main([*base, "--bands", "0.4", "0.52", "2.0"]) == 0
    env = GearVibrationEnv(realistic_rig(0.52))
    ctrl = controllers.make("rl", env=env, model_path=out)
    assert ctrl.metadata["band_selection"]["kept_bands"] == [1.05, 2.49]
    ctrl.prepare(env, 0)
    obs, _ = env.reset(seed=0)
    assert np.abs(ctrl.policy_action(ctrl.policy_features(obs), True)).max() == 0.0  # every band zero near 0.52
    env.close()
    assert module.main([*base, "--bands", "0.52"]) == 2  # --out exists now
    assert "exists" in capsys.readouterr().err


def test_the_feedforward_model_loads_on_the_realistic_rig_only(realistic_env):
    path = REALISTIC_MODEL.parent / "ars_realistic_feedforward"
    ctrl = controllers.make("rl", env=realistic_env, model_path=path)
    assert ctrl.velocity_base is None and not ctrl.feature_config.residual  # no velocity-feedback base
    action, _ = ctrl.predict(realistic_env.reset(seed=0)[0])
    assert action.shape == (2,) and np.all(np.isfinite(action))
    with pytest.raises(ValueError, match="the env has"):
        controllers.make("rl", env=GearVibrationEnv(EnvConfig(excitation_frequency=0.52)), model_path=path)


def test_a_model_is_refused_on_an_env_with_other_sensors(realistic_env):
    paper = GearVibrationEnv(EnvConfig(excitation_frequency=0.52))
    with pytest.raises(ValueError, match=r"sensors \['ahy1', 'ahy2', 'y1', 'y2'\].*the env has \['y1', 'y2'\]"):
        controllers.make("rl", env=paper, model_path=REALISTIC_MODEL)
    with pytest.raises(ValueError, match=r"sensors \['y1', 'y2'\].*the env has \['ahy1', 'ahy2', 'y1', 'y2'\]"):
        controllers.make("rl", env=realistic_env, model_path=DEFAULT_MODEL)
    unbound = RLController(model_path=DEFAULT_MODEL)  # bound at prepare: checked there too
    with pytest.raises(ValueError, match="the env has"):
        unbound.prepare(realistic_env, 0)


def test_the_feedback_reads_the_shaft_probes_not_the_accelerometers(realistic_env):
    config = FeatureConfig(velocity_gain=3e4)
    base = VelocityBase(realistic_env, config)
    assert [realistic_env.sensors[i] for i in base.index] == ["y1", "y2"]
    sensors = np.array([[9.0, -9.0, 1.0, 2.0], [0.0, 0.0, 0.0, 0.0]])  # accelerometers move, probes by 1 and 2
    b = base(sensors)
    assert b == pytest.approx(-base.coefficient * np.array([1.0, 2.0]))
    ctrl = controllers.make("rl", env=realistic_env)
    assert [realistic_env.sensors[i] for i in ctrl.velocity_base.index] == ["y1", "y2"]
    swapped = VelocityBase(realistic_env, FeatureConfig(velocity_gain=3e4, feedback_sensors=["y2", "y1"]))
    assert swapped.index.tolist() == [3, 2]


def test_missing_feedback_sensors_are_named(realistic_env):
    with pytest.raises(ValueError, match=r"feedback_sensors \['x1', 'x2'\] among the env's sensors .*missing"):
        VelocityBase(realistic_env, FeatureConfig(velocity_gain=3e4, feedback_sensors=["x1", "x2"]))
    with pytest.raises(ValueError, match="one sensor per actuator"):
        VelocityBase(realistic_env, FeatureConfig(velocity_gain=3e4, feedback_sensors=["y1"]))
    accelerometers_only = GearVibrationEnv(realistic_rig(0.52, sensors=REALISTIC_ERROR_SENSORS))
    with pytest.raises(ValueError, match=r"the collocated sensors \['y1', 'y2'\] among the env's sensors"):
        GearFeatureWrapper(accelerometers_only, FeatureConfig(velocity_gain=3e4))
    with pytest.raises(ValueError, match="a sensor is named twice"):
        FeatureConfig(feedback_sensors=["y1", "y1"])


def test_the_reward_on_the_accelerometers_is_that_of_an_env_with_only_them():
    full = GearVibrationEnv(realistic_rig(0.52, sensor_noise=0.0))
    only = GearVibrationEnv(realistic_rig(0.52, sensor_noise=0.0, sensors=REALISTIC_ERROR_SENSORS))
    reward = SensorSubsetReward(full, REALISTIC_ERROR_SENSORS)
    full.reset(seed=3)
    only.reset(seed=3)
    reward.bind(full.reward_levels)
    rng = np.random.default_rng(0)
    for _ in range(60):
        a = rng.uniform(-0.3, 0.3, 2).astype(np.float32)
        obs, r_full, done, *_ = full.step(a)
        _, r_only, *_ = only.step(a)
        assert reward(obs, r_full, done) == pytest.approx(r_only, rel=1e-12)
        assert r_full != pytest.approx(r_only, rel=1e-6)  # the env's own reward counts the probes too
    with pytest.raises(ValueError, match=r"\['x1'\] are not among the env's sensors"):
        SensorSubsetReward(full, ["x1"])


def test_apply_rig_realistic_sets_the_rig_and_the_reward_sensors():
    trainer = {"rig": "realistic", "env_kwargs": {"reward": "normalised"}, "features": {"harmonics": 4}}
    apply_rig(trainer, [0.52, 1.05, 2.49], "ars.yaml")
    kw = trainer["env_kwargs"]
    cfg = EnvConfig.from_kwargs(excitation_frequency=1.05, **kw)
    assert cfg == realistic_rig(1.05)
    assert trainer["features"]["reward_sensors"] == list(REALISTIC_ERROR_SENSORS)
    paper = {"rig": "paper", "env_kwargs": {"reward": "normalised"}, "features": {}}
    apply_rig(paper, [0.52], "ars.yaml")
    assert paper == {"rig": "paper", "env_kwargs": {"reward": "normalised"}, "features": {}}
    with pytest.raises(ConfigError, match="env_kwargs: settings the realistic rig accepts"):
        apply_rig({"rig": "realistic", "env_kwargs": {"sensors": ["ahx9"]}, "features": {}}, [0.52], "x.yaml")


def test_ramps_at_a_fixed_sample_rate_are_in_seconds():
    s = ramp_schedule(0.4, 2.6, 1500, 20, sample_rate=100e3)["excitation_frequency"]
    assert s[1][0] == pytest.approx(1.5e-3) and s[2] == (pytest.approx(13.5e-3), 2.6)
    assert FIXED_RATE_RAMP_SETTINGS["schedule_time"] == "seconds"
    assert ramp_schedule(0.4, 2.6, 1500, 20)["excitation_frequency"][2][0] == pytest.approx(67.5)


BAD_RIG_OPTIONS = [
    (["--rig", "lab"], "invalid choice: 'lab'"),
    (["--rig", "realistic", "--hyperparams", "features.reward_sensors=[x1]"], "['x1'] are not among the env's"),
    (["--rig", "realistic", "--hyperparams", "features.feedback_sensors=[y1]"], "one sensor per actuator"),
    (["--rig", "realistic", "--hyperparams", "features.feedback_sensors=[x1, x2]"], "missing ['x1', 'x2']"),
    (["--rig", "realistic", "--hyperparams", "env_kwargs={sensor_noise: [0.1, 0.1]}"], "the realistic rig accepts"),
    (["--rig", "realistic", "--algo", "ppo", "--vec-env", "batched"], "--vec-env batched scores every sensor"),
    (["--hyperparams", "rig=lab"], "rig: expected one of ['paper', 'realistic']"),
]


@pytest.mark.parametrize(("extra", "expected"), BAD_RIG_OPTIONS, ids=[" ".join(e) for e, _ in BAD_RIG_OPTIONS])
def test_gear_train_rig_bad_input_exits_2_before_anything_is_written(extra, expected, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["--output", str(out), "--no-progress", *extra]
    if "--algo" not in argv:
        argv = ["--algo", "ars", *argv]
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse's own usage error
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert expected in err.splitlines()[-1], err
    assert not out.exists()


def test_the_shipped_realistic_model_is_the_lines_recipe_s_chain():
    """ars_realistic_lines: ars_realistic -> 22 bands on the orders (step 1) -> orders+total (step 2, the model
    ars_realistic_dense) -> tracked lines (step 3), per-band credit, each step's command and configuration in the
    metadata."""
    from gear_train.settings import CONFIG_DIR, load_config

    ctrl = RLController(model_path=REALISTIC_MODEL)
    meta = ctrl.metadata
    step3 = load_config("ars", CONFIG_DIR / "ars_realistic_lines.yaml")
    assert meta["config"]["score"] == "orders+total" and meta["config"]["credit"] == "bands"
    assert list(ctrl.feature_config.speed_bands) == step3["features"]["speed_bands"]
    assert len(ctrl.feature_config.speed_bands) == 22
    c = ctrl.feature_config
    assert (c.line_orders, c.line_periods, c.line_scale) == (3, 8.0, 0.03)
    assert c.line_sensors == ("ahy1", "ahy2") and ctrl.features.n_lines == 2 * 2 * 3 * 22
    assert "ars_realistic_lines.yaml" in meta["commands"][0] and "--seed 0" in meta["commands"][0]
    step2 = meta["init_model"]
    assert step2["path"] == "controllers/rl/models/ars_realistic_dense"
    assert "ars_realistic_dense_total.yaml" in step2["commands"][0] and "--seed 1" in step2["commands"][0]
    step1 = step2["init_model"]
    assert "ars_realistic_dense.yaml" in step1["commands"][0] and "--seed 1" in step1["commands"][0]
    assert step1["init_model"]["path"] == "controllers/rl/models/ars_realistic"
    assert meta["chain_train_wall_s"] == step2["chain_train_wall_s"] > meta["train_wall_s"] > 0  # the whole chain
