"""The scenario benchmark: windowed metrics, the registry, the plan, the CLI and resumability."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from controllers.presets import tuned_frequency
from gear_bench.cli import main
from gear_bench.core.runner import Task
from gear_bench.scenarios import catalog as S
from gear_bench.scenarios.metrics import reconvergence_periods, scenario_numbers
from gear_bench.scenarios.plan import plan_scenarios, speed_table
from gear_bench.scenarios.report import aggregate_scenarios, seed_stats
from gear_bench.scenarios.targets import target_rows
from gear_env.metrics import db_per_window, reconvergence_windows, window_rms


# -- windowed metrics on signals with known answers ---------------------------------------------------------
def test_window_rms_of_sines_and_steps():
    t = np.arange(1000)
    x = np.sin(2 * np.pi * t / 20) * np.where(t < 500, 1.0, 3.0)  # whole periods per window
    w = window_rms(x, 100)
    assert w.shape == (10,)
    np.testing.assert_allclose(w[:5], 1 / math.sqrt(2), rtol=1e-12)
    np.testing.assert_allclose(w[5:], 3 / math.sqrt(2), rtol=1e-12)
    assert window_rms(x, 300).shape == (3,)  # the partial last window is left out
    np.testing.assert_allclose(db_per_window(w[5:], w[:5]), 20 * math.log10(3), rtol=1e-12)
    with pytest.raises(ValueError, match="window"):
        window_rms(x, 0)
    with pytest.raises(ValueError, match="shape"):
        db_per_window(w, w[:3])


def test_reconvergence_counts_the_windows_outside_the_band():
    # steady at 1, a change at window 10 with a decaying transient to a new level 2
    g = np.r_[np.ones(10), 2.0 * (1 + 3 * np.exp(-np.arange(30) / 2.0))]
    # |20 log10(1 + 3 exp(-k/2))| <= 1 dB  <=>  3 exp(-k/2) <= 10^(1/20) - 1  <=>  k >= 6.07: windows 0..6 outside
    assert reconvergence_windows(g, 10) == 7
    assert reconvergence_windows(np.ones(20), 5) == 0  # never left the band
    assert reconvergence_windows(np.r_[np.ones(10), np.nan, np.ones(9)], 5) is None  # diverged
    assert reconvergence_windows(np.ones(20), 19) is None  # one window: no steady value
    # a stop: the next change's window bounds the segment
    two = np.r_[np.ones(10), 5.0, 2 * np.ones(9), 9.0, 9.0, 4 * np.ones(8)]
    assert reconvergence_windows(two, 10, 20) == 1
    assert reconvergence_windows(two, 20) == 2


def test_reconvergence_periods_from_the_change_itself():
    spm, wp = 20, 5
    n_periods = 100
    t = np.arange(n_periods * spm)
    amp = np.where(t < 40 * spm, 1.0, 2.0 + 4.0 * np.exp(-(t - 40 * spm) / (3.0 * spm)))
    e = amp * np.sin(2 * np.pi * t / spm)
    (k,) = reconvergence_periods(e, [40.0], wp, spm, n_periods)
    assert k % wp == 0 and 5 <= k <= 20  # the transient decays to 1 dB in ~ 3 ln(4 / 0.12) = 10.5 periods
    (k2,) = reconvergence_periods(e, [42.0], wp, spm, n_periods)  # a change inside a window
    assert k2 == k - 2.0


def _arrays(e: np.ndarray) -> dict[str, np.ndarray]:
    return {"e": e, "dte_um": 0.5 * e, "forces": np.zeros((e.shape[0], 2))}


def test_scenario_numbers_against_the_reference():
    spm, periods = 20, 80
    n = spm * periods
    ref = np.sin(2 * np.pi * np.arange(n) / spm)
    ctl = ref.copy()
    ctl[n // 2 :] *= 0.1  # -20 dB in the second half
    spec = {"samples_per_mesh": spm, "n_mesh_periods": periods, "n_groups": 40}
    info = {"changes": [40.0], "steps": True, "window_periods": 5}
    stats = {"rms": 0.07, "saturation_fraction": 0.0, "diverged": False, "controller_diverged": False}
    out = scenario_numbers(_arrays(ctl), _arrays(ref), stats, info, spec)
    assert out["error_change_db"] == pytest.approx(-10.0, abs=1e-9)  # half the groups at 0, half at -20
    assert out["error_worst_group_db"] == pytest.approx(0.0, abs=1e-9)
    assert out["te_change_db"] == pytest.approx(-10.0, abs=1e-9)
    assert out["reconvergence_periods_1"] == 0.0
    assert len(out["error_group_db"]) == 40
    short = scenario_numbers(_arrays(ctl[: n // 4]), _arrays(ref), stats, info, spec)  # diverged early
    assert math.isnan(short["error_change_db"]) and math.isnan(short["reconvergence_periods_1"])


def test_seed_stats_interval():
    m, h, n = seed_stats([1.0, 2.0, 3.0])
    assert (m, n) == (2.0, 3) and h == pytest.approx(4.302652729911275 * 1.0 / math.sqrt(3))
    assert math.isnan(seed_stats([1.0])[1]) and seed_stats([math.nan])[2] == 0


# -- the registry -------------------------------------------------------------------------------------------
def test_registry_names_documented_and_schedules_increasing():
    assert set(S.SCENARIO_NAMES) == {
        "run-up",
        "run-down",
        "load-step",
        "bearing-change",
        "tooth-crack",
        "noisy-sensors",
        "real-actuator",
    }
    for name, rig in [(n, r) for n in S.SCENARIOS for r in ("paper", "realistic")]:
        sc = S.get_scenario(name, rig)
        assert f"``{name}``" in S.__doc__
        for scale in (1.0, S.QUICK_SCALE):
            assert all(0 < t < sc.length(scale) for t in sc.change_times(scale))
            try:
                cases = sc.cases(scale, rig)  # builds every env: a run-up a drive cannot deliver is refused here
            except S.Unavailable:
                continue
            assert all(spec.rig == rig for _, spec in cases)
            for case, spec in cases:
                for table in (case.settings.get("schedule") or {}).values():
                    times = [t for t, _ in table]
                    assert all(b > a for a, b in zip(times, times[1:], strict=False)), (name, table)
                    if spec.env.schedule_time == "mesh_periods":
                        assert times[-1] < sc.length(scale)
                speed = speed_table(spec.env)
                if speed and spec.env.schedule_time == "seconds":  # the ramp ends at its change time
                    assert speed[-1][0] == pytest.approx(sc.change_times(scale)[-1], rel=1e-9)
                    assert speed[-1][0] < sc.length(scale)


def test_unknown_scenarios_are_refused():
    with pytest.raises(ValueError, match="unknown scenario 'nope'.*run-up"):
        S.get_scenario("nope")
    with pytest.raises(ValueError, match="listed twice"):
        S.parse_scenarios("run-up,run-up")
    with pytest.raises(ValueError, match="no scenario"):
        S.parse_scenarios(" , ")
    assert S.parse_scenarios("all") == S.SCENARIO_NAMES


def test_unavailable_scenario_names_the_missing_setting(monkeypatch):
    sc = S.Scenario("x", "needs a setting", 10, lambda s: (S.Case("0.52", 0.52, {"no_such_setting": 1}),))
    with pytest.raises(S.Unavailable, match="no_such_setting"):
        sc.cases()


def test_preset_of_the_nearest_tuned_frequency_at_the_start():
    assert tuned_frequency("vsmfxlms", 0.4) == 0.52
    assert tuned_frequency("vsmfxlms", 2.6) == 2.49
    assert tuned_frequency("vsmfxlms", 0.52) is None  # a tuned frequency: the standard key
    assert tuned_frequency("none", 0.4) is None
    spec = S.EpisodeSpec(S.EnvConfig(excitation_frequency=0.4), n_mesh_periods=10)
    cfg = Task("vsmfxlms", spec, 0, preset_frequency=0.52).config()
    from controllers.presets import preset_kwargs

    assert cfg["preset"]["frequency"] == 0.52
    assert cfg["preset"]["kwargs"]["reference"] == preset_kwargs("vsmfxlms", 0.52)["reference"]
    with pytest.raises(ValueError, match="no settings for 'vsmfxlms' at Omega = 0.4"):
        Task("vsmfxlms", spec, 0).config()  # untuned frequency, no tuned frequency named: no silent defaults
    std = S.EpisodeSpec(S.EnvConfig(excitation_frequency=0.52))
    assert Task("fxlms", std, 0).key == Task("fxlms", std, 0, preset_frequency=None).key


# -- plan, run, resume, report ------------------------------------------------------------------------------
def _tiny(monkeypatch) -> None:
    fast = {"burn_in_periods": 20}
    steady = S.Scenario(
        "load-step",
        "stand-in without a schedule",
        40,
        lambda s: (S.Case("0.52", 0.52, dict(fast)),),
        ((20.0, "nothing"),),
    )
    noisy = S.Scenario(
        "noisy-sensors", "stand-in noise", 40, lambda s: (S.Case("2.49", 2.49, {"sensor_noise": 0.01, **fast}),)
    )
    monkeypatch.setitem(S.SCENARIOS, "load-step", steady)
    monkeypatch.setitem(S.SCENARIOS, "noisy-sensors", noisy)


def test_online_modelling_runs_once_as_the_registered_controller_on_its_rig_preset():
    # with vsmfxlms the bearing change runs vsmfxlms+online as an extra; named too, it runs once, not twice
    for names in (["vsmfxlms"], ["vsmfxlms", "vsmfxlms+online"]):
        for rig in ("paper", "realistic"):
            _, manifest = plan_scenarios(scenarios="bearing-change", controllers=names, seeds=1, rig=rig)
            online = [t for t in manifest["tasks"] if t["label"] == "vsmfxlms+online" and t["role"] == "main"]
            assert len(online) == 1, (names, rig)
            assert online[0]["controller"] == "vsmfxlms+online" and online[0]["kwargs"] == {}


def test_plan_pairs_every_run_with_its_reference(monkeypatch):
    _tiny(monkeypatch)
    tasks, manifest = plan_scenarios(
        scenarios="load-step,run-up", controllers=["velocity-feedback"], seeds=2, rig="paper"
    )
    assert manifest["rigs"] == ["paper"] and {t["rig"] for t in manifest["tasks"]} == {"paper"}
    info = manifest["scenarios"]["paper"]
    steps = [t for t in manifest["tasks"] if t["scenario"] == "load-step"]
    refs = [t for t in steps if t["group"] == "reference"]
    runs = [t for t in steps if t["group"] == "scenario"]
    assert len(refs) == len(runs) == 2 and {t["seed"] for t in runs} == {0, 1}
    assert all(r["reference_key"] in {x["key"] for x in refs} for r in runs)
    assert info["load-step"]["changes"] == [20.0]
    up = [t for t in manifest["tasks"] if t["scenario"] == "run-up"]
    assert {t["label"] for t in up} == {"none", "velocity-feedback"}  # no vsmfxlms: no extras
    speed = np.array(info["run-up"]["speed"])  # against mesh periods (the figures' axis)
    changes = info["run-up"]["changes"]
    assert speed[0].tolist() == [0.0, 0.4] and speed[-1, 1] == pytest.approx(2.6)
    assert np.interp(changes, speed[:, 0], speed[:, 1]) == pytest.approx([0.4, 2.6])
    assert np.all(np.diff(speed[:, 0]) > 0) and np.all(np.diff(speed[:, 1]) >= 0)
    run_up = [t for t in tasks if t.spec.env.schedule]
    assert run_up and all(t.spec.env.excitation_frequency == 0.4 for t in run_up)
    with pytest.raises(ValueError, match="unknown controller"):
        plan_scenarios(scenarios="load-step", controllers=["nope"])


def test_plan_runs_the_rl_model_given(monkeypatch, tmp_path):
    from controllers.rl.policy import DEFAULT_MODEL, model_fingerprint

    _tiny(monkeypatch)
    shipped, _ = plan_scenarios(scenarios="load-step", controllers=["rl"], seeds=1)
    tasks, manifest = plan_scenarios(scenarios="load-step", controllers=["rl"], seeds=1, rl_model=str(DEFAULT_MODEL))
    rl = [t for t in tasks if t.controller == "rl"]
    assert rl and all(t.kwargs == {"fast_eval": True, "model_path": str(DEFAULT_MODEL)} for t in rl)
    assert rl[0].config()["rl_model"] == model_fingerprint(DEFAULT_MODEL)  # the model is part of the key
    assert "model_path=" in rl[0].display and "model_path=" not in shipped[-1].display
    with pytest.raises(ValueError, match="no model.zip"):
        plan_scenarios(scenarios="load-step", controllers=["rl"], seeds=1, rl_model=str(tmp_path))
    (tmp_path / "model.zip").write_bytes(b"")
    with pytest.raises(ValueError, match="has no metadata.json"):
        plan_scenarios(scenarios="load-step", controllers=["rl"], seeds=1, rl_model=str(tmp_path))


def test_cli_runs_resumes_and_reports(monkeypatch, tmp_path, capsys):
    _tiny(monkeypatch)
    out = tmp_path / "s"
    argv = ["scenarios", "--scenarios", "load-step,noisy-sensors", "--controllers", "none,velocity-feedback"]
    argv += ["--seeds", "1", "--jobs", "1", "--out", str(out), "--no-progress", "--no-figures", "--rig", "paper"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "## Targets" not in printed and "|" not in printed  # a short summary, not the markdown
    assert f"tables, targets and figures: {out / 'scenarios.md'}" in printed and "targets (paper rig):" in printed
    first = json.loads((out / "scenarios_run.json").read_text())
    assert first["n_computed"] == 4
    csv_text = (out / "scenarios.csv").read_text()
    assert "velocity-feedback" in csv_text and "reconvergence_periods_1" in csv_text
    assert main(argv) == 0  # resumed: nothing to compute
    assert json.loads((out / "scenarios_run.json").read_text())["n_computed"] == 0
    assert (out / "scenarios.csv").read_text() == csv_text
    md = (out / "scenarios.md").read_text()
    assert "## Targets" in md and "| 2.49 | velocity-feedback | 1/1 |" in md and "issue" not in md
    header = next(ln for ln in md.splitlines() if ln.startswith("Controllers: "))
    listed = header.removeprefix("Controllers: ").split(";")[0].split(", ")
    in_tables = {ln.split(" | ")[1] for ln in md.splitlines() if ln.startswith("| 2.49 | ")}
    assert set(listed) == in_tables - {"uncontrolled"}, (listed, in_tables)
    assert main(["report", str(out), "--no-figures", "--no-progress"]) == 0


def test_cli_bad_scenario_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["scenarios", "--scenarios", "run-up,warp-drive", "--out", "/nonexistent/x"])
    assert exc.value.code == 2
    assert "unknown scenario 'warp-drive'" in capsys.readouterr().err
    assert main(["scenarios", "--list"]) == 0
    assert "run-up" in capsys.readouterr().out


def test_targets_on_synthetic_aggregates():
    def row(scenario, label, controller, v, seed=0, role="main", **extra):
        return {
            "scenario": scenario,
            "case": "c",
            "role": role,
            "label": label,
            "controller": controller,
            "seed": seed,
            "status": "ok",
            "error_change_db": v,
            "error_worst_group_db": v + 5,
            "controller_diverged": False,
            "diverged": False,
            **extra,
        }

    rows = [row("run-up", "vsmfxlms", "vsmfxlms", -12.0, s) for s in range(3)]
    rows += [row("run-up", "fxlms", "fxlms", -11.0), row("run-up", "velocity-feedback", "velocity-feedback", -10.0)]
    manifest = {"scenarios": {"run-up": {"changes": [], "steps": False}}}
    got = {t[:20]: (m, v) for t, m, v in target_rows(aggregate_scenarios(rows), manifest)}
    up = got["run-up: the best ada"]
    assert up[1] == "met" and "best `vsmfxlms` -12.0 dB (worst group -7.0 dB); velocity feedback -10.0 dB" in up[0]
    assert got["run-down: the best a"][1] == "not measured"  # not run
    rows[-1]["error_change_db"] = -20.0  # velocity feedback ahead of every filter
    got = {t[:20]: (m, v) for t, m, v in target_rows(aggregate_scenarios(rows), manifest)}
    assert got["run-up: the best ada"][1] == "MISSED" and "velocity feedback -20.0" in got["run-up: the best ada"][0]
    assert got["re-convergence <= 50"][1] == "not measured"
    assert got["VSMFxLMS >= FxLMS (e"][1] == "met"


def test_quick_real_scenario_with_the_probe_noise(tmp_path):
    from gear_env.sensors import probe_noise

    tasks, manifest = plan_scenarios(scenarios="noisy-sensors", controllers=["velocity-feedback"], quick=True)
    assert manifest["scenarios"]["paper"]["noisy-sensors"]["n_mesh_periods"] == 80 and manifest["seeds"] == [0]
    assert "has this already" in manifest["scenarios"]["realistic"]["noisy-sensors"]["unavailable"]
    spec = tasks[0].spec
    assert spec.env.sensor_noise == pytest.approx(probe_noise(spec.env)) and spec.env.burn_in_jitter_periods > 0
    out = tmp_path / "q"
    argv = ["scenarios", "--quick", "--scenarios", "noisy-sensors", "--controllers", "none,velocity-feedback"]
    assert main([*argv, "--jobs", "1", "--out", str(out), "--no-progress", "--no-figures"]) == 0
    rows = [r for r in json.loads((out / "scenarios.json").read_text()) if r["label"] == "velocity-feedback"]
    assert len(rows) == 3 and all(r["error_change_db"] < -3.0 for r in rows)  # it damps at every frequency
    assert {r["rig"] for r in rows} == {"paper"}  # the realistic rig has the probes' noise already: not run there
    assert "## noisy-sensors (realistic rig)" in (out / "scenarios.md").read_text()


# -- the realistic rig ---------------------------------------------------------------------------------------
PLUGIN = str(Path(__file__).with_name("bench_plugin_controllers.py"))


@pytest.mark.parametrize("value", ["lab", "paper,lab", ""])
def test_bad_rig_is_refused(value, tmp_path, capsys):
    with pytest.raises(ValueError, match="choose all, paper or realistic"):
        plan_scenarios(scenarios="load-step", controllers=["none"], rig=value)
    with pytest.raises(SystemExit) as exc:
        main(["scenarios", "--rig", value, "--out", str(tmp_path / "o"), "--no-progress"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--rig" in err[0] and "choose all, paper or realistic" in err[0]
    assert not (tmp_path / "o").exists()


def test_rigs_parsed_and_planned_with_their_presets():
    tasks, manifest = plan_scenarios(scenarios="load-step", controllers=["vsmfxlms"], seeds=1)
    assert manifest["rigs"] == ["paper", "realistic"] and set(manifest["scenarios"]) == {"paper", "realistic"}
    by_rig = {t.spec.rig: t for t in tasks if t.controller == "vsmfxlms"}
    assert by_rig["paper"].preset == "standard" and by_rig["realistic"].preset == "realistic"
    real = by_rig["realistic"].spec
    assert real.env.sample_rate == 100e3 and real.env.housing is not None and "ahy1" in real.env.sensors
    assert dict(real.env.schedule)["load_factor"] and real.env.schedule_time == "mesh_periods"
    entries = {e["rig"] for e in manifest["tasks"]}
    assert entries == {"paper", "realistic"}
    only = plan_scenarios(scenarios="load-step", controllers=["vsmfxlms"], seeds=1, rig="realistic")[1]
    assert only["rigs"] == ["realistic"] and {e["rig"] for e in only["tasks"]} == {"realistic"}


def test_realistic_run_up_lasts_its_seconds_at_the_fixed_rate():
    """At a fixed rate the samples of a speed ramp are its duration times the rate, not its mesh periods at
    the start speed's samples per mesh period."""
    sc = S.get_scenario("run-up", "realistic")
    ((case, spec),) = sc.cases(1.0, "realistic")
    table = dict(spec.env.schedule)["excitation_frequency"]
    ramp_end = table[-1][0]
    assert ramp_end - table[1][0] == pytest.approx(S.REALISTIC_RAMP_SECONDS)
    f_mesh_end = spec.env.params.mesh_frequency(2.6)
    seconds = ramp_end + (sc.length() - sc.change_times()[-1]) / f_mesh_end  # the margin at the end speed
    assert spec.n_samples == pytest.approx(seconds * 100e3, abs=2)
    # the last quarter of the mesh periods: the samples after the one at which the first three quarters end
    t = np.arange(spec.n_samples + 1) / 100e3
    f = spec.env.params.mesh_frequency(np.interp(t, *zip(*table, strict=True)))
    periods = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) / 100e3)])  # at the end of each sample
    before = np.searchsorted(periods, sc.length() - round(0.25 * sc.length()))
    assert spec.final_window_samples == pytest.approx(spec.n_samples - before, abs=2)
    speed = speed_table(spec.env)
    assert speed[-1][0] == pytest.approx(sc.change_times()[-1], rel=1e-9)
    assert sc.length() < S.get_scenario("run-up").length()  # shorter than the paper rig's 1 s ramp


