"""The claims against the displacement scale b_c (gear_bench/claims/scan.py): plan, command, report column."""

from __future__ import annotations

import csv
import json

import pytest

from gear_bench.claims import catalog as claims_mod
from gear_bench.claims import scan as cs
from gear_bench.cli import main
from gear_bench.standard.plan import plan_run


def test_parse_scales():
    assert cs.parse_scales("1, 3,10") == (1.0, 3.0, 10.0)
    assert cs.parse_scales([5, 20.0]) == (5.0, 20.0)
    for bad, msg in (("", "no scale"), ("0", "invalid"), ("1,1", "twice"), ("x", "not a number"), ([True], "invalid")):
        with pytest.raises(ValueError, match=msg):
            cs.parse_scales(bad)


def test_plan_runs_the_claim_tasks_at_each_scale():
    tasks, manifest = cs.plan_claims_scan(scales="1,10", seeds=1)
    std, _ = plan_run(controllers=["none"], seeds=1, claims=True, frequencies=claims_mod.ALL, rig="paper")
    at = {b: {e["key"] for e in manifest["tasks"] if e["scale_um"] == b} for b in (1.0, 10.0)}
    assert at[1.0] == {t.key for t in std}  # the standard scale: the very tasks (and cache) of gear-bench run
    assert not at[1.0] & at[10.0]
    n_claim = len(claims_mod.claim_tasks_needed())
    assert len(at[10.0]) == n_claim + len(claims_mod.ALL)  # the claim runs and one reference per frequency
    t10 = next(t for t in tasks if t.key in at[10.0])
    assert t10.config()["gear_params"]["displacement_scale"] == 1e-5  # as typed: the same key as a run's
    assert manifest["kind"] == "claims-scan" and manifest["scales_um"] == [1.0, 10.0]
    # a user's other gear parameters stay
    _, m = cs.plan_claims_scan(scales="3", seeds=1, episode={"params": {"bearing": {"stiffness": 6e8}}})
    assert m["spec"]["params"] == {"bearing": {"stiffness": 6e8}}


def test_reproduced_at_text():
    v = {1.0: "not reproduced", 3.0: "reproduced", 5.0: "reproduced"}
    assert cs._at([1.0, 3.0, 5.0], v) == "at 3, 5 um"
    v = {1.0: "not reproduced", 100.0: "not evaluated"}
    assert cs._at([1.0, 100.0], v) == "at no scale of 1-100 um (not evaluated at 100 um)"


def test_claims_scan_command_and_report_column(tmp_path, capsys):
    out = tmp_path / "scan"
    base = ["--quick", "--out", str(out), "--no-progress", "--no-figures", "--jobs", "2"]
    assert main(["claims-scan", "--scales", "1,10", *base]) in (0, 1)
    printed = capsys.readouterr().out
    assert "C10" in printed
    with open(out / "claims_scan.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(claims_mod.CLAIMS) * 2
    scan = {(r["claim"], r["scale_um"]): r for r in rows}
    md = (out / "claims_scan.md").read_text()
    assert "gear-bench claims-scan --scales 1,10" in md and "Not reproduced at any scale" in md
    # the run at 10 um in the same folder reuses the scan's cache and judges the claims alike
    ep = json.dumps({"displacement_scale": 1e-5})
    assert main(["run", "--rig", "paper", "--controllers", "none", "--claims", "--episode", f"params={ep}", *base]) in (
        0,
        1,
    )
    assert "(0 computed," in capsys.readouterr().err
    report = (out / "report.md").read_text()
    assert "reproduced at b_c =" in report
    at = cs.reproduced_at(out)
    for c in claims_mod.CLAIMS:
        row = scan[(c.id, "10")]
        line = next(x for x in report.splitlines() if x.startswith(f"| **{c.id}** "))
        assert row["numbers"] in line and f"**{row['verdict']}**" in line and at[c.id] in line
    with pytest.raises(SystemExit) as exc:
        main(["claims-scan", "--frequencies", "0.52", *base])
    assert exc.value.code == 2 and "drop --frequencies" in capsys.readouterr().err
