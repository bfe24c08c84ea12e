"""The training configuration of ``gear-train``: read, override, validate before anything runs.

A configuration is one flat YAML mapping (``gear_train/config/<algo>.yaml``): the trainer's own
keys (:data:`TRAINER_KEYS`) and keyword arguments of the stable-baselines3 algorithm; or an rl_zoo3
hyperparameter file with a ``GearVibration-v0`` entry (:func:`from_zoo`), which is where SAC, TD3
and PPO take their defaults from (``gear_train/hyperparams/<algo>.yml``: one set of
hyperparameters for rl_zoo3 and ``gear-train``). Files are read with ``yaml.safe_load`` (a
``!!python/...`` tag is refused, never executed). Every value is checked against :data:`CHECKS`
before an environment or a model is built; a bad one raises :class:`ConfigError`, one line naming
the file, the key and what is expected.

``rig`` (``--rig``) names the rig the policy trains on (:mod:`gear_env.rig`): ``paper``, the
environment's defaults, or ``realistic``, the settings of :func:`gear_env.rig.realistic_rig` under the
configuration's ``env_kwargs``, with the training reward's vibration term over the housing
accelerometers (:func:`apply_rig`).
"""

from __future__ import annotations

import copy
import inspect
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from controllers.rl.features import FeatureConfig
from gear_env.config import EnvConfig

from . import HYPERPARAMS_DIR

__all__ = [
    "ConfigError",
    "load_config",
    "default_config",
    "from_zoo",
    "apply_overrides",
    "split_config",
    "apply_rig",
    "packaged",
    "TRAINER_KEYS",
    "CONFIG_DIR",
]

CONFIG_DIR = Path(__file__).resolve().parent / "config"
ZOO_ENV_ID = "GearVibration-v0"
ZOO_WRAPPER = "gear_train.envs.GearFeatureWrapper"
TRAINER_DEFAULTS: dict[str, Any] = {
    "n_timesteps": 50000,
    "policy": "MlpPolicy",
    "normalize": False,
    "normalize_kwargs": {},
    "max_episode_steps": 1000,
    "features": {},
    "env_kwargs": {},
    "noise_type": None,
    "noise_std": 0.1,
    "speed_range": None,
    "standard_fraction": 0.5,
    "initial_log_std": None,
    "init_model": None,
    "rig": "paper",
}
TRAINER_KEYS = frozenset(TRAINER_DEFAULTS)
COMMAND_LINE_KEYS = ("seed", "device", "tensorboard_log", "verbose")
OBJECT_KEYS = (
    "action_noise",
    "replay_buffer_class",
    "rollout_buffer_class",
    "activation_fn",
    "features_extractor_class",
    "optimizer_class",
)  # Python objects: not expressible in YAML


class ConfigError(ValueError):
    """An invalid training configuration: ``<source>: <key>: <what is expected>, got <value>``."""


class _Bad(Exception):
    """Raised by a check with the description of what is expected."""


# -- checks: value -> normalised value, or _Bad(expected) ------------------------------------------------
_YAML11_EXPONENT = re.compile(r"[-+]?\d+[eE][-+]?\d+")  # '1e-3': a string to YAML 1.1, a number to the user


def _number(lo: float, hi: float, *, lo_open: bool = False) -> Callable[[Any], float]:
    what = f"a finite number in {'(' if lo_open else '['}{lo:g}, {hi:g}]"

    def check(v):
        if isinstance(v, str) and _YAML11_EXPONENT.fullmatch(v):
            v = float(v)
        if (
            isinstance(v, bool)
            or not isinstance(v, (int, float))
            or not math.isfinite(v)
            or not (lo < v if lo_open else lo <= v)
            or v > hi
        ):
            raise _Bad(what)
        return float(v)

    return check


def _integer(lo: int, hi: int = 10**12) -> Callable[[Any], int]:
    def check(v):
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise _Bad(f"an integer in [{lo}, {hi}]")
        return v

    return check


def _boolean(v):
    if not isinstance(v, bool):
        raise _Bad("true or false")
    return v


