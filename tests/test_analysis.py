"""Tests of the nonlinear-dynamics analysis (classifier, sweeps, CLI)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from gear_env import DEFAULT_PARAMS, STANDARD_FREQUENCIES
from gear_env.analysis import (
    bifurcation_sweep,
    classify,
    classify_series,
    count_distinct,
    detect_period,
    elastic_matrix,
    make_system,
    parse_omega_range,
    rational_distance,
    zero_one_test,
)
from gear_env.cli import main as cli_main
from gear_env.dynamics import remove_rigid_rotation

EXPECTED = {0.52: "period-1", 1.05: "quasi-periodic", 2.49: "chaotic"}


# -- the standard frequencies with the defaults ------------------------------------------------------
@pytest.mark.parametrize("omega", STANDARD_FREQUENCIES)
def test_standard_frequencies_classify_as_stated(omega):
    res = classify(DEFAULT_PARAMS, omega)
    assert res.state == EXPECTED[omega], res.summary()
    if res.state == "chaotic":
        assert res.lyapunov > 0.02 and res.zero_one_k > 0.5
    elif res.state == "quasi-periodic":
        assert abs(res.lyapunov) < 0.02 and res.zero_one_k < 0.5 and res.period is None
    else:
        assert res.period == 1 and res.points_full == 1 and res.lyapunov < 0


def test_environment_start_is_on_the_stated_attractor():
    """The env's burn-in state (1500 periods at 20 x 10 steps), continued, classifies as stated."""
    from gear_env.env import GearVibrationEnv, starting_state

    for omega in STANDARD_FREQUENCIES:
        env = GearVibrationEnv(excitation_frequency=omega)
        assert env.system.steps_per_mesh == 200 and env.burn_in_periods == 1500
        x, step = starting_state(env.system, env.burn_in_periods)
        assert step % env.system.steps_per_mesh == 0
        res = classify(env.params, omega, burn_in_periods=0, x0=x, n_points=1024)
        assert res.state == EXPECTED[omega], res.summary()


# -- synthetic signals: the classifier can fail ----------------------------------------------------
GOLDEN_ROTATION = (math.sqrt(5) - 1) / 2 * 0.37  # an irrational rotation number (cycles per point)


def _torus(n, rho=GOLDEN_ROTATION):
    k = np.arange(n)
    a = 2 * np.pi * rho * k
    return np.column_stack([3.0 + 0.5 * np.cos(a) + 0.1 * np.cos(2 * a), 0.5 * np.sin(a)])


def test_synthetic_torus_is_quasi_periodic():
    res = classify_series(_torus(2048), np.zeros(2048))
    assert res.state == "quasi-periodic", res.summary()
    assert res.peak_rational_bins > 3


def test_synthetic_period_3_and_slow_transient():
    base = np.array([[1.0, 0.0], [2.0, 0.5], [0.5, -1.0]])
    z = np.tile(base, (700, 1))[:2048]
    res = classify_series(z, np.full(2048, -0.05))
    assert res.state == "period-3" and res.points_full == 3
    # a period-2 orbit approached slowly (a decaying oscillation at an irrational frequency) is no torus
    k = np.arange(2048)
    decay = 0.3 * np.exp(-k / 600.0) * np.cos(2 * np.pi * 0.2371 * k)
    z2 = np.column_stack([np.where(k % 2 == 0, 1.0, 2.0) + decay, decay])
    res2 = classify_series(z2, np.full(2048, -0.004))
    assert res2.state not in ("quasi-periodic", "chaotic"), res2.summary()
    # a torus that is phase locked on a long orbit (rotation number 5/17) is periodic, not a torus
    res3 = classify_series(_torus(2048, rho=5 / 17), np.zeros(2048))
    assert res3.state == "period-17"


