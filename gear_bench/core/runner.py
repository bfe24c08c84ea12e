"""Run benchmark tasks in parallel, resumably, on local processes (joblib) or on Ray.

A :class:`Task` is one episode: a controller with its keyword arguments, an
:class:`~gear_bench.core.episodes.EpisodeSpec` and a seed. Its **key** is a hash of its full
configuration (controller, kwargs, every episode setting, the complete gear parameter set,
the seed, plugin files, the result format version), so a result is reused exactly when
nothing that could change it has changed.

Results live in ``<out>/cache`` (:mod:`gear_bench.core.cache`: one ``.json`` and ``.npz`` per key,
written atomically, checked when loaded). A rerun after a kill loads the entries whose stored
key matches and recomputes only the missing, failed or damaged tasks (a damaged entry is
reported in one line and set aside).

A task's controller settings: with ``preset="standard"`` (the default) the tuned settings of
:mod:`controllers.presets` at the task's frequency, if the controller has any (a preset
that lists the controller but not the frequency is a ``ValueError``, never the class defaults
under a tuned label), with the task's ``kwargs`` merged on top key by key -- the rule of
``controllers.make(name, env=env, preset=..., **kwargs)``; with ``preset=None`` the ``kwargs``
alone on the class defaults (the claims' literal paper settings, sweeps). The merged settings are part of the key.

The identification cost a result reports (``prepare``) is a property of the task: the cost
of the identification it needs, whether this worker computed it or reused one computed for
another task (how it was obtained is kept apart, in ``prepare_reuse``), so a resumed run's
tables equal an uninterrupted run's.

Workers compute and return results; the driver alone writes the cache, so the same code
works on a remote Ray cluster without a shared file system. The tasks of one episode
(same settings and seed, different controllers) go to one worker as a bundle, so work a
controller's ``prepare`` caches in-process (secondary-path identification) is shared.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import json
import math
import os
import sys
import time
import traceback
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gear_bench.core.backends import run_joblib, run_ray, worker_lost_errors
from gear_bench.core.cache import (
    check_entry,
    clean_tmp,
    load_arrays,
    load_result,
    save_result,
    set_aside_damaged,
    short_message,
)
from gear_bench.core.episodes import EpisodeSpec, identification_seed, make_env
from gear_env.dynamics import MODEL_VERSION

__all__ = [
    "Task",
    "run_tasks",
    "run_task",
    "make_controller",
    "load_result",
    "load_arrays",
    "check_entry",
    "task_key",
    "effective_kwargs",
    "task_cost",
    "short_message",
    "FORMAT_VERSION",
    "BACKENDS",
    "load_plugins",
    "check_controllers",
]

FORMAT_VERSION = (
    3  # 2: preset-merged kwargs, task-property identification cost; 3: the housing, shaft, TE-line, demand stats
)
BACKENDS = ("joblib", "ray")
TIMING_KEYS = ("wall_s", "samples_per_s", "prepare_wall_s", "make_wall_s")


@dataclass(frozen=True)
class Task:
    """One episode to run. ``label`` and ``group`` are for display only (not in the key).

    ``preset``: the tuned settings the ``kwargs`` are merged onto (``None``: the class defaults).
    ``preset_frequency``: take the preset's settings tuned at this frequency instead of the
    episode's own (a time-varying scenario starts between the tuned frequencies; it is then
    part of the key).
    """

    controller: str
    spec: EpisodeSpec
    seed: int
    kwargs: dict[str, Any] = field(default_factory=dict)
    plugins: tuple[str, ...] = ()
    label: str = ""
    group: str = "standard"
    preset: str | None = "standard"
    preset_frequency: float | None = None

    def config(self) -> dict[str, Any]:
        from controllers.identification.identify import IDENTIFICATION_VERSION
        from gear_env.params import GearParams

        params = GearParams.from_dict(self.spec.params) if self.spec.params else GearParams()
        cfg = {
            "format": FORMAT_VERSION,
            "model_version": MODEL_VERSION,
            # the identified models every model-based controller runs on (3: the FIR one sample earlier)
            "identification_version": IDENTIFICATION_VERSION,
            "controller": self.controller,
            "kwargs": _jsonable(self.kwargs),
            "episode": _jsonable(self.spec.to_dict()),
            "gear_params": _jsonable(params.to_dict()),
            "seed": int(self.seed),
            "plugins": [str(Path(p).resolve()) if p.endswith(".py") else p for p in self.plugins],
        }
        if self.controller == "rl":  # the model's files are part of what is scored
            from controllers.rl.policy import model_fingerprint

            path = self.kwargs.get("model_path")
            if path is None and self.spec.rig != "paper":  # the rig's own model (the paper's key stays as it was)
                from controllers.rl.policy import default_model

                path = default_model(self.spec.rig)
            cfg["rl_model"] = model_fingerprint(path)
        # the tuned settings (controllers.presets) at this frequency, under the task's kwargs; they are
        # part of the key, so re-tuning invalidates the cached result
        at = self.spec.frequency if self.preset_frequency is None else self.preset_frequency
        preset = preset_settings(self.controller, at, self.preset)
        if preset is not None:
            cfg["preset"] = {"name": self.preset, "kwargs": _jsonable(preset)}
            if self.preset_frequency is not None:
                cfg["preset"]["frequency"] = float(self.preset_frequency)
        return cfg

    @property
    def key(self) -> str:
        return task_key(self.config())

    @property
    def display(self) -> str:
        return self.label or label_of(self.controller, self.kwargs, self.preset)


def preset_settings(controller: str, frequency: float, preset: str | None) -> dict[str, Any] | None:
    """The tuned settings of ``controller`` at ``frequency`` in ``preset``; ``None`` if it has none.

    ``None`` for ``preset=None`` and for a controller the preset does not list (it runs on its
    class defaults, as ``controllers.make`` does). An unknown preset, or a listed controller
    without settings at ``frequency``, raises a ``ValueError`` naming both: the task would
    otherwise run on the class defaults while its label and key say it is tuned.
    """
    from controllers.presets import PRESETS, preset_kwargs

    if preset is None:
        return None
    if preset not in PRESETS:
        raise ValueError(f"preset {preset!r} is unknown: choose from {sorted(PRESETS)} (or none)")
    if controller not in PRESETS[preset]:
        return None
    return preset_kwargs(controller, frequency, preset)


def _has_preset(controller: str, preset: str | None) -> bool:
    try:
        from controllers.presets import preset_frequencies
    except ImportError:
        return False
    return preset is not None and bool(preset_frequencies(controller, preset))


def effective_kwargs(config: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments a task's controller is built with: its preset's, then its own on top."""
    return {**config.get("preset", {}).get("kwargs", {}), **config["kwargs"]}


