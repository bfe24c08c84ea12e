"""Run benchmark tasks in parallel, resumably, on local processes (joblib) or on Ray.

A :class:`Task` is one episode: a controller with its keyword arguments, an
:class:`~gear_bench.episodes.EpisodeSpec` and a seed. Its **key** is a hash of its full
configuration (controller, kwargs, every episode setting, the complete gear parameter set,
the seed, plugin files, the result format version), so a result is reused exactly when
nothing that could change it has changed.

Results live in ``<out>/cache/<key>.json`` (numbers) and ``<key>.npz`` (time histories).
Both are written atomically: to a temporary file in the same folder, then ``os.replace``;
the ``.npz`` first, so an existing ``.json`` means a complete result. A rerun after a kill
loads the ``.json`` files whose stored key matches, and recomputes only the missing (or
failed) tasks; temporary files are never read.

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
import re
import sys
import time
import traceback
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .episodes import EpisodeSpec, make_env

__all__ = ["Task", "run_tasks", "run_task", "load_result", "task_key", "FORMAT_VERSION", "BACKENDS",
           "load_plugins", "check_controllers"]

FORMAT_VERSION = 1
BACKENDS = ("joblib", "ray")
TIMING_KEYS = ("wall_s", "samples_per_s", "prepare_wall_s", "make_wall_s")


@dataclass(frozen=True)
class Task:
    """One episode to run. ``label`` and ``group`` are for display only (not in the key)."""

    controller: str
    spec: EpisodeSpec
    seed: int
    kwargs: dict[str, Any] = field(default_factory=dict)
    plugins: tuple[str, ...] = ()
    label: str = ""
    group: str = "standard"

    def config(self) -> dict[str, Any]:
        from gear_env.params import GearParams

        params = GearParams.from_dict(self.spec.params) if self.spec.params else GearParams()
        cfg = {
            "format": FORMAT_VERSION,
            "controller": self.controller,
            "kwargs": _jsonable(self.kwargs),
            "episode": _jsonable(self.spec.to_dict()),
            "gear_params": _jsonable(params.to_dict()),
            "seed": int(self.seed),
            "plugins": [str(Path(p).resolve()) if p.endswith(".py") else p for p in self.plugins],
        }
        # a controller run without options runs its tuned settings (controllers.presets "standard") at
        # this frequency; the settings are part of the key, so re-tuning invalidates the cached result
        preset = _standard_preset(self.controller, self.spec.frequency) if not self.kwargs else None
        if preset is not None:
            cfg["preset"] = {"name": "standard", "kwargs": _jsonable(preset)}
        return cfg

    @property
    def key(self) -> str:
        return task_key(self.config())

    @property
    def display(self) -> str:
        return self.label or label_of(self.controller, self.kwargs)


def _standard_preset(controller: str, frequency: float) -> dict[str, Any] | None:
    try:
        from controllers.presets import preset_kwargs

        return preset_kwargs(controller, frequency, "standard")
    except (ImportError, ValueError):
        return None


def label_of(controller: str, kwargs: dict[str, Any]) -> str:
    """``fxlms(step_size=0.001)``: the controller name with its non-default keyword arguments."""
    if not kwargs:
        return controller
    return controller + "(" + ", ".join(f"{k}={_fmt(v)}" for k, v in sorted(kwargs.items())) + ")"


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
    """Import each plugin (a module name or a ``.py`` file) once per process."""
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
            spec.loader.exec_module(module)
        else:
            importlib.import_module(p)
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

    from . import metrics

    key = task_key(config)
    result: dict[str, Any] = {"key": key, "config": config, "status": "ok", "message": "",
                              "host": os.uname().nodename if hasattr(os, "uname") else ""}
    try:
        load_plugins(config["plugins"])
        spec = EpisodeSpec.from_dict({**config["episode"], "sensors": tuple(config["episode"]["sensors"]),
                                      "actuators": tuple(config["episode"]["actuators"])})
        seed = int(config["seed"])
        env = make_env(spec)
        t0 = time.perf_counter()
        try:
            kwargs = {**config.get("preset", {}).get("kwargs", {}), **config["kwargs"]}
            policy = _make(controllers, config["controller"], env, kwargs, seed)
        except ImportError as exc:
            result.update(status="skipped", message=short_message(exc))
            return result, None
        result["make_wall_s"] = time.perf_counter() - t0
        cost: dict[str, Any] = {}
        t0 = time.perf_counter()
        if hasattr(policy, "prepare"):
            cost = dict(policy.prepare(env, seed) or {})
        result["prepare_wall_s"] = result["make_wall_s"] + time.perf_counter() - t0
        result["prepare"] = _jsonable(cost)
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


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def short_message(exc: BaseException, limit: int = 300) -> str:
    """``Type: first line of the message`` without terminal colour codes, at most ``limit`` characters."""
    text = _ANSI.sub("", str(exc)).strip().splitlines()
    msg = f"{type(exc).__name__}: {text[0] if text else ''}"
    return msg if len(msg) <= limit else msg[: limit - 3] + "..."


def _make(controllers, name: str, env, kwargs: dict[str, Any], seed: int):
    """``controllers.make(name, env=env, **kwargs)``.

    The episode ``seed`` is not passed: controllers that identify their secondary path do it
    once per operating point in ``prepare(env, seed)`` with their own identification seed
    (cached in-process, so the tasks of a bundle share it).
    """
    return controllers.make(name, env=env, **kwargs)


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


# -- the cache --------------------------------------------------------------------------------------
def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _save(cache: Path, result: dict[str, Any], arrays: dict[str, np.ndarray] | None) -> None:
    key = result["key"]
    if arrays is not None:
        import io

        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        _atomic_write_bytes(cache / f"{key}.npz", buf.getvalue())
    _atomic_write_bytes(cache / f"{key}.json", json.dumps(result, indent=1, sort_keys=True).encode())


def load_result(cache: Path, key: str) -> dict[str, Any] | None:
    """A completed result from the cache, or ``None`` (missing, unreadable, failed or another key)."""
    path = Path(cache) / f"{key}.json"
    try:
        with open(path) as fh:
            res = json.load(fh)
    except (OSError, ValueError):
        return None
    if not isinstance(res, dict) or res.get("key") != key or res.get("status") not in ("ok", "skipped"):
        return None
    if res["status"] == "ok" and not (Path(cache) / f"{key}.npz").is_file():
        return None
    return res


def load_arrays(cache: Path, key: str) -> dict[str, np.ndarray] | None:
    path = Path(cache) / f"{key}.npz"
    try:
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError):
        return None


# -- many tasks -----------------------------------------------------------------------------------
def run_tasks(tasks: Sequence[Task], out: str | os.PathLike, *, jobs: int | None = None,
              backend: str = "joblib", address: str | None = None, progress: bool = True,
              desc: str = "episodes") -> dict[str, dict[str, Any]]:
    """Run the tasks not yet in ``<out>/cache``; return ``{key: result}`` for all of them."""
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r} is invalid: choose from {list(BACKENDS)}")
    jobs = _jobs(jobs)
    cache = Path(out) / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    configs: dict[str, dict[str, Any]] = {}
    for t in tasks:
        configs.setdefault(t.key, t.config())
    results: dict[str, dict[str, Any]] = {}
    missing: list[dict[str, Any]] = []
    for key, cfg in configs.items():
        res = load_result(cache, key)
        if res is None:
            missing.append(cfg)
        else:
            results[key] = res
    if missing:
        bar = _progress(len(configs), len(results), desc, progress)
        try:
            runner = _run_ray if backend == "ray" else _run_joblib
            for bundle in runner(_bundles(missing), jobs, address):
                for res, arrays in bundle:
                    _save(cache, res, arrays)
                    results[res["key"]] = res
                    bar.update(1)
        finally:
            bar.close()
    _clean_tmp(cache)
    return results


def _jobs(jobs: int | None) -> int:
    if jobs is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs == 0 or jobs < -1:
        raise ValueError(f"jobs = {jobs!r} is invalid: give a positive number of workers (or -1 for all cores)")
    return max(1, os.cpu_count() or 1) if jobs == -1 else int(jobs)


def _progress(total: int, done: int, desc: str, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=done, desc=desc, unit="ep", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True)


def _run_joblib(bundles: list[list[dict[str, Any]]], jobs: int, address: str | None):
    if address is not None:
        raise ValueError("--address is for the ray backend only")
    if jobs == 1 or len(bundles) == 1:
        for b in bundles:
            yield run_bundle(b)
        return
    from joblib import Parallel, delayed

    par = Parallel(n_jobs=min(jobs, len(bundles)), backend="loky", return_as="generator_unordered",
                   batch_size=1, pre_dispatch="all")
    yield from par(delayed(run_bundle)(b) for b in bundles)


def _import_ray():
    try:
        import ray
    except ImportError as exc:
        raise ImportError("the ray backend needs ray, which is not installed: pip install gear-avc[ray]") from exc
    return ray


def _run_ray(bundles: list[list[dict[str, Any]]], jobs: int, address: str | None):
    ray = _import_ray()
    if not ray.is_initialized():
        if address:
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
        else:
            ray.init(num_cpus=jobs, include_dashboard=False, ignore_reinit_error=True, log_to_driver=False)
    remote = ray.remote(num_cpus=1, max_retries=1)(run_bundle)
    pending = [remote.remote(b) for b in bundles]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            yield ray.get(ref)


def _clean_tmp(cache: Path) -> None:
    """Remove temporary files left by a killed run of this process's parents (never read anyway)."""
    now = time.time()
    for p in cache.glob(".*.tmp"):
        try:
            if now - p.stat().st_mtime > 60.0:
                p.unlink()
        except OSError:
            pass
