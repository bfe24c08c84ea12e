"""``identify_secondary_path``: run the injection experiments on a copy of the env, estimate, cache.

The steps (numbered as in :mod:`controllers.identification`) are separate functions:
argument checks, cache keys, cache look-up, the runs, the FIR part, the harmonic part, the
cost summary and the store. The operating-point controller is any controller with
``reset``/``predict``; one with ``rollout_compiled`` (a kernel controller) runs in compiled
code. Zero force is the registered ``"none"`` controller, looked up by name, so this module
imports no controller class.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from gear_env.config import EnvConfig
from gear_env.dynamics import MODEL_VERSION
from gear_env.env import GearVibrationEnv, starting_state

from ..registry import make
from .estimate import choose_length, harmonic_matrix, least_squares_fir
from .path import SecondaryPath, default_force_unit, json_default

__all__ = [
    "IDENTIFICATION_VERSION",
    "identify_secondary_path",
    "identification_config",
    "clear_cache",
    "resolve_cache_dir",
]

_CACHE: dict[str, SecondaryPath] = {}
_FIR_CACHE: dict[str, tuple] = {}
# identification procedure version (part of the cache keys; 3: the FIR's tap 0 is the response one
# sample after the force, it was two before)
IDENTIFICATION_VERSION = 3


def identification_config(env) -> EnvConfig:
    """The settings of the separate copy: ``env``'s own, with at least one mesh-phase harmonic.

    Its reward is ``"sensor"`` whatever ``env``'s: the identification reads the sensors only.

    The copy starts at the cached burn-in (no ``burn_in_jitter_periods``): the harmonic part
    takes its mesh phase from there; the identification seed varies the excitation. A
    ``schedule`` is held at its values at time 0 (the operating point the episode starts at:
    the identification runs there, not along the schedule).
    """
    cfg = env.unwrapped.config
    # the copy's reward is never read: the sensor one costs nothing at reset (the normalised one
    # runs an uncontrolled reference first)
    cfg = cfg.replace(harmonics=max(1, cfg.harmonics), burn_in_jitter_periods=0, reward="sensor")
    schedule = getattr(cfg, "schedule", None)
    if not schedule:
        return cfg
    # a scheduled speed or crack depth already sets its field to the value at time 0
    start = cfg.schedule_values(0.0)
    held = {name: [(0.0, start[name])] for name, _ in schedule if name not in ("excitation_frequency", "crack_depth")}
    return cfg.replace(schedule=held or None)


def clear_cache() -> None:
    """Forget the identifications cached in this process (the disk cache is left alone)."""
    _CACHE.clear()
    _FIR_CACHE.clear()


def resolve_cache_dir(cache_dir: str | os.PathLike | None = None) -> str | None:
    """The on-disk identification cache: ``cache_dir``, else ``$GEAR_AVC_CACHE``, else none."""
    if cache_dir is not None:
        return str(cache_dir)
    return os.environ.get("GEAR_AVC_CACHE") or None


def _check_integers(**values: tuple[Any, int]) -> None:
    for name, (v, lo) in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{name} = {v!r} is invalid: it must be an integer >= {lo}")


def _check_force(name: str, v: Any, force_limit: float) -> float:
    if isinstance(v, bool) or not (isinstance(v, (int, float)) and 0 < v <= force_limit):
        raise ValueError(f"{name} = {v!r} N is invalid: it must be in (0, force_limit]")
    return v


def _check_arguments(force_limit: float, fir: tuple, harmonic: tuple):
    """Validated ``(injection_rms, harmonic_rms, orders or None)``; ``ValueError`` naming the argument.

    ``fir = (n_samples, injection_rms, max_taps, max_length, tail_tolerance)``,
    ``harmonic = (harmonic_orders, harmonic_samples, harmonic_settle, harmonic_design, harmonic_rms)``.
    """
    n_samples, injection_rms, max_taps, max_length, tail_tolerance = fir
    harmonic_orders, harmonic_samples, harmonic_settle, harmonic_design, harmonic_rms = harmonic
    _check_integers(
        n_samples=(n_samples, 256),
        max_taps=(max_taps, 4),
        max_length=(max_length, 1),
        harmonic_samples=(harmonic_samples, 20),
    )
    if harmonic_settle is not None and (
        isinstance(harmonic_settle, bool) or not isinstance(harmonic_settle, (int, np.integer)) or harmonic_settle < 0
    ):
        raise ValueError(f"harmonic_settle = {harmonic_settle!r} is invalid: it must be an integer >= 0 or None")
    if max_taps >= n_samples // 2:
        raise ValueError(f"max_taps = {max_taps} is too long for n_samples = {n_samples}: use < n_samples / 2")
    injection_rms = _check_force(
        "injection_rms", 0.1 * force_limit if injection_rms is None else injection_rms, force_limit
    )
    harmonic_rms = _check_force("harmonic_rms", injection_rms if harmonic_rms is None else harmonic_rms, force_limit)
    if harmonic_design not in ("multisine", "single"):
        raise ValueError(f"harmonic_design = {harmonic_design!r} is invalid: choose 'multisine' or 'single'")
    if not (0.0 < tail_tolerance < 1.0):
        raise ValueError(f"tail_tolerance = {tail_tolerance!r} is invalid: it must be in (0, 1)")
    ho = None
    if harmonic_orders is not None:
        ho = np.asarray(harmonic_orders, dtype=np.float64).reshape(-1)
        if ho.size == 0 or np.any(ho <= 0) or not np.all(np.isfinite(ho)):
            raise ValueError(f"harmonic_orders = {harmonic_orders!r} is invalid: give positive mesh orders")
    return injection_rms, harmonic_rms, ho


def _config_key(cfg: EnvConfig) -> dict[str, Any]:
    """The plant's settings in the cache key (the reward weights do not change the plant)."""
    d = cfg.to_dict()
    del d["reward_weights"]
    return d


