"""The command line of ``gear-train``: its options (:func:`build_parser`) and their checks.

:func:`check_arguments` rejects an invalid option with a :class:`~gear_train.settings.ConfigError`
naming it, before a configuration is read or anything is built; :func:`gear_train.train.main` runs
both.
"""

from __future__ import annotations

import argparse
import math

from gear_env.config import EnvConfig

from .settings import ConfigError

__all__ = ["build_parser", "check_arguments", "INTEGER_OPTIONS"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="gear-train",
        description="Train the RL baseline (stable-baselines3) on GearVibration-v0. "
        "WARNING: model and checkpoint files are pickles; loading one executes code - "
        "load (and --resume from) only files you trust.",
        epilog="Exit status: 0 done, 2 invalid option or configuration, 1 training or resuming failed, "
        "130 interrupted (a checkpoint is written; continue with --resume).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--algo", choices=["sac", "td3", "ppo", "ars"], default="sac", help="algorithm")
    p.add_argument(
        "--config",
        help="YAML hyperparameter file, flat or rl_zoo3's (default: gear_train/hyperparams/<algo>.yml for "
        "sac, td3, ppo; gear_train/config/ars.yaml)",
    )
    p.add_argument(
        "--hyperparams",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="override configuration keys (YAML values; features.X for the observation design)",
    )
    p.add_argument(
        "--frequencies",
        type=float,
        nargs="+",
        default=[EnvConfig().excitation_frequency],
        help="excitation frequencies Omega; several = across-frequency training (one per episode)",
    )
    p.add_argument(
        "--rig",
        choices=["paper", "realistic"],
        help="the rig to train on (overrides the configuration's rig, default paper): realistic = "
        "gear_env.rig.realistic_rig, the reward on the housing accelerometers",
    )
    p.add_argument("--timesteps", type=int, help="total environment steps (overrides n_timesteps)")
    p.add_argument("--time-budget", type=float, metavar="MIN", help="stop after this many minutes of training")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=1, help="parallel envs (SubprocVecEnv when > 1)")
    p.add_argument(
        "--vec-env",
        choices=["subproc", "dummy", "batched"],
        default="subproc",
        help="batched: all envs in one compiled call (gear_env.vector; one frequency, no speed_range)",
    )
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--device", default="cpu", help="torch device")
    p.add_argument("--output", help="run directory (default runs/<algo>_omega<f>_seed<seed>)")
    p.add_argument("--resume", action="store_true", help="continue from the newest good checkpoint in --output")
    p.add_argument("--eval-freq", type=int, default=5000, help="evaluate every this many steps")
    p.add_argument("--eval-episodes", type=int, default=2, help="standard episodes (seeds 0..n-1) per frequency")
    p.add_argument("--eval-steps", type=int, default=2000, help="samples per evaluation episode")
    p.add_argument(
        "--eval-frequencies", type=float, nargs="+", help="evaluation frequencies (default: the training frequencies)"
    )
    p.add_argument("--checkpoint-freq", type=int, default=10000, help="checkpoint every this many steps")
    p.add_argument(
        "--keep",
        choices=["last", "best"],
        default="last",
        help="final/ holds the last model, or the best evaluated one (evaluations from step 0)",
    )
    p.add_argument(
        "--no-final-eval",
        dest="final_eval",
        action="store_false",
        help="skip the 8000-sample error-RMS evaluation of the final model",
    )
    p.add_argument("--no-tensorboard", action="store_true")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


#: integer options and their allowed ranges
INTEGER_OPTIONS = {
    "n_envs": (1, 256),
    "threads": (1, 1024),
    "eval_freq": (1, 10**12),
    "eval_episodes": (1, 10000),
    "eval_steps": (1, 10**9),
    "checkpoint_freq": (1, 10**12),
    "timesteps": (1, 10**12),
    "seed": (0, 2**32 - 1),
}


def check_arguments(args: argparse.Namespace) -> None:
    """Reject an invalid option (``ConfigError`` naming it) before anything is read or built."""
    for name, (lo, hi) in INTEGER_OPTIONS.items():
        v = getattr(args, name)
        if v is not None and not lo <= v <= hi:
            raise ConfigError(f"--{name.replace('_', '-')} = {v}: expected an integer in [{lo}, {hi}]")
    if args.vec_env == "batched" and len(args.frequencies) != 1:
        raise ConfigError(f"--vec-env batched runs one excitation frequency, got --frequencies {args.frequencies}")
    if args.time_budget is not None and not (math.isfinite(args.time_budget) and args.time_budget > 0):
        raise ConfigError(f"--time-budget = {args.time_budget}: expected a positive number of minutes")
    for opt in ("frequencies", "eval_frequencies"):
        freqs = getattr(args, opt) or []
        if len(set(freqs)) != len(freqs):
            raise ConfigError(f"--{opt.replace('_', '-')} {freqs}: lists a frequency twice")
        for f in freqs:
            try:
                EnvConfig(excitation_frequency=f)
            except ValueError as exc:
                raise ConfigError(f"--{opt.replace('_', '-')}: {exc}") from None
    import torch

    try:
        torch.device(args.device)
    except (RuntimeError, TypeError) as exc:
        raise ConfigError(f"--device {args.device!r}: {exc}") from None
