"""``gear-bench`` as a user meets it: exit statuses, damaged caches, bad flags and config files.

Most cases run ``main([...])`` in process with the test-only controllers of
``tests/bench_plugin_controllers.py``; a few run the installed console script to check the
exit status the shell sees. The preset and identification-cost tests use the real FxLMS.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_bench.cli import main, plan_run
from gear_bench.core import options as opt
from gear_bench.core.runner import check_entry, effective_kwargs, task_cost

REPO = Path(__file__).resolve().parents[1]
PLUGIN = str(Path(__file__).with_name("bench_plugin_controllers.py"))
BASE = [
    "--plugin",
    PLUGIN,
    "--reference",
    "test-zero",
    "--rig",
    "paper",
    "--no-claims",
    "--no-progress",
    "--no-figures",
]
TWO = ["--controllers", "test-zero,test-feedback", "--frequencies", "0.52", "--jobs", "1"]
TIMING = {"wall_s", "samples_per_s", "prepare_wall_s", "make_wall_s", "prepare_cost_wall_s"}

BROKEN_PLUGIN = """
import controllers
from controllers import Controller


class Broken(Controller):
    def _predict(self, observation):
        raise RuntimeError("this controller always fails")


controllers.register("test-broken", lambda env, **kw: Broken(len(env.unwrapped.actuators)))
"""


def _run(out: Path, *extra: str) -> int:
    return main(["run", "--quick", "--out", str(out), *BASE, *TWO, *extra])


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv") as fh:
        return list(csv.DictReader(fh))


def _comparable(rows: list[dict[str, str]]) -> list[tuple]:
    return sorted(tuple((k, v) for k, v in sorted(r.items()) if k not in TIMING and k != "message") for r in rows)


def _bad_exit(argv: list[str], capsys) -> str:
    """Run ``main(argv)``, expect exit status 2 and return the (one-line) error message."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def _console(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    exe = shutil.which("gear-bench")
    cmd = [exe] if exe else [sys.executable, "-m", "gear_bench.cli"]
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([*cmd, *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


# -- exit status and failure messages ------------------------------------------------------------------------
def test_failed_tasks_are_printed_and_give_exit_status_1(tmp_path, capsys):
    assert _run(tmp_path / "ok") == 0
    capsys.readouterr()
    # one task fails while it runs, the other runs
    assert _run(tmp_path / "some", "--set", "test-feedback.fail=true") == 1
    err = capsys.readouterr().err
    assert "FAILED test-feedback(fail=True) at Omega = 0.52, seed 0: RuntimeError" in err
    assert "1 of 2 episodes failed" in err
    assert (tmp_path / "some" / "report.md").is_file()  # the report is still written
    # every task fails
    plugin = tmp_path / "broken.py"
    plugin.write_text(BROKEN_PLUGIN)
    status = main(
        [
            "run",
            "--quick",
            "--out",
            str(tmp_path / "all"),
            "--plugin",
            str(plugin),
            "--reference",
            "test-broken",
            "--controllers",
            "test-broken",
            "--frequencies",
            "0.52",
            "--jobs",
            "1",
            "--no-claims",
            "--no-progress",
            "--no-figures",
        ]
    )
    assert status == 1
    assert "RuntimeError: this controller always fails" in capsys.readouterr().err
    # rebuilding the report of a folder with failures says so too
    assert main(["report", str(tmp_path / "some"), "--no-progress", "--no-figures"]) == 1
    assert "FAILED test-feedback(fail=True)" in capsys.readouterr().err


def test_help_states_the_exit_statuses(capsys):
    for sub in ([], ["run"], ["sweep"], ["report"]):
        with pytest.raises(SystemExit):
            main([*sub, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert "exit status: 0 = every task ran" in text and "1 = a task failed" in text, sub
        assert "2 = a bad argument or config file" in text


def test_console_script_exit_statuses(tmp_path):
    common = ["--quick", *BASE, "--frequencies", "0.52", "--jobs", "1"]
    ok = _console("run", "--out", str(tmp_path / "a"), "--controllers", "test-zero", *common, cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    failed = _console(
        "run",
        "--out",
        str(tmp_path / "b"),
        "--controllers",
        "test-zero,test-feedback",
        "--set",
        "test-feedback.fail=true",
        *common,
        cwd=tmp_path,
    )
    assert failed.returncode == 1 and "FAILED test-feedback" in failed.stderr
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("controllers: 5\n")
    bad = _console("run", "--out", str(tmp_path / "c"), "--config", str(cfg), *common, cwd=tmp_path)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert "bad.yaml" in bad.stderr and "key controllers" in bad.stderr


# -- damaged cache entries -------------------------------------------------------------------------------------
def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[:200])


def _without_e(path: Path) -> None:
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if k != "e"}
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def _swap_npz(path: Path) -> None:
    """Replace the entry's time histories by another entry's (a copy swapped in by hand)."""
    other = next(p for p in sorted(path.parent.glob("*.npz")) if p != path)
    shutil.copy(other, path)


def _edit_stats(change):
    def damage(path: Path) -> None:
        res = json.loads(path.read_text())
        change(res)
        path.write_text(json.dumps(res))

    return damage


DAMAGES = {
    "truncated npz": (".npz", _truncate, "is unreadable"),
    "npz without e": (".npz", _without_e, "lacks the array(s) ['e']"),
    "npz deleted": (".npz", Path.unlink, "are missing"),
    "truncated json": (".json", _truncate, "is not valid JSON"),
    "stats not a mapping": (".json", _edit_stats(lambda r: r.update(stats=5)), "'stats' is not a mapping"),
    "stats without rms": (".json", _edit_stats(lambda r: r["stats"].pop("rms")), "lacks ['rms']"),
    "stats value a string": (".json", _edit_stats(lambda r: r["stats"].update(rms="x")), "not finite numbers: ['rms']"),
    "group_rms not a list": (".json", _edit_stats(lambda r: r["stats"].update(group_rms="x")), "not finite numbers"),
    "another key": (".json", _edit_stats(lambda r: r.update(key="0" * 24)), "another key"),
    "stats value NaN": (".json", _edit_stats(lambda r: r["stats"].update(rms=float("nan"))), "finite numbers: ['rms']"),
    "stats list with inf": (
        ".json",
        _edit_stats(lambda r: r["stats"].update(group_rms=[float("inf")] * 3)),
        "finite numbers: ['group_rms']",
    ),
    "npz of another entry": (".npz", _swap_npz, "holds the time histories of another key"),
}


@pytest.fixture(scope="module")
def intact_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("intact") / "run"
    assert _run(out) == 0
    return out


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_damaged_cache_entry_is_reported_and_recomputed(intact_run, tmp_path, capsys, damage):
    ext, apply, problem = DAMAGES[damage]
    out = tmp_path / "run"
    shutil.copytree(intact_run, out)
    capsys.readouterr()
    manifest = json.loads((out / "run.json").read_text())
    key = next(t["key"] for t in manifest["tasks"] if t["label"] == "test-feedback")
    path = out / "cache" / f"{key}{ext}"
    apply(path)
    assert check_entry(out / "cache", key).problem is not None
    # the report alone cannot recompute: it names the file, sets the entry aside and exits 1, without a crash
    assert main(["report", str(out), "--no-progress"]) == 1
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "damaged cache entry" in ln]
    assert len(lines) == 1 and str(path.parent / key) in lines[0] and problem in lines[0], lines
    # a run recomputes it (and only it), and the tables equal the intact run's
    apply_again = ext == ".json" or damage != "npz deleted"
    if apply_again:  # damage the fresh copy's entry again: now the run itself finds it
        shutil.copy(intact_run / "cache" / f"{key}.json", out / "cache" / f"{key}.json")
        shutil.copy(intact_run / "cache" / f"{key}.npz", out / "cache" / f"{key}.npz")
        apply(path)
    assert _run(out) == 0
    err = capsys.readouterr().err
    assert ("damaged cache entry" in err) == apply_again
    assert json.loads((out / "run.json").read_text())["n_computed"] == 1
    assert check_entry(out / "cache", key).problem is None
    assert _comparable(_rows(out)) == _comparable(_rows(intact_run))


# -- --episode values ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "item, key, value",
    [
        ("sensors=y1", "sensors", ["y1"]),
        ("sensors=y1, y2", "sensors", ["y1", "y2"]),
        ("actuators=y2", "actuators", ["y2"]),
        ('params={"bearing": {"stiffness": 6e8}}', "params", {"bearing": {"stiffness": 6e8}}),
        ("n_mesh_periods=200", "n_mesh_periods", 200),
        ("sensor_noise=0.01", "sensor_noise", 0.01),
        ("force_limit=2000", "force_limit", 2000.0),
    ],
)
def test_episode_flag_values(item, key, value):
    assert opt.episode_from_cli([item]) == {key: value}


def test_episode_list_reaches_the_spec():
    _, manifest = plan_run(
        quick=True,
        controllers=["test-zero"],
        frequencies="0.52",
        claims=False,
        plugins=[PLUGIN],
        reference="test-zero",
        episode=opt.episode_from_cli(["sensors=y1"]),
    )
    assert manifest["spec"]["sensors"] == ["y1"]


@pytest.mark.parametrize(
    "item, message",
    [
        ("final_fraction=abc", "--episode final_fraction: expected a finite number, got 'abc'"),
        ("force_limit=nan", "--episode force_limit = 'nan' is not a finite number"),
        ("n_mesh_periods=2.5", "--episode n_mesh_periods: expected an integer"),
        ("n_mesh_periods=true", "--episode n_mesh_periods: expected an integer"),
        ("sensors=y1,q", "--episode sensors: expected a non-empty comma-separated list"),
        ("actuators=", "--episode actuators: expected a non-empty comma-separated list"),
        ("params={bad", "--episode params: expected a JSON object"),
        ("params=7", "--episode params: expected a mapping of gear-parameter overrides"),
        ("params=[1]", "--episode params: expected a mapping of gear-parameter overrides"),
        ('params={"nope": 1}', "--episode params: unknown parameter group 'nope'"),
        ("no_such_setting=3", "unknown episode setting 'no_such_setting'"),
        ("final_fraction", "write KEY=VALUE"),
        ("final_fraction=2", "final_fraction = 2.0 is invalid"),
    ],
)
def test_bad_episode_flags(tmp_path, capsys, item, message):
    err = _bad_exit(["run", "--quick", "--out", str(tmp_path), *BASE, *TWO, "--episode", item], capsys)
    assert message in err


# -- config files ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "text, message",
    [
        ('controllers: !!python/object/apply:os.system ["touch PWNED"]\n', "is not valid YAML at line 1"),
        ("controllers: [a, b\n", "is not valid YAML at line 2"),
        ("controllers: {a: 1\n  b: 2\n", "is not valid YAML"),
        ("- a\n- b\n", "must hold a mapping at the top level"),
        ("nope: 1\n", "unknown key(s) ['nope']"),
        ("episode: [1, 2]\n", "key episode: expected a mapping of episode settings"),
        ("episode: {final_fraction: abc}\n", "key episode.final_fraction: expected a finite number, got 'abc'"),
        ('episode: {force_limit: "abc"}\n', "key episode.force_limit: expected a finite number, got 'abc'"),
        ("episode: {sensors: 5}\n", "key episode.sensors: expected a comma-separated string or a list of names"),
        ("episode: {nope: 5}\n", "key episode: unknown episode setting(s) ['nope']"),
        ("controllers: 5\n", "key controllers: expected a controller name, a list of names or a mapping"),
        ("controllers: []\n", "key controllers: names no controller"),
        ('controllers: ","\n', "key controllers: names no controller"),
        ("controllers: {test-feedback: 7}\n", "key controllers.test-feedback: expected a mapping of keyword arguments"),
        ("controllers: {test-feedback: {gain: .nan}}\n", "controllers.test-feedback.gain = nan is not a finite"),
        ('claims: "maybe"\n', "key claims: expected true or false"),
        ("quick: 2\n", "key quick: expected true or false"),
        ("seeds: 1.0e+9\n", "key seeds = 1000000000.0: at most 1000 seeds"),
        ("seeds: 1.0e9\n", "key seeds = '1.0e9': at most 1000 seeds"),  # YAML 1.1 reads this one as a string
        ("seeds: [0, 1.0e+300]\n", "key seeds: seed 1e+300 is too large"),
        ("seeds: abc\n", "key seeds: seed 'abc' is not an integer"),
        ("frequencies: [true]\n", "key frequencies: expected a number"),
        ("frequencies: 50\n", "key frequencies: frequency 50 is invalid"),
        ("jobs: two\n", "key jobs: expected a positive number of workers"),
        ("backend: spark\n", "key backend: expected one of ['joblib', 'ray']"),
        ("plugins: 3\n", "key plugins: expected a comma-separated string or a list"),
        ("reference: 3\n", "key reference: expected a non-empty string"),
    ],
)
def test_bad_config_file_is_one_line_naming_file_and_key(tmp_path, capsys, monkeypatch, text, message):
    cfg = tmp_path / "bench.yaml"
    cfg.write_text(text)
    monkeypatch.chdir(tmp_path)
    err = _bad_exit(["run", "--quick", "--out", str(tmp_path / "o"), *BASE, "--config", str(cfg)], capsys)
    assert err.startswith(f"gear-bench run: error: config file {str(cfg)!r}")
    assert message in err
    assert not (tmp_path / "PWNED").exists()  # yaml.safe_load: the tag is refused, never executed


