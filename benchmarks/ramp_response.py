"""The uncontrolled whine on the realistic rig's ramps against its steady state at the same speed.

    python benchmarks/ramp_response.py [--seeds 3] [--step 0.025] [--jobs 2] [--out benchmarks/results/ramp_response]

Why a feedforward that is a fixed function of the speed and the mesh phase (``rl``'s banded references,
:mod:`controllers.rl.features`) loses on a ramp what it wins at a constant speed. The script runs, with no
controller, the realistic rig's run-up and run-down (``gear-bench scenarios --rig realistic --scenarios
run-up,run-down``, their uncontrolled reference runs) and constant-speed episodes on a grid of speeds ``--step``
apart over 0.4-2.6 (``gear-bench run --rig realistic --controllers none``), the same seeds. For each of the
ramps' 40 groups and each grid speed it fits the housing acceleration's mesh-order lines 1-3 at the recorded
mesh phase (complex, per channel: the fit of :func:`gear_env.demand.mesh_order_amplitudes`, at the absolute
phase so that a ramp's line and the steady line compare in phase), the constant-speed ones over the episode's
final window (the benchmark's scored window).

It runs the ramps a second time with the speed swept and no inertia torque (``--episode speed_change=sweep``:
the drive does not accelerate the gears' inertia, so the transmitted torque stays the constant-speed one),
which separates what the ramp's rate does to the gear from what its inertia torque does to the load.

For each group it writes:

- ``ramp_db`` / ``steady_db``: the lines' RMS (orders summed, channels pooled, dB re 1 m/s^2) on the ramp and
  at a constant speed (the steady lines interpolated in complex to the group's mean speed);
- ``no_inertia_db``: the lines' RMS on the same ramp without the inertia torque;
- ``steady_canceller_db``: ``20 log10(|R - S| / |R|)`` over the lines: the change on the ramp's group left by
  a feedforward that cancels the steady lines exactly at every speed (``R`` the ramp's lines, ``S`` the steady
  ones). It assumes superposition at the housing (the housing and its mounts are linear; the gear's own
  response to the force is not modelled), so it bounds what any such feedforward can do on the ramp,
  not what a particular policy does.

Writes ``ramp_response.csv`` (one row per ramp, seed and group), ``ramp_response.md`` (seed means per ramp
and speed range, and the command) and ``ramp_response.png`` into ``--out``; the episodes' caches go to
``--out``/``runs`` (delete it or give a new ``--out`` after a model change: the caches are keyed on the
settings, not the code). Exit 2 on a bad argument, 1 when a run failed.
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import sys
from pathlib import Path

import numpy as np

ORDERS = (1, 2, 3)
RAMPS = ("run-up", "run-down")
SPEED_RANGE = (0.4, 2.6)
_NUMBERS = ("speed", "ramp_db", "steady_db", "no_inertia_db", "steady_canceller_db")
RANGES = ((0.4, 1.0), (1.0, 1.6), (1.6, 2.6))  # the speed ranges of the summary table


def line_phasors(x: np.ndarray, periods: np.ndarray, orders=ORDERS) -> np.ndarray:
    """Complex amplitude of each mesh order's line in each channel of ``x``, ``(len(orders), channels)``.

    ``periods``: the unwrapped mesh phase of each sample (mesh periods, absolute). The least-squares fit of
    a mean plus ``a cos + b sin`` at each order over the whole mesh periods of the samples; the phasor is
    ``a - i b`` (the line is ``Re(phasor exp(2 pi i order phase))``).
    """
    x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
    phi = np.asarray(periods, dtype=np.float64)
    whole = np.floor(phi[-1] - phi[0] + 1e-9)
    n = int(np.searchsorted(phi, phi[0] + whole, side="right")) if whole >= 1 else phi.shape[0]
    ang = 2.0 * np.pi * np.outer(phi[:n], orders)
    basis = np.column_stack([np.ones(n), np.cos(ang), np.sin(ang)])
    coef, *_ = np.linalg.lstsq(basis, x[:n], rcond=None)
    k = len(orders)
    return coef[1 : 1 + k] - 1j * coef[1 + k : 1 + 2 * k]


def lines_rms(phasors: np.ndarray) -> float:
    """RMS of the lines (orders summed, channels pooled) of ``phasors`` (``(orders, channels)``)."""
    return float(np.sqrt(np.sum(np.mean(np.abs(phasors) ** 2, axis=1) / 2.0)))


def _bench(argv: list[str]) -> None:
    from gear_bench.cli import main as bench_main

    code = bench_main(argv)
    if code != 0:
        raise RuntimeError(f"gear-bench {' '.join(argv)} exited {code}")


def _ramp_groups(folder: Path, seeds: list[int]) -> dict[tuple[str, int], list[tuple[float, np.ndarray]]]:
    """``{(ramp, seed): [(group mean speed, phasors), ...]}`` of the uncontrolled ramp runs in ``folder``."""
    from gear_bench.core.cache import check_entry, load_arrays
    from gear_bench.scenarios.metrics import episode_of, group_speeds, mesh_periods, score_signal

    rows = json.loads((folder / "scenarios.json").read_text())
    out = {}
    for r in rows:
        key = (r["scenario"], int(r["seed"]))
        if r.get("rig") != "realistic" or r["scenario"] not in RAMPS or key in out or key[1] not in seeds:
            continue
        ref = r["reference_key"]
        res, arr = check_entry(folder / "cache", ref).result, load_arrays(folder / "cache", ref)
        episode = episode_of(res["config"]["episode"])
        e, p = score_signal(arr, "realistic"), mesh_periods(arr)
        n_req, n_groups = episode.n_samples, episode.n_groups
        speeds = group_speeds(episode.to_dict(), p, n_groups, n_req)
        size = n_req // n_groups  # the groups of gear_env.metrics.group_rms: the last takes the remainder
        bounds = [(g * size, n_req if g == n_groups - 1 else (g + 1) * size) for g in range(n_groups)]
        out[key] = [(float(s), line_phasors(e[lo:hi], p[lo:hi])) for s, (lo, hi) in zip(speeds, bounds, strict=True)]
    return out


def _steady_lines(folder: Path) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """``{seed: (speeds, phasors (speeds, orders, channels))}`` of the constant-speed runs in ``folder``."""
    from gear_bench.core.cache import check_entry, load_arrays
    from gear_bench.scenarios.metrics import episode_of, mesh_periods, score_signal

    per_seed: dict[int, list] = {}
    for r in json.loads((folder / "results.json").read_text()):
        if r.get("controller") != "none":
            continue
        res, arr = check_entry(folder / "cache", r["key"]).result, load_arrays(folder / "cache", r["key"])
        episode = episode_of(res["config"]["episode"])
        e, p = score_signal(arr, "realistic"), mesh_periods(arr)
        w = episode.final_window_samples
        per_seed.setdefault(int(r["seed"]), []).append((float(r["frequency"]), line_phasors(e[-w:], p[-w:])))
    out = {}
    for seed, v in per_seed.items():
        v.sort(key=lambda t: t[0])
        out[seed] = (np.array([s for s, _ in v]), np.stack([ph for _, ph in v]))
    return out


def _interp(speeds: np.ndarray, phasors: np.ndarray, at: float) -> np.ndarray:
    """The steady phasors at speed ``at``: linear in complex between the two grid speeds around it."""
    j = int(np.clip(np.searchsorted(speeds, at), 1, speeds.size - 1))
    t = float(np.clip((at - speeds[j - 1]) / (speeds[j] - speeds[j - 1]), 0.0, 1.0))
    return (1.0 - t) * phasors[j - 1] + t * phasors[j]


def _db(x: float) -> float:
    return 20.0 * float(np.log10(x))


def _rows(ramps, steady, no_inertia) -> list[dict]:
    rows = []
    for (ramp, seed), groups in sorted(ramps.items()):
        speeds, phasors = steady[seed]
        swept = no_inertia[(ramp, seed)]
        for g, (speed, r) in enumerate(groups):
            s = _interp(speeds, phasors, speed)
            rows.append(
                dict(
                    ramp=ramp,
                    seed=seed,
                    group=g,
                    speed=round(speed, 4),
                    ramp_db=round(_db(lines_rms(r)), 3),
                    steady_db=round(_db(lines_rms(s)), 3),
                    no_inertia_db=round(_db(lines_rms(swept[g][1])), 3),
                    steady_canceller_db=round(_db(lines_rms(r - s) / lines_rms(r)), 3),
                )
            )
    return rows


def _summary(rows: list[dict], command: str) -> str:
    lines = [
        "# The uncontrolled whine on the realistic ramps against its steady state",
        "",
        f"`{command}`",
        "",
        "Housing acceleration, mesh-order lines 1-3 (dB re 1 m/s^2), seed means over the groups whose mean speed",
        "lies in the range. `ramp - steady`: the ramp's lines against the constant-speed lines at the same speed.",
        "`steady canceller`: the change left on the ramp by a feedforward that cancels the steady lines exactly at",
        "every speed (superposition at the housing assumed; `benchmarks/ramp_response.py`'s docstring).",
        "`no inertia - steady`: the same ramp with the speed swept and no inertia torque on the load",
        "(`--episode speed_change=sweep`) against the constant-speed lines.",
        "",
        "| ramp | speeds | groups | ramp dB | steady dB | ramp - steady dB | no inertia - steady dB "
        "| steady canceller dB |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for ramp in RAMPS:
        for lo, hi in (*RANGES, SPEED_RANGE):
            sel = [r for r in rows if r["ramp"] == ramp and lo <= r["speed"] <= hi]
            if not sel:
                continue
            m = {k: float(np.mean([r[k] for r in sel])) for k in _NUMBERS[1:]}
            n = len({r["group"] for r in sel})
            lines.append(
                f"| {ramp} | {lo:g}-{hi:g} | {n} | {m['ramp_db']:.1f} | {m['steady_db']:.1f} | "
                f"{m['ramp_db'] - m['steady_db']:+.1f} | {m['no_inertia_db'] - m['steady_db']:+.1f} | "
                f"{m['steady_canceller_db']:+.1f} |"
            )
    return "\n".join(lines) + "\n"


def _figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, ramp in enumerate(RAMPS):
        sel = [r for r in rows if r["ramp"] == ramp]
        groups = sorted({r["group"] for r in sel})
        mean = {k: np.array([np.mean([r[k] for r in sel if r["group"] == g]) for g in groups]) for k in _NUMBERS}
        order = np.argsort(mean["speed"])
        sp = mean["speed"][order]
        ax.plot(sp, mean["ramp_db"][order], color=f"C{i}", label=f"{ramp} (uncontrolled)")
        ax.plot(sp, mean["no_inertia_db"][order], color=f"C{i}", ls=":", label=f"{ramp}, no inertia torque")
        bx.plot(sp, mean["steady_canceller_db"][order], color=f"C{i}", label=ramp)
        if i == 0:
            ax.plot(sp, mean["steady_db"][order], color="k", ls="--", label="constant speed (final window)")
    ax.set_ylabel("mesh orders 1-3 [dB re 1 m/s^2]", fontsize=8)
    ax.legend(fontsize=7)
    ax.set_title("realistic rig, housing acceleration: ramps against the steady state (seed means)", fontsize=9)
    bx.axhline(0.0, color="0.5", lw=0.8)
    bx.set_ylim(bottom=max(bx.get_ylim()[0], -40.0))  # the run-up's first groups are the steady state itself
    bx.set_ylabel("change left by cancelling\nthe steady lines [dB]", fontsize=8)
    bx.set_xlabel("speed Omega (group mean)")
    bx.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 (default 3)")
    p.add_argument("--step", type=float, default=0.025, help="grid step of the constant speeds (default 0.025)")
    p.add_argument("--jobs", type=int, default=2, help="parallel workers (default 2)")
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/ramp_response"))
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error(f"--seeds {args.seeds}: give at least 1")
    if not 0.005 <= args.step <= 0.2:
        p.error(f"--step {args.step}: give a grid step in 0.005-0.2")
    if args.jobs < 1:
        p.error(f"--jobs {args.jobs}: give at least 1")
    seeds = list(range(args.seeds))
    grid = np.round(np.arange(SPEED_RANGE[0], SPEED_RANGE[1] + 1e-9, args.step), 4)
    runs = args.out / "runs"
    common = ["--seeds", ",".join(map(str, seeds)), "--jobs", str(args.jobs), "--no-figures", "--no-progress"]
    try:
        _bench(["scenarios", "--rig", "realistic", "--scenarios", ",".join(RAMPS), "--controllers",
                "velocity-feedback", *common, "--out", str(runs / "ramps")])  # fmt: skip
        _bench(["scenarios", "--rig", "realistic", "--scenarios", ",".join(RAMPS), "--controllers",
                "velocity-feedback", "--episode", "speed_change=sweep", *common,
                "--out", str(runs / "ramps_no_inertia")])  # fmt: skip
        _bench(["run", "--rig", "realistic", "--controllers", "none", "--frequencies", ",".join(f"{f:g}" for f in grid),
                "--no-claims", *common, "--out", str(runs / "steady")])  # fmt: skip
    except RuntimeError as exc:
        print(f"ramp_response: {exc}", file=sys.stderr)
        return 1
    ramps, no_inertia = _ramp_groups(runs / "ramps", seeds), _ramp_groups(runs / "ramps_no_inertia", seeds)
    rows = _rows(ramps, _steady_lines(runs / "steady"), no_inertia)
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "ramp_response.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    command = "python benchmarks/ramp_response.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    (args.out / "ramp_response.md").write_text(_summary(rows, command.strip()))
    _figure(rows, args.out / "ramp_response.png")
    print((args.out / "ramp_response.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
