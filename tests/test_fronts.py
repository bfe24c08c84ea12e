"""Trade-off fronts (gear_bench/fronts/plan.py): the definitions, the knob table, the command and the report."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from gear_bench.cli import main
from gear_bench.fronts import plan as fr
from gear_bench.fronts.report import load_headline

PLUGIN = str(Path(__file__).with_name("bench_plugin_controllers.py"))
BASE = ["--plugin", PLUGIN, "--reference", "test-zero", "--rig", "paper", "--no-progress", "--jobs", "1"]


def _p(name: str, te: float, err: float, knob: str = "k", value=None, unstable: int = 0) -> fr.Point:
    return fr.Point(name, knob, value, 0.52, err, te, n_seeds=3, unstable_n=unstable)


# -- definitions -----------------------------------------------------------------------------------------
def test_front_best_and_unstable_points():
    pts = [_p("a", 0.0, -5.0), _p("a", 2.0, -10.0), _p("a", 1.0, -4.0), _p("a", -1.0, -30.0, unstable=1)]
    assert [(p.te_db, p.error_db) for p in fr.front(pts)] == [(0.0, -5.0), (2.0, -10.0)]
    assert fr.best_at(pts, 0.0).error_db == -5.0  # the unstable -30 dB point never counts
    assert fr.best_at(pts, 3.0).error_db == -10.0
    assert fr.best_at(pts, -0.5) is None


def test_best_prefers_the_knob_setting_over_its_equal_tuned_point():
    tuned = fr.Point("a", fr.TUNED, None, 0.52, -5.0, 0.0, n_seeds=1, tuned=True)
    knob = fr.Point("a", "notch_effort", 0.014, 0.52, -5.0, 0.0, n_seeds=1, tuned=True)
    assert fr.best_at([tuned, knob], 0.0).setting == "notch_effort=0.014, tuned"
    assert tuned.setting == "tuned"


def test_dominance_needs_every_point_beaten():
    a = [_p("a", 0.0, -5.0), _p("a", 3.0, -8.0)]
    b = [_p("b", -1.0, -6.0), _p("b", 2.0, -9.0)]
    assert fr.dominates(b, a) and not fr.dominates(a, b)
    # a point at lower TE than any of B's is not dominated: A offers something B does not
    a_low = [*a, _p("a", -3.0, -1.0)]
    assert not fr.dominates(b, a_low)
    # equal error is not beaten
    assert not fr.dominates([_p("b", 0.0, -5.0), _p("b", 3.0, -8.0)], a)
    # a controller without a stable point has no front and is not dominated
    assert not fr.dominates(b, [_p("c", 5.0, 10.0, unstable=3)])
    dom = fr.dominated_by({"a": a, "b": b, "c": [_p("c", 1.0, 2.0)]})
    assert dom == {"a": ["b"], "b": [], "c": ["a", "b", "none"]}  # c is worse than doing nothing


def test_optimum_envelope_and_gap(tmp_path):
    path = tmp_path / "optimum_front_0.52.csv"
    cols = "te_bound_db,te_change_db,error_change_db,error_all_sensors_change_db,force_rms_N,force_peak_N,harmonics"
    path.write_text(f"{cols}\n0,0.0,-20,-19,900,1500,4\n3,3.0,-25,-24,1100,1700,4\n6,6.02,-32,-30,1500,2100,4\n")
    opt = fr.load_optimum(tmp_path)
    assert list(opt) == [0.52] and fr.load_optimum(path) == opt
    rows = opt[0.52]
    assert fr.optimum_at(rows, 0.0) == -20 and fr.optimum_at(rows, 5.9) == -25
    assert fr.optimum_at(rows, 5.98) == -32  # within the solver's TE tolerance of the bound
    assert math.isnan(fr.optimum_at(rows, -1.0))
    assert fr.optimum_gap(_p("a", 0.5, -14.0), rows) == pytest.approx(6.0)
    assert fr.optimum_gap(_p("a", 0.5, -14.0), rows, te=3.0) == pytest.approx(11.0)
    assert fr.load_optimum(tmp_path / "missing") == {}
    bad = tmp_path / "front.csv"
    bad.write_text(path.read_text())
    with pytest.raises(ValueError, match="optimum_front_<Omega>"):
        fr.load_optimum(bad)


# -- the knob table ---------------------------------------------------------------------------------------
def test_every_knob_applies_to_its_controller_on_its_preset():
    """Each knob value builds its controller on top of the standard preset (a keyword that does not apply raises)."""
    import controllers
    from controllers.presets import preset_frequencies, preset_kwargs
    from gear_bench.core.episodes import STANDARD, make_env

    for name, knobs in fr.KNOBS.items():
        if name == "rl":
            assert knobs == {}
            continue
        for f in preset_frequencies(name):
            env = make_env(STANDARD.spec.with_(frequency=f))
            for knob, values in knobs.items():
                for v in (values[0], values[-1]):
                    kw = preset_kwargs(name, f) | {knob: v}
                    controllers.make(name, env=env, preset=None, **kw)


def test_plan_puts_knob_values_on_the_preset_and_shares_the_tuned_key():
    tasks, manifest = fr.plan_fronts(controllers=["vsmfxlms"], frequencies="0.52", seeds=1, optimum=None, rig="paper")
    by_point = {e["point"]: e for e in manifest["tasks"]}
    tuned, same = by_point["vsmfxlms|tuned|"], by_point["vsmfxlms|notch_effort|0.014"]
    assert same["kwargs"] == {} and same["key"] == tuned["key"]  # the preset's own value: the tuned task
    low = by_point["vsmfxlms|notch_effort|0.002"]
    assert low["kwargs"] == {"notch_effort": 0.002}
    task = next(t for t in tasks if t.key == low["key"])
    cfg = task.config()
    assert cfg["preset"]["kwargs"]["notch_normalised"] == "matrix"  # the preset's other keys stay
    assert len({t.key for t in tasks}) == 1 + 1 + len(fr.EFFORTS) - 1  # reference, tuned, the other values
    with pytest.raises(ValueError, match="unknown controller"):
        fr.plan_fronts(controllers=["no-such"], seeds=1)


# -- the command and the report ------------------------------------------------------------------------------
def test_fronts_command_report_and_headline(tmp_path, capsys):
    out = tmp_path / "f"
    opt = tmp_path / "optimum_front_0.52.csv"
    opt.write_text("te_bound_db,te_change_db,error_change_db\n0,0,-30\n6,6,-40\n")
    argv = ["fronts", "--quick", "--out", str(out), *BASE, "--frequencies", "0.52", "--controllers", "test-feedback"]
    argv += ["--knob", "test-feedback.gain=0.01,0.05,0.2", "--optimum", str(opt)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "best at TE <= +0 dB" in printed and "gap to optimum" in printed
    for name in ("fronts.csv", "fronts.json", "fronts.md", "figures/front_0p52.png"):
        assert (out / name).is_file(), name
    with open(out / "fronts.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["knob"] for r in rows] == ["tuned", "gain", "gain", "gain"]
    # the tuned point of a controller without a preset is the class default gain 0.05
    by_value = {r["value"]: r for r in rows}
    assert by_value[""]["error_change_db"] == by_value["0.05"]["error_change_db"]
    data = json.loads((out / "fronts.json").read_text())
    best = data["best"][0]
    pts = [r for r in rows if float(r["te_change_db"]) <= 0.0]
    if pts:
        assert best["best_0"]["error_change_db"] == pytest.approx(min(float(r["error_change_db"]) for r in pts))
        assert best["optimum_gap_0"] == pytest.approx(best["best_0"]["error_change_db"] + 30)
    else:
        assert best["best_0"] is None
    # the run's report in the same folder heads its summary with the best point
    assert (
        main(
            [
                "run",
                "--quick",
                "--out",
                str(out),
                *BASE,
                "--controllers",
                "test-feedback",
                "--no-claims",
                "--frequencies",
                "0.52",
                "--no-figures",
            ]
        )
        == 0
    )
    report = (out / "report.md").read_text()
    assert "best RMS dB at DTE <= 0 (fronts)" in report
    with open(out / "results.csv") as fh:
        assert not any("fronts" in c for c in next(csv.reader(fh)))  # results.csv unchanged
    assert load_headline(out)[("test-feedback", 0.52)] == best["best_0"]
    assert main(["report", str(out), "--no-progress", "--no-figures"]) == 0


def test_tuned_point_is_per_frequency(tmp_path):
    """A knob value equal to the preset at one frequency is the tuned point there only."""
    out = tmp_path / "vf"
    argv = ["fronts", "--quick", "--out", str(out), "--no-progress", "--no-figures", "--jobs", "1"]
    argv += ["--controllers", "velocity-feedback", "--knob", "velocity-feedback.gain=30000,300000"]
    assert main([*argv, "--frequencies", "0.52,2.49", "--optimum", "none"]) == 0
    with open(out / "fronts.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r["knob"] == "gain"]
    assert {r["rig"] for r in rows} == {"paper", "realistic"}  # both rigs by default
    tuned = {(r["frequency"], float(r["value"])): r["tuned"] for r in rows if r["rig"] == "paper"}
    real = {(r["frequency"], float(r["value"])): r["tuned"] for r in rows if r["rig"] == "realistic"}
    # on the realistic rig a knob value is the tuned point where it equals that rig's preset
    from controllers.presets import preset_kwargs

    gains = {f: preset_kwargs("velocity-feedback", float(f), "realistic")["gain"] for f in ("0.52", "2.49")}
    assert real == {(f, v): str(v == gains[f]) for f, v in real}
    assert tuned == {
        ("0.52", 3e4): "True",
        ("0.52", 3e5): "False",
        ("2.49", 3e4): "False",
        ("2.49", 3e5): "True",
    }


def test_fronts_bad_arguments(tmp_path, capsys):
    for extra, msg in (
        (["--knob", "gain=1,2"], "CONTROLLER.KEY"),
        (["--optimum", str(tmp_path / "x.csv")], None),
    ):
        argv = ["fronts", "--quick", "--out", str(tmp_path), *BASE, "--controllers", "test-feedback", *extra]
        if msg is None:
            (tmp_path / "x.csv").write_text("a\n1\n")
            argv += ["--frequencies", "0.52"]
            msg = "optimum_front_<Omega>"
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        assert msg in capsys.readouterr().err


def test_the_default_optimum_is_package_data_and_loads():
    """`gear-bench fronts` draws the 0.52 optimum after a plain install: the CSV is inside the package."""
    import gear_bench
    from gear_bench.fronts.plan import DEFAULT_OPTIMUM, load_optimum

    assert DEFAULT_OPTIMUM.is_relative_to(Path(gear_bench.__file__).resolve().parent)
    rows = load_optimum(DEFAULT_OPTIMUM)[0.52]
    assert len(rows) >= 3 and all(math.isfinite(r["error_change_db"]) for r in rows)


# -- the two rigs -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("value", ["lab", "paper,lab"])
def test_bad_rig_is_refused(value, tmp_path, capsys):
    with pytest.raises(ValueError, match="choose all, paper or realistic"):
        fr.plan_fronts(controllers=["fxlms"], seeds=1, rig=value)
    with pytest.raises(SystemExit) as exc:
        main(["fronts", "--rig", value, "--out", str(tmp_path / "o"), "--no-progress"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "choose all, paper or realistic" in err[0]
    assert not (tmp_path / "o").exists()


def test_plan_runs_the_knobs_on_each_rig_with_its_preset():
    from controllers.presets import preset_kwargs

    real_effort = preset_kwargs("vsmfxlms", 0.52, "realistic")["notch_effort"]
    paper_effort = preset_kwargs("vsmfxlms", 0.52)["notch_effort"]
    knobs = {"vsmfxlms": {"notch_effort": sorted({real_effort, paper_effort, 0.002})}}
    tasks, manifest = fr.plan_fronts(controllers=["vsmfxlms"], knobs=knobs, frequencies="0.52", seeds=1, optimum=None)
    assert manifest["rigs"] == ["paper", "realistic"] and set(manifest["rig_specs"]) == {"paper", "realistic"}
    real = {e["point"]: e for e in manifest["tasks"] if e["rig"] == "realistic"}
    paper = {e["point"]: e for e in manifest["tasks"] if e["rig"] == "paper"}
    assert set(real) == set(paper) and all(real[p]["key"] != paper[p]["key"] for p in real)
    # the value of each rig's own preset is that rig's tuned point
    assert real[f"vsmfxlms|notch_effort|{real_effort!r}"]["key"] == real["vsmfxlms|tuned|"]["key"]
    assert paper[f"vsmfxlms|notch_effort|{paper_effort!r}"]["key"] == paper["vsmfxlms|tuned|"]["key"]
    task = next(t for t in tasks if t.key == real["vsmfxlms|notch_effort|0.002"]["key"])
    assert task.spec.rig == "realistic" and task.preset == "realistic"
    assert task.config()["preset"]["kwargs"]["error_sensors"] == ["ahy1", "ahy2"]
    only = fr.plan_fronts(controllers=["vsmfxlms"], frequencies="0.52", seeds=1, optimum=None, rig="realistic")[1]
    assert {e["rig"] for e in only["tasks"]} == {"realistic"}


def test_realistic_optimum_reads_the_housing_rows(tmp_path):
    (tmp_path / "optimum_front_0.52.csv").write_text("te_bound_db,te_change_db,error_change_db\n0,0,-30\n")
    (tmp_path / "optimum_realistic_0.52.csv").write_text(
        "objective,actuator,te_change_db,housing_orders_change_db,y1_change_db\n"
        "housing,piezo,-0.03,-17.2,-2.3\ny1,piezo,0.0,3.6,-40\nhousing,ideal,0.0,-18.6,-0.3\n"
    )
    assert fr.load_rig_optimum(tmp_path, "paper")[0.52][0]["error_change_db"] == -30.0
    # the rig's actuator's row of the housing objective
    assert fr.load_rig_optimum(tmp_path, "realistic") == {0.52: [{"te_change_db": -0.03, "error_change_db": -17.2}]}
    committed = fr.load_rig_optimum(fr.DEFAULT_OPTIMUM, "realistic")[0.52]
    assert len(committed) == 1 and committed[0]["error_change_db"] < -10.0
    assert fr.load_rig_optimum(tmp_path / "optimum_front_0.52.csv", "realistic") == {}  # a file is the paper's
    (tmp_path / "optimum_realistic_0.52.csv").write_text("objective,te_change_db\nhousing,0\n")
    with pytest.raises(ValueError, match="housing_orders_change_db"):
        fr.load_rig_optimum(tmp_path, "realistic")


def test_fronts_on_both_rigs_score_each_on_its_headline(tmp_path):
    out = tmp_path / "both"
    argv = ["fronts", "--quick", "--out", str(out), "--plugin", PLUGIN, "--reference", "test-zero"]
    argv += ["--no-progress", "--jobs", "1", "--frequencies", "0.52", "--controllers", "test-feedback"]
    argv += ["--knob", "test-feedback.gain=0.01,0.2", "--optimum", "none"]
    assert main(argv) == 0
    with open(out / "fronts.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["rig"] for r in rows] == ["paper"] * 3 + ["realistic"] * 3
    # each point's error is its rig's headline: y1 on the paper rig, the housing at mesh orders 1-3 on the other
    import numpy as np

    from gear_bench.standard.tables import load_rows

    manifest, results = load_rows(out, "fronts_manifest.json")
    for rig, column in (("paper", "rms_reduction_db"), ("realistic", "housing_acc_orders_change_db")):
        entry = next(e for e in manifest["tasks"] if e["rig"] == rig and e["point"] == "test-feedback|gain|0.2")
        res = next(r for e, r in zip(manifest["tasks"], results, strict=True) if e is entry)
        row = next(r for r in rows if r["rig"] == rig and r["value"] == "0.2")
        assert float(row["error_change_db"]) == pytest.approx(float(res[column])), rig
        assert np.isfinite(float(res[column]))
    md = (out / "fronts.md").read_text()
    assert md.index("## Paper rig: Omega = 0.52") < md.index("## Realistic rig: Omega = 0.52")
    assert "housing acceleration at mesh orders 1-3" in md
    assert (out / "figures" / "front_0p52.png").is_file() and (out / "figures" / "front_realistic_0p52.png").is_file()
    data = json.loads((out / "fronts.json").read_text())
    assert {r["rig"] for r in data["best"]} == {"paper", "realistic"}
    paper_best = next(r for r in data["best"] if r["rig"] == "paper")
    assert load_headline(out) == {("test-feedback", 0.52): paper_best["best_0"]}  # the run's summary: paper rig


def test_the_gain_margin_knob_turns_the_rule_on_where_the_preset_has_a_fixed_gain():
    from gear_bench.fronts.plan import KNOBS, _points_of

    knobs = {"velocity_gain_margin": KNOBS["vsmfxlms+vfb"]["velocity_gain_margin"][:2]}
    real = _points_of("vsmfxlms+vfb", knobs, 0.52, "realistic")  # preset: a fixed gain of 3000 N s/m
    assert [kw for k, _, kw in real if k == "velocity_gain_margin"] == [
        {"velocity_gain_margin": 2.0, "velocity_gain": "auto"},
        {"velocity_gain_margin": 4.0, "velocity_gain": "auto"},
    ]
    paper = _points_of("vsmfxlms+vfb", knobs, 0.52, "standard")  # preset: the rule itself
    assert [kw for k, _, kw in paper if k == "velocity_gain_margin"] == [
        {"velocity_gain_margin": 2.0},
        {"velocity_gain_margin": 4.0},
    ]
