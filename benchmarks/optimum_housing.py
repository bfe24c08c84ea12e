"""The realistic rig's yardstick: the best periodic force for the housing at one frequency, checked in the env.

For each case the best periodic force (harmonics 1..H of the force each actuator applies,
both actuators) is solved by shooting on the realistic rig's plant with its housing
(:mod:`gear_bench.optimum_housing`), under the force limit, the slew limit of the piezo's
amplifier and the TE bound (0 dB: the TE RMS not raised), then commanded as a harmonic waveform
of the measured mesh phase in the env on :func:`gear_env.rig.realistic_rig` (100 kHz, one sample
of latency, the actuator's lag and slew limit; the latency and the lag compensated in phase)
for ``--periods`` mesh periods, ramped in over ``--ramp-periods``, and scored over the last
quarter against the same episode without force. Cases (``objective / actuator``):

- ``housing / piezo``: the housing acceleration at mesh orders 1-3, the four channels
  ``ahx1 .. ahy2`` pooled: the yardstick of the realistic table;
- ``housing_y / piezo``: the same on the error sensors ``ahy1, ahy2`` only;
- ``y1 / piezo``: the shaft probe ``y1`` (the paper's objective), measured on the housing;
- ``housing / ideal``, ``housing_y / ideal``, ``y1 / ideal``: the same without the slew
  limit and the lag (the amplifier ideal; the rate and the latency stay);
- ``housing_y / ideal`` without the TE bound: what the bound costs.

The TE bound is 0 dB (the TE RMS not raised) but in the last case.

Writes ``optimum_realistic_<f>.csv`` to ``--csv-out`` (the package data, read by
:func:`gear_bench.optimum_housing.realistic_optimum_row`) and the JSON (coefficients,
shooting values, solve times) and a Markdown table to ``--out``.

Run: ``PYTHONPATH=$PWD python benchmarks/optimum_housing.py [--frequency 0.52] [--force-harmonics 8]``
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from gear_bench.optimum import solve_optimum, uncontrolled_orbit
from gear_bench.optimum_housing import (
    OPTIMUM_FREQUENCY,
    SHOOTING_SAMPLES,
    HousingPlant,
    orbit_changes,
    realistic_check,
    realistic_optimum_path,
    write_rows,
)
from gear_env.rig import realistic_rig

CASES = (  # objective, actuator, TE bound (dB; inf: none)
    ("housing", "piezo", 0.0),
    ("housing_y", "piezo", 0.0),
    ("y1", "piezo", 0.0),
    ("housing", "ideal", 0.0),
    ("housing_y", "ideal", 0.0),
    ("y1", "ideal", 0.0),
    ("housing_y", "ideal", math.inf),
)
IDEAL = {"actuator_bandwidth": 0.0, "actuator_slew_rate": 0.0}
DEFAULT_CSV = realistic_optimum_path().parent
COLUMNS = (
    "housing_orders_change_db",
    "housing_order1_change_db",
    "housing_order2_change_db",
    "housing_order3_change_db",
    "housing_acc_rms_change_db",
    "housing_orders_continuous_change_db",
    "housing_y_orders_change_db",
    "housing_y_order1_change_db",
    "housing_y_order2_change_db",
    "housing_y_order3_change_db",
    "housing_y_acc_rms_change_db",
    "housing_y_orders_continuous_change_db",
    "mount_force_rms_change_db",
    "mount_force_orders_change_db",
    "y1_change_db",
    "te_change_db",
    "force_rms_N",
    "force_peak_N",
    "slew_peak_N_per_s",
    "amplifier_power_W",
    "command_peak",
)


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line on stderr and exit status 2, before anything runs or is written."""

    def error(self, message: str):
        print(f"optimum_housing.py: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    ap = _Parser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--frequency", type=float, default=OPTIMUM_FREQUENCY, help="excitation frequency Omega (period-1 motion)"
    )
    ap.add_argument("--force-harmonics", type=int, default=8, help="force harmonics: mesh orders 1..H per actuator")
    ap.add_argument(
        "--samples-per-mesh", type=int, default=SHOOTING_SAMPLES, help="samples per mesh period of the shooting grid"
    )
    ap.add_argument("--periods", type=int, default=400, help="mesh periods of the env check")
    ap.add_argument("--ramp-periods", type=int, default=50, help="mesh periods to ramp the force in")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="benchmarks/results/optimum", help="folder of the JSON and the table")
    ap.add_argument("--csv-out", default=str(DEFAULT_CSV), help="folder of the CSV (default: the package data)")
    a = ap.parse_args(argv)
    if not 1 <= a.force_harmonics <= 12:
        ap.error(f"--force-harmonics = {a.force_harmonics} is invalid: give 1 to 12")
    if not 2 * max(a.force_harmonics, 3) < a.samples_per_mesh <= 256:
        ap.error(f"--samples-per-mesh = {a.samples_per_mesh} is invalid: give more than twice the harmonics, <= 256")
    if not 20 <= a.periods <= 100000 or not 0 <= a.ramp_periods < a.periods * 3 // 4:
        ap.error(
            f"--periods {a.periods} / --ramp-periods {a.ramp_periods} is invalid: "
            "give 20 to 100000 periods and a ramp within the first three quarters"
        )
    for flag, folder in (("--out", a.out), ("--csv-out", a.csv_out)):
        if Path(folder).exists() and not Path(folder).is_dir():
            ap.error(f"{flag} {folder!r} is invalid: it is a file, give a folder")
    try:
        realistic_rig(a.frequency)
    except ValueError as e:
        ap.error(f"--frequency {a.frequency:g}: {e}")
    return a


