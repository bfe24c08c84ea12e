"""The settings of ``gear-bench`` from its flags and its YAML/TOML config file, checked.

Every setting is checked before a task is planned, and a bad one raises a one-line
``ValueError`` that names where it came from (``--seeds``, ``config file 'c.yaml': key
'episode.force_limit'``), the value and what is expected; ``gear-bench`` exits with status 2
on it. Booleans are real booleans or the words true/false/yes/no/1/0; seeds are bounded
(:data:`MAX_SEEDS` of them, each in ``[0, MAX_SEED]``); no number may be non-finite (it
could not be stored in the results files). The list-valued episode settings (``sensors``,
``actuators``) are comma-separated lists on the command line, ``params`` is a JSON object.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from typing import Any

from gear_bench.core.config import check_finite, load_config, parse_value
from gear_bench.core.episodes import STANDARD, parse_frequencies, parse_seeds

__all__ = [
    "MAX_SEEDS",
    "MAX_SEED",
    "as_bool",
    "check_seeds",
    "controller_names",
    "overrides_from_cli",
    "kv_from_cli",
    "episode_from_cli",
    "episode_settings",
    "read_config",
    "parse_scales",
    "RUN_KEYS",
    "SWEEP_KEYS",
    "FRONTS_KEYS",
    "SCAN_KEYS",
]

MAX_SEEDS = 1000
MAX_SEED = 2**32 - 1
_TRUE, _FALSE = ("true", "yes", "1"), ("false", "no", "0")


def _show(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _bad(where: str, expected: str, value: Any) -> ValueError:
    return ValueError(f"{where}: expected {expected}, got {_show(value)}")


def as_bool(value: Any, where: str) -> bool:
    """A real boolean, 0/1, or one of the words true/false/yes/no/1/0 (any case)."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
        return value.strip().lower() in _TRUE
    raise _bad(where, "true or false (or yes/no, 1/0)", value)


def _as_str(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _bad(where, "a non-empty string", value)
    return value.strip()


def _name_list(value: Any, where: str, what: str) -> list[str]:
    """A comma-separated string or a list of strings; empty entries are dropped."""
    if isinstance(value, str):
        return [s.strip() for s in value.split(",") if s.strip()]
    if isinstance(value, (list, tuple)) and all(isinstance(s, str) for s in value):
        return [s.strip() for s in value if s.strip()]
    raise _bad(where, f"a comma-separated string or a list of {what}", value)


def controller_names(value: Any, where: str) -> list[str]:
    """Controller names from ``none,fxlms`` or a list; at least one."""
    names = _name_list(value, where, "controller names")
    if not names:
        raise ValueError(f"{where}: names no controller: give at least one, e.g. none,fxlms")
    return names


def check_seeds(value: Any, where: str) -> tuple[int, ...]:
    """``parse_seeds`` with bounds: at most :data:`MAX_SEEDS` seeds, each an integer in [0, MAX_SEED]."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str, list, tuple)):
        raise _bad(where, "a number of seeds or a list of seeds", value)
    items = [s for s in value.split(",") if s.strip()] if isinstance(value, str) else value
    if isinstance(value, (int, float)) or (isinstance(value, str) and len(items) == 1):
        count = _number(items[0] if isinstance(value, str) else value)
        if count is not None and count > MAX_SEEDS:
            raise ValueError(f"{where} = {_show(value)}: at most {MAX_SEEDS} seeds per run")
    else:
        if len(items) > MAX_SEEDS:
            raise ValueError(f"{where}: {len(items)} seeds listed, at most {MAX_SEEDS} per run")
        for s in items:
            x = _number(s)
            if x is not None and x > MAX_SEED:
                raise ValueError(f"{where}: seed {_show(s)} is too large: seeds are integers in [0, {MAX_SEED}]")
    try:
        return parse_seeds(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def _number(v: Any) -> float | None:
    if isinstance(v, bool):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError, OverflowError):
        return None
    return x if math.isfinite(x) else None  # parse_seeds names the non-finite ones


def _frequencies(value: Any, where: str) -> Any:
    flat = value if isinstance(value, (list, tuple)) else [value]
    if any(isinstance(v, bool) or not isinstance(v, (int, float, str)) for v in flat):
        raise _bad(where, "a number, a comma-separated string or a list of numbers", value)
    try:
        parse_frequencies(value)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return value


# -- controller keyword arguments ------------------------------------------------------------------------
def _mapping(value: Any, where: str, expected: str) -> dict:
    """``value`` as a dict (``None``: empty); anything else is a ``ValueError`` saying what is expected."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise _bad(where, expected, value)
    return value


def _keyword_args(value: Any, where: str) -> dict[str, Any]:
    value = _mapping(value, where, "a mapping of keyword arguments (or nothing)")
    for k, v in value.items():
        if not isinstance(k, str) or not k.isidentifier():
            raise _bad(where, "keyword argument names", k)
        check_finite(v, f"{where}.{k}")
    return dict(value)


def kv_from_cli(items: Sequence[str], what: str) -> dict[str, Any]:
    """``KEY=VALUE`` flags as a dict; values parsed by :func:`~gear_bench.core.config.parse_value`."""
    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"{what} {item!r} is invalid: write KEY=VALUE")
        k, _, v = item.partition("=")
        k = k.strip()
        if not k:
            raise ValueError(f"{what} {item!r} has no name before '='")
        out[k] = parse_value(v, f"{what} {k}")
    return out


