"""Tests of the benchmark runner ``gear-bench`` (gear_bench/).

They use the test-only controllers of ``tests/bench_plugin_controllers.py`` (loaded as a
plugin file, also inside worker processes), so they do not depend on the real controllers.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from gear_bench.claims import catalog as claims_mod
from gear_bench.cli import main, plan_run
from gear_bench.core import metrics
from gear_bench.core.episodes import EpisodeSpec, parse_frequencies, parse_seeds
from gear_bench.core.runner import run_tasks
from gear_env.config import EnvConfig

PLUGIN = str(Path(__file__).with_name("bench_plugin_controllers.py"))
BASE = ["--plugin", PLUGIN, "--reference", "test-zero", "--rig", "paper", "--no-claims", "--no-progress"]
TIMING = {"wall_s", "samples_per_s", "prepare_wall_s", "make_wall_s"}


def _run(out: Path, *extra: str) -> int:
    return main(["run", "--quick", "--out", str(out), "--controllers", "test-zero,test-feedback", *BASE, *extra])


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv") as fh:
        return list(csv.DictReader(fh))


def _comparable(rows: list[dict[str, str]]) -> list[tuple]:
    return sorted(tuple((k, v) for k, v in sorted(r.items()) if k not in TIMING and k != "message") for r in rows)


# -- end to end ---------------------------------------------------------------------------------------
def test_quick_run_writes_tables_report_and_figures(tmp_path, capsys):
    out = tmp_path / "q"
    assert _run(out, "--jobs", "1", "--frequencies", "0.52,2.49") == 0
    printed = capsys.readouterr().out
    assert "test-feedback" in printed and "RMS dB (AC)" in printed  # the summary table is printed
    for name in ("results.csv", "results.json", "report.md", "run.json"):
        assert (out / name).is_file(), name
    rows = _rows(out)
    assert len(rows) == 2 * 2  # 2 controllers x 2 frequencies x 1 seed
    for col in (
        "label",
        "frequency",
        "seed",
        "status",
        "rms_reduction_db",
        "rms_reduction_full_db",
        "peak_reduction_db",
        "convergence_periods",
        "convergence_s",
        "control_rms",
        "control_peak",
        "saturation_fraction",
        "diverged",
        "dte_rms_change_db",
        "mesh_force_rms_change_db",
        "wall_s",
        "samples_per_s",
        "prepare_cost_samples",
    ):
        assert col in rows[0], col
    assert all(r["status"] == "ok" for r in rows)
    ref = [r for r in rows if r["label"] == "test-zero"]
    fb = [r for r in rows if r["label"] == "test-feedback"]
    assert all(float(r["rms_reduction_db"]) == 0.0 and float(r["control_rms"]) == 0.0 for r in ref)
    assert all(float(r["control_rms"]) > 0.0 and float(r["rms_reduction_db"]) != 0.0 for r in fb)
    data = json.loads((out / "results.json").read_text())
    assert len(data) == 4 and len(data[0]["group_rms"]) == 40
    report = (out / "report.md").read_text()
    assert "## Paper rig" in report and "## Paper claims C1-C10" in report
    assert report.count("| **C") == 10 and "not run (needs" in report
    for f in ("0p52", "2p49"):
        for kind in ("time", "fft", "groups"):
            png = out / "figures" / f"{kind}_{f}.png"
            assert png.is_file() and png.stat().st_size > 1000
            assert f"figures/{kind}_{f}.png" in report
    # the report is rebuilt from the cache alone
    (out / "report.md").unlink()
    assert main(["report", str(out), "--no-figures", "--no-progress"]) == 0
    assert "## Paper rig" in (out / "report.md").read_text()


def test_reference_metrics_match_a_direct_computation(tmp_path):
    """The row's RMS reduction is 20 log10 of the final-window AC RMS ratio, recomputed here."""
    out = tmp_path / "d"
    assert _run(out, "--jobs", "1", "--frequencies", "1.05") == 0
    import controllers
    from gear_bench.core.episodes import QUICK, make_env
    from gear_bench.core.runner import load_plugins

    load_plugins([PLUGIN])
    spec = QUICK.spec.with_(frequency=1.05)
    e = {}
    for name in ("test-zero", "test-feedback"):
        env = make_env(spec)
        rec = controllers.run_episode(controllers.make(name, env=env), env, spec.n_samples, 0)
        x = rec.observations[-spec.final_window_samples :, 0]
        e[name] = np.sqrt(np.mean((x - x.mean()) ** 2))
    row = next(r for r in _rows(out) if r["label"] == "test-feedback")
    assert float(row["rms_reduction_db"]) == pytest.approx(
        20 * math.log10(e["test-feedback"] / e["test-zero"]), abs=1e-9
    )