def _case(objective: str, actuator: str, te_bound: float, a: argparse.Namespace, refs: dict) -> tuple[dict, dict]:
    """Solve and check one case: the CSV row and the JSON details."""
    cfg = realistic_rig(a.frequency, **(IDEAL if actuator == "ideal" else {}))
    t0 = time.perf_counter()
    plant = HousingPlant(cfg, a.force_harmonics, a.samples_per_mesh)
    ref = uncontrolled_orbit(plant)
    pt = solve_optimum(plant, ref, te_bound, objective=objective)
    solve_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    metrics, refs[actuator] = realistic_check(
        cfg, pt.coef, plant.H, a.periods, a.ramp_periods, a.seed, refs.get(actuator)
    )
    check_s = time.perf_counter() - t1
    limit = cfg.force_limit
    c = np.asarray(pt.coef).reshape(plant.J, 2 * plant.H) * limit
    row = {
        "objective": objective,
        "actuator": actuator,
        "frequency": a.frequency,
        "harmonics": plant.H,
        "te_bound_db": te_bound,
        "slew_limit_N_per_s": plant.slew_rate,
        **{k: metrics[k] for k in COLUMNS},
        "shooting_housing_orders_change_db": orbit_changes(plant, pt.orbit, ref)["housing_orders_change_db"],
        "solve_s": solve_s,
    }
    detail = {
        **row,
        "shooting": {**orbit_changes(plant, pt.orbit, ref), "iterations": pt.iterations, "message": pt.message},
        "floquet_spectral_radius": pt.orbit.spectral_radius,
        "uncontrolled_floquet_spectral_radius": ref.spectral_radius,
        "check": metrics,
        "check_s": check_s,
        "force_coefficients_N": {
            name: {"cos": c[j, : plant.H].tolist(), "sin": c[j, plant.H :].tolist()}
            for j, name in enumerate(cfg.actuators)
        },
    }
    return row, detail


def _table(rows: list[dict]) -> str:
    cols = (
        ("housing_orders_change_db", "housing 1-3"),
        ("housing_order1_change_db", "o1"),
        ("housing_order2_change_db", "o2"),
        ("housing_order3_change_db", "o3"),
        ("housing_acc_rms_change_db", "housing total"),
        ("housing_orders_continuous_change_db", "housing 1-3 continuous"),
        ("housing_y_orders_change_db", "ahy 1-3"),
        ("mount_force_rms_change_db", "mount"),
        ("y1_change_db", "y1"),
        ("te_change_db", "TE"),
        ("force_peak_N", "peak N"),
        ("slew_peak_N_per_s", "peak slew N/s"),
        ("solve_s", "solve s"),
    )
    lines = [
        "| objective | actuator | TE bound | " + " | ".join(h for _, h in cols) + " |",
        "|---|---|---|" + "---|" * len(cols),
    ]
    for r in rows:
        cells = [
            f"{r[k]:.3g}" if "slew" in k else f"{r[k]:.0f}" if k == "force_peak_N" else f"{r[k]:+.1f}" for k, _ in cols
        ]
        cells[-1] = f"{r['solve_s']:.0f}"
        bound = "none" if math.isinf(r["te_bound_db"]) else f"{r['te_bound_db']:+g} dB"
        lines.append(f"| {r['objective']} | {r['actuator']} | {bound} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    a = _arguments(argv)
    t0 = time.perf_counter()
    refs: dict = {}
    rows, details = [], []
    for objective, actuator, te_bound in CASES:
        row, detail = _case(objective, actuator, te_bound, a, refs)
        rows.append(row)
        details.append(detail)
        print(
            f"{objective} / {actuator}: housing orders 1-3 {row['housing_orders_change_db']:+.2f} dB, "
            f"solve {row['solve_s']:.1f} s"
        )
    out, csv_out = Path(a.out), Path(a.csv_out)
    out.mkdir(parents=True, exist_ok=True)
    csv_out.mkdir(parents=True, exist_ok=True)
    write_rows(realistic_optimum_path(a.frequency, csv_out), rows)
    stem = f"optimum_realistic_{a.frequency:g}"
    settings = {
        k: getattr(a, k)
        for k in ("frequency", "force_harmonics", "samples_per_mesh", "periods", "ramp_periods", "seed")
    }
    (out / f"{stem}.json").write_text(json.dumps({"settings": settings, "cases": details}, indent=1))
    table = _table(rows)
    head = (
        f"# The realistic rig's optimum at Omega = {a.frequency:g}\n\n"
        "dB changes against the same env episode without force (last quarter of "
        f"{a.periods} mesh periods; harmonics 1-{a.force_harmonics} of both actuators). Housing 1-3: the "
        "mesh-order lines of `info['housing_acceleration']` (the sampled accelerometers ahx1 .. ahy2); "
        "continuous: the same lines of the continuous acceleration, from the housing displacement (what "
        "the shooting minimises; the sampled signal adds the aliases of the force's sample steps); "
        "ahy 1-3: ahy1, ahy2 only. `python benchmarks/optimum_housing.py` wrote it.\n\n"
    )
    (out / f"{stem}.md").write_text(head + table + "\n")
    print("\n" + table)
    print(f"\nwrote {csv_out}/ and {out}/ in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
