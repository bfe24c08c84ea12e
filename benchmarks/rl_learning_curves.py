"""Learning curves of the RL baseline over training seeds: mean and min-max band, as RL Zoo reports.

    python benchmarks/rl_learning_curves.py --train                       # train seeds 0 1 2 (one at a time), then plot
    python benchmarks/rl_learning_curves.py --runs runs/curves/seed0 runs/curves/seed1 runs/curves/seed2

``--train`` runs ``gear-train`` with the same command (``--command``, default: the shipped ``rl``
controller's, :data:`COMMAND`) for each of ``--seeds`` into ``--out-runs/seed<s>`` (``--parallel``
at a time). Then, from each run's ``eval/evaluations.npz`` (the fixed standard episodes of
``gear-train``'s evaluation: each evaluation frequency, seeds ``0..eval_episodes-1``, from the
standard start), the evaluation return per frequency as dB: ``10 log10(-return / steps)``. With
the normalised reward (uncontrolled = -1 per step, :mod:`gear_env.reward`) that is the
all-sensors RMS change of the episode on the dB scale, plus the transmission-error penalty and
the force cost (0 dB = uncontrolled). Curves at the evaluations every run reached; mean over the
seeds and their min-max band, one panel per frequency; PNG + CSV into ``--out``. ``--each``: one line
per run at its own evaluations (runs evaluated at different steps, e.g. a run and its warm-started
continuation, drawn after it), no band; ``--labels`` names the lines. ARS runs also get their training
curves (``training_curves.png`` / ``.csv``: each run's ``progress.csv``, the candidates' mean score per
update against the steps and the wall time).
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

COMMAND = (
    "gear-train --algo ars --frequencies 0.52 1.05 2.49 --time-budget 14 --eval-freq 2016000 "
    "--checkpoint-freq 4032000 --eval-episodes 1 --eval-steps 2000 --keep best --no-progress --no-tensorboard"
)


def _pyplot():
    """matplotlib's pyplot on the file-only Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, axes, title: str, path: Path, sizes: tuple[int, int], dpi: int) -> None:
    """The first panel's legend and the title (font ``sizes``: legend, title), laid out and saved to ``path``."""
    axes[0][0].legend(fontsize=sizes[0])
    fig.suptitle(title, fontsize=sizes[1])
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)


def train(command: str, seeds: list[int], out_runs: Path, parallel: int) -> list[Path]:
    """Run ``command --seed s --output out_runs/seed<s>`` for each seed, ``parallel`` at a time."""
    argv = shlex.split(command)
    if argv[0] == "gear-train":
        argv = [sys.executable, "-m", "gear_train.train", *argv[1:]]
    runs, pending, active = [], list(seeds), []
    while pending or active:
        while pending and len(active) < parallel:
            s = pending.pop(0)
            run = out_runs / f"seed{s}"
            runs.append(run)
            run.mkdir(parents=True, exist_ok=True)
            log = open(run / "train.log", "w")  # noqa: SIM115 (closed when the process ends)
            proc = subprocess.Popen([*argv, "--seed", str(s), "--output", str(run)], stdout=log, stderr=log)
            active.append((proc, log, s))
            print(f"seed {s}: training into {run}", file=sys.stderr)
        time.sleep(5)
        for item in list(active):
            proc, log, s = item
            if proc.poll() is not None:
                log.close()
                active.remove(item)
                print(f"seed {s}: exit {proc.returncode}", file=sys.stderr)
    return runs