# -- resume -----------------------------------------------------------------------------------------------
def test_killed_and_resumed_run_equals_uninterrupted(tmp_path):
    full, resumed = tmp_path / "full", tmp_path / "resumed"
    assert _run(full, "--jobs", "2", "--seeds", "2") == 0
    # "killed" run: only part of the work done, then files lost and a half-written temp file left
    assert _run(resumed, "--jobs", "1", "--seeds", "2", "--frequencies", "0.52") == 0
    cache = resumed / "cache"
    done = sorted(cache.glob("*.json"))
    assert len(done) == 4
    done[0].unlink()  # lost result
    (cache / f".{done[1].name}.999.tmp").write_text('{"key": "partial')  # a write that was interrupted
    keep = done[2]
    mtime = keep.stat().st_mtime_ns
    # a corrupt result file is never trusted
    done[3].write_text(done[3].read_text()[:50])
    assert _run(resumed, "--jobs", "2", "--seeds", "2") == 0
    assert keep.stat().st_mtime_ns == mtime  # not recomputed
    manifest = json.loads((resumed / "run.json").read_text())
    assert manifest["n_computed"] == 12 - 2  # 3 frequencies x 2 seeds x 2 controllers, 2 intact
    assert _comparable(_rows(full)) == _comparable(_rows(resumed))
    # rerunning a complete folder computes nothing
    assert _run(resumed, "--jobs", "2", "--seeds", "2") == 0
    assert json.loads((resumed / "run.json").read_text())["n_computed"] == 0


def test_task_key_changes_with_any_setting():
    tasks, _ = plan_run(
        quick=True,
        controllers=["test-zero"],
        frequencies="0.52",
        seeds=1,
        claims=False,
        plugins=[PLUGIN],
        reference="test-zero",
    )
    t = tasks[0]
    from dataclasses import replace

    keys = {
        t.key,
        replace(t, seed=1).key,
        replace(t, kwargs={"gain": 1.0}).key,
        replace(t, spec=t.spec.with_(force_limit=1000.0)).key,
        replace(t, spec=t.spec.with_(params={"bearing": {"stiffness": 6e8}})).key,
    }
    assert len(keys) == 5
    assert replace(t, label="other", group="claims").key == t.key  # display fields are not configuration


# -- ray --------------------------------------------------------------------------------------------------
@pytest.mark.ray
def test_ray_backend_equals_process_backend(tmp_path):
    ray = pytest.importorskip("ray")
    tasks, _ = plan_run(
        quick=True,
        controllers=["test-zero", "test-feedback"],
        frequencies="0.52,2.49",
        seeds=1,
        claims=False,
        plugins=[PLUGIN],
        reference="test-zero",
    )
    ray.init(num_cpus=2, include_dashboard=False, ignore_reinit_error=True, log_to_driver=False)
    try:
        by_ray = run_tasks(tasks, tmp_path / "ray", backend="ray", jobs=2, progress=False)
    finally:
        ray.shutdown()
    by_joblib = run_tasks(tasks, tmp_path / "joblib", backend="joblib", jobs=2, progress=False)
    assert set(by_ray) == set(by_joblib) == {t.key for t in tasks}
    for k in by_ray:
        assert by_ray[k]["status"] == by_joblib[k]["status"] == "ok", (by_ray[k]["message"], by_joblib[k]["message"])
        assert by_ray[k]["stats"] == by_joblib[k]["stats"]


