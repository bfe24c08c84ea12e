"""The value checks of a ``gear-train`` configuration: one per key, before anything is built.

A check takes a value as read from YAML (or a ``--hyperparams`` override) and returns it normalised
(``'1e-3'``, a string to YAML 1.1, becomes the number 1e-3; ``2.0`` an integer where one is expected)
or raises :class:`BadValue` with the description of what is expected, which
:func:`gear_train.settings.split_config` turns into a :class:`~gear_train.settings.ConfigError`
naming the file and the key. :data:`CHECKS` holds one check per known key: the trainer's own keys
and the keywords of the stable-baselines3 / sb3-contrib algorithms that YAML can express
(:data:`OBJECT_KEYS`, Python objects, cannot be given in a file).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

from controllers.rl.features import FeatureConfig
from gear_env.config import EnvConfig

__all__ = ["CHECKS", "POLICY_CHECKS", "NORMALIZE_CHECKS", "OBJECT_KEYS", "BadValue"]


OBJECT_KEYS = (
    "action_noise",
    "replay_buffer_class",
    "rollout_buffer_class",
    "activation_fn",
    "features_extractor_class",
    "optimizer_class",
)  # Python objects: not expressible in YAML


class BadValue(Exception):
    """Raised by a check with the description of what is expected (``str(exc)``)."""


# -- checks: value -> normalised value, or BadValue(what is expected) ---------------------------------------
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
            raise BadValue(what)
        return float(v)

    return check


def _integer(lo: int, hi: int = 10**12) -> Callable[[Any], int]:
    def check(v):
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise BadValue(f"an integer in [{lo}, {hi}]")
        return v

    return check


def _boolean(v):
    if not isinstance(v, bool):
        raise BadValue("true or false")
    return v


def _optional(check: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def opt(v):
        return None if v is None else check(v)

    return opt


def _speed_rates(v):
    """``[rate, ...]``: speed rates Omega per second (nonzero, |rate| <= 100)."""
    what = "a list of speed rates Omega per second (nonzero, -100..100)"
    if not isinstance(v, (list, tuple)) or not v:
        raise BadValue(what)
    rate = _number(-100.0, 100.0)
    out = []
    for r in v:
        try:
            r = rate(r)
        except BadValue:
            raise BadValue(what) from None
        if r == 0:
            raise BadValue(what)
        out.append(r)
    return out


def _speed_ramps(v):
    """``[[from, to], ...]``: speed ramps Omega (0.1..10 each, from != to)."""
    speed = _number(0.1, 10.0)
    what = "a list of [from, to] speed pairs Omega (0.1..10, from != to)"
    if not isinstance(v, (list, tuple)) or not v:
        raise BadValue(what)
    out = []
    for r in v:
        if not isinstance(r, (list, tuple)) or len(r) != 2:
            raise BadValue(what)
        try:
            a, b = speed(r[0]), speed(r[1])
        except BadValue:
            raise BadValue(what) from None
        if a == b:
            raise BadValue(what)
        out.append([a, b])
    return out


def _path(v):
    """A model directory (or ``model.zip``) path: a non-empty string."""
    if not isinstance(v, str) or not v.strip():
        raise BadValue("a model directory written by gear-train (a path)")
    return v


def _choice(*options: Any) -> Callable[[Any], Any]:
    def check(v):
        if v not in options:
            raise BadValue(f"one of {list(options)}")
        return v

    return check


def _mapping(v):
    if not isinstance(v, dict) or not all(isinstance(k, str) for k in v):
        raise BadValue("a mapping of names to values")
    return v


def _train_freq(v):
    if isinstance(v, list) and len(v) == 2 and v[1] in ("step", "episode"):
        return [_integer(1)(v[0]), v[1]]
    try:
        return _integer(1)(v)
    except BadValue:
        raise BadValue("a positive integer or [n, 'step' | 'episode']") from None


def _gradient_steps(v):
    if v == -1 and not isinstance(v, bool):
        return -1
    try:
        return _integer(1)(v)
    except BadValue:
        raise BadValue("a positive integer or -1 (as many as environment steps)") from None


def _ent_coef(v):
    if isinstance(v, str) and re.fullmatch(r"auto(_\d+(\.\d*)?([eE][-+]?\d+)?)?", v):
        return v
    try:
        return _number(0.0, 1e6)(v)
    except BadValue:
        raise BadValue("'auto', 'auto_<initial value>' or a number >= 0") from None


def _target_entropy(v):
    return v if v == "auto" else _number(-1e6, 1e6)(v)


def _net_arch(v):
    layers = _integer(1, 100000)
    if isinstance(v, list) and v:
        return [layers(x) for x in v]
    if isinstance(v, dict) and v and set(v) <= {"pi", "qf", "vf"} and all(isinstance(x, list) for x in v.values()):
        return {k: [layers(x) for x in x_list] for k, x_list in v.items()}
    raise BadValue("a list of layer sizes, or {pi: [...], qf|vf: [...]}")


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
            raise BadValue(f"no {k!r} (a Python object cannot be given in a configuration file)")
        try:
            out[k] = POLICY_CHECKS[k](x) if k in POLICY_CHECKS else x
        except BadValue as exc:
            raise BadValue(f"{k}: {exc}") from None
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
        raise BadValue(f"VecNormalize options from {sorted(NORMALIZE_CHECKS)} (unknown: {sorted(unknown)})")
    out = {}
    for k, x in v.items():
        try:
            out[k] = NORMALIZE_CHECKS[k](x)
        except BadValue as exc:
            raise BadValue(f"{k}: {exc}") from None
    return out


def _features(v):
    try:
        FeatureConfig.from_dict(_mapping(v))
    except ValueError as exc:
        raise BadValue(f"feature options of controllers.rl.features.FeatureConfig ({exc})") from None
    return dict(v)


def _env_kwargs(v):
    _mapping(v)
    if "excitation_frequency" in v:
        raise BadValue("environment settings without excitation_frequency (give it with --frequencies)")
    try:
        EnvConfig.from_kwargs(**v)
    except ValueError as exc:
        raise BadValue(f"environment settings of gear_env.config.EnvConfig ({exc})") from None
    return dict(v)


def _speed_range(v):
    if not (isinstance(v, list) and len(v) == 2):
        raise BadValue("null or [low, high]: the range of the speeds drawn per training episode")
    a, b = (_number(0.0, 1e6, lo_open=True)(x) for x in v)
    if not a < b:
        raise BadValue("[low, high] with low < high")
    for f in (a, b):
        try:
            EnvConfig(excitation_frequency=f)
        except ValueError as exc:
            raise BadValue(f"speeds the env accepts ({exc})") from None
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
    "speed_rates": _optional(_speed_rates),
    "score": _choice("total", "orders", "orders+total"),
    "score_orders": _integer(1, 20),
    "credit": _choice("joint", "bands"),
    "learning_rate_final": _optional(_number(0.0, 10.0)),
    "delta_std_final": _optional(_number(0.0, 10.0, lo_open=True)),
}