def label_of(controller: str, kwargs: dict[str, Any], preset: str | None = None) -> str:
    """The controller name with the keyword arguments it is given.

    ``fxlms(step_size=0.001)``: those keywords on the class defaults;
    ``fxlms(preset=standard, step_size=0.0001)``: on top of the controller's tuned preset.
    A controller with its preset alone (or without one, and no keywords) is its name.
    """
    if not kwargs:
        return controller
    items = [f"{k}={_fmt(v)}" for k, v in sorted(kwargs.items())]
    if _has_preset(controller, preset):
        items.insert(0, f"preset={preset}")
    return controller + "(" + ", ".join(items) + ")"


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def task_key(config: dict[str, Any]) -> str:
    text = json.dumps(config, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if v is None or isinstance(v, str):
        return v
    return repr(v)


# -- plugins: Python files or modules that register extra controllers ------------------------------
_LOADED_PLUGINS: set[str] = set()


def load_plugins(plugins: Iterable[str]) -> None:
    """Import each plugin (a module name or a ``.py`` file) once per process.

    A plugin that is missing or raises while it is imported is a ``ValueError`` naming it and
    the error in one line.
    """
    for p in plugins:
        if p in _LOADED_PLUGINS:
            continue
        if p.endswith(".py"):
            path = Path(p)
            if not path.is_file():
                raise ValueError(f"plugin file {p!r} does not exist")
            name = "gear_bench_plugin_" + hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:10]
            spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except Exception as exc:  # the plugin's own error, named in one line
                sys.modules.pop(name, None)
                raise ValueError(f"plugin {p!r} failed to import: {short_message(exc)}") from None
        else:
            try:
                importlib.import_module(p)
            except ModuleNotFoundError as exc:
                if exc.name is not None and p.split(".")[0] == exc.name.split(".")[0]:
                    raise ValueError(f"plugin module {p!r} is not found (a file must end in .py)") from None
                raise ValueError(f"plugin {p!r} failed to import: {short_message(exc)}") from None
            except Exception as exc:
                raise ValueError(f"plugin {p!r} failed to import: {short_message(exc)}") from None
        _LOADED_PLUGINS.add(p)


def check_controllers(names: Sequence[str], plugins: Sequence[str] = ()) -> None:
    """Raise a ``ValueError`` naming every controller that is not registered."""
    import controllers

    load_plugins(plugins)
    registered = controllers.available()
    unknown = [n for n in names if n not in registered]
    if unknown:
        raise ValueError(f"unknown controller(s) {unknown}; registered: {registered}")