def test_fixed_rate_samples_of_a_speed_table_in_mesh_periods():
    from gear_bench.core.episodes import EpisodeSpec
    from gear_env.rig import realistic_rig

    table = [(0.0, 0.4), (100.0, 0.4), (1100.0, 2.6)]
    schedule = {"excitation_frequency": table}
    env = realistic_rig(0.4, schedule=schedule, schedule_time="mesh_periods", speed_change="sweep")
    f_n = env.params.mesh_frequency(1.0)
    seconds = 100 / (f_n * 0.4) + 1000 * math.log(2.6 / 0.4) / (f_n * 2.2) + 100 / (f_n * 2.6)
    assert EpisodeSpec(env, n_mesh_periods=1200).n_samples == round(seconds * 100e3)
    steady = EpisodeSpec(realistic_rig(0.52), n_mesh_periods=400)  # constant speed: as before
    assert steady.n_samples == round(400 * 100e3 / env.params.mesh_frequency(0.52))


def test_scenario_numbers_score_the_housing_on_the_realistic_rig():
    spm, periods = 20, 80
    n = spm * periods
    sine = np.sin(2 * np.pi * np.arange(n) / spm)
    acc = np.column_stack([sine, 2 * sine, sine, sine])
    ref = {**_arrays(sine), "housing_acc": acc, "phases": np.mod(np.arange(1, n + 1) / spm, 1.0)}
    ctl = {**ref, "housing_acc": 0.5 * acc}  # the probe y1 unchanged, the housing halved
    info = {"changes": [40.0], "steps": True, "window_periods": 5}
    stats = {"rms": 0.07, "saturation_fraction": 0.0, "diverged": False, "controller_diverged": False}
    paper = {"samples_per_mesh": spm, "n_mesh_periods": periods, "n_groups": 40}
    assert scenario_numbers(ctl, ref, stats, info, paper)["error_change_db"] == pytest.approx(0.0, abs=1e-9)
    real = {**paper, "rig": "realistic"}
    out = scenario_numbers(ctl, ref, stats, info, real)
    assert out["error_change_db"] == pytest.approx(20 * math.log10(0.5), abs=1e-9)
    assert out["final_error_rms"] == pytest.approx(0.5 * math.sqrt(7 / 8), rel=1e-6)  # pooled AC RMS, not stats
    with pytest.raises(ValueError, match="no 'housing_acc'"):
        scenario_numbers(_arrays(sine), _arrays(sine), stats, info, real)


