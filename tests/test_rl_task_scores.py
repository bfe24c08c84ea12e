"""``benchmarks/rl_task_scores.py``: the shipped realistic model's score per task at one frequency, and its usage
errors (exit 2 before anything is written)."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from scripts import assert_usage_error, load_script  # noqa: E402

pytest.importorskip("sb3_contrib")


def test_one_frequency_constant_and_passing(tmp_path):
    """At 2.49 the shipped model cancels the constant-speed whine and loses most of it when the speed passes
    through at the run-down's rate (the load the braked train takes off the mesh)."""
    ts = load_script("rl_task_scores")
    assert ts.main(["--frequencies", "2.49", "--rates", "-4.4", "--out", str(tmp_path)]) == 0
    rows = list(csv.DictReader(open(tmp_path / "task_scores.csv")))
    assert [r["frequency"] for r in rows] == ["2.49"] and set(rows[0]) == {"frequency", "constant", "rate -4.4"}
    constant, passing = float(rows[0]["constant"]), float(rows[0]["rate -4.4"])
    assert np.isfinite([constant, passing]).all()
    assert constant < -3.0 and passing > constant + 1.0
    assert "| rate -4.4 |" in (tmp_path / "task_scores.md").read_text()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--model", "nowhere"], "not a model folder"),
        (["--rates", "0"], "give nonzero rates"),
        (["--rates", "500"], "give nonzero rates"),
        (["--frequencies", "50"], "give speeds Omega"),
        (["--rates", "-4.4", "--model", "controllers/rl/models/ars_warm_bands"], "samples synchronously"),
    ],
)
def test_usage_errors_exit_2(args, message, tmp_path):
    import subprocess
    import sys

    from scripts import BENCHMARKS

    assert_usage_error("rl_task_scores", args, tmp_path)
    p = subprocess.run([sys.executable, str(BENCHMARKS / "rl_task_scores.py"), *args, "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)  # fmt: skip
    assert message in p.stderr.splitlines()[-1]