def _cache_keys(cfg: EnvConfig, fir: dict[str, Any], harmonic: dict[str, Any]) -> tuple[str, str]:
    """``(fir_key, key)``: the FIR part's and the whole result's; equal settings give equal keys."""
    versions = {"version": IDENTIFICATION_VERSION, "model_version": MODEL_VERSION}
    fir_key = json.dumps({"env": _config_key(cfg), **fir, **versions}, sort_keys=True, default=json_default)
    key = json.dumps({"fir": fir_key, **harmonic}, sort_keys=True, default=json_default)
    return fir_key, key


def _disk_file(key: str, cache_dir: str | None) -> Path | None:
    if cache_dir is None:
        return None
    return Path(cache_dir) / f"secondary_path_{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"


def _cached(key: str, disk: Path | None) -> SecondaryPath | None:
    """The result of ``key`` from memory or ``disk`` (marked reused), or None; a damaged file is ignored."""
    if key in _CACHE:
        return _reused(_CACHE[key], "memory")
    try:
        if disk is None or not disk.is_file():
            return None
    except OSError:  # an unreadable cache folder: no cached result (storing warns about it)
        return None
    try:
        sp = SecondaryPath.load(disk)
    except ValueError as exc:  # damaged: reported, kept aside for inspection, recomputed and rewritten
        _set_aside(disk, str(exc))
        return None
    if sp.meta.get("key") != key:
        _set_aside(disk, "it holds the identification of another configuration")
        return None
    _CACHE[key] = sp
    return _reused(sp, "disk")


def _set_aside(disk: Path, problem: str) -> None:
    """Warn that an identification file is damaged and move it to ``<name>.damaged`` (never read)."""
    target = disk.with_name(disk.name + ".damaged")
    try:
        os.replace(disk, target)
        where = f"moved to {target}"
    except OSError as exc:
        where = f"could not be moved aside ({exc.strerror or exc})"
    warnings.warn(
        f"damaged identification cache file {disk}: {' '.join(problem.split())}; {where}, to be recomputed",
        RuntimeWarning,
        stacklevel=4,
    )


_UNWRITABLE: set[str] = set()  # cache folders found unwritable (warned about once per process)


