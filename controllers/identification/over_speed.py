"""The secondary path over speed: identifications at a grid of constant speeds, as one cached object.

:func:`identify_path_over_speed` runs :func:`~controllers.identification.identify_secondary_path` on
a copy of the env at each grid speed (the env's settings, every scheduled value but the speed held
at its time-0 value, the speed constant at the grid speed) and returns a :class:`PathOverSpeed`:
the FIR path and the harmonic matrix at each grid speed, which the adaptive filters with
``schedule_path=True`` interpolate from the tachometer every sample
(:mod:`controllers.kernel.path_schedule`). The grid (:func:`speed_grid`) holds the start speed and
its multiples of ``speed_step`` away, from the last at or below the schedule's lowest speed to the
first at or above its highest, so every speed of the episode lies between two grid speeds.

The result is cached in-process and, with ``cache_dir`` (or ``$GEAR_AVC_CACHE``), on disk in one
``.npz`` file under a key of the env's settings, the grid and the identification options (each
speed's identification is cached as well, under its own key).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gear_env.env import GearVibrationEnv

from .identify import (
    IDENTIFICATION_VERSION,
    _config_key,
    identification_config,
    identify_secondary_path,
    resolve_cache_dir,
)
from .path import SecondaryPath, json_default

__all__ = ["PathOverSpeed", "identify_path_over_speed", "speed_grid", "speed_range"]

_CACHE: dict[str, PathOverSpeed] = {}


def speed_range(env) -> tuple[float, float]:
    """The lowest and highest speed ``Omega`` of the env's schedule (the constant speed without one)."""
    cfg = env.unwrapped.config
    lo = hi = float(cfg.excitation_frequency)
    for name, table in getattr(cfg, "schedule", None) or ():
        if name == "excitation_frequency":
            v = [float(x) for _, x in table]
            lo, hi = min(lo, *v), max(hi, *v)
    return lo, hi


def speed_grid(env, speed_step: float = 0.05, speeds=None) -> np.ndarray:
    """The grid speeds of the path over speed for ``env``: ``speeds`` (checked), or the start speed's grid.

    ``ValueError`` when ``speeds`` does not cover the env's speed range (the model would be held
    beyond its last speed) or is not increasing.
    """
    lo, hi = speed_range(env)
    if speeds is not None:
        grid = np.asarray(speeds, dtype=np.float64).reshape(-1)
        if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(np.diff(grid) <= 0) or grid[0] <= 0:
            raise ValueError(f"path_speeds = {list(speeds)!r} is invalid: give increasing positive speeds Omega")
        if grid[0] > lo + 1e-9 or grid[-1] < hi - 1e-9:
            raise ValueError(
                f"path_speeds {grid[0]:g} .. {grid[-1]:g} do not cover the env's speed range {lo:g} .. {hi:g}: "
                "give grid speeds at or beyond both ends"
            )
        return grid
    if not (isinstance(speed_step, (int, float)) and not isinstance(speed_step, bool) and 0 < speed_step <= 10):
        raise ValueError(f"path_speed_step = {speed_step!r} is invalid: give a speed spacing in (0, 10]")
    s0 = float(env.unwrapped.config.excitation_frequency)
    k_lo = math.floor((lo - s0) / speed_step + 1e-9)
    k_hi = math.ceil((hi - s0) / speed_step - 1e-9)
    grid = [round(s0 + k * speed_step, 9) for k in range(k_lo, k_hi + 1)]
    return np.array(sorted({max(0.05, s) for s in grid}))