def test_reconvergence_at_a_fractional_samples_per_mesh():
    spm, wp, n_periods = 32.03, 5, 100
    n = int(round(n_periods * spm))
    t = np.arange(n) / spm  # mesh periods
    amp = np.where(t < 40, 1.0, 2.0 + 4.0 * np.exp(-(t - 40) / 3.0))
    e = amp * np.sin(2 * np.pi * t)
    (k,) = reconvergence_periods(e, [40.0], wp, spm, n_periods)
    window = round(wp * spm) / spm
    assert 5 <= k <= 20 and (k + 40.0) / window == pytest.approx(round((k + 40.0) / window))


def test_order_tracking_puts_a_mesh_order_line_on_its_order():
    from gear_bench.scenarios.figures import order_map, order_resample
    from gear_bench.scenarios.metrics import mesh_periods

    rate, f0, a = 100e3, 2400.0, 5000.0  # a linear chirp of the mesh frequency
    time = np.arange(1, 20001) / rate
    periods = f0 * time + 0.5 * a * time**2
    x = np.sin(2 * np.pi * 2 * periods)  # mesh order 2
    got = mesh_periods({"phases": np.mod(periods, 1.0)})
    np.testing.assert_allclose(got, periods, atol=1e-6)  # the first sample's advance taken as the second's
    tracked = order_resample(x, got)
    _, orders, amp = order_map(tracked, 20)
    assert np.all(orders[np.argmax(amp, axis=1)] == 2.0)


