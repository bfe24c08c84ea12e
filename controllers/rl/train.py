"""``gear-train``: train the RL baseline (stable-baselines3 SAC / TD3 / PPO) on GearVibration-v0.

Per frequency (the shipped model)::

    gear-train --algo sac --frequencies 0.52 --seed 0 --output runs/sac_0.52

Across frequencies (one env per frequency, one drawn per training episode by
:class:`controllers.rl.wrappers.MultiFrequencyEnv`; evaluation on each of them)::

    gear-train --algo sac --frequencies 0.52 1.05 2.49 --timesteps 150000 --output runs/sac_all

Hyperparameters come from ``controllers/rl/config/<algo>.yaml`` (or ``--config``); override
any key from the command line, RL-Zoo style, values parsed as YAML::

    gear-train --hyperparams learning_rate=1e-3 features.action_scale=0.3 normalize=true

The output directory gets ``monitor/`` (Monitor CSVs), ``tb/`` (TensorBoard), ``checkpoints/``
(model, replay buffer and VecNormalize every ``--checkpoint-freq`` steps), ``eval/``
(EvalCallback's ``evaluations.npz`` and best model), ``learning_curve.png`` and ``final/``: the
deployable model directory (``model.zip``, ``vecnormalize.npz`` when normalising,
``metadata.json`` with the command, resolved configuration, seed, steps, wall time and the
error-RMS reduction measured through ``controllers.run_episode``). Load it with
``controllers.make("rl", env=env, model_path="runs/.../final")``.

A killed run continues from its last checkpoint with the same command plus ``--resume``.

Loading a model or a checkpoint executes pickled code: load only files you trust.
"""

from __future__ import annotations

import argparse
import copy
import functools
import inspect
import json
import math
import re
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from .wrappers import FeatureConfig, GearFeatureWrapper, make_env

__all__ = ["main", "load_config", "apply_overrides", "train"]

CONFIG_DIR = Path(__file__).resolve().parent / "config"
TRAINER_KEYS = {"n_timesteps", "policy", "normalize", "normalize_kwargs", "max_episode_steps", "features",
                "env_kwargs", "noise_type", "noise_std"}
OFF_POLICY = ("sac", "td3")


# -- configuration ----------------------------------------------------------------------------
def load_config(algo: str, path: str | Path | None = None) -> dict[str, Any]:
    """The YAML configuration of ``algo`` (the repository's default, or ``path``)."""
    import yaml

    p = Path(path) if path is not None else CONFIG_DIR / f"{algo}.yaml"
    if not p.is_file():
        raise ValueError(f"configuration file {str(p)!r} does not exist")
    cfg = yaml.safe_load(p.read_text())
    if not isinstance(cfg, dict):
        raise ValueError(f"{p}: the configuration must be a mapping of hyperparameters")
    return cfg