def overrides_from_cli(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``--set NAME.KEY=VALUE`` flags as ``{controller: {key: value}}``."""
    out: dict[str, dict[str, Any]] = {}
    for k, v in kv_from_cli(items, "--set").items():
        name, dot, key = k.rpartition(".")
        if not dot or not name or not key.isidentifier():
            raise ValueError(f"--set {k}={v!r} is invalid: write CONTROLLER.KEY=VALUE, e.g. fxlms.step_size=1e-4")
        out.setdefault(name, {})[key] = v
    return out


# -- episode settings ------------------------------------------------------------------------------------
def _episode_defaults() -> dict[str, Any]:
    return STANDARD.spec.to_dict(complete=True)


def _episode_value(key: str, value: Any, default: Any, where: str) -> Any:
    if isinstance(default, list):
        from gear_env.config import ACTUATOR_NAMES, SENSOR_NAMES

        names = _name_list(value, where, "names")
        allowed = {"sensors": SENSOR_NAMES, "actuators": ACTUATOR_NAMES}.get(key)
        unknown = [n for n in names if allowed is not None and n not in allowed]
        if unknown or not names:
            raise _bad(where, f"a non-empty comma-separated list from {list(allowed or [])}", value)
        return names
    if isinstance(default, dict):
        if not isinstance(value, dict):
            raise _bad(where, 'a mapping of gear-parameter overrides, e.g. {"bearing": {"stiffness": 6e8}}', value)
        check_finite(value, where)
        from gear_env.params import GearParams

        try:
            GearParams.from_dict(value)
        except (TypeError, ValueError, KeyError) as exc:
            raise ValueError(f"{where}: {exc}") from None
        return value
    if isinstance(default, bool):
        return as_bool(value, where)
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise _bad(where, "an integer", value)
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise _bad(where, "a finite number", value)
        return float(value)
    return value


def episode_settings(value: Any, where: str) -> dict[str, Any]:
    """Episode settings (a mapping of :class:`~gear_bench.core.episodes.EpisodeSpec` fields), type-checked."""
    value = _mapping(value, where, "a mapping of episode settings, e.g. {n_mesh_periods: 200}")
    defaults = _episode_defaults()
    unknown = sorted(str(k) for k in value if k not in defaults)
    if unknown:
        raise ValueError(f"{where}: unknown episode setting(s) {unknown}: allowed are {sorted(defaults)}")
    out = {k: _episode_value(k, v, defaults[k], f"{where}.{k}") for k, v in value.items()}
    try:  # the ranges and the settings together, named where they came from: valid on the paper rig ...
        STANDARD.spec.with_(**out)
    except (TypeError, ValueError) as exc:
        try:  # ... or on the realistic one (housing sensors); plan.episode_spec checks them on each rig run
            from gear_bench.core.episodes import rig_spec

            rig_spec(STANDARD.spec, "realistic").with_(**{"sensor_noise": 0.0, **out})
        except (TypeError, ValueError):
            raise ValueError(f"{where}: {' '.join(str(exc).split())}") from None
    return out


def episode_from_cli(items: Sequence[str]) -> dict[str, Any]:
    """``--episode KEY=VALUE`` flags: ``sensors=y1,y2`` a list, ``params={...}`` JSON, else a value."""
    defaults = _episode_defaults()
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--episode {item!r} is invalid: write KEY=VALUE, e.g. n_mesh_periods=200")
        k, _, text = item.partition("=")
        k, where = k.strip(), f"--episode {k.strip()}"
        if k not in defaults:
            raise ValueError(f"--episode {item!r}: unknown episode setting {k!r}: allowed are {sorted(defaults)}")
        if isinstance(defaults[k], list):
            v: Any = text
        elif isinstance(defaults[k], dict):
            try:
                v = json.loads(text)
            except ValueError:
                raise _bad(where, 'a JSON object, e.g. params={"bearing": {"stiffness": 6e8}}', text) from None
        else:
            v = parse_value(text, where)
        out[k] = _episode_value(k, v, defaults[k], where)
    return out


# -- the config file ----------------------------------------------------------------------------------------
def _run_controllers(value: Any, where: str) -> list[str] | dict[str, dict[str, Any]]:
    if isinstance(value, dict):
        if not value:
            raise ValueError(f"{where}: names no controller: give at least one")
        return {_as_str(k, where): _keyword_args(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, (str, list, tuple)):
        return controller_names(value, where)
    raise _bad(where, "a controller name, a list of names or a mapping name -> {keyword: value}", value)


def _grid(value: Any, where: str) -> dict[str, list[Any]]:
    if not isinstance(value, dict) or not value:
        raise _bad(where, "a mapping parameter -> list of values, e.g. {step_size: [1.0e-6, 1.0e-3]}", value)
    out = {}
    for k, v in value.items():
        if not isinstance(k, str) or not k.isidentifier():
            raise _bad(where, "keyword argument names", k)
        vals = list(v) if isinstance(v, (list, tuple)) else [v]
        if not vals:
            raise _bad(f"{where}.{k}", "a non-empty list of values", v)
        check_finite(vals, f"{where}.{k}")
        out[k] = vals
    return out


def _jobs(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not (value >= 1 or value == -1):
        raise _bad(where, "a positive number of workers (or -1 for all cores)", value)
    return value


def _backend(value: Any, where: str) -> str:
    from gear_bench.core.runner import BACKENDS

    if value not in BACKENDS:
        raise _bad(where, f"one of {list(BACKENDS)}", value)
    return value


def _preset(value: Any, where: str) -> str | None:
    if value is None or (isinstance(value, str) and value.strip().lower() in ("none", "null")):
        return None
    return _as_str(value, where)


Check = Callable[[Any, str], Any]
_COMMON: dict[str, Check] = {
    "frequencies": _frequencies,
    "seeds": lambda v, w: check_seeds(v, w) and v,
    "episode": episode_settings,
    "plugins": lambda v, w: _name_list(v, w, "plugin files or modules"),
    "reference": _as_str,
    "jobs": _jobs,
    "backend": _backend,
    "address": _as_str,
    "out": _as_str,
    "quick": as_bool,
}


def _rigs(value: Any, where: str) -> Any:
    from gear_bench.core.episodes import parse_rigs

    try:
        parse_rigs(value)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return value


_COMMON["rig"] = _rigs
RUN_KEYS: dict[str, Check] = {**_COMMON, "controllers": _run_controllers, "claims": as_bool}
SWEEP_KEYS: dict[str, Check] = {
    **_COMMON,
    "controller": _as_str,
    "grid": _grid,
    "fixed": lambda v, w: _keyword_args(v, w),
    "preset": _preset,
}


def _knobs(value: Any, where: str) -> dict[str, dict[str, list[Any]]]:
    value = _mapping(value, where, "a mapping controller -> {knob: [values]}")
    return {_as_str(k, where): _grid(v, f"{where}.{k}") for k, v in value.items()}


def parse_scales(value: Any, where: str = "--scales") -> tuple[float, ...]:
    """Displacement scales in micrometres: a comma-separated string or a list; each in [0.001, 10000]."""
    items = [s for s in value.split(",") if s.strip()] if isinstance(value, str) else list(value)
    out: list[float] = []
    for v in items:
        try:
            b = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{where}: {v!r} is not a number of micrometres, e.g. 1,3,10") from None
        if isinstance(v, bool) or not (math.isfinite(b) and 1e-3 <= b <= 1e4):
            raise ValueError(f"{where}: {v!r} is invalid: a scale is a number of micrometres in [0.001, 10000]")
        if b in out:
            raise ValueError(f"{where}: the scale {b:g} um is listed twice")
        out.append(b)
    if not out:
        raise ValueError(f"{where}: no scale given, e.g. 1,3,10")
    return tuple(out)


def _scales(value: Any, where: str) -> Any:
    parse_scales(value, where)
    return value


FRONTS_KEYS: dict[str, Check] = {
    **_COMMON,
    "controllers": controller_names,
    "knobs": _knobs,
    "optimum": _as_str,
}
SCAN_KEYS: dict[str, Check] = {**_COMMON, "scales": _scales}


def read_config(path: str | None, keys: dict[str, Check]) -> dict[str, Any]:
    """The checked settings of a config file (``{}`` without one); see the module docstring."""
    if not path:
        return {}
    cfg = load_config(path)
    unknown = sorted(set(cfg) - set(keys))
    if unknown:
        raise ValueError(f"config file {path!r}: unknown key(s) {unknown}; allowed: {sorted(keys)}")
    return {k: keys[k](v, f"config file {path!r}: key {k}") for k, v in cfg.items()}