def test_missing_ray_gives_install_hint(monkeypatch):
    import builtins

    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("No module named 'ray'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)
    from gear_bench.core.backends import import_ray

    with pytest.raises(ImportError, match=r"pip install -e '\.\[ray\]'"):
        import_ray()


# -- bad arguments -----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args, message",
    [
        (["--controllers", "test-zero,no-such-controller"], "unknown controller"),
        (["--frequencies", "abc"], "not a number"),
        (["--frequencies", "0.01"], "frequency"),
        (["--frequencies", "0.52,0.52"], "twice"),
        (["--seeds", "0"], "seeds"),
        (["--seeds", "1,-1"], "seed"),
        (["--seeds", "x"], "not an integer"),
        (["--jobs", "0"], "jobs"),
        (["--address", "auto"], "--address is for the ray backend"),
        (["--episode", "no_such_setting=3"], "unknown episode setting"),
        (["--set", "step_size=3"], "CONTROLLER.KEY=VALUE"),
        (["--set", "fxlms.step_size=3"], "not in this run"),
    ],
)
def test_bad_arguments_give_clear_errors(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--quick", "--out", str(tmp_path), "--controllers", "test-zero", *BASE, *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_bad_sweep_arguments(tmp_path, capsys):
    for args, message in (
        (["--grid", "step_size"], "NAME=V1,V2"),
        (["--grid", "gain="], "no values"),
        (["--controller", "nope"], "unknown controller"),
    ):
        with pytest.raises(SystemExit):
            main(
                [
                    "sweep",
                    "--quick",
                    "--out",
                    str(tmp_path),
                    "--controller",
                    "test-feedback",
                    *BASE[:4],
                    "--no-progress",
                    *args,
                ]
            )
        assert message in capsys.readouterr().err


def test_help_on_every_subcommand(capsys):
    for sub in ([], ["run"], ["sweep"], ["report"]):
        with pytest.raises(SystemExit) as exc:
            main([*sub, "--help"])
        assert exc.value.code == 0
        assert "usage: gear-bench" in capsys.readouterr().out


# -- sweeps ----------------------------------------------------------------------------------------------
def test_sweep_from_config_file(tmp_path, capsys):
    cfg = tmp_path / "sweep.yaml"
    cfg.write_text(
        "controller: test-feedback\nfrequencies: [0.52]\nseeds: 1\n"
        "grid:\n  gain: [0.01, 0.1]\nepisode: {n_mesh_periods: 40}\n"
    )
    out = tmp_path / "s"
    assert main(["sweep", "--config", str(cfg), "--out", str(out), "--jobs", "1", *BASE[:4], "--no-progress"]) == 0
    with open(out / "sweep_results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted(float(r["grid_gain"]) for r in rows) == [0.01, 0.1]
    assert all(r["status"] == "ok" for r in rows)
    md = (out / "sweep.md").read_text()
    assert "| gain |" in md and (out / "figures" / "sweep_map_0p52.png").is_file()
    # the stronger feedback pushes harder
    f = {float(r["grid_gain"]): float(r["control_rms"]) for r in rows}
    assert f[0.1] > f[0.01] > 0


# -- metric definitions --------------------------------------------------------------------------------------
def test_spectrum_reads_the_amplitude_of_a_mesh_harmonic():
    spm, periods = 20, 100
    k = np.arange(spm * periods)
    x = 3.0 + 2.5 * np.sin(2 * np.pi * 2 * k / spm + 0.3)  # amplitude 2.5 at mesh order 2, plus a mean
    orders, a = metrics.amplitude_spectrum(x, spm)
    i = int(np.argmax(a))
    assert orders[i] == pytest.approx(2.0) and a[i] == pytest.approx(2.5, rel=1e-9)


def test_group_rms_and_convergence_time():
    n, groups = 400, 40
    x = np.where(np.arange(n) < 120, 10.0, 1.0) * np.sin(np.arange(n))
    g = metrics.group_rms(x, groups, n)
    assert g.shape == (groups,) and g[0] > 5 * g[-1]
    assert metrics.convergence_index(g) == 12  # groups 0-11 are loud, 12.. are within 1 dB of the last
    short = metrics.group_rms(x[:95], groups, n)  # an episode that stopped early
    assert np.isnan(short[-1]) and np.isfinite(short[8])
    assert metrics.convergence_index(short) is None


def test_compare_is_db_of_ratios():
    ref = {"rms": 10.0, "rms_full": 10.0, "peak_amplitude": 4.0, "dte_rms": 2.0}
    st = {"rms": 1.0, "rms_full": 5.0, "peak_amplitude": 4.0, "dte_rms": 4.0}
    c = metrics.compare(st, ref)
    assert c["rms_reduction_db"] == pytest.approx(-20.0)
    assert c["rms_reduction_full_db"] == pytest.approx(20 * math.log10(0.5))
    assert c["peak_reduction_db"] == 0.0
    assert c["dte_rms_change_db"] == pytest.approx(20 * math.log10(2))  # worse transmission error shows
    assert math.isnan(c["mesh_force_rms_change_db"])  # missing numbers are NaN, never 0


# -- claims -------------------------------------------------------------------------------------------------
def _fake(values: dict[tuple[str, float], dict]):
    def get(name, f):
        return values.get((name, f))

    return get


def _m(r=-20.0, conv=20.0, unstable=0, diverged=0, n=3, peak=-5.0, off=0.0, fq=1.0, growth=0.0):
    return {
        "rms_reduction_db": r,
        "convergence_periods": conv,
        "unstable_n": unstable,
        "diverged_n": diverged,
        "n": n,
        "peak_reduction_db": peak,
        "off_harmonic_change_db": off,
        "first_quarter_rms": fq,
        "late_growth_db": growth,
    }


def test_claim_verdicts_follow_the_numbers():
    vals = {("fxlms_1e-3", 0.52): _m(-20.0, 20.0), ("fxlms_1e-3", 2.49): _m(unstable=3, diverged=3)}
    rows = {r["id"]: r for r in claims_mod.evaluate_claims(_fake(vals))}
    assert rows["C1"]["verdict"] is True and "-20.0 dB" in rows["C1"]["numbers"]
    assert rows["C5"]["verdict"] is True
    assert rows["C3"]["verdict"] is None and "not run" in rows["C3"]["numbers"]
    vals[("fxlms_1e-3", 0.52)] = _m(-20.0, 300.0)  # too slow to be "fast"
    vals[("fxlms_1e-3", 2.49)] = _m(-3.0)  # stable at 2.49: the paper's divergence not reproduced
    rows = {r["id"]: r for r in claims_mod.evaluate_claims(_fake(vals))}
    assert rows["C1"]["verdict"] is False and rows["C5"]["verdict"] is False


def test_claim_runs_are_data_with_existing_frequencies():
    for name, run in claims_mod.CLAIM_RUNS.items():
        assert run.frequencies and set(run.frequencies) <= set(claims_mod.ALL), name
    needed = {n for c in claims_mod.CLAIMS for n, _ in c.needs}
    assert needed <= set(claims_mod.CLAIM_RUNS)


# -- episodes -----------------------------------------------------------------------------------------------
def test_standard_episode_definition():
    s = EpisodeSpec()
    # the environment's own defaults, not a copy of them, but the sensor reward (no benchmark number reads it)
    assert s.env == EnvConfig(reward="sensor")
    spm = s.env.samples_per_mesh
    assert (s.n_samples, s.final_window_samples, s.group_samples) == (400 * spm, 100 * spm, 10 * spm)
    assert parse_frequencies("0.52, 1.05,2.49") == (0.52, 1.05, 2.49)
    assert parse_seeds("3") == (0, 1, 2) and parse_seeds("4,7") == (4, 7) and parse_seeds(2) == (0, 1)
    with pytest.raises(ValueError, match="final_fraction"):
        EpisodeSpec(final_fraction=0.0)


def test_plugin_file_must_exist(tmp_path):
    with pytest.raises(SystemExit):
        main(["run", "--quick", "--out", str(tmp_path), "--plugin", os.path.join(str(tmp_path), "nope.py")])


# the keys of EpisodeSpec.to_dict() go into every result's cache key and into run.json: they stay
FLAT_KEYS = {
    "frequency",
    "n_mesh_periods",
    "burn_in_periods",
    "samples_per_mesh",
    "substeps",
    "force_limit",
    "sensors",
    "actuators",
    "sensor_noise",
    "actuator_delay",
    "harmonics",
    "initial_perturbation",
    "final_fraction",
    "n_groups",
    "params",
}


def test_episode_spec_embeds_envconfig_and_keeps_its_flat_settings():
    from gear_bench.core.episodes import make_env

    s = EpisodeSpec.from_dict(
        {
            "frequency": 1.05,
            "force_limit": 2000.0,
            "sensors": ["y1"],
            "params": {"bearing": {"stiffness": 6e8}},
            "n_mesh_periods": 50,
        }
    )
    assert s.env == EnvConfig(
        excitation_frequency=1.05,
        force_limit=2000.0,
        sensors=("y1",),
        params={"bearing": {"stiffness": 6e8}},
        reward="sensor",
    )
    assert (s.frequency, s.n_mesh_periods, s.params) == (1.05, 50, {"bearing": {"stiffness": 6e8}})
    assert set(s.to_dict()) == FLAT_KEYS and EpisodeSpec.from_dict(s.to_dict()) == s
    assert set(EpisodeSpec().to_dict()) == FLAT_KEYS and EpisodeSpec().to_dict()["params"] == {}
    assert EpisodeSpec().with_(frequency=2.49, substeps=5).env == EnvConfig(
        excitation_frequency=2.49, substeps=5, reward="sensor"
    )
    assert s.with_(reward_weights=(1.0, 0.5)).to_dict()["reward_weights"] == [1.0, 0.5]  # only when not default
    env = make_env(s)
    assert env.config == s.env and env.force_limit == 2000.0
    for bad, message in (
        ({"no_such_setting": 1}, "unknown episode setting"),
        ({"frequency": 1.0, "excitation_frequency": 1.0}, "not both"),
        ({"force_limit": -1.0}, "force_limit"),
        ({"n_groups": 0}, "n_groups"),
        ({"n_mesh_periods": 1, "n_groups": 40}, "fewer than n_groups"),
    ):
        with pytest.raises(ValueError, match=message):
            EpisodeSpec.from_dict(bad)


def test_the_rl_model_files_are_part_of_the_task_key(tmp_path):
    import shutil

    from controllers.rl.policy import DEFAULT_MODEL

    shutil.copytree(DEFAULT_MODEL, tmp_path / "m")
    from gear_bench.core.runner import Task

    t = Task("rl", EpisodeSpec(), 0, kwargs={"model_path": str(tmp_path / "m")})
    before = t.key
    (tmp_path / "m" / "model.zip").write_bytes((tmp_path / "m" / "model.zip").read_bytes() + b"x")
    assert t.key != before  # a retrained model is never scored from the old model's cached result


def test_a_preset_without_settings_at_the_frequency_is_an_error_not_class_defaults(tmp_path, capsys):
    """A tuned controller at a frequency its preset does not cover fails while planning, naming both.

    The task would otherwise run on the class defaults under a label and a key that leave the
    preset out without saying so.
    """
    from gear_bench.core.runner import Task, preset_settings

    assert preset_settings("none", 0.7, "standard") is None  # not a tuned controller: its class defaults
    assert preset_settings("fxlms", 0.7, None) is None
    assert preset_settings("fxlms", 0.52, "standard")  # tuned there
    with pytest.raises(ValueError, match=r"no settings for 'fxlms' at Omega = 0.7"):
        preset_settings("fxlms", 0.7, "standard")
    with pytest.raises(ValueError, match="preset 'nope' is unknown"):
        preset_settings("fxlms", 0.52, "nope")
    with pytest.raises(ValueError, match="Omega = 0.7"):
        Task("fxlms", EpisodeSpec().with_(frequency=0.7), 0).config()
    # the planners run an untuned frequency on the settings tuned nearest (controllers.make's rule), and say so
    from controllers.presets import tuned_frequency

    assert tuned_frequency("fxlms", 0.7) == 0.52 and tuned_frequency("fxlms", 0.52) is None
    task = Task("fxlms", EpisodeSpec().with_(frequency=0.7), 0, preset_frequency=tuned_frequency("fxlms", 0.7))
    assert task.config()["preset"]["frequency"] == 0.52
    assert task.config()["preset"]["kwargs"] == preset_settings("fxlms", 0.52, "standard")