def apply_overrides(cfg: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Apply ``key=value`` overrides (value parsed as YAML; ``a.b=v`` sets a nested key).

    >>> apply_overrides({"features": {"harmonics": 3}, "gamma": 0.98},
    ...                 ["features.harmonics=5", "gamma=0.99", "policy_kwargs={net_arch: [32]}"])
    {'features': {'harmonics': 5}, 'gamma': 0.99, 'policy_kwargs': {'net_arch': [32]}}
    """
    import yaml

    out = copy.deepcopy(cfg)
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"hyperparameter override {item!r} is invalid: write key=value")
        key, raw = item.split("=", 1)
        key = key.strip()
        if not key or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", key):
            raise ValueError(f"hyperparameter override {item!r}: {key!r} is not a valid key")
        value = yaml.safe_load(raw) if raw.strip() else None
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            if not isinstance(node.get(p, {}), dict):
                raise ValueError(f"hyperparameter override {item!r}: {p!r} is not a mapping")
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return out


def _split_config(cfg: dict[str, Any], algo: str) -> tuple[dict[str, Any], dict[str, Any]]:
    from .policy import algorithm_class

    trainer = {k: v for k, v in cfg.items() if k in TRAINER_KEYS}
    algo_kwargs = {k: v for k, v in cfg.items() if k not in TRAINER_KEYS}
    allowed = set(inspect.signature(algorithm_class(algo).__init__).parameters) - {"self", "env", "policy"}
    bad = set(algo_kwargs) - allowed - {"seed", "device", "tensorboard_log", "verbose"}
    if bad:
        raise ValueError(f"unknown hyperparameter(s) {sorted(bad)} for {algo.upper()}; "
                         f"trainer keys are {sorted(TRAINER_KEYS)}")
    for k in ("seed", "device", "tensorboard_log", "verbose"):
        if k in algo_kwargs:
            raise ValueError(f"set {k!r} with its command-line option, not in the configuration")
    trainer.setdefault("n_timesteps", 50000)
    trainer.setdefault("policy", "MlpPolicy")
    trainer.setdefault("normalize", False)
    trainer.setdefault("normalize_kwargs", {})
    trainer.setdefault("max_episode_steps", 1000)
    trainer.setdefault("features", {})
    trainer.setdefault("env_kwargs", {})
    if not isinstance(trainer["features"], dict) or not isinstance(trainer["env_kwargs"], dict):
        raise ValueError("'features' and 'env_kwargs' must be mappings")
    for k in ("n_timesteps", "max_episode_steps"):
        if isinstance(trainer[k], float) and trainer[k].is_integer():
            trainer[k] = int(trainer[k])
        if isinstance(trainer[k], bool) or not isinstance(trainer[k], int) or trainer[k] < 1:
            raise ValueError(f"{k} = {trainer[k]!r} is invalid: it must be a positive integer")
    return trainer, algo_kwargs


# -- environments -----------------------------------------------------------------------------
class StandardEpisodes(GearFeatureWrapper):
    """Evaluation env: cycles through fixed ``(frequency, seed)`` episodes.

    ``restart()`` goes back to the first episode, so every evaluation runs the same episodes.
    """

    def __init__(self, frequencies: list[float], seeds: list[int], max_episode_steps: int,
                 config: FeatureConfig, env_kwargs: dict[str, Any]) -> None:
        from .wrappers import MultiFrequencyEnv

        inner = MultiFrequencyEnv(frequencies, max_episode_steps, **env_kwargs)
        super().__init__(inner, config)
        self.episodes = [(float(f), int(s)) for f in frequencies for s in seeds]
        self._next = 0

    def restart(self) -> None:
        self._next = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        f, s = self.episodes[self._next % len(self.episodes)]
        self._next += 1
        return super().reset(seed=s, options={"excitation_frequency": f})


def _train_env(frequencies: list[float], max_episode_steps: int, features: dict[str, Any],
               env_kwargs: dict[str, Any]):
    return make_env(frequencies, max_episode_steps, FeatureConfig.from_dict(features), env_kwargs)


def _eval_env(frequencies, seeds, max_episode_steps, features, env_kwargs):
    from stable_baselines3.common.monitor import Monitor

    return Monitor(StandardEpisodes(frequencies, seeds, max_episode_steps, FeatureConfig.from_dict(features),
                                    env_kwargs))


# -- callbacks (built lazily: they subclass SB3 classes) -------------------------------------------
def _callbacks(out: Path, args, eval_venv, wall_before: float, t_start: float, budget_s: float | None,
               cpu_before: float, cpu_start: float):
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
    from tqdm.auto import tqdm

    class FixedEpisodeEval(EvalCallback):
        """EvalCallback whose every evaluation runs the same standard episodes."""

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.env_method("restart")
            return super()._on_step()

    class Checkpoint(CheckpointCallback):
        """Checkpoint + training wall time; keeps only the newest replay buffer (they are large)."""

        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                super()._on_step()
                _write_progress(out, self.num_timesteps, wall_before + time.perf_counter() - t_start,
                                cpu_before + time.process_time() - cpu_start)
                buffers = sorted(Path(self.save_path).glob(f"{self.name_prefix}_replay_buffer_*_steps.pkl"),
                                 key=_steps_of)
                for b in buffers[:-1]:
                    b.unlink()
            return True

    class Progress(BaseCallback):
        """tqdm progress bar over all timesteps (resumed runs start at the checkpoint)."""

        def _on_training_start(self) -> None:
            total = self.locals["total_timesteps"]
            self.bar = tqdm(total=total, initial=self.model.num_timesteps, unit="step", dynamic_ncols=True,
                            disable=args.no_progress, desc=f"{args.algo.upper()} training")

        def _on_step(self) -> bool:
            self.bar.update(self.model.num_timesteps - self.bar.n)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    class WallBudget(BaseCallback):
        """Stop training when the wall-clock budget (all resumed parts together) is used up."""

        def _on_step(self) -> bool:
            return budget_s is None or wall_before + time.perf_counter() - t_start < budget_s

    n_envs = args.n_envs
    evalcb = FixedEpisodeEval(eval_venv, n_eval_episodes=len(eval_venv.get_attr("episodes")[0]),
                              eval_freq=max(args.eval_freq // n_envs, 1), log_path=str(out / "eval"),
                              best_model_save_path=str(out / "eval"), deterministic=True, verbose=0)
    ckpt = Checkpoint(save_freq=max(args.checkpoint_freq // n_envs, 1), save_path=str(out / "checkpoints"),
                      name_prefix="rl_model", save_replay_buffer=args.algo in OFF_POLICY,
                      save_vecnormalize=True, verbose=0)
    return evalcb, [evalcb, ckpt, Progress(), WallBudget()]


def _steps_of(p: Path) -> int:
    m = re.search(r"_(\d+)_steps", p.name)
    return int(m.group(1)) if m else -1


def _write_progress(out: Path, timesteps: int, wall_s: float, cpu_s: float) -> None:
    (out / "checkpoints" / "progress.json").write_text(
        json.dumps({"timesteps": int(timesteps), "wall_s": wall_s, "cpu_s": cpu_s}))


def _latest_checkpoint(out: Path) -> Path | None:
    ckpts = sorted((out / "checkpoints").glob("rl_model_*_steps.zip"), key=_steps_of)
    return ckpts[-1] if ckpts else None


# -- learning curve ---------------------------------------------------------------------------
def _monitor_episodes(folder: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wall time, length, return) of every training episode in the Monitor CSVs, in time order."""
    rows = []
    for f in sorted(folder.glob("*monitor.csv")):
        lines = f.read_text().splitlines()
        if len(lines) < 3 or not lines[0].startswith("#"):
            continue
        t0 = json.loads(lines[0][1:]).get("t_start", 0.0)
        header = lines[1].split(",")
        ir, il, it = header.index("r"), header.index("l"), header.index("t")
        for line in lines[2:]:
            v = line.split(",")
            if len(v) == len(header):
                rows.append((t0 + float(v[it]), float(v[il]), float(v[ir])))
    if not rows:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    a = np.array(sorted(rows))
    return a[:, 0], a[:, 1], a[:, 2]


def plot_learning_curve(out: Path, uncontrolled_cost: float | None = None) -> Path:
    """``learning_curve.png``: mean per-step cost (-reward) of training and evaluation episodes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    _, length, ret = _monitor_episodes(out / "monitor")
    if len(ret):
        ax.plot(np.cumsum(length), -ret / length, ".", ms=3, alpha=0.5, color="C0", label="training episodes")
    ev = out / "eval" / "evaluations.npz"
    if ev.is_file():
        with np.load(ev) as d:
            ts, cost = d["timesteps"], -d["results"] / np.maximum(d["ep_lengths"], 1)
        if len(ts):
            ax.plot(ts, cost.mean(axis=1), "o-", color="C1", label="evaluation (standard episodes)")
    if uncontrolled_cost is not None:
        ax.axhline(uncontrolled_cost, color="k", ls="--", lw=1, label="no control (evaluation episodes)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean cost per step (-reward)")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best")
    ax.set_title(f"{out.name}: training reward (effort_weight 0: mean squared error, b_c^2)", fontsize=9)
    fig.tight_layout()
    path = out / "learning_curve.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _uncontrolled_cost(eval_venv) -> float:
    """Mean per-step cost (-reward) of the evaluation episodes with zero action."""
    eval_venv.env_method("restart")
    n = len(eval_venv.get_attr("episodes")[0])
    costs = []
    eval_venv.reset()
    total, steps = 0.0, 0
    while len(costs) < n:
        _, r, done, _ = eval_venv.step(np.zeros((1, eval_venv.action_space.shape[0]), dtype=np.float32))
        total -= float(eval_venv.get_original_reward()[0] if hasattr(eval_venv, "get_original_reward") else r[0])
        steps += 1
        if done[0]:
            costs.append(total / steps)
            total, steps = 0.0, 0
    eval_venv.env_method("restart")
    return float(np.mean(costs))


# -- training ---------------------------------------------------------------------------------
def train(args: argparse.Namespace) -> Path:
    """Run (or resume) a training; returns the final model directory."""
    import stable_baselines3
    import torch
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    from .evaluate import error_rms_reduction
    from .policy import RLController, algorithm_class, save_normalization

    torch.set_num_threads(args.threads)
    out = Path(args.output) if args.output else Path("runs") / (
        f"{args.algo}_omega{'-'.join(f'{f:g}' for f in args.frequencies)}_seed{args.seed}")
    ckpt = _latest_checkpoint(out)
    if ckpt is not None and not args.resume:
        raise SystemExit(f"{out} already holds checkpoints: add --resume to continue that run, "
                         "or choose another --output")
    if args.resume and ckpt is None:
        print(f"--resume: no checkpoint in {out / 'checkpoints'}, starting from scratch", file=sys.stderr)
    resuming = ckpt is not None
    out.mkdir(parents=True, exist_ok=True)
    (out / "checkpoints").mkdir(exist_ok=True)

    command = "gear-train " + shlex.join(args.argv)
    if resuming:
        saved = json.loads((out / "run.json").read_text())
        cfg = saved["config"]
        if args.timesteps is not None:  # extending a finished or killed run
            cfg["n_timesteps"] = args.timesteps
        commands = saved["commands"] + [command]
        resumed_from = saved.get("resumed_from", [])
        if saved["algo"] != args.algo or saved["seed"] != args.seed or saved["frequencies"] != args.frequencies:
            raise SystemExit(f"--resume: {out} was trained with algo={saved['algo']} seed={saved['seed']} "
                             f"frequencies={saved['frequencies']}; give the same options")
    else:
        cfg = apply_overrides(load_config(args.algo, args.config), args.hyperparams)
        if args.timesteps is not None:
            cfg["n_timesteps"] = args.timesteps
        commands = [command]
        resumed_from = []
    trainer, algo_kwargs = _split_config(cfg, args.algo)
    FeatureConfig.from_dict(trainer["features"])  # validate before starting processes

    def write_run_json() -> None:
        (out / "run.json").write_text(json.dumps(
            {"algo": args.algo, "seed": args.seed, "frequencies": args.frequencies, "config": cfg,
             "commands": commands, "resumed_from": resumed_from}, indent=2))

    write_run_json()

    env_fn = functools.partial(_train_env, args.frequencies, trainer["max_episode_steps"], trainer["features"],
                               trainer["env_kwargs"])
    vec_cls = SubprocVecEnv if args.n_envs > 1 and args.vec_env == "subproc" else DummyVecEnv
    (out / "monitor").mkdir(exist_ok=True)
    venv = make_vec_env(env_fn, n_envs=args.n_envs, seed=args.seed, monitor_dir=str(out / "monitor"),
                        vec_env_cls=vec_cls, monitor_kwargs={"override_existing": not resuming})
    eval_venv = DummyVecEnv([functools.partial(_eval_env, args.eval_frequencies or args.frequencies,
                                               list(range(args.eval_episodes)), args.eval_steps,
                                               trainer["features"], trainer["env_kwargs"])])
    if trainer["normalize"]:
        nk = dict(trainer["normalize_kwargs"])
        if resuming:
            vn_file = out / "checkpoints" / f"rl_model_vecnormalize_{_steps_of(ckpt)}_steps.pkl"
            venv = VecNormalize.load(str(vn_file), venv)  # pickled: our own checkpoint
        else:
            venv = VecNormalize(venv, gamma=algo_kwargs.get("gamma", 0.99), **nk)
        eval_venv = VecNormalize(eval_venv, training=False, norm_reward=False,
                                 **{k: v for k, v in nk.items() if k not in ("norm_reward",)})

    cls = algorithm_class(args.algo)
    tb = None if args.no_tensorboard else str(out / "tb")
    if resuming:
        model = cls.load(str(ckpt), env=venv, device=args.device, tensorboard_log=tb)
        rb = out / "checkpoints" / f"rl_model_replay_buffer_{_steps_of(ckpt)}_steps.pkl"
        if args.algo in OFF_POLICY:
            if rb.is_file():
                model.load_replay_buffer(str(rb))
            else:
                print(f"--resume: replay buffer {rb.name} missing, continuing with an empty buffer",
                      file=sys.stderr)
        progress = out / "checkpoints" / "progress.json"
        done = json.loads(progress.read_text()) if progress.is_file() else {}
        wall_before, cpu_before = float(done.get("wall_s", 0.0)), float(done.get("cpu_s", 0.0))
        n_buffer = int(model.replay_buffer.size()) if args.algo in OFF_POLICY else 0
        print(f"resuming {out} from {ckpt.name} ({model.num_timesteps} steps, {wall_before:.0f} s so far, "
              f"replay buffer {n_buffer} transitions)", file=sys.stderr)
        resumed_from.append({"checkpoint": ckpt.name, "timesteps": int(model.num_timesteps),
                             "replay_buffer_size": n_buffer})
        write_run_json()
    else:
        kw = dict(algo_kwargs)
        if trainer.get("noise_type"):
            if trainer["noise_type"] != "normal":
                raise ValueError(f"noise_type {trainer['noise_type']!r} is invalid: only 'normal' is supported")
            n_act = venv.action_space.shape[0]
            kw["action_noise"] = NormalActionNoise(np.zeros(n_act), float(trainer["noise_std"]) * np.ones(n_act))
        model = cls(trainer["policy"], venv, seed=args.seed, device=args.device, tensorboard_log=tb,
                    verbose=0, **kw)
        wall_before = cpu_before = 0.0
    if not resuming:
        # previous evaluations of a resumed run are reloaded below; a fresh run starts clean
        for f in (out / "eval").glob("evaluations.npz"):
            f.unlink()

    budget_s = None if args.time_budget is None else 60.0 * args.time_budget
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    evalcb, callbacks = _callbacks(out, args, eval_venv, wall_before, t_start, budget_s, cpu_before, cpu_start)
    ev_file = out / "eval" / "evaluations.npz"
    if resuming and ev_file.is_file():  # keep the learning curve of the earlier part
        with np.load(ev_file) as d:
            evalcb.evaluations_timesteps = d["timesteps"].tolist()
            evalcb.evaluations_results = d["results"].tolist()
            evalcb.evaluations_length = d["ep_lengths"].tolist()
    unc = _uncontrolled_cost(eval_venv)
    remaining = trainer["n_timesteps"] - model.num_timesteps
    interrupted = False
    if remaining > 0:
        try:
            model.learn(remaining, callback=callbacks, reset_num_timesteps=not resuming, tb_log_name="run",
                        progress_bar=False)
        except KeyboardInterrupt:
            interrupted = True
            path = out / "checkpoints" / f"rl_model_{model.num_timesteps}_steps.zip"
            model.save(str(path))
            if args.algo in OFF_POLICY:
                model.save_replay_buffer(str(out / "checkpoints" /
                                             f"rl_model_replay_buffer_{model.num_timesteps}_steps.pkl"))
            if isinstance(venv, VecNormalize):
                venv.save(str(out / "checkpoints" / f"rl_model_vecnormalize_{model.num_timesteps}_steps.pkl"))
            _write_progress(out, model.num_timesteps, wall_before + time.perf_counter() - t_start,
                            cpu_before + time.process_time() - cpu_start)
            print(f"\ninterrupted: checkpoint {path.name} written; continue with --resume", file=sys.stderr)
    wall_s = wall_before + time.perf_counter() - t_start
    cpu_s = cpu_before + time.process_time() - cpu_start
    _write_progress(out, model.num_timesteps, wall_s, cpu_s)
    plot_learning_curve(out, unc)
    if interrupted:
        raise SystemExit(130)

    final = out / "final"
    final.mkdir(exist_ok=True)
    model.save(str(final / "model.zip"))
    if isinstance(venv, VecNormalize):
        save_normalization(final / "vecnormalize.npz", venv)
    elif (final / "vecnormalize.npz").exists():
        (final / "vecnormalize.npz").unlink()
    base = venv.get_attr("unwrapped")[0]
    meta: dict[str, Any] = {
        "format": 1,
        "algorithm": args.algo,
        "commands": commands,
        "config": cfg,
        "features": FeatureConfig.from_dict(trainer["features"]).to_dict(),
        "normalize": bool(trainer["normalize"]),
        "env_kwargs": trainer["env_kwargs"],
        "frequencies": args.frequencies,
        "max_episode_steps": trainer["max_episode_steps"],
        "env": {"force_limit": float(base.force_limit), "samples_per_mesh": int(base.system.samples_per_mesh),
                "substeps": int(base.system.substeps), "harmonics": int(base.harmonics),
                "sensor_noise": float(base.sensor_noise), "actuator_delay": int(base.actuator_delay)},
        "sensors": list(base.sensors),
        "actuators": list(base.actuators),
        "seed": args.seed,
        "n_envs": args.n_envs,
        "torch_threads": args.threads,
        "device": args.device,
        "timesteps": int(model.num_timesteps),
        "train_wall_s": round(wall_s, 1),
        "train_cpu_s": round(cpu_s, 1),  # main process (learner + evaluations); the machine may be shared
        "time_budget_min": args.time_budget,
        "versions": {"python": sys.version.split()[0], "stable_baselines3": stable_baselines3.__version__,
                     "torch": torch.__version__, "numpy": np.__version__},
        "reward": "r = reward_scale * (-mean_k(e_k^2) - effort_weight * mean_j(a_j^2)), clipped at -reward_clip",
    }
    (final / "metadata.json").write_text(json.dumps(meta, indent=2))
    if args.final_eval:
        policy = RLController(model_path=final)
        results = []
        for f in args.eval_frequencies or args.frequencies:
            r = error_rms_reduction(policy, f, seed=0, n_samples=8000, window=2000, env_kwargs=trainer["env_kwargs"])
            results.append(r)
            print(f"Omega {f:g}: error RMS {r['rms_uncontrolled']:.3f} -> {r['rms_controlled']:.3f} b_c, "
                  f"reduction {r['reduction_db']:+.2f} dB (y per sensor "
                  f"{', '.join(f'{x:+.2f}' for x in r['reduction_db_per_sensor'])} dB)", file=sys.stderr)
        meta["evaluation"] = {"definition": "20 log10(rms_ctrl / rms_unctrl), AC part of all error sensors, "
                                            "last 2000 of 8000 samples, seed 0, via controllers.run_episode",
                              "results": results}
        (final / "metadata.json").write_text(json.dumps(meta, indent=2, default=_json_default))
    print(f"final model: {final} ({model.num_timesteps} steps, {wall_s:.0f} s)", file=sys.stderr)
    return final


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, float) and math.isnan(o):
        return None
    raise TypeError(type(o).__name__)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="gear-train",
        description="Train the RL baseline (stable-baselines3) on GearVibration-v0. "
                    "WARNING: model and checkpoint files are pickles; loading one executes code - "
                    "load (and --resume from) only files you trust.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--algo", choices=["sac", "td3", "ppo"], default="sac", help="algorithm")
    p.add_argument("--config", help="YAML hyperparameter file (default controllers/rl/config/<algo>.yaml)")
    p.add_argument("--hyperparams", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override configuration keys (YAML values; features.X for the observation design)")
    p.add_argument("--frequencies", type=float, nargs="+", default=[0.52],
                   help="excitation frequencies Omega; several = across-frequency training (one per episode)")
    p.add_argument("--timesteps", type=int, help="total environment steps (overrides n_timesteps)")
    p.add_argument("--time-budget", type=float, metavar="MIN", help="stop after this many minutes of training")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=1, help="parallel envs (SubprocVecEnv when > 1)")
    p.add_argument("--vec-env", choices=["subproc", "dummy"], default="subproc")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--device", default="cpu", help="torch device")
    p.add_argument("--output", help="run directory (default runs/<algo>_omega<f>_seed<seed>)")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in --output")
    p.add_argument("--eval-freq", type=int, default=5000, help="evaluate every this many steps")
    p.add_argument("--eval-episodes", type=int, default=2, help="standard episodes (seeds 0..n-1) per frequency")
    p.add_argument("--eval-steps", type=int, default=2000, help="samples per evaluation episode")
    p.add_argument("--eval-frequencies", type=float, nargs="+",
                   help="evaluation frequencies (default: the training frequencies)")
    p.add_argument("--checkpoint-freq", type=int, default=10000, help="checkpoint every this many steps")
    p.add_argument("--no-final-eval", dest="final_eval", action="store_false",
                   help="skip the 8000-sample error-RMS evaluation of the final model")
    p.add_argument("--no-tensorboard", action="store_true")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    for name in ("n_envs", "threads", "eval_freq", "eval_episodes", "eval_steps", "checkpoint_freq"):
        if getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1")
    if args.timesteps is not None and args.timesteps < 1:
        raise SystemExit("--timesteps must be >= 1")
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError:
        raise SystemExit("gear-train needs stable-baselines3 and torch: pip install gear-avc[rl]") from None
    try:
        train(args)
    except ValueError as exc:
        raise SystemExit(f"gear-train: {exc}") from None
    return 0


if __name__ == "__main__":
    sys.exit(main())