def test_synthetic_chaos_logistic_map():
    x = np.empty(2048)
    x[0] = 0.3
    for i in range(1, len(x)):
        x[i] = 3.9 * x[i - 1] * (1 - x[i - 1])
    logs = np.log(np.abs(3.9 * (1 - 2 * x)))  # the map's own log-derivative: lambda ~ 0.49
    res = classify_series(x[:, None], logs)
    assert res.state == "chaotic", res.summary()
    assert res.lyapunov > 0.3 and res.zero_one_k > 0.8
    # the same record with a small Lyapunov exponent: criteria disagree -> not chaotic
    assert classify_series(x[:, None], np.zeros(2048)).state != "chaotic"
    # without a Lyapunov exponent the 0-1 test and the broadband spectrum decide
    assert classify_series(x[:, None]).state == "chaotic"


def test_building_blocks():
    assert detect_period(np.array([1.0, 2.0] * 50)) == 2
    assert detect_period(np.arange(100.0)) is None
    assert count_distinct(np.array([[0.0], [1e-5], [1.0]]), tol=1e-3) == 2
    d, frac = rational_distance(0.3334)
    assert frac == "1/3" and d < 1e-3
    assert zero_one_test(np.ones(500)) == 0.0
    assert zero_one_test(np.cos(0.7 * np.arange(2000))) < 0.2
    # the elastic map ignores the rigid rotation exactly and sees every elastic coordinate
    system = make_system(DEFAULT_PARAMS, 1.05)
    E = elastic_matrix(DEFAULT_PARAMS, system.p)
    rigid = np.zeros(16)
    rho = system.p[6] / system.p[7]
    rigid[[0, 3]], rigid[[6, 7]] = 1.0, rho
    assert np.allclose(E @ rigid, 0.0, atol=1e-9 * np.abs(E).max())
    v = np.random.default_rng(0).normal(size=16)
    remove_rigid_rotation(v, system.p)
    assert np.linalg.matrix_rank(E) == 14 and np.linalg.norm(E @ v) > 0


def test_bad_input():
    with pytest.raises(ValueError, match="frequency range"):
        parse_omega_range("3.0:0.3:0.01")
    with pytest.raises(ValueError, match="frequency range"):
        parse_omega_range("abc")
    assert len(parse_omega_range("0.3:3.0:0.01")) == 271
    with pytest.raises(ValueError, match="burn_in_periods"):
        classify(DEFAULT_PARAMS, 1.0, burn_in_periods=-1)
    with pytest.raises(ValueError, match="direction"):
        bifurcation_sweep(DEFAULT_PARAMS, [1.0], directions=("sideways",))
    with pytest.raises(ValueError, match="at least 64"):
        classify_series(np.zeros((10, 2)))


def test_sweep_continuation_and_directions():
    res = bifurcation_sweep(
        DEFAULT_PARAMS, np.array([0.50, 0.52]), directions=("up", "down"), burn_in_periods=100, record=32, jobs=1
    )
    assert list(res["up"].excitation_frequencies) == [0.50, 0.52]
    assert list(res["down"].excitation_frequencies) == [0.52, 0.50]
    assert res["up"].poincare_te.shape == (2, 32)
    assert np.all(res["up"].period == 1)  # period-1 at 0.50-0.52
    # the same frequency reached from both sides lands on the same period-1 orbit
    assert np.allclose(res["up"].poincare_te[1], res["down"].poincare_te[0], atol=1e-3)


# -- CLI -------------------------------------------------------------------------------------------------
def test_cli_help(capsys):
    for argv in (["--help"], ["bifurcation", "--help"], ["classify", "--help"]):
        with pytest.raises(SystemExit) as exc:
            cli_main(argv)
        assert exc.value.code == 0
    assert "--omega" in capsys.readouterr().out