def test_realistic_quick_scenario_with_the_plugin_controllers(monkeypatch, tmp_path):
    steady = S.Scenario(
        "load-step",
        "stand-in load step",
        30,
        lambda s: (
            S.Case(
                "0.52",
                0.52,
                {
                    "schedule": {"load_factor": [(0.0, 1.0), (15.0, 1.0), (16.0, 1.5)]},
                    "schedule_time": "mesh_periods",
                    "burn_in_periods": 20,
                },
            ),
        ),
        ((15.0, "load +50 %"),),
    )
    monkeypatch.setitem(S.SCENARIOS, "load-step", steady)
    out = tmp_path / "r"
    argv = ["scenarios", "--scenarios", "load-step,real-actuator", "--plugin", PLUGIN, "--reference", "test-zero"]
    argv += ["--controllers", "test-zero,test-feedback", "--seeds", "1", "--jobs", "1", "--out", str(out)]
    assert main([*argv, "--no-progress"]) == 0
    rows = json.loads((out / "scenarios.json").read_text())
    real = [r for r in rows if r["rig"] == "realistic"]
    assert {r["scenario"] for r in real} == {"load-step"}  # the rig has the piezo actuator: real-actuator not run
    fb = next(r for r in real if r["label"] == "test-feedback")
    assert fb["status"] == "ok" and math.isfinite(fb["error_change_db"]) and math.isfinite(fb["te_change_db"])
    assert {r["rig"] for r in rows} == {"paper", "realistic"}
    md = (out / "scenarios.md").read_text()
    assert "## load-step (realistic rig)" in md and "housing acc. dB" in md and "m/s^2 (final)" in md
    assert "## Targets (realistic rig)" in md and "## Targets (paper rig)" in md
    assert (out / "figures" / "scenario_realistic_load-step_groups.png").is_file()
    assert (out / "figures" / "scenario_load-step_groups.png").is_file()
    csv_text = (out / "scenarios.csv").read_text()
    assert csv_text.splitlines()[0].startswith("rig,") and "\nrealistic,load-step," in csv_text


def test_a_manifest_without_rigs_is_the_paper_rigs():
    from gear_bench.scenarios.plan import rig_infos

    old = {"scenarios": {"load-step": {"changes": [200.0]}}}
    assert rig_infos(old) == {"paper": old["scenarios"]}
    new = {"rigs": ["realistic"], "scenarios": {"realistic": {"load-step": {}}}}
    assert rig_infos(new) == {"realistic": {"load-step": {}}}
