"""``benchmarks/tune_controllers.py``: ``--controllers`` runs only the named grids; usage errors are one line;
``--rig realistic`` tunes on the realistic rig's episodes with its housing objective.

The grid runs themselves are benchmark runs (minutes); here the episode and scoring functions are
replaced by stand-ins so that only the selection of what is run is checked, and the objective is
checked on one setting of a short episode.
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "benchmarks" / "tune_controllers.py"


def _load():
    spec = importlib.util.spec_from_file_location("tune_controllers_under_test", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def tuner(monkeypatch):
    """The script with stand-in episodes: ``score`` records the controller names it is asked for."""
    import controllers
    from gear_bench.core import episodes, metrics

    module = _load()
    scored: list[str] = []

    def fake_score(name, kw, env, spec, refs):
        scored.append(name)
        return {
            "controller": name,
            "kwargs": kw,
            "error_db": -1.0,
            "te_db": 0.0,
            "unstable": False,
            "error_db_per_seed": [-1.0],
            "unstable_seeds": 0,
        }

    monkeypatch.setattr(module, "score", fake_score)
    monkeypatch.setattr(episodes, "make_env", lambda spec: None)
    monkeypatch.setattr(controllers, "make", lambda *a, **k: None)
    monkeypatch.setattr(controllers, "run_episode", lambda *a, **k: None)
    monkeypatch.setattr(metrics, "episode_stats", lambda *a, **k: {})
    return module, scored


def test_named_controllers_only(tuner):
    module, scored = tuner
    rows = module.tune_frequency(1.05, 0.5, (0,), ("fxlms", "vsmfxlms"))
    assert set(scored) == {"fxlms", "vsmfxlms"}
    grid = module.grids(1.05, None)
    assert len(rows) == len(grid["fxlms"]) + len(grid["vsmfxlms"])


def test_velocity_feedback_grid_runs_for_its_gain_candidates_but_is_not_reported(tuner):
    module, scored = tuner
    rows = module.tune_frequency(2.49, 0.5, (0,), ("vsmfxlms+vfb",))
    assert "velocity-feedback" in scored  # the gain candidates of vsmfxlms+vfb come from its best gain
    assert {r["controller"] for r in rows} == {"vsmfxlms+vfb"}


def test_every_grid_without_a_selection(tuner):
    module, scored = tuner
    module.tune_frequency(0.52, 0.5, (0,))
    assert set(scored) == set(module.grids(0.52, None))


@pytest.mark.parametrize(
    "args, word",
    [
        (["--controllers", "fxlms", "lms"], "'lms'"),
        (["--frequencies", "1.2"], "[1.2]"),
        (["--rig", "bench"], "'bench'"),
        (["--rig", "realistic", "--controllers", "lms"], "'lms'"),
    ],
)
def test_usage_error_is_one_line_exit_2_nothing_written(tmp_path, args, word):
    out = tmp_path / "tune.json"
    p = subprocess.run(
        [sys.executable, str(SCRIPT), *args, "--json", str(out)], capture_output=True, text=True, cwd=ROOT
    )
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], p.stderr
    assert not out.exists() and p.stdout == ""


@pytest.fixture
def rig_tuner(monkeypatch):
    """The script with stand-in episodes whose ``score`` records the rig of the episode and the settings."""
    import controllers
    from gear_bench.core import episodes, metrics

    module = _load()
    seen: list[tuple[str, str, dict]] = []

    def fake_score(name, kw, env, spec, refs):
        seen.append((spec.rig, name, kw))
        return {"controller": name, "kwargs": kw, "error_db": -1.0, "te_db": 0.0, "unstable": False}

    monkeypatch.setattr(module, "score", fake_score)
    monkeypatch.setattr(module, "progress", lambda omega, row: None)
    monkeypatch.setattr(episodes, "make_env", lambda spec: None)
    monkeypatch.setattr(controllers, "make", lambda *a, **k: None)
    monkeypatch.setattr(controllers, "run_episode", lambda *a, **k: None)
    monkeypatch.setattr(metrics, "episode_stats", lambda *a, **k: {})
    return module, seen


def test_realistic_rig_runs_its_episodes_and_its_grids(rig_tuner):
    module, seen = rig_tuner
    rows = module.tune_frequency(0.52, 0.5, (0,), ("fxlms", "vsmfxlms+vfb"), "realistic")
    assert {r for r, _, _ in seen} == {"realistic"}
    filters = [kw for _, name, kw in seen if name != "velocity-feedback"]
    assert filters and all(kw["error_sensors"] == ["ahy1", "ahy2"] for kw in filters)  # the housing accelerometers
    assert len(rows) == len(module.grids(0.52, None, "realistic")["fxlms"]) + len(
        module.grids(0.52, module.REALISTIC_VFB_GAINS[0], "realistic")["vsmfxlms+vfb"]  # every gain ties: the first
    )
    seen.clear()
    module.tune_frequency(0.52, 0.5, (0,), ("fxlms",))  # the paper rig keeps its episodes and grids
    assert {r for r, _, _ in seen} == {"paper"} and [kw for *_, kw in seen] == module.grids(0.52, None)["fxlms"]


def test_paper_grids_do_not_depend_on_the_realistic_option():
    module = _load()
    for omega in (0.52, 1.05, 2.49):
        assert module.grids(omega, 1e5) == module.grids(omega, 1e5, "paper")
        assert module.grids(omega, 1e5, "realistic") != module.grids(omega, 1e5)


def _row(error_db, te_db=0.0, mount=None, unstable=False):
    row = {"error_db": error_db, "te_db": te_db, "unstable": unstable, "kwargs": {"gain": error_db}}
    if mount is not None:
        row["mount_force_rms_change_db"] = mount
    return row


def test_pick_keeps_the_mount_force_on_the_realistic_rig_and_the_least_increase_of_velocity_feedback():
    module = _load()
    # a realistic row that raises the mount force is not admissible; paper rows (no mount column) are as before
    rows = [_row(-10.0, mount=3.0), _row(-4.0, mount=-1.0)]
    assert module.pick(rows, 0.5)["error_db"] == -4.0
    assert module.pick([_row(-10.0), _row(-4.0)], 0.5)["error_db"] == -10.0
    # no gain lowers the housing: the smallest increase within the TE tolerance, marked; else nothing
    raising = [_row(4.0, mount=4.0), _row(0.3, mount=0.2), _row(0.1, te_db=2.0, mount=0.0)]
    best = module.pick(raising, 0.5, True, least_increase=True)
    assert best["error_db"] == 0.3 and best["least_increase"]
    assert module.pick(raising, 0.5, True) is None


def test_realistic_table_is_printed_under_its_preset_name(rig_tuner, monkeypatch, capsys):
    module, _ = rig_tuner

    def fake_tune(omega, te_tol, seeds, names, rig):
        kw = {"gain": 1e3}
        row = dict(_row(0.4, mount=0.1), controller="velocity-feedback", kwargs=kw, omega=omega)
        row.update(control_rms_N=1.0, saturation=0.0, convergence_periods=0.0, error_db_per_seed=[0.4])
        row.update(housing_acc_rms_change_db=0.2, demand_slew_peak_N_per_s=1e6)
        return [row]

    monkeypatch.setattr(module, "tune_frequency", fake_tune)
    monkeypatch.setattr(sys, "argv", ["tune_controllers.py", "--rig", "realistic", "--frequencies", "0.52"])
    module.main()
    out = capsys.readouterr().out
    assert "PRESETS['realistic'] =" in out and "least increase" in out


def test_the_objective_is_the_rigs_headline_on_one_setting_of_a_short_episode():
    import controllers
    from gear_bench.core import metrics
    from gear_bench.core.episodes import STANDARD, make_env, rig_spec

    module = _load()
    for rig, column in (("paper", "rms_reduction_db"), ("realistic", "housing_acc_orders_change_db")):
        spec = rig_spec(STANDARD.spec, rig).with_(frequency=0.52, n_mesh_periods=8)
        env = make_env(spec)
        ref = metrics.episode_stats(
            controllers.run_episode(controllers.make("none", env=env), env, spec.n_samples, 0), env, spec
        )
        row = module.score("velocity-feedback", {"gain": 3e4}, env, spec, {0: ref})
        c = controllers.make("velocity-feedback", env=env, preset=None, gain=3e4)
        cmp = metrics.compare(metrics.episode_stats(controllers.run_episode(c, env, spec.n_samples, 0), env, spec), ref)
        assert row["error_db"] == pytest.approx(cmp[column]) and math.isfinite(row["error_db"])
        assert ("mount_force_rms_change_db" in row) == (rig == "realistic")
        env.close()


def test_every_realistic_preset_builds_on_the_realistic_rig():
    import controllers
    from controllers.presets import PRESETS
    from gear_bench.core.episodes import STANDARD, make_env, rig_spec

    module = _load()
    for f in (0.52, 1.05, 2.49):
        env = make_env(rig_spec(STANDARD.spec, "realistic").with_(frequency=f))
        for name, table in PRESETS["realistic"].items():
            kw = table[f] if f in table else table[None]  # None: one setting for every speed (tracking)
            if name != "velocity-feedback":  # the filters adapt on the housing, identified without slew distortion
                assert kw["error_sensors"] == list(module.REALISTIC_ERROR_SENSORS), (name, f)
                assert kw["identification"] == module.REALISTIC_IDENTIFICATION, (name, f)
            c = controllers.make(name, env=env)  # the rig's default preset
            assert c.n_actions == 2, (name, f)
            if name != "velocity-feedback":
                assert tuple(c.error_sensors) == module.REALISTIC_ERROR_SENSORS, (name, f)
        env.close()