def _optional(check: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def opt(v):
        return None if v is None else check(v)

    return opt


def _speed_ramps(v):
    """``[[from, to], ...]``: speed ramps Omega (0.1..10 each, from != to)."""
    speed = _number(0.1, 10.0)
    what = "a list of [from, to] speed pairs Omega (0.1..10, from != to)"
    if not isinstance(v, (list, tuple)) or not v:
        raise _Bad(what)
    out = []
    for r in v:
        if not isinstance(r, (list, tuple)) or len(r) != 2:
            raise _Bad(what)
        try:
            a, b = speed(r[0]), speed(r[1])
        except _Bad:
            raise _Bad(what) from None
        if a == b:
            raise _Bad(what)
        out.append([a, b])
    return out


def _path(v):
    """A model directory (or ``model.zip``) path: a non-empty string."""
    if not isinstance(v, str) or not v.strip():
        raise _Bad("a model directory written by gear-train (a path)")
    return v


def _choice(*options: Any) -> Callable[[Any], Any]:
    def check(v):
        if v not in options:
            raise _Bad(f"one of {list(options)}")
        return v

    return check


def _mapping(v):
    if not isinstance(v, dict) or not all(isinstance(k, str) for k in v):
        raise _Bad("a mapping of names to values")
    return v


def _train_freq(v):
    if isinstance(v, list) and len(v) == 2 and v[1] in ("step", "episode"):
        return [_integer(1)(v[0]), v[1]]
    try:
        return _integer(1)(v)
    except _Bad:
        raise _Bad("a positive integer or [n, 'step' | 'episode']") from None


def _gradient_steps(v):
    if v == -1 and not isinstance(v, bool):
        return -1
    try:
        return _integer(1)(v)
    except _Bad:
        raise _Bad("a positive integer or -1 (as many as environment steps)") from None


def _ent_coef(v):
    if isinstance(v, str) and re.fullmatch(r"auto(_\d+(\.\d*)?([eE][-+]?\d+)?)?", v):
        return v
    try:
        return _number(0.0, 1e6)(v)
    except _Bad:
        raise _Bad("'auto', 'auto_<initial value>' or a number >= 0") from None


def _target_entropy(v):
    return v if v == "auto" else _number(-1e6, 1e6)(v)


def _net_arch(v):
    layers = _integer(1, 100000)
    if isinstance(v, list) and v:
        return [layers(x) for x in v]
    if isinstance(v, dict) and v and set(v) <= {"pi", "qf", "vf"} and all(isinstance(x, list) for x in v.values()):
        return {k: [layers(x) for x in x_list] for k, x_list in v.items()}
    raise _Bad("a list of layer sizes, or {pi: [...], qf|vf: [...]}")


POLICY_CHECKS: dict[str, Callable[[Any], Any]] = {
    "net_arch": _net_arch,
    "log_std_init": _number(-20.0, 20.0),
    "n_critics": _integer(1, 100),
    "share_features_extractor": _boolean,
    "use_expln": _boolean,
    "squash_output": _boolean,
    "full_std": _boolean,
    "ortho_init": _boolean,
    "normalize_images": _boolean,
    "optimizer_kwargs": _mapping,
    "features_extractor_kwargs": _mapping,
    "clip_mean": _number(0.0, 1e6, lo_open=True),
}


def _policy_kwargs(v):
    _mapping(v)
    out = {}
    for k, x in v.items():
        if k in OBJECT_KEYS:
            raise _Bad(f"no {k!r} (a Python object cannot be given in a configuration file)")
        try:
            out[k] = POLICY_CHECKS[k](x) if k in POLICY_CHECKS else x
        except _Bad as exc:
            raise _Bad(f"{k}: {exc}") from None
    return out


NORMALIZE_CHECKS = {
    "norm_obs": _boolean,
    "norm_reward": _boolean,
    "clip_obs": _number(0.0, 1e9, lo_open=True),
    "clip_reward": _number(0.0, 1e9, lo_open=True),
    "gamma": _number(0.0, 1.0),
    "epsilon": _number(0.0, 1.0, lo_open=True),
}


def _normalize_kwargs(v):
    _mapping(v)
    unknown = set(v) - set(NORMALIZE_CHECKS)
    if unknown:
        raise _Bad(f"VecNormalize options from {sorted(NORMALIZE_CHECKS)} (unknown: {sorted(unknown)})")
    out = {}
    for k, x in v.items():
        try:
            out[k] = NORMALIZE_CHECKS[k](x)
        except _Bad as exc:
            raise _Bad(f"{k}: {exc}") from None
    return out


def _features(v):
    try:
        FeatureConfig.from_dict(_mapping(v))
    except ValueError as exc:
        raise _Bad(f"feature options of controllers.rl.features.FeatureConfig ({exc})") from None
    return dict(v)


def _env_kwargs(v):
    _mapping(v)
    if "excitation_frequency" in v:
        raise _Bad("environment settings without excitation_frequency (give it with --frequencies)")
    try:
        EnvConfig.from_kwargs(**v)
    except ValueError as exc:
        raise _Bad(f"environment settings of gear_env.config.EnvConfig ({exc})") from None
    return dict(v)


def _speed_range(v):
    if not (isinstance(v, list) and len(v) == 2):
        raise _Bad("null or [low, high]: the range of the speeds drawn per training episode")
    a, b = (_number(0.0, 1e6, lo_open=True)(x) for x in v)
    if not a < b:
        raise _Bad("[low, high] with low < high")
    for f in (a, b):
        try:
            EnvConfig(excitation_frequency=f)
        except ValueError as exc:
            raise _Bad(f"speeds the env accepts ({exc})") from None
    return [a, b]


#: one check per known key (trainer keys and stable-baselines3 keywords that YAML can express)
CHECKS: dict[str, Callable[[Any], Any]] = {
    "n_timesteps": _integer(1),
    "policy": _choice("MlpPolicy", "LinearPolicy"),
    "normalize": _boolean,
    "normalize_kwargs": _normalize_kwargs,
    "max_episode_steps": _integer(1, 10**9),
    "features": _features,
    "env_kwargs": _env_kwargs,
    "noise_type": _optional(_choice("normal")),
    "noise_std": _number(0.0, 10.0),
    "speed_range": _optional(_speed_range),
    "standard_fraction": _number(0.0, 1.0),
    "initial_log_std": _optional(_number(-20.0, 2.0)),
    "init_model": _optional(_path),
    "rig": _choice("paper", "realistic"),
    "learning_rate": _number(0.0, 10.0, lo_open=True),
    "buffer_size": _integer(1, 10**9),
    "learning_starts": _integer(0),
    "batch_size": _integer(1, 10**9),
    "tau": _number(0.0, 1.0, lo_open=True),
    "gamma": _number(0.0, 1.0),
    "train_freq": _train_freq,
    "gradient_steps": _gradient_steps,
    "replay_buffer_kwargs": _mapping,
    "rollout_buffer_kwargs": _mapping,
    "optimize_memory_usage": _boolean,
    "n_steps": _integer(1, 10**9),
    "ent_coef": _ent_coef,
    "target_update_interval": _integer(1),
    "target_entropy": _target_entropy,
    "use_sde": _boolean,
    "sde_sample_freq": _integer(-1),
    "use_sde_at_warmup": _boolean,
    "stats_window_size": _integer(1),
    "policy_kwargs": _policy_kwargs,
    "policy_delay": _integer(1),
    "target_policy_noise": _number(0.0, 10.0),
    "target_noise_clip": _number(0.0, 10.0),
    "n_epochs": _integer(1, 10**6),
    "gae_lambda": _number(0.0, 1.0),
    "clip_range": _number(0.0, 10.0, lo_open=True),
    "clip_range_vf": _optional(_number(0.0, 10.0, lo_open=True)),
    "normalize_advantage": _boolean,
    "vf_coef": _number(0.0, 1e6),
    "max_grad_norm": _number(0.0, 1e6, lo_open=True),
    "target_kl": _optional(_number(0.0, 1e6, lo_open=True)),
    "n_delta": _integer(1, 10000),
    "n_top": _optional(_integer(1, 10000)),
    "delta_std": _number(0.0, 10.0, lo_open=True),
    "zero_policy": _boolean,
    "alive_bonus_offset": _number(-1e9, 1e9),
    "n_eval_episodes": _integer(1, 10000),
    "score_steps": _optional(_integer(1, 10**9)),
    "speed_ramps": _optional(_speed_ramps),
    "ramps_per_update": _optional(_integer(1, 1000)),
    "score": _choice("total", "orders"),
    "score_orders": _integer(1, 20),
    "credit": _choice("joint", "bands"),
    "learning_rate_final": _optional(_number(0.0, 10.0)),
    "delta_std_final": _optional(_number(0.0, 10.0, lo_open=True)),
}


# -- reading ------------------------------------------------------------------------------------
def _yaml_error_line(exc: Exception) -> str:
    mark = getattr(exc, "problem_mark", None)
    where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return f"not valid YAML{where}: {problem}".replace("\n", " ")


def packaged(path: Path, folder: Path, parents: tuple[tuple[str, str], ...]) -> Path:
    """``path``, or the package's own file of that name when ``path`` is relative, does not exist
    here, and is a bare name or ``.../<parent>/<name>`` for one of ``parents`` (so that the commands
    in a model's metadata, written from the repository, run from any folder after ``pip install``)."""
    if path.exists() or path.is_absolute():
        return path
    if len(path.parts) == 1 or tuple(path.parts[-3:-1]) in parents:
        own = folder / path.name
        if own.exists():
            return own
    return path


#: the folders a configuration file's path may name: this package's, and where the shipped
#: models' commands found it (``controllers/rl/config``)
CONFIG_PARENTS = (("gear_train", "config"), ("rl", "config"))


def load_config(algo: str, path: str | Path | None = None) -> dict[str, Any]:
    """The YAML configuration of ``algo`` (the repository's default, or ``path``); ``ConfigError`` if unreadable."""
    import yaml

    p = Path(path) if path is not None else default_config(algo)
    p = packaged(p, CONFIG_DIR, CONFIG_PARENTS)
    if not p.is_file():
        raise ConfigError(f"{p}: the configuration file does not exist")
    try:
        cfg = yaml.safe_load(p.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as exc:  # a !!python/... tag is a ConstructorError: refused
        raise ConfigError(f"{p}: {_yaml_error_line(exc)}") from None
    if not isinstance(cfg, dict) or not all(isinstance(k, str) for k in cfg):
        raise ConfigError(f"{p}: expected a mapping of hyperparameter names to values, got {type(cfg).__name__}")
    if isinstance(cfg.get(ZOO_ENV_ID), dict):  # rl_zoo3's format: one mapping per env id
        return from_zoo(cfg[ZOO_ENV_ID], f"{p}: {ZOO_ENV_ID}")
    return cfg


def default_config(algo: str) -> Path:
    """The configuration ``gear-train --algo algo`` reads by default: the rl_zoo3 hyperparameter file
    (``gear_train/hyperparams/<algo>.yml``, the one rl_zoo3 trains with) for SAC, TD3 and PPO, or
    ``gear_train/config/<algo>.yaml`` (ARS, which rl_zoo3 cannot run batched)."""
    zoo = HYPERPARAMS_DIR / f"{algo}.yml"
    return zoo if zoo.is_file() else CONFIG_DIR / f"{algo}.yaml"


#: rl_zoo3 keys gear-train does not read, and what to use instead
ZOO_ONLY = {
    "n_envs": "give --n-envs",
    "frame_stack": "the features hold the error and action history (features.error_history, action_history)",
    "vec_env_wrapper": "gear-train builds its own vectorised env (--vec-env)",
    "monitor_kwargs": "gear-train writes its own monitor logs",
    "callback": "gear-train runs its own evaluation and checkpoints (--eval-freq, --checkpoint-freq)",
}


def from_zoo(entry: dict[str, Any], where: str) -> dict[str, Any]:
    """gear-train's flat configuration of an rl_zoo3 hyperparameter entry of GearVibration-v0.

    ``env_wrapper`` must be :class:`gear_train.envs.GearFeatureWrapper` (its options become
    ``features``); ``env_kwargs``'s ``max_episode_steps`` becomes the trainer's and its
    ``excitation_frequency`` is left to ``--frequencies``; ``normalize: {...}`` becomes
    ``normalize: true`` with those ``normalize_kwargs``. The other keys are read as in a flat file.

    >>> cfg = from_zoo({"normalize": {"norm_obs": True}, "env_kwargs": {"excitation_frequency": 0.52,
    ...                 "max_episode_steps": 500, "reward": "normalised"}}, "ppo.yml")
    >>> cfg["normalize"], cfg["normalize_kwargs"], cfg["max_episode_steps"], cfg["env_kwargs"]
    (True, {'norm_obs': True}, 500, {'reward': 'normalised'})
    """
    out: dict[str, Any] = {}
    for key, value in entry.items():
        if key == "env_wrapper":
            out["features"] = _zoo_features(value, where)
        elif key == "env_kwargs":
            if not isinstance(value, dict):
                raise ConfigError(f"{where}: env_kwargs: expected a mapping of environment settings, got {value!r}")
            kwargs = dict(value)
            kwargs.pop("excitation_frequency", None)  # gear-train: --frequencies
            if "max_episode_steps" in kwargs:
                out["max_episode_steps"] = kwargs.pop("max_episode_steps")
            out["env_kwargs"] = kwargs
        elif key == "normalize" and isinstance(value, dict):
            out["normalize"], out["normalize_kwargs"] = True, dict(value)
        elif key in ZOO_ONLY:
            raise ConfigError(f"{where}: {key}: an rl_zoo3 key gear-train does not read ({ZOO_ONLY[key]})")
        else:
            out[key] = value
    return out


def _zoo_features(value: Any, where: str) -> dict[str, Any]:
    """The feature options of an rl_zoo3 ``env_wrapper`` that is :class:`gear_train.envs.GearFeatureWrapper`."""
    wrappers = value if isinstance(value, list) else [value]
    if len(wrappers) == 1:
        w = wrappers[0]
        if w == ZOO_WRAPPER:
            return {}
        if isinstance(w, dict) and len(w) == 1 and next(iter(w)) == ZOO_WRAPPER:
            options = w[ZOO_WRAPPER]
            if options is None or isinstance(options, dict):
                return dict(options or {})
    raise ConfigError(
        f"{where}: env_wrapper: expected {ZOO_WRAPPER} with its feature options (the only wrapper "
        f"gear-train builds), got {value!r}"
    )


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
            raise ConfigError(f"--hyperparams {item!r}: write key=value")
        key, raw = item.split("=", 1)
        key = key.strip()
        if not key or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", key):
            raise ConfigError(f"--hyperparams {item!r}: {key!r} is not a valid key")
        try:
            value = yaml.safe_load(raw) if raw.strip() else None
        except yaml.YAMLError as exc:
            raise ConfigError(f"--hyperparams {item!r}: {_yaml_error_line(exc)}") from None
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            if not isinstance(node.get(p, {}), dict):
                raise ConfigError(f"--hyperparams {item!r}: {p!r} is not a mapping")
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return out


def _keywords(cls) -> set[str]:
    """The keyword arguments of ``cls`` (and of its base when it passes ``**kwargs`` on)."""
    params = inspect.signature(cls.__init__).parameters
    names = {n for n, p in params.items() if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}
    if any(p.kind == p.VAR_KEYWORD for p in params.values()):
        names |= _keywords(cls.__mro__[1])
    return names


def split_config(cfg: dict[str, Any], algo: str, source: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """Validated ``(trainer settings, algorithm keywords)``; ``source`` names the origin in errors."""
    from .algorithms import algorithm_class

    allowed = _keywords(algorithm_class(algo)) - {
        "self",
        "env",
        "policy",
        "_init_setup_model",
    }
    trainer, algo_kwargs = dict(TRAINER_DEFAULTS), {}
    for key, value in cfg.items():
        if key in COMMAND_LINE_KEYS:
            raise ConfigError(f"{source}: {key}: set it with its command-line option, not in the configuration")
        if key in OBJECT_KEYS:
            raise ConfigError(f"{source}: {key}: a Python object cannot be given in a configuration file")
        if key not in TRAINER_KEYS and key not in allowed:
            raise ConfigError(
                f"{source}: {key}: unknown hyperparameter for {algo.upper()}; trainer keys are "
                f"{sorted(TRAINER_KEYS)}, the others are keywords of stable_baselines3."
                f"{algo.upper()}"
            )
        try:
            value = CHECKS[key](value) if key in CHECKS else value
        except _Bad as exc:
            raise ConfigError(f"{source}: {key}: expected {exc}, got {value!r}") from None
        (trainer if key in TRAINER_KEYS else algo_kwargs)[key] = value
    if trainer["noise_type"] is not None and algo in ("ppo", "ars"):
        raise ConfigError(f"{source}: noise_type: action noise is for the off-policy algorithms (sac, td3)")
    if (trainer["policy"] == "LinearPolicy") != (algo == "ars"):
        raise ConfigError(
            f"{source}: policy: ARS runs LinearPolicy (its candidates are batched as linear maps), "
            f"the others MlpPolicy; got {trainer['policy']!r} for {algo.upper()}"
        )
    steps = algo_kwargs.get("score_steps")
    if steps is not None and steps > trainer["max_episode_steps"]:
        raise ConfigError(
            f"{source}: score_steps: expected at most max_episode_steps = {trainer['max_episode_steps']}, got {steps}"
        )
    return trainer, algo_kwargs


def apply_rig(trainer: dict[str, Any], frequencies, source: str) -> None:
    """Put the rig's environment settings and reward sensors into ``trainer`` (in place).

    ``paper``: nothing changes (the env's defaults are the paper's rig). ``realistic``: ``env_kwargs``
    becomes the settings of :func:`gear_env.rig.realistic_rig` with the configuration's ``env_kwargs``
    on top (the fields that differ from the env's defaults, and those given), which must be the same at
    every one of ``frequencies`` (the rig's fixed sample rate makes its sensor noise independent of the
    speed); ``features.reward_sensors`` defaults to the housing accelerometers
    (:data:`gear_env.rig.REALISTIC_ERROR_SENSORS`), so the reward scores the housing acceleration, not
    the shaft probes the velocity-feedback base reads (``features.feedback_sensors``, by default the
    sensors named as the actuators: the probes ``y1, y2``). A setting the rig refuses raises
    :class:`ConfigError`.
    """
    if trainer["rig"] == "paper":
        return
    from gear_env.rig import REALISTIC_ERROR_SENSORS, realistic_rig

    given = dict(trainer["env_kwargs"])
    settings = []
    for f in frequencies:
        try:
            d = realistic_rig(float(f), **given).to_dict()
        except ValueError as exc:
            raise ConfigError(f"{source}: env_kwargs: settings the realistic rig accepts ({exc})") from None
        default = EnvConfig(excitation_frequency=float(f)).to_dict()
        settings.append({k: v for k, v in d.items() if k != "excitation_frequency" and (k in given or v != default[k])})
    differ = [float(f) for f, d in zip(frequencies, settings, strict=True) if d != settings[0]]
    if differ:
        raise ConfigError(
            f"{source}: env_kwargs: the realistic rig's settings at Omega {differ} differ from those at "
            f"{float(frequencies[0]):g}; give settings that hold at every training frequency"
        )
    trainer["env_kwargs"] = settings[0]
    features = dict(trainer["features"])
    if features.get("reward_sensors") is None:
        features["reward_sensors"] = list(REALISTIC_ERROR_SENSORS)
    try:
        FeatureConfig.from_dict(features)
    except ValueError as exc:
        raise ConfigError(f"{source}: features: {exc}") from None
    trainer["features"] = features