def _reused(sp: SecondaryPath, where: str) -> SecondaryPath:
    """The cached result, marked as reused (arrays shared, metadata copied)."""
    return replace(sp, meta={**sp.meta, "reused": True, "reused_from": where}, cost=dict(sp.cost))


def _store(sp: SecondaryPath, key: str, disk: Path | None) -> None:
    """Keep ``sp`` in memory and, with a disk cache, in ``disk`` (atomically).

    A cache folder that cannot be written is warned about once per process and the result is
    kept in memory only: the identification itself has succeeded.
    """
    _CACHE[key] = sp
    if disk is None or str(disk.parent) in _UNWRITABLE:
        return
    tmp = disk.with_name(f".{disk.stem}.{os.getpid()}.tmp.npz")
    try:
        disk.parent.mkdir(parents=True, exist_ok=True)
        sp.save(tmp)
        os.replace(tmp, disk)
    except OSError as exc:
        _UNWRITABLE.add(str(disk.parent))
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        warnings.warn(
            f"the identification cache {str(disk.parent)!r} (GEAR_AVC_CACHE) cannot be written "
            f"({exc.strerror or type(exc).__name__}): identifications are not cached on disk",
            RuntimeWarning,
            stacklevel=3,
        )


def _runner(copy, operating_controller, seed: int, err: list[int]):
    """``run(inject_N (n, J) | None, n) -> (n, K)`` error signals on ``copy`` from ``reset(seed)``.

    Row ``i`` is the observation after the step that applied ``inject_N[i]`` (the error the
    controller reads at sample ``i + 1``).

    Compiled closed loop (the operating controller, or zero force, plus the injection) when
    the controller has ``rollout_compiled``; the Python step loop otherwise.
    """
    fl = copy.force_limit
    ctrl = make("none", env=copy, preset=None) if operating_controller is None else operating_controller
    compiled = callable(getattr(ctrl, "rollout_compiled", None))

    def run(inject: np.ndarray | None, n_run: int) -> np.ndarray:
        obs, _ = copy.reset(seed=seed)
        ctrl.reset()
        if compiled:
            rec = ctrl.rollout_compiled(
                copy, n_run, obs, inject=None if inject is None else inject / fl, record_states=False
            )
            out, diverged = rec.observations, rec.diverged
        else:
            out = np.empty((n_run, len(copy.sensors)))
            diverged = False
            for i in range(n_run):
                a = np.asarray(ctrl.predict(obs)[0], dtype=np.float64)
                if inject is not None:
                    a = a + inject[i] / fl
                obs, _, diverged, _, _ = copy.step(np.clip(a, -1.0, 1.0))
                if diverged:
                    break
                out[i] = obs[: len(copy.sensors)]
        if diverged:
            raise RuntimeError(
                f"the plant diverged during identification at Omega={copy.excitation_frequency}: lower injection_rms"
            )
        return np.ascontiguousarray(out[:, err], dtype=np.float64)

    return run


def _fir_part(
    run,
    n_actuators: int,
    n_errors: int,
    *,
    n_samples: int,
    injection_rms: float,
    seed: int,
    max_taps: int,
    max_length: int,
    tail_tolerance: float,
    force_unit: float,
    force_limit: float,
):
    """Steps 1-4: ``((h, length, decay, truncated, cost), e0)`` from ``J + 1`` runs of ``n_samples``."""
    rng = np.random.default_rng(seed)
    e0 = run(None, n_samples)
    h = np.empty((n_errors, n_actuators, max_taps))
    applied = []
    for j in range(n_actuators):
        v = np.clip(rng.normal(0.0, injection_rms, size=n_samples), -force_limit, force_limit)
        inj = np.zeros((n_samples, n_actuators))
        inj[:, j] = v
        ej = run(inj, n_samples)
        applied.append(float(np.sqrt(np.mean(v * v))))
        h[:, j, :] = least_squares_fir(v / force_unit, ej - e0, max_taps)
    length, decay, truncated = choose_length(h, tail_tolerance, max_length)
    cost = {
        "fir_samples": int(n_samples * (n_actuators + 1)),
        "fir_injected_samples": int(n_samples * n_actuators),
        "fir_injection_rms_N": float(np.mean(applied)),
    }
    return (h, length, decay, truncated, cost), e0