def test_cli_bad_arguments(capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main(["classify", "--omega", "1.0", "--set", "bearing.stifness=1e8"])
    assert exc.value.code == 2 and "bearing.stifness" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        cli_main(["bifurcation", "--omega", "1:0.5:0.1", "--out", "x"])
    assert exc.value.code == 2 and "frequency range" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        cli_main(["bifurcation", "--jobs", "0", "--out", "x"])
    assert exc.value.code == 2


def test_cli_tiny_runs_write_files(tmp_path, capsys):
    assert (
        cli_main(
            [
                "bifurcation",
                "--omega",
                "0.50:0.52:0.02",
                "--out",
                str(tmp_path),
                "--jobs",
                "1",
                "--burn-in-periods",
                "20",
                "--record",
                "16",
                "--no-progress",
            ]
        )
        == 0
    )
    for name in ("bifurcation.png", "waterfall.png", "bifurcation.npz", "bifurcation.csv"):
        assert (tmp_path / name).stat().st_size > 0
    data = np.load(tmp_path / "bifurcation.npz")
    assert data["up_poincare_te"].shape == (2, 16)
    assert len((tmp_path / "bifurcation.csv").read_text().splitlines()) == 1 + 4
    params = tmp_path / "p.json"
    params.write_text('{"mesh": {"damping_ratio": 0.05}}')
    assert (
        cli_main(
            [
                "classify",
                "--omega",
                "0.52",
                "--out",
                str(tmp_path),
                "--burn-in-periods",
                "200",
                "--points",
                "128",
                "--params",
                str(params),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "period-1" in out and (tmp_path / "state_0.52.png").stat().st_size > 0
    # the JSON keeps its published keys
    saved = json.loads((tmp_path / "state_0.52.json").read_text())
    assert saved["omega"] == 0.52 and saved["transient"] == 200 and "burn_in_periods" not in saved


# -- the old argument names still work, with a warning -----------------------------------------------
def test_transient_is_a_deprecated_alias_of_burn_in_periods():
    with pytest.warns(DeprecationWarning, match="burn_in_periods"):
        old = classify(DEFAULT_PARAMS, 0.52, transient=300, n_points=128)
    new = classify(DEFAULT_PARAMS, 0.52, burn_in_periods=300, n_points=128)
    assert old == new and new.burn_in_periods == 300 and new.to_dict()["transient"] == 300
    with pytest.raises(ValueError, match="transient"):  # errors name the argument the caller gave
        with pytest.warns(DeprecationWarning):
            classify(DEFAULT_PARAMS, 1.0, transient=-1)
    with pytest.raises(ValueError, match="not both"):
        classify(DEFAULT_PARAMS, 1.0, burn_in_periods=10, transient=10)
    with pytest.warns(DeprecationWarning, match="deprecated") as caught:
        old_sweep = bifurcation_sweep(DEFAULT_PARAMS, [0.52], transient=20, first_transient=30, record=16)
    assert sorted(str(w.message).split("=")[0] for w in caught) == ["first_transient", "transient"]
    new_sweep = bifurcation_sweep(DEFAULT_PARAMS, [0.52], burn_in_periods=20, first_burn_in_periods=30, record=16)
    assert np.array_equal(old_sweep["up"].poincare_te, new_sweep["up"].poincare_te)
    assert old_sweep["up"].omegas is old_sweep["up"].excitation_frequencies


def test_cli_transient_flag_still_works(capsys):
    argv = ["classify", "--omega", "0.52", "--points", "128"]
    assert cli_main([*argv, "--transient", "300"]) == 0
    old = capsys.readouterr().out
    assert cli_main([*argv, "--burn-in-periods", "300"]) == 0
    assert capsys.readouterr().out == old and "period-1" in old
    with pytest.raises(SystemExit):
        cli_main(["classify", "--help"])
    assert "--burn-in-periods" in capsys.readouterr().out


def test_importing_the_analysis_does_not_load_matplotlib():
    code = "import sys, gear_env.analysis; assert 'matplotlib' not in sys.modules, 'matplotlib loaded'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_package_exports_the_public_api():
    import gear_env.analysis as analysis

    assert len(set(analysis.__all__)) == len(analysis.__all__)
    assert all(hasattr(analysis, name) for name in analysis.__all__)
    assert callable(analysis.classify) and analysis.classify is analysis.classifier.classify
    # the names of the former single module gear_env/analysis.py
    former = (
        "SAMPLES_PER_MESH POINT_TOL PERIOD_MAX LYAP_TOL K_CHAOS elastic_matrix elastic_coordinates "
        "make_system twin_sections poincare_section lyapunov_exponent detect_period count_distinct "
        "sequence_spectrum rational_distance zero_one_test Classification classify classify_series "
        "BifurcationResult bifurcation_sweep parse_omega_range te_history plot_state plot_bifurcation "
        "plot_waterfall "
    )
    for name in former.split():
        assert name in analysis.__all__, name
