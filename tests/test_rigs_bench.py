"""The two rigs in gear-bench: the realistic rig's episodes, plan, default presets, columns and report table."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import controllers
from gear_bench.cli import main
from gear_bench.core.episodes import STANDARD, EpisodeSpec, parse_rigs, rig_spec
from gear_bench.core.metrics import compare
from gear_bench.standard.plan import plan_run
from gear_bench.standard.rigs import rig_table
from gear_env.env import GearVibrationEnv
from gear_env.rig import REALISTIC_ERROR_SENSORS, operating_point, realistic_rig, rig_of
from gear_env.system import bearing_forces, housing_outputs

PLUGIN = str(Path(__file__).with_name("bench_plugin_controllers.py"))


def test_realistic_spec_counts_samples_at_the_fixed_rate():
    spec = rig_spec(STANDARD.spec, "realistic")
    assert spec.rig == "realistic" and spec.env.sample_rate == 100e3 and spec.env.housing is not None
    assert spec.env.burn_in_jitter_periods == STANDARD.spec.env.burn_in_jitter_periods
    for f in (0.52, 1.05, 2.49):
        s = spec.with_(frequency=f)
        hz, _ = operating_point(f)
        assert s.n_samples == round(400 * 100e3 / hz)  # 400 mesh periods, not 400 x samples_per_mesh
        assert s.final_window_samples == round(100 * 100e3 / hz)
    assert "a fixed 100 kHz" in spec.describe() and "actuator delay 1 sample" in spec.describe()


def test_paper_spec_keys_stay_as_they_were():
    d = STANDARD.spec.to_dict()
    assert "rig" not in d  # the paper rig's cache keys do not change
    assert rig_spec(STANDARD.spec, "paper") is STANDARD.spec
    assert EpisodeSpec.from_dict({**rig_spec(STANDARD.spec, "realistic").to_dict()}).rig == "realistic"


@pytest.mark.parametrize("value, ok", [("all", ("paper", "realistic")), ("realistic", ("realistic",)), ("x", None)])
def test_parse_rigs(value, ok):
    if ok is None:
        with pytest.raises(ValueError, match="choose all, paper or realistic"):
            parse_rigs(value)
    else:
        assert parse_rigs(value) == ok


def test_unknown_rig_in_a_spec_is_refused():
    with pytest.raises(ValueError, match="rig = 'lab' is invalid"):
        EpisodeSpec(rig="lab")


def test_plan_runs_every_controller_on_both_rigs_and_the_claims_on_the_paper_rig():
    tasks, manifest = plan_run(controllers=["none", "fxlms"], frequencies="0.52", seeds="1", claims=True)
    rigs = {(t.spec.rig, t.controller, t.group) for t in tasks}
    assert ("realistic", "fxlms", "standard") in rigs and ("paper", "fxlms", "standard") in rigs
    assert not any(t.group == "claims" and t.spec.rig == "realistic" for t in tasks)
    real = next(t for t in tasks if t.spec.rig == "realistic" and t.controller == "fxlms")
    assert real.preset == "realistic" and real.config()["preset"]["kwargs"]["error_sensors"] == ["ahy1", "ahy2"]
    assert {e["rig"] for e in manifest["tasks"]} == {"paper", "realistic"}
    assert set(manifest["rig_specs"]) == {"paper", "realistic"}


def test_episode_settings_on_the_realistic_rig_keep_its_noise_per_sensor():
    tasks, _ = plan_run(
        controllers=["none"], frequencies="0.52", seeds="1", claims=False, rig="realistic", episode={"sensors": "ahy1"}
    )
    env = tasks[0].spec.env
    assert env.sensors == ("ahy1",) and isinstance(env.sensor_noise, tuple) and len(env.sensor_noise) == 1


def test_make_picks_the_realistic_preset_on_the_realistic_rig():
    env = GearVibrationEnv(realistic_rig(0.52))
    assert rig_of(env.config) == "realistic"
    ctrl = controllers.make("fxlms", env=env)
    assert ctrl.error_sensors == REALISTIC_ERROR_SENSORS
    paper = controllers.make("fxlms", env=GearVibrationEnv())
    assert paper.error_sensors == ("y1", "y2")


def test_housing_outputs_equal_the_env_info():
    env = GearVibrationEnv(realistic_rig(0.52))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    states, phases, forces, mount, acc = [], [], [], [], []
    for _ in range(50):
        _, _, _, _, info = env.step(rng.uniform(-0.1, 0.1, 2))
        states.append(env.state.copy())
        phases.append(info["mesh_phase"])
        forces.append(info["forces"])
        mount.append(info["mount_force"])
        acc.append(info["housing_acceleration"])
    m, a = housing_outputs(
        np.array(states), np.array(phases), bearing_forces(np.array(forces), env.actuators), env.system.p
    )
    np.testing.assert_allclose(m, np.array(mount), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(a, np.array(acc), rtol=1e-12, atol=1e-9)
    with pytest.raises(ValueError, match="do not match the actuators"):
        bearing_forces(np.zeros((3, 2)), ("y1",))


def test_mount_force_rise_is_flagged():
    ref = {"mount_force_rms": 1.0}
    assert compare({"mount_force_rms": 1.1}, ref)["mount_force_raised"] is True  # +0.8 dB
    assert compare({"mount_force_rms": 1.02}, ref)["mount_force_raised"] is False  # +0.17 dB
    assert math.isnan(compare({}, ref)["housing_acc_orders_change_db"])


def _row(label, f, **v):
    return {"label": label, "controller": label, "group": "standard", "frequency": f, "seed": 0, "status": "ok", **v}


def test_rig_table_flags_a_raised_mount_force_and_a_demand_beyond_the_limit():
    rows = [
        _row("a", 0.52, housing_acc_orders_change_db=-20.0, mount_force_rms_change_db=1.5, demand_slew_ratio=3.0),
        _row("b", 0.52, housing_acc_orders_change_db=-5.0, mount_force_rms_change_db=-1.0, demand_slew_ratio=1.0),
    ]
    md = rig_table(rows)
    assert "+1.5 **raised**" in md and "**3.00**" in md and "| 1.00 |" in md and "-20.0" in md


def test_realistic_quick_run_writes_both_tables(tmp_path):
    out = tmp_path / "o"
    argv = ["run", "--quick", "--out", str(out), "--plugin", PLUGIN, "--reference", "test-zero"]
    argv += ["--controllers", "test-zero,test-feedback", "--frequencies", "0.52", "--jobs", "1"]
    assert main([*argv, "--no-progress", "--no-figures", "--episode", "n_mesh_periods=30"]) == 0
    md = (out / "report.md").read_text()
    assert md.index("## Realistic rig") < md.index("## Paper rig") and "| 0.52 | 3122 | 6938 |" in md
    import csv

    rows = list(csv.DictReader((out / "results.csv").open()))
    assert {r["rig"] for r in rows} == {"paper", "realistic"}
    real = next(r for r in rows if r["rig"] == "realistic" and r["label"] == "test-feedback")
    paper = next(r for r in rows if r["rig"] == "paper" and r["label"] == "test-feedback")
    assert math.isfinite(float(real["housing_acc_orders_change_db"])) and real["housing_acc_rms_change_db"] != "nan"
    assert paper["housing_acc_rms_change_db"] == "nan" and math.isfinite(float(paper["mount_force_rms_change_db"]))
    assert float(real["demand_force_peak_N"]) > 0 and float(real["demand_slew_ratio"]) <= 1.0 + 1e-6


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "--rig", "lab"], "choose all, paper or realistic"),
        (["claims-scan", "--rig", "realistic"], "the claims are about the paper's rig"),
        (["sweep", "--rig", "all"], "a sweep runs on one rig"),
    ],
)
def test_bad_rig_exits_2_with_one_line(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--out", str(tmp_path / "o"), "--no-progress"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "o").exists()


def test_the_yardstick_names_the_best_filter_and_its_distance_from_the_optimum():
    from gear_bench.optimum_housing import realistic_optimum_row
    from gear_bench.standard.rigs import optimum_lines

    opt = realistic_optimum_row(0.52)["housing_orders_change_db"]
    rows = [
        _row("none", 0.52, housing_acc_orders_change_db=0.0, dte_rms_change_db=0.0),
        _row("fxlms", 0.52, housing_acc_orders_change_db=opt + 1.0, dte_rms_change_db=-0.5),
        _row("vsmfxlms", 0.52, housing_acc_orders_change_db=opt - 3.0, dte_rms_change_db=+2.0),  # TE raised: out
        _row("fxlms", 1.05, housing_acc_orders_change_db=-3.0, dte_rms_change_db=0.0),  # no optimum at 1.05
    ]
    lines = optimum_lines(rows, "none")
    assert len(lines) == 1 and "TE not raised, `fxlms`" in lines[0] and "is +1.0 dB from it" in lines[0]
    assert f"{opt:+.1f} dB at orders 1-3" in lines[0] and "TE within +0.5 dB, `fxlms`" in lines[0]