def read_run(run: Path) -> tuple[np.ndarray, dict[float, np.ndarray], dict]:
    """``(timesteps, {frequency: dB per evaluation}, run.json)`` of one ``gear-train`` run."""
    meta = json.loads((run / "run.json").read_text())
    d = np.load(run / "eval" / "evaluations.npz")
    steps, returns = d["timesteps"], d["results"]  # (n_evals, n_episodes): frequency-major
    argv = shlex.split(meta["commands"][0])
    freqs = _option(argv, "--eval-frequencies") or _option(argv, "--frequencies") or meta["frequencies"]
    n_steps = float((_option(argv, "--eval-steps") or [2000])[0])
    per = returns.reshape(len(steps), len(freqs), -1).mean(axis=2)
    db = {float(f): 10.0 * np.log10(np.maximum(-per[:, i] / n_steps, 1e-12)) for i, f in enumerate(freqs)}
    return steps, db, meta


def _option(argv: list[str], name: str) -> list[float] | None:
    if name not in argv:
        return None
    out, i = [], argv.index(name) + 1
    while i < len(argv) and not argv[i].startswith("--"):
        out.append(float(argv[i]))
        i += 1
    return out


def curves(runs: list[Path]) -> tuple[np.ndarray, dict[float, np.ndarray]]:
    """Common evaluation steps and ``{frequency: (n_seeds, n_evals) dB}``."""
    data = [read_run(r) for r in runs]
    n = min(len(s) for s, _, _ in data)
    steps = data[0][0][:n]
    for s, _, _ in data:
        if not np.array_equal(s[:n], steps):
            raise ValueError("the runs were evaluated at different steps: use the same command")
    return steps, {f: np.stack([db[f][:n] for _, db, _ in data]) for f in data[0][1]}


def write(steps: np.ndarray, db: dict[float, np.ndarray], seeds: list[int], out: Path, title: str) -> None:
    plt = _pyplot()

    out.mkdir(parents=True, exist_ok=True)
    with open(out / "learning_curves.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["timesteps", "frequency", *[f"seed{s}_db" for s in seeds], "mean_db", "min_db", "max_db"])
        for f, m in db.items():
            for j, t in enumerate(steps):
                col = m[:, j]
                w.writerow(
                    [int(t), f, *[f"{x:.3f}" for x in col], *(f"{x:.3f}" for x in (col.mean(), col.min(), col.max()))]
                )
    fig, axes = plt.subplots(1, len(db), figsize=(4.2 * len(db), 3.4), sharey=False, squeeze=False)
    for ax, (f, m) in zip(axes[0], db.items(), strict=True):
        ax.fill_between(steps, m.min(axis=0), m.max(axis=0), alpha=0.3, label="min-max")
        ax.plot(steps, m.mean(axis=0), lw=2, label=f"mean of {len(seeds)} seeds")
        ax.axhline(m[:, 0].mean(), color="gray", ls=":", lw=1, label="at the first evaluation")
        ax.set(title=f"Omega = {f:g}", xlabel="environment steps", ylabel="evaluation return (dB)")
        ax.grid(alpha=0.3)
    _finish(fig, axes, title, out / "learning_curves.png", sizes=(8, 9), dpi=110)


def write_each(runs: list[Path], labels: list[str], out: Path, title: str) -> None:
    """One line per run at its own evaluation steps (``--each``); PNG + CSV."""
    plt = _pyplot()

    data = [read_run(r) for r in runs]
    freqs = list(data[0][1])
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "learning_curves.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run", "timesteps", *[f"omega_{f:g}_db" for f in freqs]])
        for label, (steps, db, _) in zip(labels, data, strict=True):
            for j, t in enumerate(steps):
                w.writerow([label, int(t), *[f"{db[f][j]:.3f}" for f in freqs]])
    fig, axes = plt.subplots(1, len(freqs), figsize=(3.4 * len(freqs), 3.2), squeeze=False)
    for ax, f in zip(axes[0], freqs, strict=True):
        for label, (steps, db, _) in zip(labels, data, strict=True):
            ax.plot(steps, db[f], marker="o", ms=3, lw=1.5, label=label)
        ax.set(title=f"Omega = {f:g}", xlabel="environment steps", ylabel="evaluation return (dB)")
        ax.grid(alpha=0.3)
    _finish(fig, axes, title, out / "learning_curves.png", sizes=(7, 8), dpi=90)


