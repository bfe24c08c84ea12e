"""``gear-train``: train the RL baseline (sb3-contrib ARS; stable-baselines3 SAC / TD3 / PPO) on GearVibration-v0.

For one frequency and the stock algorithms rl_zoo3 is the way (``python -m rl_zoo3.train --algo
sac --env GearVibration-v0 --gym-packages gear_env --conf-file gear_train/hyperparams/sac.yml``,
:mod:`gear_train`). ``gear-train`` does what rl_zoo3 cannot: ARS with all candidates of an update
in the compiled vector env (:mod:`gear_train.ars`; the shipped model)::

    gear-train --algo ars --frequencies 0.52 1.05 2.49 --time-budget 14 --output runs/ars

a warm start from a trained model (``init_model``, :mod:`gear_train.warm_start`), training on the
batched SB3 VecEnv (``--vec-env batched``), across frequencies (one env per frequency, one drawn
per training episode by :class:`gear_train.envs.MultiFrequencyEnv`; evaluation on each of them,
``--keep best`` by their mean dB)::

    gear-train --algo sac --frequencies 0.52 1.05 2.49 --timesteps 150000 --output runs/sac_all

a residual policy that starts as velocity feedback exactly, a time budget, and a model directory
the ``rl`` controller loads.

Hyperparameters: SAC, TD3 and PPO read rl_zoo3's files (``gear_train/hyperparams/<algo>.yml``,
the same hyperparameters rl_zoo3 trains with), ARS ``gear_train/config/ars.yaml``; ``--config``
takes a flat file or an rl_zoo3 one (:mod:`gear_train.settings`). Override any key from the
command line, values parsed as YAML::

    gear-train --hyperparams learning_rate=1e-3 features.action_scale=0.3 normalize=true

Every option and setting is checked before anything is built (:mod:`gear_train.options`,
:mod:`gear_train.settings`).
The output directory gets ``monitor/`` (Monitor CSVs), ``tb/`` (TensorBoard), ``checkpoints/``
(:mod:`gear_train.checkpoints`), ``eval/`` (EvalCallback's ``evaluations.npz`` and best
model), ``learning_curve.png`` and ``final/``: the deployable model directory (``model.zip``,
``vecnormalize.npz`` when normalising, ``metadata.json`` with the command, resolved
configuration, environment settings, seed, steps, wall time and the error-RMS reduction
measured through ``controllers.run_episode``). Load it with
``controllers.make("rl", env=env, model_path="runs/.../final")``.

A killed run continues from its newest good checkpoint with the same command plus ``--resume``
(which exits 2 when the run directory holds no checkpoint, rather than start a new run).
``init_model: DIR`` (ARS) starts from a trained model's weights (:mod:`gear_train.warm_start`);
``metadata.json``'s ``init_model`` then holds that model's commands and wall time, and the chain's.

Exit status: 0 done; 2 invalid option or configuration (one line naming the file, the key and
what is expected); 1 training or resuming failed; 130 interrupted (a checkpoint is written).

Loading a model or a checkpoint executes pickled code: load only files you trust.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from controllers.identification.path import json_default
from controllers.rl.features import FeatureConfig

from .checkpoints import (
    Clock,
    ResumeError,
    load_newest_good,
    read_progress,
    save_checkpoint,
    write_progress,
)
from .checkpoints import checkpoint_file as _ckpt_file
from .envs import StandardEpisodes, make_env
from .model_start import best_model as _best_model
from .model_start import zero_action_layer
from .monitoring import make_callbacks, plot_learning_curve, restore_evaluations, uncontrolled_cost
from .options import build_parser, check_arguments
from .run import Run, prepare_run
from .settings import ConfigError, apply_overrides, load_config
from .warm_start import chain_record, warm_start

__all__ = ["main", "train", "build_parser", "load_config", "apply_overrides", "ConfigError"]

EXIT_CONFIG, EXIT_FAILED, EXIT_INTERRUPTED = 2, 1, 130


# -- environments and model --------------------------------------------------------------------------
def _train_env(frequencies, trainer):
    t = trainer
    draw = {"speed_range": t["speed_range"], "standard_fraction": t["standard_fraction"]}
    return make_env(
        frequencies, t["max_episode_steps"], FeatureConfig.from_dict(t["features"]), t["env_kwargs"], **draw
    )


def _eval_env(frequencies, seeds, max_episode_steps, features, env_kwargs):
    from stable_baselines3.common.monitor import Monitor

    return Monitor(
        StandardEpisodes(frequencies, seeds, max_episode_steps, FeatureConfig.from_dict(features), env_kwargs)
    )


def _make_envs(run: Run):
    """``(training VecEnv, evaluation VecEnv)`` without normalisation."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from .vec_features import batched_venv

    a, t = run.args, run.trainer
    (run.out / "monitor").mkdir(exist_ok=True)
    if a.vec_env == "batched":
        venv = batched_venv(a.frequencies, a.n_envs, t, a.seed, run.out / "monitor")
    else:
        vec_cls = SubprocVecEnv if a.n_envs > 1 and a.vec_env == "subproc" else DummyVecEnv
        venv = make_vec_env(
            functools.partial(_train_env, a.frequencies, t),
            n_envs=a.n_envs,
            seed=a.seed,
            monitor_dir=str(run.out / "monitor"),
            vec_env_cls=vec_cls,
            monitor_kwargs={"override_existing": not run.resuming},
        )
    eval_venv = DummyVecEnv(
        [
            functools.partial(
                _eval_env,
                a.eval_frequencies or a.frequencies,
                list(range(a.eval_episodes)),
                a.eval_steps,
                t["features"],
                t["env_kwargs"],
            )
        ]
    )
    return venv, eval_venv


