"""What bounds re-convergence after a load step or a bearing change on the paper rig.

    python benchmarks/reconvergence.py [--seeds 3] [--jobs 2] [--out benchmarks/results/reconvergence]

The scenario set's ``load-step`` (F0 +50 % at mesh period 200, back at 400) and ``bearing-change`` (pinion
bearing -20 % at 200), at Omega 0.52, are scored by their re-convergence (the target: 50 mesh periods). The
script runs both on the paper rig (``gear-bench scenarios --rig paper``) with velocity feedback, ``notch-fxlms``
and ``vsmfxlms+vfb`` at their presets, and the variants of ``benchmarks/reconvergence_variants.py``:
``notch-fxlms`` at the step sizes 0.002-0.006 around its preset's 0.003 (NLMS), alone and with
``vsmfxlms+vfb``'s inner velocity feedback. For each run it splits the scored signal ``y1`` into

- the **mesh-order part**: ``y1`` minus its moving average over one mesh period (the lines the filters act
  on), and
- the **slow part**: that moving average, the drive's own transient after the step,

and gives the re-convergence of ``y1`` (the scenario benchmark's metric,
:func:`gear_bench.scenarios.metrics.reconvergence_periods`: mesh periods from the change until every
5-period window stays within 1 dB of the new steady value) and of the mesh-order part. After the first
load step it fits the slow part with a damped cosine ``A exp(-t / tau) cos(2 pi t / T + phi) + c`` and gives
``T`` and ``tau`` in mesh periods.

Writes ``reconvergence.csv`` (one row per run), ``reconvergence.md`` (per controller and scenario: the seed
means of the error change, the largest re-convergence over the seeds, the slow mode of seed 0) into
``--out``; the episodes go to ``--out``/``runs``. Exit 2 on a bad argument, 1 when a run failed.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import shlex
import sys
from pathlib import Path

import numpy as np

SCENARIOS = ("load-step", "bearing-change")
VARIANTS = Path(__file__).resolve().with_name("reconvergence_variants.py")
BASE = ("velocity-feedback", "notch-fxlms", "vsmfxlms+vfb")
OMEGA = 0.52  # the speed of both scenarios (gear_bench.scenarios.catalog)


def controller_names() -> list[str]:
    """The controllers the script runs: :data:`BASE` and the variants of ``reconvergence_variants.py``."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("reconvergence_variants", VARIANTS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    steps = [f"{s:g}" for s in module.STEPS]
    return [*BASE, *(f"notch-fxlms@{s}" for s in steps), *(f"notch-fxlms+vfb@{s}" for s in steps)]


def split_slow(e: np.ndarray, samples_per_mesh: int) -> tuple[np.ndarray, np.ndarray]:
    """``(mesh-order part, slow part)`` of ``e``: the slow part is the centred moving average over one mesh
    period, which passes a motion 10 mesh periods long with a gain of 0.98 and takes out every mesh order."""
    slow = np.convolve(e, np.ones(samples_per_mesh) / samples_per_mesh, mode="same")
    return e - slow, slow


def slow_mode(slow: np.ndarray, samples_per_mesh: int, start: float, stop: float) -> tuple[float, float]:
    """``(T, tau)`` in mesh periods of the damped cosine fitted to ``slow`` between mesh periods ``start``+2 and
    ``stop``-2 (NaN when the fit fails)."""
    from scipy.optimize import curve_fit

    t = np.arange(slow.shape[0]) / samples_per_mesh
    sel = (t > start + 2.0) & (t < stop - 2.0)
    tt, y = t[sel] - start, slow[sel]

    def damped(t, a, tau, period, phase, c):
        return a * np.exp(-t / tau) * np.cos(2.0 * np.pi * t / period + phase) + c

    peak = float(np.max(np.abs(y - y.mean()))) or 1.0
    try:
        p, _ = curve_fit(damped, tt, y, p0=[peak, 40.0, 10.0, 0.0, 0.0], maxfev=20000)
    except RuntimeError:
        return math.nan, math.nan
    return float(abs(p[2])), float(abs(p[1]))


def _rows(folder: Path) -> list[dict]:
    from gear_bench.core.cache import check_entry, load_arrays
    from gear_bench.scenarios.metrics import episode_of, reconvergence_periods, score_signal

    manifest = json.loads((folder / "scenarios_run.json").read_text())
    infos = manifest["scenarios"]["paper"]
    out = []
    for r in json.loads((folder / "scenarios.json").read_text()):
        if r["status"] != "ok" or r["role"] != "main" or r["scenario"] not in SCENARIOS:
            continue
        res, arr = check_entry(folder / "cache", r["key"]).result, load_arrays(folder / "cache", r["key"])
        episode = episode_of(res["config"]["episode"])
        spm, periods = int(round(episode.samples_per_mesh_period)), episode.n_mesh_periods
        info = infos[r["scenario"]]
        changes, window = [float(c) for c in info["changes"]], int(info["window_periods"])
        e = score_signal(arr, "paper")
        lines, slow = split_slow(e, spm)
        total = reconvergence_periods(e, changes, window, spm, periods)
        orders = reconvergence_periods(lines, changes, window, spm, periods)
        bounds = [*changes, float(periods)]
        period, tau = slow_mode(slow, spm, bounds[0], bounds[1])
        row = dict(scenario=r["scenario"], label=r["label"], seed=int(r["seed"]))
        row.update(error_db=round(r["error_change_db"], 3), te_db=round(r["te_change_db"], 3))
        for i, (a, b) in enumerate(zip(total, orders, strict=True)):
            row[f"reconv_{i + 1}"], row[f"reconv_lines_{i + 1}"] = a, b
        row.update(slow_period=round(period, 2), slow_tau=round(tau, 1))
        out.append(row)
    return out