@pytest.mark.parametrize(
    "suffix, text, message",
    [
        (".toml", "controllers = \n", "is not valid TOML"),
        (".toml", "claims = 'sometimes'\n", "key claims: expected true or false"),
        (".json", "{}", "use a .yaml, .yml or .toml file"),
    ],
)
def test_bad_toml_and_other_files(tmp_path, capsys, suffix, text, message):
    cfg = tmp_path / f"bench{suffix}"
    cfg.write_text(text)
    err = _bad_exit(["run", "--quick", "--out", str(tmp_path / "o"), *BASE, "--config", str(cfg)], capsys)
    assert "bench" + suffix in err and message in err


@pytest.mark.parametrize(
    "text, message",
    [
        ("grid: 5\n", "key grid: expected a mapping parameter -> list of values"),
        ("grid: {gain: []}\n", "key grid.gain: expected a non-empty list of values"),
        ("grid: {gain: [0.1, .inf]}\n", "key grid.gain = inf is not a finite number"),
        ("fixed: {gain: .nan}\n", "key fixed.gain = nan is not a finite number"),
        ("fixed: [1]\n", "key fixed: expected a mapping of keyword arguments"),
        ("controller: [a]\n", "key controller: expected a non-empty string"),
    ],
)
def test_bad_sweep_config(tmp_path, capsys, text, message):
    cfg = tmp_path / "sweep.yaml"
    cfg.write_text(text)
    err = _bad_exit(["sweep", "--quick", "--out", str(tmp_path / "o"), *BASE[:4], "--config", str(cfg)], capsys)
    assert "sweep.yaml" in err and message in err


