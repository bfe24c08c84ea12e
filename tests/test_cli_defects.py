"""Bad inputs and faults at the command lines, one table row each: what the user gets.

Every row of :data:`USAGE_ERRORS` is a command that must exit with status 2 and one line
naming the problem, before anything is written (the folders it names stay as they were).
The faults (a damaged identification cache, a killed worker, a huge action) and the output
folders of the commands have their own tests below. The controllers are the test-only ones
of ``tests/bench_plugin_controllers.py`` where a real one is not the point.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from gear_bench.cli import main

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

RAISING_PLUGIN = "raise RuntimeError('the plugin is broken')\n"
KILLING_PLUGIN = '''
import os
import signal

import controllers
from controllers import Controller


class KillsItsWorker(Controller):
    """Kills the process it runs in, unless that is the run's own process (``main_pid``)."""

    def __init__(self, n_actions, main_pid=0):
        super().__init__(n_actions)
        self.main_pid = int(main_pid)

    def _predict(self, observation):
        if os.getpid() != self.main_pid:
            os.kill(os.getpid(), signal.SIGKILL)
        return observation[: self.n_actions] * 0.0


class Slow(Controller):
    def _predict(self, observation):
        import time

        time.sleep(0.05)
        return observation[: self.n_actions] * 0.0


