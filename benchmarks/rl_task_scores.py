"""A linear ARS model's score on each training task: constant speed and the speed passing through at a drive's rate.

    python benchmarks/rl_task_scores.py [--model controllers/rl/models/ars_realistic_lines] [--seed 0]
                                        [--rates -4.4 4.4] [--frequencies ...] [--out benchmarks/results/rl_task_scores]

The score ARS trains on (``gear_train.ars.CandidateRunner``: ``10 log10`` of the candidate's cost over an
uncontrolled row's, the model's ``score`` and ``score_orders``) of the model's own weights, at each of its
training frequencies (``--frequencies``: others) at constant speed and again per ``--rates`` (Omega per second)
with the speed passing through the frequency at that rate and the drive's inertia torque on the load
(``gear_train.ars.passing_schedule``, what ``speed_rates`` trains on). The model's rig settings
(``metadata.json``'s ``env_kwargs``, which must have a fixed sample rate for rates) and episode length are used.
Writes ``task_scores.csv`` (one row per frequency, one column per task type) and ``task_scores.md`` (the means and
the command) into ``--out``. Exit 2 on a bad argument.
"""

from __future__ import annotations

import argparse
import csv
import shlex
import sys
from pathlib import Path

import numpy as np

DEFAULT_MODEL = Path("controllers/rl/models/ars_realistic_lines")


def task_scores(model: Path, frequencies, rates, seed: int) -> dict[str, np.ndarray]:
    """``{task type: dB per frequency}``: ``"constant"`` and ``"rate <r>"`` for each of ``rates``."""
    import torch as th
    from sb3_contrib import ARS

    from controllers.rl.features import FeatureConfig
    from controllers.rl.policy import ars_model_files
    from gear_train.ars import CandidateRunner

    zip_file, meta = ars_model_files(model)
    policy = ARS.load(zip_file, device="cpu").policy
    weights = th.nn.utils.parameters_to_vector(policy.parameters()).detach().numpy()[None, :]
    steps = int(meta["max_episode_steps"])
    config = meta.get("config", {})
    runner = CandidateRunner(
        list(frequencies),
        1,
        steps,
        int(config.get("score_steps") or steps),
        FeatureConfig.from_dict(meta["features"]),
        meta["env_kwargs"],
        score=config.get("score", "total"),
        score_orders=int(config.get("score_orders", 3)),
        speed_rates=list(rates),
    )
    try:
        db = 10.0 * np.log10(np.maximum(runner.costs(weights, seed)[0], 1e-12))
    finally:
        runner.close()
    n = len(frequencies)
    out = {"constant": db[:n]}
    for i, r in enumerate(rates):
        out[f"rate {r:+g}"] = db[(i + 1) * n : (i + 2) * n]
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", type=Path, default=DEFAULT_MODEL, help="a gear-train ARS model folder")
    p.add_argument("--seed", type=int, default=0, help="the episodes' seed (default 0)")
    p.add_argument("--rates", type=float, nargs="*", default=[-4.4, 4.4], help="Omega per second (default -4.4 4.4)")
    p.add_argument("--frequencies", type=float, nargs="+", help="default: the model's training frequencies")
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/rl_task_scores"))
    args = p.parse_args(argv)
    from controllers.rl.policy import ModelFileError, ars_model_files

    try:
        _, meta = ars_model_files(args.model)
    except ModelFileError as exc:
        p.error(f"not a model folder of ARS: {exc}")
    if any(r == 0 or not -100 <= r <= 100 for r in args.rates):
        p.error(f"--rates {args.rates}: give nonzero rates in -100..100 Omega per second")
    if args.rates and not meta["env_kwargs"].get("sample_rate"):
        p.error("--rates: the model's rig samples synchronously, rates need a fixed sample_rate (give --rates alone)")
    frequencies = args.frequencies or meta["frequencies"]
    if any(not 0.1 <= f <= 10 for f in frequencies):
        p.error(f"--frequencies {frequencies}: give speeds Omega in 0.1..10")
    scores = task_scores(args.model, frequencies, args.rates, args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "task_scores.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frequency", *scores])
        for i, fr in enumerate(frequencies):
            w.writerow([fr, *(round(float(v[i]), 3) for v in scores.values())])
    command = "python benchmarks/rl_task_scores.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    lines = [f"# Task scores of `{args.model}`", "", f"`{command.strip()}`", "",
             f"dB ({meta.get('config', {}).get('score', 'total')}), seed {args.seed}, mean over "
             f"{len(frequencies)} frequencies:", "", "| task | mean dB |", "|---|---|"]  # fmt: skip
    lines += [f"| {k} | {float(np.mean(v)):+.2f} |" for k, v in scores.items()]
    (args.out / "task_scores.md").write_text("\n".join(lines) + "\n")
    print((args.out / "task_scores.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
