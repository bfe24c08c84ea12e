"""The training configuration of ``gear-train``: read, override, validate before anything runs.

A configuration is one flat YAML mapping (``gear_train/config/<algo>.yaml``): the trainer's own
keys (:data:`TRAINER_KEYS`) and keyword arguments of the stable-baselines3 algorithm; or an rl_zoo3
hyperparameter file with a ``GearVibration-v0`` entry (:func:`from_zoo`), which is where SAC, TD3
and PPO take their defaults from (``gear_train/hyperparams/<algo>.yml``: one set of
hyperparameters for rl_zoo3 and ``gear-train``). Files are read with ``yaml.safe_load`` (a
``!!python/...`` tag is refused, never executed). Every value is checked against
:data:`gear_train.checks.CHECKS` before an environment or a model is built; a bad one raises
:class:`ConfigError`, one line naming the file, the key and what is expected.

``rig`` (``--rig``) names the rig the policy trains on (:mod:`gear_env.rig`): ``paper``, the
environment's defaults, or ``realistic``, the settings of :func:`gear_env.rig.realistic_rig` under the
configuration's ``env_kwargs``, with the training reward's vibration term over the housing
accelerometers (:func:`apply_rig`).
"""

from __future__ import annotations

import copy
import inspect
import re
from pathlib import Path
from typing import Any

from controllers.rl.features import FeatureConfig
from gear_env.config import EnvConfig

from . import HYPERPARAMS_DIR
from .checks import CHECKS, OBJECT_KEYS, BadValue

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


class ConfigError(ValueError):
    """An invalid training configuration: ``<source>: <key>: <what is expected>, got <value>``."""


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
        except BadValue as exc:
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
