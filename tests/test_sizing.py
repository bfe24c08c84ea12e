"""``gear-bench sizing``: the actuator grid and what each point is made of, the argument errors, the rule
that picks the smallest actuator reaching the target, and a quick run with the test-only controllers."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from gear_bench.cli import main
from gear_bench.core.episodes import QUICK, STANDARD, rig_spec
from gear_bench.sizing.plan import (
    FORCE_LIMITS,
    GRID_SETTINGS,
    RIG_SLEW_RATE,
    SLEW_RATES,
    actuator,
    parse_limits,
    plan_sizing,
)
from gear_bench.sizing.report import headline, smallest_reaching
from gear_env.actuators import PIEZO_ACTUATOR, STACK_BLOCKED_FORCE

PLUGIN = str(Path(__file__).with_name("bench_plugin_controllers.py"))
SHORT_BURN_IN = ["--episode", "burn_in_periods=50"]  # the rig's 1500 periods are not what these tests check


# -- the grid and the actuators -------------------------------------------------------------------------------
def test_the_default_grid_is_the_rig_slew_rate_on_a_log_grid_and_three_force_limits():
    assert SLEW_RATES == tuple(m * 1.2e7 for m in (1, 3, 10, 30, 100)) + (0.0,)
    assert FORCE_LIMITS == (5e3, 10e3, 20e3)
    tasks, manifest = plan_sizing(controllers=["fxlms"], frequencies="1.05", seeds=1)
    sized = [t for t in tasks if t.group == "sizing"]
    assert len(sized) == len(SLEW_RATES) * len(FORCE_LIMITS)
    assert [t.controller for t in tasks if t.group != "sizing"] == ["none"]  # one reference per frequency and seed
    points = {(t.spec.env.actuator_slew_rate, t.spec.env.force_limit) for t in sized}
    assert points == {(s, f) for s in SLEW_RATES for f in FORCE_LIMITS}
    assert manifest["target_db"] == -10.0 and manifest["target_metric"] == "housing_acc_rms_change_db"
    # the rig's own actuator is a grid point: that task is the realistic standard episode itself
    rig = rig_spec(STANDARD.spec, "realistic").with_(frequency=1.05)
    at_rig = [t for t in sized if t.spec.env.actuator_slew_rate == RIG_SLEW_RATE and t.spec.env.force_limit == 5e3]
    assert at_rig[0].spec == rig and at_rig[0].preset == "realistic"


def test_the_quick_plan_is_60_mesh_periods_seed_0_and_two_points():
    tasks, manifest = plan_sizing(quick=True, controllers=["fxlms"], frequencies="0.52")
    sized = [t for t in tasks if t.group == "sizing"]
    assert len(sized) == 2 and manifest["seeds"] == [0] and manifest["preset"] == QUICK.name
    assert {t.spec.env.actuator_slew_rate for t in sized} == {RIG_SLEW_RATE, 0.0}
    assert all(t.spec.n_mesh_periods == 60 and t.spec.env.force_limit == 5e3 for t in sized)


def test_the_actuator_bandwidth_follows_the_amplifier_current_and_the_stack_capacitance():
    rig = actuator(RIG_SLEW_RATE, STACK_BLOCKED_FORCE)
    assert rig["actuator_bandwidth"] == PIEZO_ACTUATOR["actuator_bandwidth"]
    assert rig["pd200_channels"] == pytest.approx(1.0, rel=0.02)  # the rig is one PD200 (its values rounded)
    ten = actuator(10 * RIG_SLEW_RATE, STACK_BLOCKED_FORCE)
    assert ten["actuator_bandwidth"] == pytest.approx(10 * rig["actuator_bandwidth"])
    assert ten["peak_current_A"] == pytest.approx(10 * rig["peak_current_A"])
    big = actuator(RIG_SLEW_RATE, 4 * STACK_BLOCKED_FORCE)  # a 4x stack on the same current: 4x slower
    assert big["peak_current_A"] == pytest.approx(rig["peak_current_A"])
    assert big["actuator_bandwidth"] == pytest.approx(rig["actuator_bandwidth"] / 4)
    assert big["capacitance_uF"] == pytest.approx(4 * rig["capacitance_uF"])
    ideal = actuator(0.0, STACK_BLOCKED_FORCE)
    assert ideal["actuator_bandwidth"] == 0.0 and math.isinf(ideal["peak_current_A"])
    tasks, _ = plan_sizing(controllers=["fxlms"], frequencies="2.49", seeds=1, slew_rates="1.2e8", force_limits="2e4")
    env = [t for t in tasks if t.group == "sizing"][0].spec.env
    want = actuator(1.2e8, 2e4)
    assert (env.actuator_slew_rate, env.actuator_bandwidth, env.force_limit) == tuple(want[k] for k in GRID_SETTINGS)


def test_the_pd200_rule_keeps_one_amplifier_bandwidth_and_only_the_slew_limit_grows():
    for slew in (RIG_SLEW_RATE, 100 * RIG_SLEW_RATE, 0.0):
        assert (
            actuator(slew, STACK_BLOCKED_FORCE, "pd200")["actuator_bandwidth"] == PIEZO_ACTUATOR["actuator_bandwidth"]
        )
    assert actuator(0.0, 2 * STACK_BLOCKED_FORCE, "pd200")["actuator_bandwidth"] == pytest.approx(9000.0)
    tasks, manifest = plan_sizing(controllers=["fxlms"], frequencies="1.05", seeds=1, bandwidth_rule="pd200")
    assert manifest["bandwidth_rule"] == "pd200"
    assert {t.spec.env.actuator_bandwidth for t in tasks if t.group == "sizing" and t.spec.env.force_limit == 5e3} == {
        PIEZO_ACTUATOR["actuator_bandwidth"]
    }
    with pytest.raises(ValueError, match="--bandwidth-rule 'wide' is unknown"):
        plan_sizing(controllers=["fxlms"], bandwidth_rule="wide")


def test_the_uncontrolled_episode_is_the_same_at_every_grid_point():
    from gear_bench.core.plan import reference_task
    from gear_bench.core.runner import run_task

    base = rig_spec(QUICK.spec, "realistic").with_(frequency=2.49, burn_in_periods=50, n_mesh_periods=20)
    stats = []
    for slew, force in ((RIG_SLEW_RATE, 5e3), (0.0, 2e4)):
        act = actuator(slew, force)
        spec = base.with_(**{k: act[k] for k in GRID_SETTINGS})
        result, _ = run_task(reference_task(spec, 0, "none", ()).config())
        assert result["status"] == "ok", result.get("message")
        stats.append(result["stats"])
    assert stats[0] == stats[1] and stats[0]["housing_acc_rms"] > 0.0


# -- argument errors --------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--slew-rates", "fast"], "--slew-rates: 'fast' is not a number"),
        (["--slew-rates=-1e7"], "--slew-rates: '-1e7' is invalid"),
        (["--slew-rates", "1e7,1e7"], "--slew-rates: 1e+07 is listed twice"),
        (["--slew-rates", ","], "--slew-rates: no value given"),
        (["--force-limits", "0"], "--force-limits: '0' is invalid"),
        (["--force-limits", "inf"], "--force-limits: 'inf' is invalid"),
        (["--target-db", "3"], "--target-db: '3' is invalid"),
        (["--target-db", "nan"], "--target-db: 'nan' is invalid"),
        (["--target-db", "much"], "--target-db: 'much' is not a number"),
        (["--controllers", "nosuch"], "unknown controller(s) ['nosuch']"),
        (["--controllers", "none"], "name at least one controller besides the reference"),
        (["--episode", "force_limit=1000"], "the sizing grid sets the actuator"),
        (["--frequencies", "0.01"], "frequency '0.01' is invalid"),
        (["--seeds=-2"], "--seeds"),
        (["--force-limits", "1e7"], "force_limit = 10000000.0 is invalid"),
        (["--bandwidth-rule", "wide"], "--bandwidth-rule"),
    ],
)
def test_bad_arguments_exit_2_with_one_line_and_write_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main(["sizing", "--out", str(out), "--plugin", PLUGIN, *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("gear-bench sizing: error:") and message in err, err
    assert not out.exists()


def test_limits_parse_from_strings_and_lists():
    assert parse_limits("1.2e7, 0", "--slew-rates", allow_zero=True) == (1.2e7, 0.0)
    assert parse_limits([5000, 1e4], "--force-limits", allow_zero=False) == (5000.0, 1e4)
    with pytest.raises(ValueError, match="--force-limits: '0' is invalid"):
        parse_limits("0", "--force-limits", allow_zero=False)


# -- the rule ------------------------------------------------------------------------------------------------
def _p(slew, force, db, unstable=0, n_ok=1):
    return {
        "slew_rate": slew,
        "force_limit": force,
        "housing_acc_rms_change_db": db,
        "n_ok": n_ok,
        "unstable_n": unstable,
    }


def test_the_smallest_slew_rate_reaching_the_target_wins_then_the_smallest_force_with_it():
    pts = [_p(1.2e7, 5e3, -2.0), _p(3.6e7, 2e4, -11.0), _p(3.6e7, 1e4, -10.0), _p(1.2e8, 5e3, -30.0), _p(0.0, 5e3, -40)]
    best, reached = smallest_reaching(pts, -10.0)
    assert reached and (best["slew_rate"], best["force_limit"]) == (3.6e7, 1e4)  # -10.0 reaches -10 (at or below)


def test_no_slew_limit_is_the_largest_actuator_and_unstable_points_never_count():
    pts = [_p(0.0, 5e3, -20.0), _p(1.2e9, 5e3, -12.0), _p(1.2e7, 5e3, -25.0, unstable=1), _p(1.2e8, 5e3, -15, n_ok=0)]
    best, reached = smallest_reaching(pts, -10.0)
    assert reached and best["slew_rate"] == 1.2e9
    best, reached = smallest_reaching([_p(0.0, 5e3, -20.0)], -10.0)
    assert reached and best["slew_rate"] == 0.0
    failed_seed = {**_p(1.2e7, 5e3, -30.0, n_ok=2), "n": 3}  # a seed failed: the mean is not over every seed
    assert smallest_reaching([failed_seed, _p(0.0, 5e3, -20.0)], -10.0)[0]["slew_rate"] == 0.0


def test_when_nothing_reaches_the_target_the_best_point_is_given_and_an_empty_grid_gives_none():
    pts = [
        _p(1.2e7, 5e3, -2.0),
        _p(1.2e8, 5e3, -6.0),
        _p(1.2e8, 2e4, -6.0),
        _p(0.0, 5e3, -5.0),
        _p(1.2e9, 5e3, math.nan),
    ]
    best, reached = smallest_reaching(pts, -10.0)
    assert not reached and (best["slew_rate"], best["force_limit"]) == (1.2e8, 5e3)  # ties: the smaller actuator
    assert smallest_reaching([_p(1.2e7, 5e3, -30.0, unstable=1)], -10.0) == (None, False)
    orders = [{**_p(1.2e7, 5e3, 0.0), "housing_acc_orders_change_db": -12.0}]
    assert smallest_reaching(orders, -10.0, "housing_acc_orders_change_db")[1]


def test_the_headline_names_the_controller_with_the_smallest_actuator_or_the_closest_one():
    def answer(c, f, reached, slew, force, db):
        act = actuator(slew, force)
        return {
            "controller": c,
            "frequency": f,
            "reached": reached,
            "slew_rate_N_per_s": slew,
            "force_limit_N": force,
            "housing_acc_rms_change_db": db,
            "housing_acc_orders_change_db": db,
            "dte_rms_change_db": -1.0,
            **{k: act[k] for k in ("peak_current_A", "rms_current_A", "pd200_channels")},
        }

    found = [
        answer("a", 1.05, True, 0.0, 5e3, -20.0),
        answer("b", 1.05, True, 1.2e8, 2e4, -11.0),
        answer("a", 2.49, False, 1.2e7, 5e3, -3.0),
        answer("b", 2.49, False, 0.0, 5e3, -7.0),
    ]
    first, second = headline(found, [1.05, 2.49], -10.0)
    assert "`b` reaches -10 dB first, -11.0 dB" in first and "1.2e+08 N/s (10 x the rig's)" in first
    assert "no controller reaches -10 dB; `b` comes closest, -7.0 dB" in second and "no slew limit" in second


# -- a quick run ------------------------------------------------------------------------------------------------
def test_a_quick_run_with_the_test_controllers_writes_sizing_md_and_csv(tmp_path, capsys):
    out = tmp_path / "sizing"
    argv = ["sizing", "--quick", "--out", str(out), "--plugin", PLUGIN, "--controllers", "test-feedback,test-zero"]
    assert main([*argv, "--frequencies", "0.52", "--jobs", "1", "--no-progress", *SHORT_BURN_IN]) == 0
    printed = capsys.readouterr().out
    assert "test-feedback" in printed and "test-zero" in printed
    md = (out / "sizing.md").read_text()
    assert "## The smallest actuator reaching the target" in md and "## The grid at Omega = 0.52" in md
    assert (out / "figures" / "sizing_0p52.png").is_file() and "figures/sizing_0p52.png" in md
    with open(out / "sizing.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["controller"] for r in rows] == ["test-feedback", "test-zero"]
    zero = rows[1]  # no force: it reaches nothing, and every point is as good, so the smallest actuator is named
    assert zero["reached"] == "False" and float(zero["slew_rate_N_per_s"]) == RIG_SLEW_RATE
    assert float(zero["housing_acc_rms_change_db"]) == 0.0 and zero["te_raised"] == "False"
    with open(out / "sizing_points.csv") as fh:
        assert len(list(csv.DictReader(fh))) == 4  # 2 controllers x the 2-point grid
    assert main(["report", str(out), "--no-progress"]) == 0  # the report is rebuilt from the cache
    assert (out / "sizing.md").read_text() == md


def test_help_names_the_grid_flags(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["sizing", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert all(flag in text for flag in ("--slew-rates", "--force-limits", "--target-db", "--quick", "--jobs"))