# -- booleans, controller lists, seeds ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "value, expected",
    [
        (True, True),
        (False, False),
        ("true", True),
        ("false", False),
        ("False", False),
        ("yes", True),
        ("no", False),
        ("1", True),
        ("0", False),
        (1, True),
        (0, False),
        (" TRUE ", True),
    ],
)
def test_booleans(value, expected):
    assert opt.as_bool(value, "claims") is expected


@pytest.mark.parametrize("value", ["maybe", "", "2", 2, -1, 0.5, None, [True]])
def test_not_booleans(value):
    with pytest.raises(ValueError, match="claims: expected true or false"):
        opt.as_bool(value, "claims")


def test_quoted_false_in_the_config_file_is_false(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text('claims: "false"\nquick: "no"\n')
    assert opt.read_config(str(cfg), opt.RUN_KEYS) == {"claims": False, "quick": False}


@pytest.mark.parametrize("value", [",", " , ", ",,"])
def test_empty_controller_list_is_an_error(tmp_path, capsys, value):
    err = _bad_exit(["run", "--quick", "--out", str(tmp_path), *BASE, "--controllers", value], capsys)
    assert "--controllers: names no controller" in err


@pytest.mark.parametrize(
    "value, message",
    [
        ("1e9", "at most 1000 seeds"),
        ("1e300", "at most 1000 seeds"),
        ("1001", "at most 1000 seeds"),
        ("0,1e300", "seed '1e300' is too large"),
        ("0,4294967296", "seed '4294967296' is too large"),
        ("inf", "not an integer"),
        ("0,nan", "not an integer"),
        (",".join(str(i) for i in range(1001)), "1001 seeds listed"),
    ],
)
def test_seeds_are_bounded(tmp_path, capsys, value, message):
    err = _bad_exit(["run", "--quick", "--out", str(tmp_path), *BASE, *TWO[:2], "--seeds", value], capsys)
    assert "--seeds" in err and message in err


def test_seed_bounds_allow_the_extremes():
    assert len(opt.check_seeds("1000", "--seeds")) == 1000
    assert opt.check_seeds("0,4294967295", "--seeds") == (0, 4294967295)


# -- non-finite values ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("value", ["nan", "NaN", "inf", "-inf", "Infinity", "-Infinity", "1e999", "[1, NaN]"])
def test_non_finite_set_values_are_rejected_naming_the_key(tmp_path, capsys, value):
    err = _bad_exit(
        ["run", "--quick", "--out", str(tmp_path), *BASE, *TWO, "--set", f"test-feedback.gain={value}"], capsys
    )
    assert "--set test-feedback.gain" in err and "not a finite number" in err


@pytest.mark.parametrize("flag", ["--grid", "--set"])
def test_non_finite_sweep_values_are_rejected(tmp_path, capsys, flag):
    err = _bad_exit(
        ["sweep", "--quick", "--out", str(tmp_path), *BASE[:4], "--controller", "test-feedback", flag, "gain=nan"],
        capsys,
    )
    assert f"{flag} gain" in err and "not a finite number" in err


# -- --set on top of the tuned preset ---------------------------------------------------------------------------------
def test_set_overrides_single_keys_of_the_preset():
    import controllers
    from controllers.presets import preset_kwargs
    from gear_bench.core.episodes import make_env

    tasks, manifest = plan_run(
        controllers=["none", "fxlms"],
        frequencies="1.05",
        seeds=1,
        claims=False,
        overrides={"fxlms": {"step_size": 1e-4}},
    )
    task = next(t for t in tasks if t.controller == "fxlms")
    tuned = preset_kwargs("fxlms", 1.05)
    assert tuned["reference"] == "sensor" and tuned["step_size"] != 1e-4  # the test means something
    kwargs = effective_kwargs(task.config())
    assert kwargs == {**tuned, "step_size": 1e-4}
    env = make_env(task.spec)
    built = controllers.make("fxlms", env=env, preset=None, **kwargs)
    by_make = controllers.make("fxlms", env=env, preset="standard", step_size=1e-4)
    assert built.settings == by_make.settings
    assert built.reference == "sensor" and built.settings.step.step_size == 1e-4
    entry = next(t for t in manifest["tasks"] if t["controller"] == "fxlms")
    assert entry["label"] == "fxlms(preset=standard, step_size=0.0001)" and entry["kwargs"] == {"step_size": 1e-4}


def test_standard_run_labels_and_claims_are_unchanged():
    from controllers.presets import preset_kwargs

    tasks, manifest = plan_run(frequencies="0.52", seeds=1)
    for t, e in zip(tasks, manifest["tasks"], strict=True):
        if e["group"] == "claims":  # the paper's literal settings: no preset under them
            assert "preset" not in t.config() and e["label"].startswith(t.controller + "(")
            assert "preset=" not in e["label"]
        else:
            assert e["label"] == t.controller and e["kwargs"] == {}
    fx = next(t for t in tasks if t.controller == "fxlms" and t.group == "standard")
    assert effective_kwargs(fx.config()) == preset_kwargs("fxlms", 0.52)


def test_sweep_starts_from_class_defaults_or_from_the_preset(tmp_path, capsys):
    from controllers.presets import preset_kwargs
    from gear_bench.cli import plan_sweep

    grid = {"step_size": [1e-4]}
    for preset, expected, label in (
        (None, {"step_size": 1e-4}, "fxlms(step_size=0.0001)"),
        ("standard", {**preset_kwargs("fxlms", 1.05), "step_size": 1e-4}, "fxlms(preset=standard, step_size=0.0001)"),
    ):
        tasks, manifest = plan_sweep(controller="fxlms", grid=grid, frequencies="1.05", seeds=1, preset=preset)
        task = next(t for t in tasks if t.group == "sweep")
        assert effective_kwargs(task.config()) == expected and task.display == label
    err = _bad_exit(["sweep", "--quick", "--out", str(tmp_path), "--controller", "fxlms", "--preset", "nope"], capsys)
    assert "preset 'nope' is unknown" in err


def test_set_merges_with_the_config_files_keywords(tmp_path, monkeypatch):
    import gear_bench.cli as cli

    seen = {}
    monkeypatch.setattr(cli, "_execute", lambda a, cfg, out, tasks, manifest, *rest: seen.update(tasks=tasks) or 0)
    cfg = tmp_path / "c.yaml"
    cfg.write_text("controllers: {test-zero: {}, test-feedback: {gain: 0.2}}\n")
    assert (
        main(
            [
                "run",
                "--quick",
                "--out",
                str(tmp_path),
                *BASE,
                "--config",
                str(cfg),
                "--frequencies",
                "0.52",
                "--set",
                "test-feedback.other=1",
            ]
        )
        == 0
    )
    fb = next(t for t in seen["tasks"] if t.controller == "test-feedback")
    assert fb.kwargs == {"gain": 0.2, "other": 1}


# -- identification cost: a property of the task ----------------------------------------------------------------------
def test_task_cost_does_not_depend_on_reuse():
    fir = {"fir_samples": 300, "fir_injected_samples": 200, "fir_injection_rms_N": 50.0}
    harm = {"harmonic_samples": 40, "harmonic_injected_samples": 30, "harmonic_injection_rms_N": 20.0}
    fresh = {
        **fir,
        **harm,
        "samples": 340,
        "fir_reused": False,
        "injected_samples": 230,
        "injection_rms_N": float(np.sqrt((50.0**2 * 200 + 20.0**2 * 30) / 230)),
        "plant_time_s": 34.0,
        "wall_s": 1.5,
    }
    fir_reused = {
        **fresh,
        "samples": 40,
        "fir_reused": True,
        "injected_samples": 30,
        "injection_rms_N": 20.0,
        "plant_time_s": 4.0,
        "reused": False,
    }
    all_reused = {**fresh, "reused": True}
    costs = [task_cost(c, 0.1) for c in (fresh, fir_reused, all_reused)]
    assert costs[0][0] == costs[1][0] == costs[2][0]
    assert costs[0][0]["samples"] == 340 and costs[0][0]["plant_time_s"] == pytest.approx(34.0)
    assert costs[0][0]["injection_rms_N"] == fresh["injection_rms_N"]
    assert costs[1][1] == {"fir_reused": True, "reused": False} and costs[2][1]["reused"] is True
    assert task_cost({"samples": 0, "note": "x"}, 0.1) == ({"samples": 0, "note": "x"}, {})


def test_resumed_run_csv_equals_uninterrupted_with_identification(tmp_path, monkeypatch):
    from controllers.secondary_path import clear_cache

    monkeypatch.delenv("GEAR_AVC_CACHE", raising=False)
    args = [
        "--quick",
        "--controllers",
        "none,fxlms",
        "--frequencies",
        "0.52",
        "--jobs",
        "1",
        "--rig",
        "paper",
        "--no-claims",
        "--no-progress",
        "--no-figures",
        "--episode",
        "seeded_identification=false",  # one identification for both seeds (the standard episode seeds it)
    ]
    full, resumed = tmp_path / "full", tmp_path / "resumed"
    clear_cache()
    assert main(["run", "--out", str(full), "--seeds", "2", *args]) == 0  # seed 1 reuses seed 0's identification
    clear_cache()
    assert main(["run", "--out", str(resumed), "--seeds", "1", *args]) == 0  # "killed" after seed 0
    clear_cache()
    assert main(["run", "--out", str(resumed), "--seeds", "2", *args]) == 0  # seed 1 identifies afresh
    rows_full, rows_resumed = _rows(full), _rows(resumed)
    assert _comparable(rows_full) == _comparable(rows_resumed)
    fx = [r for r in rows_full if r["controller"] == "fxlms"]
    assert len(fx) == 2 and all(int(r["prepare_cost_samples"]) > 0 for r in fx)
    assert not any(k.endswith("reused") for k in rows_full[0])
    # how each got its identification is kept in the cache, out of the tables
    reuse = {}
    for d in (full, resumed):
        for t in json.loads((d / "run.json").read_text())["tasks"]:
            if t["controller"] == "fxlms":
                res = json.loads((d / "cache" / f"{t['key']}.json").read_text())
                reuse[(d.name, t["seed"])] = res["prepare_reuse"]["reused"]
    assert reuse == {("full", 0): False, ("full", 1): True, ("resumed", 0): False, ("resumed", 1): False}