def _fmt(values: list[float]) -> str:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return "/".join(f"{v:.0f}" for v in finite) if finite else "-"


def _summary(rows: list[dict], command: str) -> str:
    lines = [
        "# Re-convergence on the paper rig: the filters' lines and the drive's transient",
        "",
        f"`{command}`",
        "",
        "Omega 0.52, scored on `y1`. `error dB` / `TE dB`: seed means of the scenario's change against the",
        "uncontrolled run. Re-convergence (mesh periods, the largest over the seeds, after each change): of `y1`",
        "(the scenario benchmark's) and of its mesh-order part (`y1` minus its one-mesh-period moving average).",
        "`slow mode`: the damped cosine fitted to the moving average after the first load step (seed 0):",
        "period `T` and decay time `tau`, mesh periods.",
        "",
        "| scenario | controller | error dB | TE dB | re-conv. `y1` | re-conv. mesh orders | slow mode T / tau |",
        "|---|---|---|---|---|---|---|",
    ]
    for scenario in SCENARIOS:
        labels = list(dict.fromkeys(r["label"] for r in rows if r["scenario"] == scenario))
        for lab in labels:
            sel = [r for r in rows if r["scenario"] == scenario and r["label"] == lab]
            n = sum(1 for k in sel[0] if k.startswith("reconv_lines_"))
            total = [max(r[f"reconv_{i + 1}"] for r in sel) for i in range(n)]
            orders = [max(r[f"reconv_lines_{i + 1}"] for r in sel) for i in range(n)]
            mode = "-"
            if scenario == "load-step":
                s0 = next((r for r in sel if r["seed"] == 0), sel[0])
                mode = f"{s0['slow_period']:.1f} / {s0['slow_tau']:.0f}"
            err = float(np.mean([r["error_db"] for r in sel]))
            te = float(np.mean([r["te_db"] for r in sel]))
            lines.append(f"| {scenario} | {lab} | {err:+.1f} | {te:+.1f} | {_fmt(total)} | {_fmt(orders)} | {mode} |")
    lines += ["", _mode_note(rows)]
    return "\n".join(lines) + "\n"


def _mode_note(rows: list[dict]) -> str:
    """The slow mode in Hz beside the lowest natural frequency of the gear's linear limit."""
    from gear_env.analysis.linear import natural_frequencies
    from gear_env.rig import operating_point

    f_mesh = operating_point(OMEGA)[0]
    periods = [r["slow_period"] for r in rows if r["scenario"] == "load-step" and math.isfinite(r["slow_period"])]
    f_slow = f_mesh / float(np.median(periods))
    return (
        f"At Omega {OMEGA:g} the mesh frequency is {f_mesh:.0f} Hz, so the slow mode (median T over the runs) is at "
        f"{f_slow:.0f} Hz; the lowest natural frequency of the gear's linear limit "
        f"(`gear_env.analysis.linear.natural_frequencies`) is {natural_frequencies()[0]:.0f} Hz."
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 (default 3)")
    p.add_argument("--jobs", type=int, default=2, help="parallel workers (default 2)")
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/reconvergence"))
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error(f"--seeds {args.seeds}: give at least 1")
    if args.jobs < 1:
        p.error(f"--jobs {args.jobs}: give at least 1")
    from gear_bench.cli import main as bench_main

    runs = args.out / "runs"
    code = bench_main(
        ["scenarios", "--rig", "paper", "--scenarios", ",".join(SCENARIOS), "--plugin", str(VARIANTS),
         "--controllers", ",".join(controller_names()), "--seeds", ",".join(map(str, range(args.seeds))),
         "--jobs", str(args.jobs), "--no-figures", "--no-progress", "--out", str(runs)]
    )  # fmt: skip
    if code != 0:
        print(f"reconvergence: gear-bench scenarios exited {code}", file=sys.stderr)
        return 1
    rows = _rows(runs)
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "reconvergence.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
        w.writeheader()
        w.writerows(rows)
    command = "python benchmarks/reconvergence.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    (args.out / "reconvergence.md").write_text(_summary(rows, command.strip()))
    print((args.out / "reconvergence.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