def _summarise_cost(
    fir_cost: dict, fir_reused: bool, hcost: dict | None, sample_time: float, t0: float
) -> dict[str, Any]:
    """The result's ``cost``: samples and injected RMS force of the parts run now, plant and wall time."""
    cost: dict[str, Any] = {
        "samples": 0 if fir_reused else fir_cost["fir_samples"],
        **fir_cost,
        "fir_reused": fir_reused,
    }
    inj_energy = 0.0 if fir_reused else fir_cost["fir_injection_rms_N"] ** 2 * fir_cost["fir_injected_samples"]
    inj_count = 0 if fir_reused else fir_cost["fir_injected_samples"]
    if hcost is not None:
        cost.update(hcost)
        cost["samples"] += hcost["harmonic_samples"]
        inj_energy += hcost["harmonic_injection_rms_N"] ** 2 * hcost["harmonic_injected_samples"]
        inj_count += hcost["harmonic_injected_samples"]
    cost["injected_samples"] = int(inj_count)
    cost["injection_rms_N"] = float(math.sqrt(inj_energy / inj_count)) if inj_count else 0.0
    cost["plant_time_s"] = float(cost["samples"] * sample_time)
    cost["wall_s"] = float(time.perf_counter() - t0)
    return cost


def _samples_per_mesh_of(cfg: EnvConfig) -> float:
    """Control samples per mesh period: the synchronous ``samples_per_mesh``, or at a fixed ``sample_rate``
    the rate over the mesh frequency (a fraction: the phase advances by its inverse every sample,
    :mod:`gear_env.fixed_rate`)."""
    if cfg.sample_rate is None:
        return cfg.samples_per_mesh
    return cfg.sample_rate / cfg.params.mesh_frequency(cfg.excitation_frequency)


def _error_indices(sensors: Sequence[str], error_sensors: Sequence[str] | None) -> list[int]:
    """Observation indices of ``error_sensors`` (default: every sensor but ``"te"``), checked."""
    if error_sensors is None:
        return [i for i, name in enumerate(sensors) if name != "te"]
    if len(error_sensors) == 0 or any(n not in sensors or n == "te" for n in error_sensors):
        raise ValueError(f"error_sensors {list(error_sensors)} must be non-'te' sensors of {list(sensors)}")
    return [list(sensors).index(n) for n in error_sensors]


