"""The scenario report's mesh-order score, its targets and the error-against-speed figure."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from gear_bench.cli import main
from gear_bench.scenarios import catalog as S
from gear_bench.scenarios.metrics import (
    AUTHORITY_OMEGA,
    authority_summary,
    group_speeds,
    mesh_periods,
    order_group_rms,
    scenario_numbers,
)
from gear_bench.scenarios.report import aggregate_scenarios, scenario_rows
from gear_bench.scenarios.targets import overall_rows, target_rows

PLUGIN = str(Path(__file__).with_name("bench_plugin_controllers.py"))


# -- the metric on signals with known answers -----------------------------------------------------------------
def test_order_lines_of_a_chirp_are_tracked_at_the_recorded_phase():
    rate, f0, a = 100e3, 2400.0, 40000.0  # the mesh frequency sweeps 2.4 -> 10.4 kHz
    time = np.arange(1, 20001) / rate
    periods = f0 * time + 0.5 * a * time**2
    lines = 3.0 * np.sin(2 * np.pi * 1 * periods) + 4.0 * np.cos(2 * np.pi * 3 * periods + 0.3)
    off = 5.0 * np.sin(2 * np.pi * 1500.0 * time)  # a fixed frequency: no mesh order
    got = order_group_rms(lines + off, mesh_periods({"phases": np.mod(periods, 1.0)}), 40, time.size)
    # the lines' RMS summed over the orders: sqrt(3^2/2 + 4^2/2); the fixed tone leaks little into a group
    np.testing.assert_allclose(got, math.sqrt(12.5), rtol=0.05)
    only_lines = order_group_rms(lines, periods, 40, time.size)
    np.testing.assert_allclose(only_lines, math.sqrt(12.5), rtol=1e-6)
    short = order_group_rms(lines[:5000], periods[:5000], 40, time.size)  # the run ended early
    assert np.all(np.isfinite(short[:10])) and np.all(np.isnan(short[11:]))


def test_group_speeds_and_the_authority_groups():
    table = [(0.0, 0.4), (100.0, 0.4), (500.0, 2.0)]
    episode = {"frequency": 0.4, "schedule": {"excitation_frequency": table}, "schedule_time": "mesh_periods"}
    periods = np.linspace(0.0, 600.0, 6001)
    speeds = group_speeds(episode, periods, 40, periods.size)
    assert speeds[0] == pytest.approx(0.4) and speeds[-1] == pytest.approx(2.0)
    assert np.all(np.diff(speeds) >= 0)
    changes = np.where(speeds < AUTHORITY_OMEGA, -8.0, 3.0)
    changes[0] = -2.0
    below = speeds < AUTHORITY_OMEGA
    got = authority_summary(changes, speeds)
    assert got["orders_authority_change_db"] == pytest.approx(np.mean(changes[below]))
    assert got["orders_authority_worst_db"] == -2.0
    none = authority_summary(changes, np.full(40, 2.0))
    assert math.isnan(none["orders_authority_change_db"]) and math.isnan(none["orders_authority_worst_db"])


def test_scenario_numbers_give_the_mesh_order_columns():
    spm, n_periods = 20, 4000  # groups of 100 mesh periods
    n = spm * n_periods
    t = np.arange(n)
    line = np.sin(2 * np.pi * t / spm)  # mesh order 1
    broadband = np.random.default_rng(0).normal(size=(n, 4))  # RMS 1, ten times the controlled line's
    acc = np.column_stack([line, 2 * line, line, line])
    phases = np.mod(np.arange(1, n + 1) / spm, 1.0)
    ref = {"e": line, "dte_um": line, "forces": np.zeros((n, 2)), "housing_acc": acc, "phases": phases}
    ctl = {**ref, "housing_acc": 0.1 * acc + broadband}  # the whine -20 dB, broadband added
    info = {"changes": [], "steps": False, "window_periods": 5}
    stats = {"rms": 0.07, "saturation_fraction": 0.0, "diverged": False, "controller_diverged": False}
    real = {"samples_per_mesh": spm, "n_mesh_periods": n_periods, "n_groups": 40, "rig": "realistic"}
    out = scenario_numbers(ctl, ref, stats, info, real)
    assert out["error_change_db"] > -3.0  # the total hardly falls: the broadband fills it
    assert -21.0 < out["orders_change_db"] < -16.0  # the whine does (the broadband's share of the fit on top)
    assert out["orders_worst_group_db"] < -10.0
    assert out["orders_authority_change_db"] == pytest.approx(out["orders_change_db"])  # 0.52: all 40 groups
    assert out["group_speed"] == [pytest.approx(0.52)] * 40 and len(out["orders_group_db"]) == 40
    paper = scenario_numbers(ctl, ref, stats, info, {**real, "rig": "paper"})
    assert "orders_authority_change_db" not in paper and paper["orders_change_db"] == pytest.approx(0.0, abs=1e-9)


# -- the targets ------------------------------------------------------------------------------------------------
def _row(scenario, label, controller, seed=0, rig_case="c", role="main", **numbers):
    return {
        "scenario": scenario,
        "case": rig_case,
        "role": role,
        "label": label,
        "controller": controller,
        "seed": seed,
        "status": "ok",
        "controller_diverged": False,
        "diverged": False,
        **numbers,
    }


def _ramp(label, controller, auth, worst, total, error=0.0, **extra):
    speeds = list(np.linspace(0.4, 2.6, 40))
    numbers = {"orders_authority_change_db": auth, "orders_worst_group_db": worst, "orders_change_db": total}
    numbers.update(error_change_db=error, error_worst_group_db=worst, group_speed=speeds)
    return [_row(name, label, controller, s, **numbers, **extra) for name in ("run-up", "run-down") for s in (0, 1)]


def test_the_realistic_ramp_targets():
    manifest = {"scenarios": {n: {"changes": [], "steps": False} for n in ("run-up", "run-down")}}
    rows = _ramp("velocity-feedback", "velocity-feedback", -0.5, 14.0, -0.5)
    rows += _ramp("vsmfxlms", "vsmfxlms", -9.0, 12.0, -2.0)  # deep but raises groups
    rows += _ramp("vsmfxlms+vfb-tracking", "vsmfxlms+vfb-tracking", -6.5, 0.8, -4.0)  # meets both
    rows += _ramp("rl", "rl", -1.0, 3.0, -0.5)
    got = {t[:8]: (m, v) for t, m, v in target_rows(aggregate_scenarios(rows), manifest, "realistic")}
    up = got["run-up: "]
    assert up[1] == "met" and "best `vsmfxlms+vfb-tracking`: -6.5 dB over the 11 groups below Omega 1" in up[0]
    assert "the lowest worst group: `vsmfxlms+vfb-tracking` +0.8 dB" in up[0]
    rl = got["`rl` wit"]
    assert rl[1] == "MISSED" and "rl -0.5 dB, best `vsmfxlms+vfb-tracking` -4.0 dB" in rl[0]
    # one seed of the tracking filter raises a group by 2 dB: no filter meets both; the deepest is named
    rows = [r for r in rows if not (r["label"] == "vsmfxlms+vfb-tracking" and r["seed"] == 1)]
    rows += [_row(n, "vsmfxlms+vfb-tracking", "vsmfxlms+vfb-tracking", 1, orders_authority_change_db=-6.5,
                  orders_worst_group_db=2.0, orders_change_db=-4.0, group_speed=rows[0]["group_speed"])
             for n in ("run-up", "run-down")]  # fmt: skip
    got = {t[:8]: (m, v) for t, m, v in target_rows(aggregate_scenarios(rows), manifest, "realistic")}
    assert got["run-up: "][1] == "MISSED" and "best `vsmfxlms`: -9.0 dB" in got["run-up: "][0]
    paper = {t[:8]: (m, v) for t, m, v in target_rows(aggregate_scenarios(rows), manifest, "paper")}
    assert paper["run-up: "][1] == "MISSED" and "velocity feedback +0.0 dB" in paper["run-up: "][0]


def test_reconvergence_names_the_best_filter_and_vsmfxlms():
    manifest = {"scenarios": {"load-step": {"changes": [200.0, 400.0]}, "bearing-change": {"changes": [200.0]}}}

    def runs(label, controller, error, times):
        load = {f"reconvergence_periods_{i + 1}": t for i, t in enumerate(times[:2])}
        out = [_row("load-step", label, controller, error_change_db=error, **load)]
        return out + [
            _row("bearing-change", label, controller, error_change_db=error, reconvergence_periods_1=times[2])
        ]

    rows = runs("vsmfxlms", "vsmfxlms", -12.0, [45.0, 90.0, 399.0]) + runs(
        "notch-fxlms", "notch-fxlms", -13.0, [45.0, 40.0, 40.0]
    )
    rows += runs("fxlms", "fxlms", 1.0, [0.0, 0.0, 0.0])  # raises the error: not a candidate
    # quieter than uncontrolled, louder than velocity feedback: not a candidate either
    rows += runs("vsmfxlms+vfb-tracking", "vsmfxlms+vfb-tracking", -0.5, [10.0, 10.0, 0.0])
    rows += runs("velocity-feedback", "velocity-feedback", -1.0, [0.0, 0.0, 0.0])
    ((_, text, verdict),) = [r for r in target_rows(aggregate_scenarios(rows), manifest) if r[0].startswith("re-conv")]
    assert verdict == "met"
    assert "best `notch-fxlms`: load-step 1 45, load-step 2 40, bearing-change 1 40" in text
    assert "`vsmfxlms`: load-step 1 45, load-step 2 90, bearing-change 1 399" in text
    only_fb = [r for r in rows if r["controller"] in ("fxlms", "vsmfxlms+vfb-tracking", "velocity-feedback")]
    ((_, text, verdict),) = [r for r in target_rows(aggregate_scenarios(only_fb), manifest) if r[0].startswith("re-c")]
    assert verdict == "MISSED" and text.startswith("no adaptive filter is quieter than velocity feedback in both")
    only_vfb = [r for r in rows if r["controller"] == "velocity-feedback"]
    ((_, text, verdict),) = [r for r in target_rows(aggregate_scenarios(only_vfb), manifest) if r[0].startswith("re-c")]
    assert verdict == "not measured" and text.startswith("no adaptive filter ran both")


def test_the_targets_over_both_rigs():
    paper = [_row("run-down", "notch-fxlms", "notch-fxlms", s, error_change_db=15.0) for s in range(3)]
    paper[0]["controller_diverged"] = True
    real = [_row("run-up", "rl", "rl", 0, error_change_db=1.0), _row("run-up", "vsmfxlms", "vsmfxlms", 0)]
    aggs = {"paper": aggregate_scenarios(paper), "realistic": aggregate_scenarios(real)}
    keys = [{"key": f"k{i}", "reference_key": "r"} for i in range(4)]
    infos = {r: {n: {} for n in S.SCENARIO_NAMES} for r in ("paper", "realistic")}
    manifest = {"rigs": ["paper", "realistic"], "scenarios": infos, "tasks": keys, "preset": "standard", "jobs": 2}
    rows = {t[:12]: (m, v) for t, m, v in overall_rows(aggs, {**manifest, "run_wall_s": 812.0, "n_computed": 5})}
    assert rows["no adaptive "] == ("stopped: paper run-down c `notch-fxlms` 1/3", "MISSED")
    assert rows["no plant div"][1] == "met"
    assert rows["the scenario"] == ("812 s for 5 of 5 episodes, 2 worker(s)", "met")
    partly = overall_rows(aggs, {**manifest, "run_wall_s": 100.0, "n_computed": 2})
    assert partly[2][2] == "not measured" and "from an empty cache" in partly[2][1]
    assert overall_rows(aggs, manifest)[2][1:] == ("no timed run", "not measured")


# -- a short realistic ramp through the CLI: the columns, the tables, the figure ------------------------------
def _short_ramp(a: float = 0.9, b: float = 1.02, seconds: float = 0.03) -> S.Scenario:
    t0, t1, _, n0, n1, n = S._ramp_timeline(a, b, 1.0, seconds)
    ramp = {"excitation_frequency": [(0.0, a), (t0, a), (t1, b)]}
    case = S.Case(f"{a:g}->{b:g}", a, {"schedule": ramp, "schedule_time": "seconds", "burn_in_periods": 20})
    return S.Scenario(
        "run-up",
        "stand-in ramp",
        int(round(n)),
        lambda s: (case,),
        ((n0, "ramp starts"), (n1, "ramp ends")),
        steps=False,
        timeline=lambda s: (n, (n0, n1)),
    )


def test_realistic_ramp_reports_the_mesh_orders_and_plots_them_against_rpm(monkeypatch, tmp_path):
    monkeypatch.setitem(S.REALISTIC_SCENARIOS, "run-up", _short_ramp())
    out = tmp_path / "r"
    argv = ["scenarios", "--scenarios", "run-up", "--rig", "realistic", "--plugin", PLUGIN, "--reference"]
    argv += ["test-zero", "--controllers", "test-zero,test-feedback", "--seeds", "1", "--jobs", "1"]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0
    rows = json.loads((out / "scenarios.json").read_text())
    fb = next(r for r in rows if r["label"] == "test-feedback")
    for k in ("orders_change_db", "orders_worst_group_db", "orders_authority_change_db", "orders_authority_worst_db"):
        assert math.isfinite(fb[k]), k
    manifest = json.loads((out / "scenarios_run.json").read_text())
    fb = next(r for r in scenario_rows(out, manifest) if r["label"] == "test-feedback")  # with the group series
    speeds = np.array(fb["group_speed"])
    assert speeds[0] == pytest.approx(0.9, abs=1e-6) and speeds[-1] == pytest.approx(1.02, abs=1e-6)
    below = speeds < AUTHORITY_OMEGA
    assert 0 < below.sum() < 40
    assert fb["orders_authority_change_db"] == pytest.approx(np.mean(np.array(fb["orders_group_db"])[below]))
    header = (out / "scenarios.csv").read_text().splitlines()[0].split(",")
    assert {"orders_change_db", "orders_worst_group_db", "orders_authority_change_db"} <= set(header)
    md = (out / "scenarios.md").read_text()
    table = md.split("## run-up (realistic rig)")[1]
    assert "| orders dB | orders worst dB | orders Omega < 1 dB | orders Omega < 1 worst dB |" in table
    assert "## Targets (both rigs)" in md and "no adaptive filter stopped by its divergence guard" in md
    assert "actuator authority" in md.split("## Targets (realistic rig)")[1]
    fig = out / "figures" / "scenario_realistic_run-up_vs_rpm.png"
    assert fig.is_file() and 0 < fig.stat().st_size < 200_000
    maps = table.index("scenario_realistic_run-up_order_map.png")
    assert table.index("scenario_realistic_run-up_vs_rpm.png") > maps  # beside the order map


def test_paper_speed_figure_from_seed_means(tmp_path):
    from gear_bench.scenarios.figures import speed_figure
    from gear_bench.standard.figures import pyplot

    speeds = list(np.linspace(0.4, 2.6, 40))
    series = {"velocity-feedback": {"error_group_db": [-7.0] * 40, "group_speed": speeds}}
    series["vsmfxlms"] = {"error_group_db": list(np.linspace(-10, 5, 40)), "group_speed": speeds}
    path = tmp_path / "f.png"
    assert speed_figure(pyplot(), path, "run-up", series, "paper")
    assert path.is_file() and path.stat().st_size < 200_000
    assert not speed_figure(pyplot(), tmp_path / "g.png", "run-up", {"x": {"error_group_db": [1.0]}}, "paper")
    assert not (tmp_path / "g.png").exists()