@dataclass
class PathOverSpeed:
    """The secondary path at each of the grid speeds ``speeds`` (one :class:`SecondaryPath` per speed)."""

    speeds: np.ndarray
    paths: list[SecondaryPath]
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.speeds = np.asarray(self.speeds, dtype=np.float64)
        if self.speeds.ndim != 1 or len(self.paths) != self.speeds.size or self.speeds.size == 0:
            raise ValueError("a path over speed needs one secondary path per grid speed")
        if np.any(np.diff(self.speeds) <= 0):
            raise ValueError(f"the grid speeds must increase, got {self.speeds.tolist()}")

    def path_at(self, speed: float) -> SecondaryPath:
        """The path identified at the grid speed nearest ``speed``."""
        return self.paths[int(np.argmin(np.abs(self.speeds - float(speed))))]

    @property
    def cost(self) -> dict[str, Any]:
        """Samples, injected samples and plant time of all the grid's identifications (reused ones count 0)."""
        keys = ("samples", "injected_samples", "plant_time_s", "wall_s")
        total = {k: 0 for k in keys}
        for p in self.paths:
            if not p.meta.get("reused", False):
                for k in keys:
                    total[k] += p.cost.get(k, 0)
        return {**total, "speeds": int(self.speeds.size)}

    def save(self, path: str | Path) -> Path:
        """One ``.npz`` file: each speed's arrays (prefix ``p<g>_``) and a JSON header."""
        path = Path(path)
        arrays: dict[str, np.ndarray] = {"speeds": self.speeds}
        headers = []
        for g, p in enumerate(self.paths):
            arrays[f"p{g}_fir"], arrays[f"p{g}_impulse_response"] = p.fir, p.impulse_response
            if p.harmonic_matrix is not None:
                arrays[f"p{g}_harmonic_orders"], arrays[f"p{g}_harmonic_matrix"] = p.harmonic_orders, p.harmonic_matrix
            headers.append(
                dict(spm=p.samples_per_mesh, T=p.sample_time, fu=p.force_unit, decay=p.decay_length)
                | dict(truncated=p.truncated_energy, cost=p.cost, meta=p.meta)
            )
        header = json.dumps({"paths": headers, "meta": self.meta}, default=json_default)
        np.savez(path, header=np.array(header), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> PathOverSpeed:
        """Read a file written by :meth:`save`; ``ValueError`` naming the file when it is damaged."""
        try:
            with np.load(path, allow_pickle=False) as z:
                header = json.loads(str(z["header"]))
                paths = []
                for g, h in enumerate(header["paths"]):
                    hm = f"p{g}_harmonic_matrix"
                    ho, hmat = (z[f"p{g}_harmonic_orders"], z[hm]) if hm in z.files else (None, None)
                    paths.append(
                        SecondaryPath(
                            z[f"p{g}_fir"],
                            z[f"p{g}_impulse_response"],
                            int(h["spm"]),
                            float(h["T"]),
                            float(h["fu"]),
                            int(h["decay"]),
                            float(h["truncated"]),
                            h["cost"],
                            h["meta"],
                            ho,
                            hmat,
                        )
                    )
                return cls(z["speeds"], paths, header["meta"])
        except (OSError, EOFError, KeyError, TypeError, ValueError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path} is damaged or not a path-over-speed file ({type(exc).__name__}: {exc})") from None


def _key(env, grid: np.ndarray, options: dict[str, Any]) -> str:
    """The cache key: the env's settings as identified, the grid and the identification options."""
    opts = dict(options)
    op = opts.pop("operating_controller", None)
    opts["op"] = None if op is None else getattr(op, "config_key", repr)()
    opts.pop("cache_dir", None)
    opts.pop("use_cache", None)
    cfg = _config_key(identification_config(env))
    text = {"env": cfg, "speeds": grid.tolist(), "options": opts, "version": IDENTIFICATION_VERSION}
    return json.dumps(text, sort_keys=True, default=json_default)


def identify_path_over_speed(
    env,
    speeds=None,
    *,
    speed_step: float = 0.05,
    use_cache: bool = True,
    cache_dir: str | os.PathLike | None = None,
    **options: Any,
) -> PathOverSpeed:
    """Identify the secondary path at each grid speed (:func:`speed_grid`) of ``env``: a :class:`PathOverSpeed`.

    ``options`` are :func:`~controllers.identification.identify_secondary_path`'s (the same at every
    speed). Cached in-process and on disk (``cache_dir`` or ``$GEAR_AVC_CACHE``): ``meta['reused']``
    says whether the result came from a cache.
    """
    grid = speed_grid(env, speed_step, speeds)
    key = _key(env, grid, options)
    folder = resolve_cache_dir(cache_dir)
    name = f"path_over_speed_{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"
    disk = None if folder is None else Path(folder) / name
    if use_cache and key in _CACHE:
        found = _CACHE[key]
        return PathOverSpeed(found.speeds, found.paths, {**found.meta, "reused": True})
    if use_cache and disk is not None and disk.is_file():
        try:
            found = PathOverSpeed.load(disk)
        except ValueError:
            found = None
        if found is not None and found.meta.get("key") == key:
            _CACHE[key] = found
            return PathOverSpeed(found.speeds, found.paths, {**found.meta, "reused": True})
    base = identification_config(env)
    paths = []
    for s in grid:
        copy = GearVibrationEnv(base.replace(excitation_frequency=float(s)))
        paths.append(identify_secondary_path(copy, use_cache=use_cache, cache_dir=folder, **options))
        copy.close()
    result = PathOverSpeed(grid, paths, {"key": key, "reused": False})
    if use_cache:
        _CACHE[key] = result
        if disk is not None:
            try:
                disk.parent.mkdir(parents=True, exist_ok=True)
                tmp = disk.with_name(f".{disk.stem}.{os.getpid()}.tmp.npz")
                result.save(tmp)
                os.replace(tmp, disk)
            except OSError:
                pass  # the per-speed identifications are cached (identify_secondary_path warns about the folder)
    return result