def identify_secondary_path(
    env,
    *,
    n_samples: int = 16384,
    injection_rms: float | None = None,
    seed: int = 12345,
    max_taps: int = 1024,
    max_length: int = 256,
    tail_tolerance: float = 1e-3,
    force_unit: float | None = None,
    operating_controller=None,
    harmonic_orders: np.ndarray | None = None,
    harmonic_samples: int = 1600,
    harmonic_settle: int | None = None,
    harmonic_design: str = "multisine",
    harmonic_rms: float | None = None,
    use_cache: bool = True,
    cache_dir: str | os.PathLike | None = None,
    error_sensors: Sequence[str] | None = None,
) -> SecondaryPath:
    """Identify ``S`` on a separate copy of ``env`` (see :mod:`controllers.identification`).

    ``injection_rms`` defaults to 10% of the force limit (N); ``harmonic_rms`` (RMS of each
    sine / multi-sine injection, N) defaults to ``injection_rms``. ``operating_controller``:
    the fixed part of the loop present during control (e.g. collocated feedback of a
    hybrid), a policy with ``reset``/``predict``; its actions are added to the injection.
    ``harmonic_settle`` (samples before the analysis window) defaults to the measured decay
    of the FIR, clipped to [200, 1600]; ``harmonic_samples`` is rounded up to whole common
    periods of the orders. ``cache_dir`` (or ``$GEAR_AVC_CACHE``): also cache on disk.
    ``error_sensors`` (names among the env's sensors; default every sensor but ``"te"``) are the
    outputs of the path: the identification runs on the env it is given, so a housing, the
    actuator's dynamics and its latency are part of what is identified.
    The result's ``cost`` holds samples and injected force RMS of every part;
    ``meta['reused']`` is True when it came from a cache.
    """
    cfg = identification_config(env)
    fir = (n_samples, injection_rms, max_taps, max_length, tail_tolerance)
    harmonic = (harmonic_orders, harmonic_samples, harmonic_settle, harmonic_design, harmonic_rms)
    injection_rms, harmonic_rms, ho = _check_arguments(cfg.force_limit, fir, harmonic)
    if force_unit is None:
        force_unit = default_force_unit(env)
    op_key = None if operating_controller is None else getattr(operating_controller, "config_key", repr)()
    fir_settings = dict(n=n_samples, rms=injection_rms, seed=seed, taps=max_taps, len=max_length)
    fir_settings.update(tol=tail_tolerance, fu=force_unit, op=op_key)
    err = _error_indices(cfg.sensors, error_sensors)
    if error_sensors is not None:  # only a chosen set enters the key (the default's keys stay as they were)
        fir_settings.update(err=list(error_sensors))
    harmonic_settings = dict(ho=None if ho is None else ho.tolist(), hs=harmonic_samples, hset=harmonic_settle)
    harmonic_settings.update(hd=harmonic_design, hrms=harmonic_rms)
    if cfg.sample_rate is not None:  # the phase rate of the sines (a fixed rate's keys only: synchronous ones stay)
        harmonic_settings.update(spm=_samples_per_mesh_of(cfg))
    fir_key, key = _cache_keys(cfg, fir_settings, harmonic_settings)
    disk = _disk_file(key, resolve_cache_dir(cache_dir)) if use_cache else None
    if use_cache and (sp := _cached(key, disk)) is not None:
        return sp

    t0 = time.perf_counter()
    copy = GearVibrationEnv(cfg)
    J = len(copy.actuators)
    run = _runner(copy, operating_controller, seed, err)
    fir_part = _FIR_CACHE.get(fir_key) if use_cache else None
    fir_reused, e0 = fir_part is not None, None
    if fir_part is None:
        fir_part, e0 = _fir_part(
            run,
            J,
            len(err),
            n_samples=n_samples,
            injection_rms=injection_rms,
            seed=seed,
            max_taps=max_taps,
            max_length=max_length,
            tail_tolerance=tail_tolerance,
            force_unit=force_unit,
            force_limit=copy.force_limit,
        )
        if use_cache:
            _FIR_CACHE[fir_key] = fir_part
    h, length, decay, truncated, fir_cost = fir_part
    hm = hcost = None
    if ho is not None:
        settle = harmonic_settle if harmonic_settle is not None else int(np.clip(decay, 200, 1600))
        phase0 = copy.system.phase_of_step(int(starting_state(copy.system, copy.burn_in_periods)[1]))
        spm = _samples_per_mesh_of(cfg)  # the phase of sample i is phase0 + i / spm
        hm, hcost = harmonic_matrix(
            run, spm, J, phase0, ho, harmonic_rms, force_unit, settle, harmonic_samples, harmonic_design, e0
        )
    cost = _summarise_cost(fir_cost, fir_reused, hcost, copy.sample_time, t0)
    meta = dict(excitation_frequency=copy.excitation_frequency, sensors=[copy.sensors[i] for i in err])
    meta.update(actuators=list(copy.actuators), seed=seed, max_taps=max_taps, chosen_length=length)
    meta.update(tail_tolerance=tail_tolerance, operating_controller=op_key, harmonic_design=harmonic_design)
    meta.update(key=key, reused=False)
    spm, T = copy.system.samples_per_mesh, copy.sample_time
    sp = SecondaryPath(h[:, :, :length].copy(), h, spm, T, float(force_unit), decay, truncated, cost, meta, ho, hm)
    copy.close()
    if use_cache:
        _store(sp, key, disk)
    return sp
