"""A ``gear-train`` run: its directory, validated settings and history (read before anything is written).

:func:`prepare_run` reads the command line, the configuration file (or, with ``--resume``, the
run's own ``run.json``) and the ``--hyperparams`` overrides, and validates them; a
:class:`~gear_train.settings.ConfigError` names what is wrong.
"""

from __future__ import annotations

import argparse
import json
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .checkpoints import list_checkpoints
from .settings import ConfigError, apply_overrides, apply_rig, default_config, load_config, split_config

__all__ = ["Run", "prepare_run", "OFF_POLICY"]

OFF_POLICY = ("sac", "td3")


@dataclass
class Run:
    """One training run: its directory, validated settings and history."""

    out: Path
    args: argparse.Namespace
    cfg: dict[str, Any]
    trainer: dict[str, Any]
    algo_kwargs: dict[str, Any]
    commands: list[str]
    resumed_from: list[dict[str, Any]] = field(default_factory=list)
    resuming: bool = False

    @property
    def off_policy(self) -> bool:
        return self.args.algo in OFF_POLICY

    def write_json(self) -> None:
        a = self.args
        (self.out / "run.json").write_text(
            json.dumps(
                {
                    "algo": a.algo,
                    "seed": a.seed,
                    "frequencies": a.frequencies,
                    "config": self.cfg,
                    "commands": self.commands,
                    "resumed_from": self.resumed_from,
                },
                indent=2,
            )
        )


# -- settings ------------------------------------------------------------------------------------
def _run_directory(args) -> Path:
    if args.output:
        return Path(args.output)
    return Path("runs") / f"{args.algo}_omega{'-'.join(f'{f:g}' for f in args.frequencies)}_seed{args.seed}"


def _saved_run(out: Path, args) -> dict[str, Any]:
    f = out / "run.json"
    try:
        saved = json.loads(f.read_text())
        keys = {k: saved[k] for k in ("algo", "seed", "frequencies", "config", "commands")}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{f}: cannot resume: the run description is missing or damaged ({exc})") from None
    if not isinstance(keys["config"], dict) or not isinstance(keys["commands"], list):
        raise ConfigError(f"{f}: cannot resume: config must be a mapping and commands a list")
    if (keys["algo"], keys["seed"], keys["frequencies"]) != (args.algo, args.seed, args.frequencies):
        raise ConfigError(
            f"--resume: {out} was trained with algo={keys['algo']} seed={keys['seed']} "
            f"frequencies={keys['frequencies']}; give the same options"
        )
    return {**keys, "resumed_from": list(saved.get("resumed_from", []))}


def prepare_run(args) -> Run:
    """Read and validate everything (nothing is written): a :class:`ConfigError` names what is wrong."""
    out = _run_directory(args)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--output {str(out)!r} is a file, not a run directory")
    has_checkpoint = bool(list_checkpoints(out / "checkpoints"))
    if has_checkpoint and not args.resume:
        raise ConfigError(
            f"{out} already holds checkpoints: add --resume to continue that run, or choose another --output"
        )
    if args.resume and not has_checkpoint:
        raise ConfigError(
            f"--resume: {out / 'checkpoints'} holds no checkpoint to resume; drop --resume to start a new run"
        )
    command = "gear-train " + shlex.join(args.argv)
    if has_checkpoint:
        saved = _saved_run(out, args)
        cfg, source = saved["config"], str(out / "run.json")
        commands, resumed_from = saved["commands"] + [command], saved["resumed_from"]
    else:
        source = str(args.config) if args.config else str(default_config(args.algo))
        cfg = load_config(args.algo, args.config)
        if args.hyperparams:
            cfg = apply_overrides(cfg, args.hyperparams)
            source += " with --hyperparams " + " ".join(args.hyperparams)
        commands, resumed_from = [command], []
    if args.timesteps is not None:  # also extends a finished or killed run
        cfg["n_timesteps"] = args.timesteps
    rig = getattr(args, "rig", None)
    if rig is not None:
        if has_checkpoint and cfg.get("rig", "paper") != rig:
            raise ConfigError(f"--resume: {out} was trained on the {cfg.get('rig', 'paper')} rig; give the same --rig")
        cfg["rig"] = rig
    trainer, algo_kwargs = split_config(cfg, args.algo, source)
    apply_rig(trainer, [*args.frequencies, *(getattr(args, "eval_frequencies", None) or [])], source)
    check_sensors(trainer, source)
    if getattr(args, "vec_env", None) == "batched" and trainer["features"].get("reward_sensors") is not None:
        raise ConfigError(f"{source}: features.reward_sensors: --vec-env batched scores every sensor; use subproc")
    return Run(out, args, cfg, trainer, algo_kwargs, commands, resumed_from, resuming=has_checkpoint)


def check_sensors(trainer: dict[str, Any], source: str) -> None:
    """The feature options' sensor names against the env's sensors: ``features.reward_sensors`` among them,
    and, for a residual policy, one feedback sensor per actuator (``features.feedback_sensors``)."""
    from controllers.rl.features import FeatureConfig
    from controllers.rl.speed import feedback_index
    from gear_env.config import EnvConfig

    env = EnvConfig.from_kwargs(**trainer["env_kwargs"])
    features = FeatureConfig.from_dict(trainer["features"])
    names = features.reward_sensors
    if names is not None:
        missing = [n for n in names if n not in env.sensors]
        if missing:
            raise ConfigError(
                f"{source}: features.reward_sensors: {missing} are not among the env's sensors {list(env.sensors)}"
            )
        if env.reward != "normalised":
            raise ConfigError(
                f"{source}: features.reward_sensors needs env_kwargs reward 'normalised', not {env.reward!r}"
            )
    if features.residual:
        try:
            feedback_index(features, env.sensors, env.actuators)
        except ValueError as exc:
            raise ConfigError(f"{source}: features: {exc}") from None