# -- one task -------------------------------------------------------------------------------------
def run_task(config: dict[str, Any]) -> tuple[dict[str, Any], dict[str, np.ndarray] | None]:
    """Run one task given its :meth:`Task.config`; returns ``(result, arrays)``.

    ``result['status']`` is ``"ok"``, ``"skipped"`` (an optional dependency such as torch
    is missing: the ImportError message is kept) or ``"error"`` (with the traceback).
    Runs in a worker process; it writes nothing.
    """
    import controllers
    from gear_bench.core import metrics as metrics

    key = task_key(config)
    result: dict[str, Any] = {
        "key": key,
        "config": config,
        "status": "ok",
        "message": "",
        "host": os.uname().nodename if hasattr(os, "uname") else "",
    }
    try:
        load_plugins(config["plugins"])
        spec = EpisodeSpec.from_dict(
            {
                **config["episode"],
                "sensors": tuple(config["episode"]["sensors"]),
                "actuators": tuple(config["episode"]["actuators"]),
            }
        )
        seed = int(config["seed"])
        env = make_env(spec)
        t0 = time.perf_counter()
        try:
            policy = make_controller(
                controllers, config["controller"], env, effective_kwargs(config), identification_seed(spec, seed)
            )
        except ImportError as exc:
            result.update(status="skipped", message=short_message(exc))
            return result, None
        result["make_wall_s"] = time.perf_counter() - t0
        cost: dict[str, Any] = {}
        t0 = time.perf_counter()
        if hasattr(policy, "prepare"):
            cost = dict(policy.prepare(env, seed) or {})
        result["prepare_wall_s"] = result["make_wall_s"] + time.perf_counter() - t0
        cost, reuse = task_cost(cost, env.unwrapped.sample_time)
        result["prepare"] = _jsonable(cost)
        result["prepare_reuse"] = _jsonable(reuse)
        rec = controllers.run_episode(policy, env, spec.n_samples, seed)
        result["wall_s"] = float(rec.wall_s)
        result["samples_per_s"] = rec.n_done / rec.wall_s if rec.wall_s > 0 else math.nan
        result["stats"] = _jsonable(metrics.episode_stats(rec, env, spec))
        # an adaptive filter that blew up reports it (and stops adapting) without the plant diverging
        flag = vars(policy).get("diverged")
        if isinstance(flag, (bool, np.bool_)):
            result["stats"]["controller_diverged"] = bool(flag)
            result["stats"]["unstable"] = bool(result["stats"]["unstable"] or flag)
        return result, metrics.episode_arrays(rec, env)
    except Exception as exc:  # a failing controller is reported in the results, not fatal to the run
        result.update(status="error", message=short_message(exc), traceback=traceback.format_exc(limit=8))
        return result, None


def make_controller(controllers, name: str, env, kwargs: dict[str, Any], ident_seed: int | None):
    """``controllers.make(name, env=env, preset=None, **kwargs)``: ``kwargs`` already hold the preset.

    Controllers that identify their secondary path do it in ``prepare`` with their
    ``identification_seed`` (cached in-process, so the tasks of a bundle share it): the
    controller's own fixed one, or ``ident_seed`` (the episode's,
    :func:`~gear_bench.core.episodes.identification_seed`) where the controller has an adaptive
    filter and ``kwargs`` do not set it.
    """
    policy = controllers.make(name, env=env, preset=None, **kwargs)
    st = getattr(policy, "settings", None)
    adaptive = st is not None and (getattr(st, "broadband", None) is not None or getattr(st, "notch", None) is not None)
    if ident_seed is None or not adaptive or "identification_seed" in kwargs:
        return policy
    return controllers.make(name, env=env, preset=None, identification_seed=ident_seed, **kwargs)


# the parts of a secondary-path identification (controllers.secondary_path): samples run, samples
# with injected force, RMS of that force
_COST_PARTS = (
    ("fir_samples", "fir_injected_samples", "fir_injection_rms_N"),
    ("harmonic_samples", "harmonic_injected_samples", "harmonic_injection_rms_N"),
)
_REUSE_KEYS = ("reused", "fir_reused", "reused_from")