controllers.register("test-kill", lambda env, **kw: KillsItsWorker(len(env.unwrapped.actuators), **kw))
controllers.register("test-slow", lambda env, **kw: Slow(len(env.unwrapped.actuators)))
'''


def _one_line_exit_2(run, capsys) -> str:
    """Run ``run()``; expect ``SystemExit(2)`` and one line on stderr, no traceback; return it."""
    with pytest.raises(SystemExit) as exc:
        run()
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


def _bench(*argv):
    return lambda: main(list(argv))


def _dynamics(*argv):
    from gear_env.cli import main as dynamics_main

    return lambda: dynamics_main(list(argv))


def _identify(*argv):
    from controllers.cli import identify_main

    return lambda: identify_main(list(argv))


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished quick run of the test controllers (copied by the tests that change it)."""
    out = tmp_path_factory.mktemp("finished") / "run"
    assert main(["run", "--quick", "--out", str(out), *BASE, *TWO]) == 0
    return out


def _copy_of(finished: Path, tmp: Path) -> Path:
    import shutil

    out = tmp / "run"
    shutil.copytree(finished, out)
    return out


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# -- usage errors: (defect, how to set it up) -> exit 2, one line, the message, nothing written ----------------
def _jobs(value):
    def case(tmp, finished):
        out = _copy_of(finished, tmp)
        return _bench("run", "--quick", "--out", str(out), *BASE, *TWO[:4], "--jobs", value), out, "--jobs"

    return case


def _scenarios_jobs(tmp, finished):
    out = tmp / "s"
    argv = ["scenarios", "--quick", "--scenarios", "load-step", "--controllers", "none", "--jobs", "0"]
    return _bench(*argv, "--out", str(out), "--no-progress"), out, "--jobs"


def _set(item, message):
    def case(tmp, finished):
        out = tmp / "o"
        argv = ["run", "--quick", "--out", str(out), "--controllers", "none,fxlms", "--frequencies", "0.52"]
        return _bench(*argv, "--jobs", "1", "--no-claims", "--no-progress", "--set", item), out, message

    return case


def _grid(tmp, finished):
    out = tmp / "o"
    argv = ["sweep", "--quick", "--out", str(out), "--plugin", PLUGIN, "--controller", "test-feedback"]
    argv += ["--reference", "test-zero", "--frequencies", "0.52", "--jobs", "1", "--grid", "nosuchkw=1,2"]
    return _bench(*argv, "--no-progress"), out, "nosuchkw"


def _out(make, message):
    def case(tmp, finished):
        out = make(tmp)
        return _bench("run", "--quick", "--out", str(out), *BASE, *TWO), None, message

    return case


def _file(tmp: Path) -> Path:
    (tmp / "a_file").write_text("x")
    return tmp / "a_file"


def _below_file(tmp: Path) -> Path:
    return _file(tmp) / "sub"


def _empty_out(tmp, finished):
    os.chdir(tmp)  # the test restores the folder
    return _bench("run", "--quick", "--out=", *BASE, *TWO), tmp, "--out is empty"


def _plugin(tmp, finished):
    bad = tmp / "bad_plugin.py"
    bad.write_text(RAISING_PLUGIN)
    out = tmp / "o"
    argv = ["run", "--quick", "--out", str(out), "--plugin", str(bad), "--controllers", "none"]
    return _bench(*argv, "--frequencies", "0.52"), out, f"plugin {str(bad)!r} failed to import: RuntimeError"


def _config(text, message):
    def case(tmp, finished):
        cfg = tmp / "bench.yaml"
        cfg.write_text(text)
        out = tmp / "o"
        return _bench("run", "--quick", "--out", str(out), *BASE, "--config", str(cfg)), out, message

    return case


def _million_seeds(tmp, finished):
    cfg = tmp / "bench.yaml"
    cfg.write_text("seeds: [" + ", ".join(str(i) for i in range(10**6)) + "]\n")
    out = tmp / "o"
    return _bench("run", "--quick", "--out", str(out), *BASE, "--config", str(cfg)), out, "bytes: at most"


def _manifest(content, message):
    def case(tmp, finished):
        out = _copy_of(finished, tmp)
        (out / "run.json").write_text(content)
        return _bench("report", str(out), "--no-progress", "--no-figures"), out, message

    return case


def _optimum(tmp, finished):
    folder = tmp / "opt"
    folder.mkdir()
    (folder / "optimum_front_0.52.csv").write_text("te_change_db,error_change_db\n-1.0,-3.0\nabc,-2.0\n")
    out = tmp / "o"
    argv = ["fronts", "--quick", "--out", str(out), *BASE[:4], "--controllers", "test-feedback"]
    argv += ["--knob", "test-feedback.gain=0.01,0.02", "--frequencies", "0.52", "--jobs", "1"]
    return _bench(*argv, "--optimum", str(folder), "--no-progress"), out, "line 3: te_change_db = 'abc'"


def _identify_case(args, message):
    def case(tmp, finished):
        argv = [a.replace("TMP", str(tmp)) for a in args]
        return _identify(*argv), None, message

    return case


def _dynamics_case(args, message):
    def case(tmp, finished):
        if "FILE" in args:
            (tmp / "file").write_text("x")
        argv = [a.replace("FILE", str(tmp / "file")) for a in args]
        return _dynamics(*argv), None, message

    return case


USAGE_ERRORS = {
    "1 run --jobs 0 on a finished folder": _jobs("0"),
    "1 run --jobs -5": _jobs("-5"),
    "1 scenarios --jobs 0": _scenarios_jobs,
    "2 --set an unknown keyword": _set("fxlms.nosuch=1", "unknown controller setting(s) ['nosuch']"),
    "2 --set a value out of range": _set("fxlms.step_size=-1", "step_size = -1 is invalid"),
    "2 sweep --grid an unknown keyword": _grid,
    "3 --out is a file": _out(_file, "is a file: name a folder"),
    "3 --out below a file": _out(_below_file, "lies below the file"),
    "3 --out under /proc": _out(lambda tmp: Path("/proc/gear-bench-out"), "cannot be written"),
    "4 --out empty": _empty_out,
    "5 a plugin that raises at import": _plugin,
    "6 a config of a million seeds": _million_seeds,
    "7 run.json a list": _manifest("[1, 2]", "holds a list: expected a JSON object with a 'tasks' list"),
    "7 run.json without tasks": _manifest('{"kind": "run"}', "has no 'tasks' list"),
    "7 run.json truncated": _manifest('{"kind": "run", "tas', "is not readable JSON"),
    "8 config episode out of range": _config(
        "episode: {n_mesh_periods: 1000000000000}\n", "key episode: n_mesh_periods = 1000000000000 is invalid"
    ),
    "8 config unknown controller": _config("controllers: [unknown]\n", "key controllers: unknown controller(s)"),
    "9 fronts --optimum malformed": _optimum,
    "10 gear-identify a missing folder": _identify_case(["/proc/none/path.npz"], "does not exist"),
    "10 gear-identify unwritable path": _identify_case(["/proc/path.npz"], "cannot be written"),
    "10 gear-identify a folder": _identify_case(["TMP"], "is a folder: name a file in it"),
    "10 gear-identify --harmonics=-1": _identify_case(["TMP/p.npz", "--harmonics=-1"], "--harmonics must be"),
    "10 gear-identify --samples 2048": _identify_case(["TMP/p.npz", "--samples", "2048"], "--samples must be"),
    "11 classify --omega step 1e-12": _dynamics_case(["classify", "--omega", "0.3:3.0:1e-12"], "at most 20000"),
    "11 classify --omega step 1e-7": _dynamics_case(["classify", "--omega", "0.3:3.0:1e-7"], "at most 20000"),
    "11 classify --points 1e12": _dynamics_case(
        ["classify", "--omega", "1.05", "--points", "1000000000000"], "--points must be <= 1000000"
    ),
    "11 classify --burn-in-periods 1e12": _dynamics_case(
        ["classify", "--omega", "1.05", "--burn-in-periods", "1000000000000"], "--burn-in-periods must be <="
    ),
    "11 bifurcation --record 1e12": _dynamics_case(
        ["bifurcation", "--omega", "1.05", "--out", "x", "--record", "1000000000000"], "--record must be <="
    ),
    "11 classify --out a file": _dynamics_case(["classify", "--omega", "1.05", "--out", "FILE"], "is a file"),
    "18 gear-bench argparse error first": lambda tmp, f: (_bench("run", "--nosuch"), None, "unrecognized arguments"),
    "18 gear-dynamics argparse error first": lambda tmp, f: (_dynamics("classify"), None, "--omega"),
    "18 gear-identify argparse error first": lambda tmp, f: (_identify("--seed", "x"), None, "--seed must be"),
}


@pytest.mark.parametrize("case", list(USAGE_ERRORS))
def test_usage_error_is_one_line_and_writes_nothing(case, tmp_path, finished, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a case may change folder; nothing may land in the current one
    run, folder, message = USAGE_ERRORS[case](tmp_path, finished)
    before = _files(folder) if folder is not None and folder.exists() else None
    err = _one_line_exit_2(run, capsys)
    assert message in err, err
    if folder is not None:  # nothing written: the folder as it was (or still absent)
        assert (_files(folder) if folder.exists() else None) == before


def test_argparse_error_comes_first(capsys):
    with pytest.raises(SystemExit):
        main(["fronts", "--knob"])
    err = capsys.readouterr().err
    assert err.startswith("gear-bench fronts: error:") and len(err.strip().splitlines()) == 1


def test_gear_identify_taps_match_the_identification():
    import inspect

    from controllers.cli import FIR_TAPS
    from controllers.identification import identify_secondary_path

    assert inspect.signature(identify_secondary_path).parameters["max_taps"].default == FIR_TAPS


# -- output folders ---------------------------------------------------------------------------------------------
def test_each_command_and_mode_has_its_own_default_folder(monkeypatch):
    import gear_bench.cli as cli

    seen = {}
    monkeypatch.setattr(cli, "_execute", lambda a, cfg, out, *rest: seen.setdefault(a.command, []).append(out) or 0)
    common = ["--plugin", PLUGIN, "--reference", "test-zero", "--frequencies", "0.52"]
    for quick in ([], ["--quick"]):
        main(["run", *quick, *common, "--controllers", "test-zero"])
        main(["sweep", *quick, *common, "--controller", "test-feedback", "--grid", "gain=0.1"])
        main(["fronts", *quick, *common, "--controllers", "test-feedback", "--knob", "test-feedback.gain=0.1"])
        main(["claims-scan", *quick, "--scales", "1"])
        main(["scenarios", *quick, "--scenarios", "load-step", "--controllers", "none"])
    folders = [str(p) for outs in seen.values() for p in outs]
    assert len(folders) == 10 and len(set(folders)) == 10, folders
    assert seen["run"] == [Path("gear-bench-results"), Path("gear-bench-results-quick")]


def test_a_quick_run_never_touches_a_full_one(tmp_path, finished, capsys):
    full = _copy_of(finished, tmp_path)
    manifest = json.loads((full / "run.json").read_text())
    manifest["preset"] = "standard"  # as a full run's
    (full / "run.json").write_text(json.dumps(manifest))
    before = _files(full)
    err = _one_line_exit_2(_bench("run", "--quick", "--out", str(full), *BASE, *TWO), capsys)
    assert "holds a standard run" in err and _files(full) == before
    # the report rebuilds the run the folder holds
    quick = _copy_of(finished, tmp_path / "q")
    assert main(["report", str(quick), "--no-progress", "--no-figures"]) == 0
    assert "**Quick run**" in (quick / "report.md").read_text()


def test_tables_and_report_are_written_atomically(tmp_path, finished, monkeypatch):
    from gear_bench.core import cache

    written = []
    real = cache.atomic_write_bytes
    monkeypatch.setattr(
        cache, "atomic_write_bytes", lambda path, data: written.append(Path(path).name) or real(path, data)
    )
    out = _copy_of(finished, tmp_path)
    assert main(["report", str(out), "--no-progress", "--no-figures"]) == 0
    assert {"results.csv", "results.json", "report.md"} <= set(written)


def test_wall_time_covers_the_command(tmp_path, capsys):
    assert main(["run", "--quick", "--out", str(tmp_path / "o"), *BASE, *TWO]) == 0
    err = capsys.readouterr().err
    line = next(ln for ln in err.splitlines() if ln.startswith("wall time"))
    assert "episodes" in line and "tables" in line and "worker(s)" not in line and "1 worker)" in line
    md = (tmp_path / "o" / "report.md").read_text()
    assert "on all cores worker" not in md
    # the summary's headline: one sentence above the table, after what the rig assumes and the episodes
    after = md.split("## Paper rig (seed means)\n", 1)[1].lstrip().split("\n\n")
    assert after[0].startswith("**Paper rig**") and after[1].startswith("Episodes: ")
    assert after[2].startswith("**Best controller at transmission-error change <= 0 dB**")
    assert "Omega = 0.52: " in after[2]


def test_claims_without_their_runs_say_what_they_need(monkeypatch, capsys):
    import gear_bench.cli as cli
    from gear_bench.claims import catalog as claims_mod
    from gear_bench.standard import tables

    monkeypatch.setattr(tables, "load_manifest", lambda out, name: {"tasks": [{"claim_run": "x"}]})
    monkeypatch.setattr(tables, "build_rows", lambda out, manifest: [])
    monkeypatch.setattr(tables, "claims_rows", lambda rows: claims_mod.evaluate_claims(lambda n, f: None))
    cli.print_claims(Path("unused"))
    out = capsys.readouterr().out
    assert "C1   not run (needs fxlms" in out and "NOT evaluated" not in out


# -- faults ---------------------------------------------------------------------------------------------------
def test_killed_worker_is_a_failed_task_and_the_report_is_written(tmp_path, capsys):
    plugin = tmp_path / "kill.py"
    plugin.write_text(KILLING_PLUGIN)
    out = tmp_path / "o"
    argv = ["run", "--quick", "--out", str(out), "--plugin", str(plugin), "--reference", "none"]
    argv += ["--controllers", "test-kill", "--frequencies", "0.52,1.05", "--jobs", "2", "--no-claims"]
    argv += ["--set", f"test-kill.main_pid={os.getpid()}", "--no-progress", "--no-figures"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "a worker process was lost" in err and "FAILED test-kill" in err
    assert (out / "report.md").is_file() and (out / "results.csv").is_file()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_end_with_a_killed_run(tmp_path):
    plugin = tmp_path / "slow.py"
    plugin.write_text(KILLING_PLUGIN)
    argv = ["run", "--quick", "--out", str(tmp_path / "o"), "--plugin", str(plugin), "--reference", "none"]
    argv += ["--controllers", "test-slow", "--frequencies", "0.52,1.05", "--jobs", "2", "--no-claims"]
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-m", "gear_bench.cli", *argv, "--no-progress"], env=env)

    def workers() -> list[int]:
        found = []
        for d in Path("/proc").iterdir():
            if d.name.isdigit():
                try:
                    ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
                except (OSError, IndexError, ValueError):
                    continue
                if ppid == proc.pid:
                    found.append(int(d.name))
        return found

    deadline = time.monotonic() + 300
    while len(workers()) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.5)
    running = workers()
    assert running, "the run started no workers"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 120  # the workers check once a second
    alive = running
    while alive and time.monotonic() < deadline:
        time.sleep(0.5)
        alive = [p for p in alive if Path(f"/proc/{p}").exists() and "Z" not in _state(p)]
    assert not alive, f"workers {alive} outlived the run"


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return "Z"


def _small_identification(cache_dir):
    from controllers.identification import identify_secondary_path
    from gear_env.env import GearVibrationEnv

    env = GearVibrationEnv(excitation_frequency=0.52, burn_in_periods=20)
    return identify_secondary_path(env, n_samples=600, max_taps=64, max_length=32, cache_dir=cache_dir)


def test_unwritable_identification_cache_warns_once_and_goes_on(tmp_path):
    from controllers.identification.identify import _UNWRITABLE, clear_cache

    _UNWRITABLE.clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(2):
            clear_cache()
            sp = _small_identification("/proc/gear-avc-cache")
            assert sp.fir.shape[-1] > 0
    notes = [w for w in caught if "cannot be written" in str(w.message)]
    assert len(notes) == 1, [str(w.message) for w in caught]


def test_damaged_identification_file_is_reported_and_kept(tmp_path):
    from controllers.identification.identify import clear_cache

    clear_cache()
    _small_identification(tmp_path)
    (path,) = tmp_path.glob("secondary_path_*.npz")
    path.write_bytes(path.read_bytes()[:100])
    clear_cache()
    with pytest.warns(RuntimeWarning, match="damaged identification cache file"):
        _small_identification(tmp_path)
    assert path.with_name(path.name + ".damaged").is_file() and path.is_file()  # kept aside, then rewritten


@pytest.mark.parametrize("action, like", [([10**400, 0], [1.0, 0.0]), ([-(10**400), 10**30], [-1.0, 1.0])])
def test_huge_integer_action_acts_like_the_bound(action, like):
    import gymnasium as gym

    import gear_env  # noqa: F401

    results = []
    for a in (action, like):
        env = gym.make("GearVibration-v0", burn_in_periods=20)
        env.reset(seed=1)
        results.append(env.step(a)[0])
    np.testing.assert_array_equal(results[0], results[1])


def test_huge_integer_without_a_bound_names_float64():
    from gear_env.checks import _real_array

    with pytest.raises(ValueError, match="too large for float64"):
        _real_array("initial_state", [10**400], (1,))
