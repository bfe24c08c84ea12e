"""The realistic rig's periodic-force optimum (gear_bench.optimum_housing): plant, limits, feed-forward, check, CSV."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from gear_bench.optimum import solve_optimum, uncontrolled_orbit
from gear_bench.optimum_housing import (
    HousingPlant,
    command_coefficients,
    orbit_changes,
    realistic_check,
    realistic_optimum_path,
    realistic_optimum_row,
)
from gear_env.actuators import actuator_force, actuator_model
from gear_env.config import EnvConfig
from gear_env.rig import realistic_rig

ROOT = Path(__file__).resolve().parent.parent
H = 2


@pytest.fixture(scope="module")
def config():
    return realistic_rig(0.52)


@pytest.fixture(scope="module")
def plant(config):
    return HousingPlant(config, force_harmonics=H)


@pytest.fixture(scope="module")
def ref(plant):
    return uncontrolled_orbit(plant)


@pytest.fixture(scope="module")
def optimum(plant, ref):
    return solve_optimum(plant, ref, te_bound_db=0.0, objective="housing")


def _waveform(coef, harmonics, phases, derivative=False):
    """``(len(phases), J)``: the harmonic waveform (or its derivative in phase) of coefficients ``coef``."""
    c = np.asarray(coef).reshape(-1, 2 * harmonics)
    h = np.arange(1, harmonics + 1)
    arg = 2 * np.pi * np.outer(phases, h)
    if derivative:
        basis = np.hstack([-2 * np.pi * h * np.sin(arg), 2 * np.pi * h * np.cos(arg)])
    else:
        basis = np.hstack([np.cos(arg), np.sin(arg)])
    return basis @ c.T


def test_the_uncontrolled_orbit_is_stable_and_holds_the_housing_state(plant, ref):
    assert plant.n_state == 22
    assert ref.residual < 1e-9
    assert ref.spectral_radius < 1.0
    assert ref.outputs.shape == (6, plant.N)
    assert np.abs(ref.outputs[:4]).max() > 1.0  # housing whine of the order of 10-100 m/s^2


def test_sensitivity_matches_finite_differences_on_the_housing_plant(plant, ref):
    G = plant.sensitivity(ref, np.zeros((plant.N, 4)))
    d = np.zeros(plant.n_unknowns)
    d[0], d[2 * H + 1] = 0.02, -0.01  # order-1 cosine of y1, order-2 cosine of y2
    eps = 1e-2
    yp = plant.orbit(plant.forces(plant.actions(eps * d)), ref.x0).outputs.ravel()
    ym = plant.orbit(plant.forces(plant.actions(-eps * d)), ref.x0).outputs.ravel()
    fd = (yp - ym) / (2 * eps)
    lin = G @ d
    for k in range(6):  # four housing channels, the probe, the TE: each block on its own scale
        sl = slice(k * plant.N, (k + 1) * plant.N)
        assert np.abs(lin[sl] - fd[sl]).max() < 1e-3 * np.abs(fd[sl]).max()


def test_optimum_keeps_the_slew_and_force_limits_and_the_te_bound(plant, ref, optimum):
    fm = plant.mesh_frequency
    phases = np.arange(4096) / 4096
    force = plant.config.force_limit * _waveform(optimum.coef, H, phases)
    slew = plant.config.force_limit * fm * _waveform(optimum.coef, H, phases, derivative=True)
    assert np.abs(slew).max() <= plant.config.actuator_slew_rate * (1 + 1e-3)
    assert np.abs(slew).max() >= 0.99 * plant.config.actuator_slew_rate  # the slew limit is what binds
    assert np.abs(force).max() <= plant.config.force_limit
    changes = orbit_changes(plant, optimum.orbit, ref)
    assert changes["te_change_db"] <= 1e-3
    assert changes["housing_orders_change_db"] < -10.0
    assert optimum.orbit.spectral_radius < 1.0


def test_feedforward_command_makes_the_lagged_delayed_actuator_apply_the_force(config):
    fm = config.params.mesh_frequency(config.excitation_frequency)
    ts = 1.0 / config.sample_rate
    rng = np.random.default_rng(1)
    coef = 0.05 * rng.standard_normal(2 * 2 * 4)
    command = command_coefficients(config, coef, 4, fm)
    model = actuator_model(config.replace(actuator_slew_rate=0.0))  # the lag alone
    n = 400
    phases = 0.123 + fm * ts * np.arange(n)  # the phase at the start of each sample
    c = _waveform(command, 4, phases)  # the command computed at each sample instant
    state = np.zeros((2, 2))
    applied = np.empty((n, 2))
    for i in range(n):
        acting = c[i - config.actuator_delay] if i >= config.actuator_delay else np.zeros(2)
        applied[i] = [actuator_force(state, j, acting[j], ts, model) for j in range(2)]
    want = _waveform(coef, 4, phases)
    np.testing.assert_allclose(applied[100:], want[100:], atol=1e-9)


def test_env_check_reproduces_the_shooting(config, plant, ref, optimum):
    metrics, reference = realistic_check(config, optimum.coef, H, periods=120, ramp_periods=20)
    changes = orbit_changes(plant, optimum.orbit, ref)
    # the continuous acceleration's lines are what the shooting computes; the sampled accelerometers
    # add the aliases of the force's sample steps (small under the slew limit)
    assert metrics["housing_orders_continuous_change_db"] == pytest.approx(changes["housing_orders_change_db"], abs=0.3)
    assert metrics["housing_orders_change_db"] == pytest.approx(changes["housing_orders_change_db"], abs=1.0)
    assert metrics["te_change_db"] == pytest.approx(changes["te_change_db"], abs=0.3)
    assert metrics["slew_peak_N_per_s"] <= config.actuator_slew_rate * (1 + 1e-9)
    assert metrics["force_peak_N"] <= config.force_limit
    assert set(reference) >= {"acc", "mount", "phase", "te", "forces"}


def test_objectives_and_rigs_it_refuses(config, plant):
    with pytest.raises(ValueError, match="objective"):
        plant.objective_rows("first")
    with pytest.raises(ValueError, match="housing"):
        HousingPlant(EnvConfig(excitation_frequency=0.52), force_harmonics=1)
    with pytest.raises(ValueError, match="samples_per_mesh"):
        HousingPlant(config, force_harmonics=8, samples_per_mesh=16)
    with pytest.raises(ValueError, match="actuator_order"):
        command_coefficients(config.replace(actuator_order=2), np.zeros(4), 1, 3000.0)


def test_reader_refuses_a_missing_file_with_its_name(tmp_path):
    with pytest.raises(FileNotFoundError, match="optimum_realistic_0.52.csv is missing"):
        realistic_optimum_row(0.52, folder=tmp_path)


def test_reader_returns_the_committed_rows():
    assert realistic_optimum_path(0.52).is_file()
    row = realistic_optimum_row(0.52)
    assert row["objective"] == "housing" and row["actuator"] == "piezo"
    for key in (
        "housing_orders_change_db",
        "housing_acc_rms_change_db",
        "mount_force_rms_change_db",
        "y1_change_db",
        "te_change_db",
        "force_peak_N",
        "slew_peak_N_per_s",
    ):
        assert isinstance(row[key], float)
    assert row["housing_orders_change_db"] < -10.0
    assert row["slew_peak_N_per_s"] <= 1.2e7 * (1 + 1e-6)
    assert row["te_change_db"] <= 0.05
    y1 = realistic_optimum_row(0.52, objective="y1")
    assert y1["housing_orders_change_db"] > row["housing_orders_change_db"]  # aimed at the shaft, not the housing
    unbounded = realistic_optimum_row(0.52, objective="housing_y", actuator="ideal", te_bound_db=math.inf)
    assert unbounded["te_change_db"] > 0.0  # without the bound the whine costs TE
    with pytest.raises(ValueError, match="objective"):
        realistic_optimum_row(0.52, objective="y2")


def test_script_usage_errors_exit_2_before_writing(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("optimum_housing_script", ROOT / "benchmarks" / "optimum_housing.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    (tmp_path / "file").write_text("")
    cases = (
        ["--force-harmonics", "0"],
        ["--frequency", "-1"],
        ["--samples-per-mesh", "10"],
        ["--periods", "x"],
        ["--csv-out", str(tmp_path / "file")],
    )
    for argv in cases:
        with pytest.raises(SystemExit) as e:
            script.main(["--out", str(tmp_path / "o"), "--csv-out", str(tmp_path / "c"), *argv])
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "error:" in err[0] and argv[0] in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