def write_training(runs: list[Path], labels: list[str], out: Path, title: str) -> list[str]:
    """ARS's training curves (each run's ``progress.csv``: the candidates' mean score in dB per update, and the
    ramps' where it trained on ramps) against the environment steps and the wall time: PNG + CSV; the lines
    printed. Runs without a ``progress.csv`` are left out."""
    plt = _pyplot()

    have = [
        (lab, np.genfromtxt(r / "progress.csv", delimiter=",", names=True))
        for lab, r in zip(labels, runs, strict=True)
        if (r / "progress.csv").is_file()
    ]
    if not have:
        return []
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.3), squeeze=False)
    lines = []
    with open(out / "training_curves.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run", "update", "timesteps", "wall_s", "mean_db", "best_db", "ramp_db"])
        for lab, c in have:
            c = np.atleast_1d(c)
            for r in c:
                w.writerow([lab, *(r[k] for k in ("update", "timesteps", "wall_s", "mean_db", "best_db", "ramp_db"))])
            axes[0][0].plot(c["timesteps"], c["mean_db"], lw=1.5, label=lab)
            axes[0][1].plot(c["wall_s"] / 60.0, c["mean_db"], lw=1.5, label=lab)
            lines.append(
                f"{lab}: {c.size} updates, {int(c['timesteps'][-1])} steps in {c['wall_s'][-1]:.0f} s; "
                f"score {c['mean_db'][0]:+.2f} -> {c['mean_db'][-1]:+.2f} dB "
                f"(best of the last update {c['best_db'][-1]:+.2f})"
            )
    axes[0][0].set(xlabel="environment steps", ylabel="candidates' mean score (dB)")
    axes[0][1].set(xlabel="wall time (min)", ylabel="candidates' mean score (dB)")
    for ax in axes[0]:
        ax.grid(alpha=0.3)
    _finish(fig, axes, title, out / "training_curves.png", sizes=(8, 8), dpi=90)
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--train", action="store_true", help="train the seeds first")
    p.add_argument("--command", default=COMMAND, help="the gear-train command (without --seed / --output)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--parallel", type=int, default=1, help="trainings at a time (each one wants a core)")
    p.add_argument("--out-runs", type=Path, default=Path("runs/curves"))
    p.add_argument("--runs", type=Path, nargs="+", help="finished runs to read (default: out-runs/seed<s>)")
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/rl"))
    p.add_argument("--each", action="store_true", help="one line per run at its own evaluations (no band)")
    p.add_argument("--labels", nargs="+", help="with --each: the runs' names in the legend (default: folders)")
    args = p.parse_args(argv)
    if args.labels and (not args.each or not args.runs or len(args.labels) != len(args.runs)):
        print("rl_learning_curves.py: --labels needs --each and one label per --runs folder", file=sys.stderr)
        return 2
    if args.train:
        train(args.command, args.seeds, args.out_runs, args.parallel)
    runs = args.runs or [args.out_runs / f"seed{s}" for s in args.seeds]
    names = args.labels or [r.name for r in runs]
    for line in write_training(runs, names, args.out, read_run(runs[0])[2]["commands"][0].split(" --seed")[0]):
        print(line)
    if args.each:
        labels = args.labels or [r.name for r in runs]
        write_each(runs, labels, args.out, read_run(runs[0])[2]["commands"][0].split(" --seed")[0])
        return 0
    steps, db = curves(runs)
    meta = read_run(runs[0])[2]
    write(steps, db, args.seeds, args.out, meta["commands"][0].split(" --seed")[0])
    for f, m in db.items():
        print(
            f"Omega {f:g}: first {m[:, 0].mean():+.1f} dB, last {m[:, -1].mean():+.1f} dB "
            f"(min {m[:, -1].min():+.1f}, max {m[:, -1].max():+.1f}) at {int(steps[-1])} steps"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
