"""Compare the metric columns of two ``gear-bench run`` results.csv files (refactor acceptance).

    python benchmarks/compare_results.py OLD/results.csv NEW/results.csv [--rtol 1e-9] [--chaotic-db 0.1]

Rows are matched by (label, frequency, seed). Timing and identification-cost columns are skipped.
A metric cell passes when it agrees to ``--rtol`` (relative, with an absolute floor of 1e-15); at
excitation frequencies listed in ``--chaotic`` (default 2.49), where chaos amplifies round-off,
``*_db`` columns need only agree to ``--chaotic-db`` dB and the other columns are reported, not
judged. Exits 1 when a judged cell fails, with a line per failure.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys

SKIP_PREFIX = ("prepare_cost_",)
SKIP = {"wall_s", "samples_per_s", "prepare_wall_s", "key", "reference_key", "message", "kwargs"}


def _rows(path: str) -> dict[tuple[str, str, str], dict[str, str]]:
    with open(path, newline="") as f:
        return {(r["label"], r["frequency"], r["seed"]): r for r in csv.DictReader(f)}


def _num(s: str) -> float | None:
    try:
        return float(s)
    except ValueError:
        return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rtol", type=float, default=1e-9)
    ap.add_argument("--chaotic", default="2.49")
    ap.add_argument("--chaotic-db", type=float, default=0.1)
    a = ap.parse_args(argv)
    chaotic = {float(f) for f in a.chaotic.split(",") if f}
    old, new = _rows(a.old), _rows(a.new)
    failures, worst = [], {}
    if set(old) != set(new):
        failures.append(f"rows differ: only old {sorted(set(old) - set(new))}, only new {sorted(set(new) - set(old))}")
    for key in sorted(set(old) & set(new)):
        ro, rn = old[key], new[key]
        is_chaotic = float(key[1]) in chaotic
        for col in ro:
            if col in SKIP or col.startswith(SKIP_PREFIX):
                continue
            vo, vn = ro[col], rn.get(col)
            xo, xn = _num(vo), _num(vn if vn is not None else "")
            if xo is None or xn is None:
                if vo != vn:
                    failures.append(f"{key} {col}: {vo!r} -> {vn!r}")
                continue
            if math.isnan(xo) and math.isnan(xn):
                continue
            if is_chaotic:
                if col.endswith("_db"):
                    d = abs(xo - xn)
                    worst[("2.49 dB", col)] = max(worst.get(("2.49 dB", col), 0.0), d)
                    if not d <= a.chaotic_db:
                        failures.append(f"{key} {col}: {xo} -> {xn} ({d:.3g} dB)")
                continue
            rel = abs(xo - xn) / max(abs(xo), abs(xn), 1e-15)
            worst[("rel", col)] = max(worst.get(("rel", col), 0.0), rel)
            if not rel <= a.rtol:
                failures.append(f"{key} {col}: {xo!r} -> {xn!r} (rel {rel:.3g})")
    top = sorted(worst.items(), key=lambda kv: -kv[1])[:5]
    print(
        f"{len(set(old) & set(new))} rows compared; largest differences: "
        + ", ".join(f"{c} {k}={v:.2g}" for (k, c), v in top)
    )
    for f in failures:
        print("FAIL", f)
    print("OK" if not failures else f"{len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
