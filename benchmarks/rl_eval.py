"""Error-RMS change of the RL baseline at the standard frequencies, through controllers.run_episode.

    python benchmarks/rl_eval.py                       # the shipped model, Omega 0.52 / 1.05 / 2.49
    python benchmarks/rl_eval.py --model runs/x/final --seeds 0 1 2 --json out.json
    python benchmarks/rl_eval.py --controller velocity-feedback --seeds 0 1 2   # a classical one, same episodes

Per episode: 8000 samples (400 mesh periods) from the env's standard start, the controller on
from the first sample, against the same seed with the zero-force controller "none"; the metrics
of gear_env.metrics over the last 2000 samples, AC part (negative = quieter): "all dB" =
all_sensors_rms_change_db (all error sensors pooled), "y1 dB" / "y2 dB" = per_sensor_rms_change_db
(y1 is the benchmark's rms_reduction_db), "TE dB" = the dynamic transmission error's RMS change
(the benchmark's dte_rms_change_db). The table gives the median over seeds. ``--controller``
evaluates another registered controller (its standard preset at each frequency) on the same
episodes. Loading a model
executes pickled code: trusted files only.

``--rig realistic`` runs the episodes on :func:`gear_env.rig.realistic_rig` (housing, accelerometers
``ahy1, ahy2`` then shaft probes ``y1, y2``, 100 kHz, one sample of latency, the piezo actuator):
400 mesh periods from the standard start unless ``--samples``, scored over the last quarter by the
housing acceleration (both accelerometers pooled, as measured, noise included) in total, at mesh
orders 1-3 together (``orders13``: the RMS of the three lines, the whine) and at each
(:func:`gear_env.demand.mesh_order_rms_change_db`), the probe ``y1`` and the transmission
error, against the same seed uncontrolled; the table gives the mean over seeds. The ``rl`` model is
the realistic rig's own (:func:`controllers.rl.policy.default_model`) unless ``--model``::

    python benchmarks/rl_eval.py --rig realistic --seeds 0 1 2
    python benchmarks/rl_eval.py --rig realistic --controller velocity-feedback --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--model", help="model directory written by gear-train (default: the shipped model)")
    p.add_argument("--controller", default="rl", help="registered controller name (default rl)")
    p.add_argument("--frequencies", type=float, nargs="+", default=[0.52, 1.05, 2.49])
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--rig", choices=["paper", "realistic"], default="paper", help="the rig of the episodes")
    p.add_argument("--samples", type=int, help="samples per episode (default 8000; realistic: 400 mesh periods)")
    p.add_argument("--window", type=int, help="scored samples at the end (default 2000; realistic: a quarter)")
    p.add_argument("--json", help="write all results here")
    p.add_argument(
        "--metadata", action="store_true", help="store the medians as 'benchmark' in the model's metadata.json"
    )
    args = p.parse_args(argv)
    for name in ("samples", "window"):
        v = getattr(args, name)
        if v is not None and not 2 <= v <= 10**7:
            p.error(f"--{name} = {v} is invalid: give 2 to 10000000 samples")
    if args.samples is not None and args.window is not None and args.window > args.samples:
        p.error(f"--window = {args.window} is larger than --samples = {args.samples}")
    if args.rig == "realistic":
        return realistic(args)
    args.samples = 8000 if args.samples is None else args.samples
    args.window = 2000 if args.window is None else args.window

    import controllers
    from controllers.rl.evaluate import error_rms_reduction

    rows, summary = [], {}
    print(
        f"{'Omega':>6} {'seeds':>5} {'rms unctrl':>10} {'rms ctrl':>9} {'all dB':>8} "
        f"{'y1 dB':>7} {'y2 dB':>7} {'TE dB':>7} {'force rms N':>14} {'s/episode':>9}"
    )
    for f in args.frequencies:
        res = []
        for s in args.seeds:
            import gymnasium as gym

            import gear_env  # noqa: F401

            env = gym.make("GearVibration-v0", excitation_frequency=f, max_episode_steps=args.samples)
            kw = {"model_path": args.model} if args.controller == "rl" else {}
            policy = controllers.make(args.controller, env=env, **kw)
            env.close()
            t0 = time.perf_counter()
            r = error_rms_reduction(policy, f, seed=s, n_samples=args.samples, window=args.window)
            r["eval_wall_s"] = time.perf_counter() - t0
            res.append(r)
        rows.extend(res)
        med = lambda key, res=res: float(np.median([r[key] for r in res]))  # noqa: E731
        per = np.median(np.array([r["per_sensor_rms_change_db"] for r in res]), axis=0)
        force = np.median(np.array([r["force_rms_N"] for r in res], dtype=float), axis=0)
        print(
            f"{f:6.2f} {len(res):5d} {med('rms_uncontrolled'):10.3f} {med('rms_controlled'):9.3f} "
            f"{med('all_sensors_rms_change_db'):+8.2f} {per[0]:+7.2f} {per[-1]:+7.2f} {med('te_rms_change_db'):+7.2f} "
            f"{' '.join(f'{x:6.0f}' for x in force):>14} {med('eval_wall_s'):9.1f}"
            + ("  DIVERGED" if any(r["diverged"] for r in res) else "")
        )
        summary[f"{f:g}"] = {
            "all_sensors_db": round(med("all_sensors_rms_change_db"), 2),
            "y1_db": round(float(per[0]), 2),
            "y2_db": round(float(per[-1]), 2),
            "te_db": round(med("te_rms_change_db"), 2),
            "force_rms_N": [round(float(x)) for x in force],
            "diverged": any(r["diverged"] for r in res),
        }
    if args.metadata:
        write_benchmark(args, summary)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2, default=lambda o: o.item() if hasattr(o, "item") else str(o))
    return 0


def realistic_episode(controller: str, model, frequency: float, seed: int, samples, window) -> dict:
    """One episode of ``controller`` on the realistic rig at ``frequency`` against the same seed uncontrolled.

    Returns the housing changes (``housing_total_db``, ``housing_order1_db`` ...: ``ahy1, ahy2`` pooled),
    ``y1_db``, ``te_db``, ``force_rms_N`` and the episode's length; ``samples`` None: 400 mesh periods,
    ``window`` None: the last quarter.
    """
    import math

    import controllers
    from controllers.rl.evaluate import te_rms_change_db
    from gear_env.demand import mesh_order_rms, mesh_order_rms_change_db
    from gear_env.env import GearVibrationEnv
    from gear_env.metrics import db, rms_change_db, rms_per_channel
    from gear_env.rig import REALISTIC_ERROR_SENSORS, realistic_rig

    cfg = realistic_rig(frequency)
    env = GearVibrationEnv(cfg)
    fm = cfg.params.mesh_frequency(frequency)
    n = int(math.ceil(400 * cfg.sample_rate / fm)) if samples is None else int(samples)
    w = n // 4 if window is None else int(window)
    kw = {"model_path": model} if controller == "rl" and model is not None else {}
    t0 = time.perf_counter()
    rec = controllers.run_episode(controllers.make(controller, env=env, **kw), env, n, seed=seed)
    wall = time.perf_counter() - t0
    ref = controllers.run_episode(controllers.make("none", env=env), env, n, seed=seed)
    acc = [cfg.sensors.index(s) for s in REALISTIC_ERROR_SENSORS]
    y1 = cfg.sensors.index("y1")
    out = {"frequency": frequency, "seed": seed, "n_samples": n, "window": w, "diverged": rec.n_done < n}
    if out["diverged"]:
        return out
    c, r = slice(n - w, n), slice(n - w, n)
    house = mesh_order_rms_change_db(
        rec.observations[c][:, acc], rec.phases[c], ref.observations[r][:, acc], ref.phases[r]
    )
    out.update({f"housing_{k}_db": v for k, v in house.items()})
    lines = [mesh_order_rms(x.observations[w_][:, acc], x.phases[w_]) for x, w_ in ((rec, c), (ref, r))]
    out["housing_orders13_db"] = db(float(np.sqrt(np.sum(lines[0] ** 2))), float(np.sqrt(np.sum(lines[1] ** 2))))
    out["y1_db"] = rms_change_db(rec.observations[c, y1], ref.observations[r, y1])
    out["te_db"] = te_rms_change_db(rec, ref, w, env.system.p)
    out["force_rms_N"] = rms_per_channel(rec.forces[c], ac=False).tolist()
    out["eval_wall_s"] = wall
    return out


REALISTIC_COLUMNS = (
    "housing_orders13_db",
    "housing_total_db",
    "housing_order1_db",
    "housing_order2_db",
    "housing_order3_db",
    "y1_db",
    "te_db",
)


def realistic(args) -> int:
    """``--rig realistic``: the table of :func:`realistic_episode`, means over the seeds."""
    import warnings

    print(
        f"{'Omega':>6} {'seeds':>5} {'samples':>7} "
        + " ".join(f"{c[:-3]:>14}" for c in REALISTIC_COLUMNS)
        + "   force rms N"
    )
    rows, summary = [], {}
    for f in args.frequencies:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # presets tuned at another frequency
            res = [realistic_episode(args.controller, args.model, f, s, args.samples, args.window) for s in args.seeds]
        rows.extend(res)
        ok = [r for r in res if not r["diverged"]]
        mean = {c: float(np.mean([r[c] for r in ok])) if ok else float("nan") for c in REALISTIC_COLUMNS}
        force = np.mean([r["force_rms_N"] for r in ok], axis=0) if ok else [float("nan")] * 2
        print(
            f"{f:6.2f} {len(res):5d} {res[0]['n_samples']:7d} "
            + " ".join(f"{mean[c]:+14.2f}" for c in REALISTIC_COLUMNS)
            + "   "
            + " ".join(f"{x:5.0f}" for x in force)
            + ("  DIVERGED" if len(ok) < len(res) else "")
        )
        summary[f"{f:g}"] = {
            **{c: round(v, 2) for c, v in mean.items()},
            "force_rms_N": [round(float(x)) for x in force],
        }
    if args.metadata and args.controller == "rl":
        write_realistic_benchmark(args, summary)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(
                {"rows": rows, "means": summary},
                fh,
                indent=2,
                default=lambda o: o.item() if hasattr(o, "item") else str(o),
            )
    return 0


def write_realistic_benchmark(args, summary: dict) -> None:
    """The realistic rig's means into the model's ``metadata.json`` (entry ``benchmark``) with this command."""
    from pathlib import Path

    from controllers.rl.policy import REALISTIC_MODEL

    meta_file = Path(args.model or REALISTIC_MODEL) / "metadata.json"
    meta = json.loads(meta_file.read_text())
    meta["benchmark"] = {
        "command": "python benchmarks/rl_eval.py " + " ".join(sys.argv[1:]),
        "definition": f"mean over seeds {args.seeds} on gear_env.rig.realistic_rig, 400 mesh periods from the "
        "standard start, the last quarter: RMS change (dB) of the housing acceleration (ahy1, ahy2 pooled, as "
        "measured) in total, at mesh orders 1-3 together and each (gear_env.demand), of the probe y1 "
        "and of the dynamic transmission error (AC) against the same seed uncontrolled; RMS forces",
        "results": summary,
    }
    meta_file.write_text(json.dumps(meta, indent=2))


def write_benchmark(args, summary: dict) -> None:
    """The medians into the model's ``metadata.json`` (entry ``benchmark``) with this command."""
    from pathlib import Path

    from controllers.rl.policy import DEFAULT_MODEL

    meta_file = Path(args.model or DEFAULT_MODEL) / "metadata.json"
    meta = json.loads(meta_file.read_text())
    meta["benchmark"] = {
        "command": "python benchmarks/rl_eval.py " + " ".join(sys.argv[1:]),
        "definition": f"median over seeds {args.seeds} of the RMS change (dB, AC) over the last {args.window} of "
        f"{args.samples} samples from the standard start: all error sensors pooled, y1 (the benchmark's "
        "rms_reduction_db), y2, the dynamic transmission error; RMS forces; env defaults (5 kN)",
        "results": summary,
    }
    meta_file.write_text(json.dumps(meta, indent=2))


if __name__ == "__main__":
    sys.exit(main())