def _new_model(run: Run, venv):
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.vec_env import VecNormalize

    from .algorithms import algorithm_class

    t, a = run.trainer, run.args
    if t["normalize"]:
        venv = VecNormalize(venv, gamma=run.algo_kwargs.get("gamma", 0.99), **t["normalize_kwargs"])
    kw = dict(run.algo_kwargs)
    if t["noise_type"] == "normal":
        n_act = venv.action_space.shape[0]
        kw["action_noise"] = NormalActionNoise(np.zeros(n_act), float(t["noise_std"]) * np.ones(n_act))
    tb = None if a.no_tensorboard else str(run.out / "tb")
    try:
        model = algorithm_class(a.algo)(
            t["policy"], venv, seed=a.seed, device=a.device, tensorboard_log=tb, verbose=0, **kw
        )
    except (TypeError, ValueError, AssertionError) as exc:
        raise ConfigError(f"{a.algo.upper()} rejects the configuration: {exc}") from None
    if FeatureConfig.from_dict(t["features"]).residual and a.algo != "ars":  # ARS: zero_policy
        zero_action_layer(model, t["initial_log_std"])
    if t["init_model"] is not None:  # gear_train.warm_start
        if a.algo != "ars":
            raise ConfigError(f"init_model: a warm start is implemented for ars only, not {a.algo}")
        base = venv.get_attr("unwrapped")[0]
        try:
            warm_start(model, t["init_model"], t["features"], base.sensors, base.actuators)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    return model


def _attach_candidates(run: Run, model) -> None:
    """ARS: its candidates run in the batched env at the training frequencies (gear_train.ars)."""
    if run.args.algo == "ars":
        t = run.trainer
        try:
            model.attach(
                run.args.frequencies, t["max_episode_steps"], FeatureConfig.from_dict(t["features"]), t["env_kwargs"]
            )
        except ValueError as exc:
            raise ConfigError(f"ARS rejects the configuration: {exc}") from None