def task_cost(cost: dict[str, Any], sample_time: float) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(cost, reuse)``: the cost of the identification a task needs, and how it was obtained.

    ``prepare`` reports what this process ran: nothing new when an identification (or its
    FIR part) was cached in-process for another task, so its totals depend on which tasks
    shared a worker. The totals here (``samples``, ``injected_samples``, ``injection_rms_N``,
    ``plant_time_s``) are summed over every part the identification consists of, whoever ran
    it; the reuse flags go to ``reuse``. Costs of other forms pass unchanged.
    """
    reuse = {k: cost[k] for k in _REUSE_KEYS if k in cost}
    out = {k: v for k, v in cost.items() if k not in _REUSE_KEYS}
    parts = [p for p in _COST_PARTS if all(k in out for k in p)]
    if parts:
        samples = sum(int(out[p[0]]) for p in parts)
        injected = sum(int(out[p[1]]) for p in parts)
        energy = 0.0
        for p in parts:
            energy += float(out[p[2]]) ** 2 * int(out[p[1]])
        out.update(
            samples=samples,
            injected_samples=injected,
            injection_rms_N=float(math.sqrt(energy / injected)) if injected else 0.0,
            plant_time_s=float(samples * sample_time),
        )
    return out, reuse


def run_bundle(configs: list[dict[str, Any]]) -> list[tuple[dict[str, Any], dict[str, np.ndarray] | None]]:
    """Run tasks of one episode (same settings and seed) in one process, in order.

    Controllers of the same episode share work that their ``prepare`` caches in-process
    (secondary-path identification of the same operating point and seed), so the runner
    sends them to one worker together.
    """
    return [run_task(cfg) for cfg in configs]


def bundle_key(config: dict[str, Any]) -> str:
    """The key of a task's episode: its configuration without the controller and its kwargs."""
    return task_key({k: v for k, v in config.items() if k not in ("controller", "kwargs")})


def _bundles(configs: list[dict[str, Any]]) -> list[list[dict[str, Any]]]:
    groups: dict[str, list[dict[str, Any]]] = {}
    for cfg in configs:
        groups.setdefault(bundle_key(cfg), []).append(cfg)
    # largest first: better load balance when the workers pull bundles from a queue
    return sorted(groups.values(), key=len, reverse=True)


# -- many tasks -----------------------------------------------------------------------------------
def run_tasks(
    tasks: Sequence[Task],
    out: str | os.PathLike,
    *,
    jobs: int | None = None,
    backend: str = "joblib",
    address: str | None = None,
    progress: bool = True,
    desc: str = "episodes",
    log=None,
) -> dict[str, dict[str, Any]]:
    """Run the tasks not yet in ``<out>/cache``; return ``{key: result}`` for all of them.

    A damaged cache entry is reported (one line to ``log``, default stderr), set aside and
    recomputed; see :func:`check_entry`.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r} is invalid: choose from {list(BACKENDS)}")
    jobs = resolve_jobs(jobs)
    cache = Path(out) / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    configs: dict[str, dict[str, Any]] = {}
    for t in tasks:
        configs.setdefault(t.key, t.config())
    results: dict[str, dict[str, Any]] = {}
    missing: list[dict[str, Any]] = []
    set_aside_damaged(cache, configs, log)
    for key, cfg in configs.items():
        res = load_result(cache, key)
        if res is None:
            missing.append(cfg)
        else:
            results[key] = res
    if missing:
        bar = _progress(len(configs), len(results), desc, progress)
        try:
            runner = run_ray if backend == "ray" else run_joblib
            try:
                for bundle in runner(run_bundle, _bundles(missing), jobs, address):
                    for res, arrays in bundle:
                        save_result(cache, res, arrays)
                        results[res["key"]] = res
                        bar.update(1)
            except worker_lost_errors() as exc:
                lost = [cfg for cfg in missing if cfg_key(cfg) not in results]
                message = f"a worker process was lost ({short_message(exc, 160)}); rerun to compute this task"
                for cfg in lost:  # recorded as failed: the report lists them, a rerun computes them
                    res = {"key": cfg_key(cfg), "config": cfg, "status": "error", "message": message}
                    save_result(cache, res, None)
                    results[res["key"]] = res
                (log or _log_stderr)(f"gear-bench: {message}: {len(lost)} task(s) recorded as failed")
        finally:
            bar.close()
    clean_tmp(cache)
    return results


def cfg_key(config: dict[str, Any]) -> str:
    """The key of a task given its configuration."""
    return task_key(config)


def _log_stderr(line: str) -> None:
    print(line, file=sys.stderr)


def resolve_jobs(jobs: int | None) -> int:
    """The number of workers of ``jobs``: a positive count, ``-1`` or ``None`` for all cores."""
    if jobs is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs == 0 or jobs < -1:
        raise ValueError(f"jobs = {jobs!r} is invalid: give a positive number of workers (or -1 for all cores)")
    return max(1, os.cpu_count() or 1) if jobs == -1 else int(jobs)


def _progress(total: int, done: int, desc: str, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(
        total=total, initial=done, desc=desc, unit="ep", disable=not enabled, file=sys.stderr, dynamic_ncols=True
    )