def _resumed_model(run: Run, venv):
    """The model from the newest good checkpoint (reported in ``run.json``'s ``resumed_from``)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from .algorithms import algorithm_class

    folder, a = run.out / "checkpoints", run.args
    tb = None if a.no_tensorboard else str(run.out / "tb")

    def load(ckpt: Path, steps: int):
        env = venv
        if run.trainer["normalize"]:  # pickled: our own checkpoint
            env = VecNormalize.load(str(_ckpt_file(folder, "vecnormalize", steps)), venv)
        return algorithm_class(a.algo).load(str(ckpt), env=env, device=a.device, tensorboard_log=tb)

    model, ckpt = load_newest_good(folder, load, run.off_policy)
    n_buffer = int(model.replay_buffer.size()) if run.off_policy else 0
    clock = read_progress(folder)
    print(
        f"resuming {run.out} from {ckpt.name} ({model.num_timesteps} steps, {clock.wall_before:.0f} s so far, "
        f"replay buffer {n_buffer} transitions)",
        file=sys.stderr,
    )
    run.resumed_from.append(
        {"checkpoint": ckpt.name, "timesteps": int(model.num_timesteps), "replay_buffer_size": n_buffer}
    )
    run.write_json()
    return model, clock


def _evaluation_venv(run: Run, eval_venv):
    from stable_baselines3.common.vec_env import VecNormalize

    if not run.trainer["normalize"]:
        return eval_venv
    nk = {k: v for k, v in run.trainer["normalize_kwargs"].items() if k != "norm_reward"}
    return VecNormalize(eval_venv, training=False, norm_reward=False, **nk)


# -- training ------------------------------------------------------------------------------------
def _learn(run: Run, model, eval_venv, clock: Clock) -> bool:
    """Train up to ``n_timesteps`` (or the time budget); True when interrupted (a checkpoint is written)."""
    a = run.args
    budget_s = None if a.time_budget is None else 60.0 * a.time_budget
    per_call = model.pop_size if a.algo == "ars" else a.n_envs  # env steps per callback call
    evalcb, callbacks = make_callbacks(run.out, a, eval_venv, clock, budget_s, run.off_policy, per_call)
    if run.resuming:
        restore_evaluations(evalcb, run.out / "eval" / "evaluations.npz")
    if a.algo == "ars":  # the training curve, one row per update (gear_train.ars.training_progress)
        from .ars import trim_progress

        model.progress_path = run.out / "progress.csv"
        trim_progress(model.progress_path, model.num_timesteps)
    unc = uncontrolled_cost(eval_venv)
    remaining = run.trainer["n_timesteps"] - model.num_timesteps
    interrupted = False
    if remaining > 0:
        try:
            model.learn(
                remaining,
                callback=callbacks,
                reset_num_timesteps=not run.resuming,
                tb_log_name="run",
                progress_bar=False,
            )
        except KeyboardInterrupt:
            interrupted = True
            path = save_checkpoint(run.out / "checkpoints", model, model.get_env(), run.off_policy, clock)
            print(f"\ninterrupted: checkpoint {path.name} written; continue with --resume", file=sys.stderr)
    plot_learning_curve(run.out, unc)
    return interrupted


def _write_final(run: Run, model, clock: Clock, kept: dict | None = None) -> tuple[Path, dict[str, Any]]:
    """``final/``: model, plain normalisation statistics and ``metadata.json``."""
    import stable_baselines3
    import torch

    from controllers.rl.policy import save_normalization

    a, t = run.args, run.trainer
    final = run.out / "final"
    final.mkdir(exist_ok=True)
    model.save(str(final / "model.zip"))
    venv = model.get_env()
    if t["normalize"]:
        save_normalization(final / "vecnormalize.npz", venv)
    elif (final / "vecnormalize.npz").exists():
        (final / "vecnormalize.npz").unlink()
    base = venv.get_attr("unwrapped")[0]
    env_settings = {k: v for k, v in base.config.to_dict().items() if k != "excitation_frequency"}
    meta: dict[str, Any] = {
        "format": 1,
        "algorithm": a.algo,
        "rig": t["rig"],
        "commands": run.commands,
        "config": run.cfg,
        "features": FeatureConfig.from_dict(t["features"]).to_dict(),
        "normalize": bool(t["normalize"]),
        "env_kwargs": t["env_kwargs"],
        "frequencies": a.frequencies,
        "speed_range": t["speed_range"],
        "standard_fraction": t["standard_fraction"] if t["speed_range"] is not None else None,
        "max_episode_steps": t["max_episode_steps"],
        "env": env_settings,
        "sensors": list(base.sensors),
        "actuators": list(base.actuators),
        "seed": a.seed,
        "n_envs": a.n_envs,
        "torch_threads": a.threads,
        "device": a.device,
        "timesteps": int(model.num_timesteps),
        "train_wall_s": round(clock.wall(), 1),
        "train_cpu_s": round(clock.cpu(), 1),  # main process (learner + evaluations); the machine may be shared
        "time_budget_min": a.time_budget,
        "versions": {
            "python": sys.version.split()[0],
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "numpy": np.__version__,
        },
        "reward": (
            f"r = reward_scale * (env reward {base.config.reward!r} (gear_env.reward) - effort_weight * mean_j(a_j^2)),"
            " clipped at -reward_clip" + _reward_sensors_note(t["features"])
        ),
    }
    if kept is not None:
        meta["kept"] = kept
    if t["init_model"] is not None:  # the start model's commands and wall time, and the whole chain's
        meta["init_model"] = chain_record(t["init_model"], clock.wall())
        meta["chain_train_wall_s"] = meta["init_model"]["chain_train_wall_s"]
    (final / "metadata.json").write_text(json.dumps(meta, indent=2, default=json_default))
    return final, meta


def _reward_sensors_note(features: dict[str, Any]) -> str:
    """The metadata's words for ``features.reward_sensors`` (empty without it)."""
    names = FeatureConfig.from_dict(features).reward_sensors
    if names is None:
        return ""
    return f"; its vibration term over the sensors {list(names)} only (gear_train.envs.SensorSubsetReward)"


def _final_evaluation(run: Run, final: Path, meta: dict[str, Any]) -> None:
    """Error-RMS reduction of the final model through ``controllers.run_episode``, into ``metadata.json``."""
    from controllers.rl.evaluate import error_rms_reduction
    from controllers.rl.policy import RLController

    policy = RLController(model_path=final)
    results = []
    for f in run.args.eval_frequencies or run.args.frequencies:
        r = error_rms_reduction(policy, f, seed=0, n_samples=8000, window=2000, env_kwargs=run.trainer["env_kwargs"])
        results.append(r)
        print(
            f"Omega {f:g}: error RMS {r['rms_uncontrolled']:.3f} -> {r['rms_controlled']:.3f} b_c, "
            f"reduction {r['reduction_db']:+.2f} dB (y per sensor "
            f"{', '.join(f'{x:+.2f}' for x in r['reduction_db_per_sensor'])} dB)",
            file=sys.stderr,
        )
    meta["evaluation"] = {
        "definition": "20 log10(rms_ctrl / rms_unctrl), AC part of all error sensors, "
        "last 2000 of 8000 samples, seed 0, via controllers.run_episode",
        "results": results,
    }
    (final / "metadata.json").write_text(json.dumps(meta, indent=2, default=json_default))


def train(args: argparse.Namespace) -> Path:
    """Run (or resume) a training; returns the final model directory. ``SystemExit(130)`` when interrupted."""
    import torch

    run = prepare_run(args)
    torch.set_num_threads(args.threads)
    (run.out / "checkpoints").mkdir(parents=True, exist_ok=True)
    run.write_json()
    venv, eval_venv = _make_envs(run)
    if run.resuming:
        model, clock = _resumed_model(run, venv)
    else:
        model, clock = _new_model(run, venv), Clock()
        for f in (run.out / "eval").glob("evaluations.npz"):  # a fresh run starts a clean curve
            f.unlink()
    _attach_candidates(run, model)
    eval_venv = _evaluation_venv(run, eval_venv)
    clock = Clock(clock.wall_before, clock.cpu_before)  # the clock runs from here
    interrupted = _learn(run, model, eval_venv, clock)
    write_progress(run.out / "checkpoints", model.num_timesteps, clock)
    if interrupted:
        raise SystemExit(EXIT_INTERRUPTED)
    kept = None
    if args.keep == "best":
        model, kept = _best_model(run, model)
    final, meta = _write_final(run, model, clock, kept)
    if args.final_eval:
        _final_evaluation(run, final, meta)
    print(f"final model: {final} ({model.num_timesteps} steps, {clock.wall():.0f} s)", file=sys.stderr)
    return final


# -- command line (the options: gear_train.options) ----------------------------------------------
def main(argv: list[str] | None = None) -> int:
    """The console script; returns the exit status (see ``--help``)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError:
        print("gear-train needs stable-baselines3 and torch: pip install gear-avc[rl]", file=sys.stderr)
        return EXIT_FAILED
    try:
        check_arguments(args)
        train(args)
    except ConfigError as exc:
        print(f"gear-train: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except (ResumeError, ValueError, RuntimeError, OSError) as exc:
        print(f"gear-train: failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    return 0


if __name__ == "__main__":
    sys.exit(main())
