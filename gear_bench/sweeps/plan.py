"""Parameter sweeps: any controller parameter over a grid, per frequency (the paper's Figs. 12-13).

A sweep is a controller, a grid ``{parameter: [values]}`` (the Cartesian product is run),
fixed keyword arguments, frequencies and seeds, on the standard episodes. The default grid
is the paper's step size x momentum grid for FxLMS (:data:`PAPER_GRID`). From the command
line::

    gear-bench sweep --controller fxlms --grid step_size=1e-6,1e-4,1e-3 --grid momentum=0,0.5,0.8

or from a YAML/TOML file (``gear-bench sweep --config sweep.yaml``)::

    controller: vsmfxlms
    frequencies: [0.52, 1.05]
    seeds: 2
    fixed: {harmonics: 3}
    grid:
      step_size: [1.0e-6, 1.0e-3]
      momentum: [0.0, 0.5, 0.8]
    episode: {n_mesh_periods: 200}

Results go to ``sweep_results.csv`` / ``.json`` and ``sweep.md`` (a heat map of the RMS
change over the grid per frequency, and 40-group RMS bars per grid row, as in Figs. 12-13;
:mod:`gear_bench.sweeps.report`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

from gear_bench.core.config import parse_value
from gear_bench.core.episodes import QUICK, REFERENCE_CONTROLLER, STANDARD, parse_rigs
from gear_bench.core.plan import episode_grid, manifest_entry, plan_manifest, with_references
from gear_bench.core.runner import Task, check_controllers, label_of

__all__ = ["PAPER_GRID", "MAX_GRID_POINTS", "expand_grid", "parse_grid_item", "plan_sweep"]

PAPER_GRID: dict[str, list[Any]] = {"step_size": [1e-6, 1e-3], "momentum": [0.0, 0.3, 0.5, 0.8]}
MAX_GRID_POINTS = 10_000


def parse_grid_item(item: str) -> tuple[str, list[Any]]:
    """``"step_size=1e-6,1e-3"`` -> ``("step_size", [1e-06, 0.001])``."""
    if "=" not in item:
        raise ValueError(f"grid entry {item!r} is invalid: write NAME=V1,V2,... (e.g. step_size=1e-6,1e-3)")
    name, _, values = item.partition("=")
    name = name.strip()
    if not name.isidentifier():
        raise ValueError(f"grid parameter name {name!r} is not a valid keyword argument name")
    vals = [parse_value(v, f"--grid {name}") for v in values.split(",") if v.strip()]
    if not vals:
        raise ValueError(f"grid entry {item!r} lists no values")
    return name, vals


def expand_grid(grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """The Cartesian product of the grid, in order (last parameter fastest)."""
    if not grid:
        raise ValueError("the sweep grid is empty: give at least one --grid NAME=V1,V2")
    for k, v in grid.items():
        if not isinstance(v, (list, tuple)) or len(v) == 0:
            raise ValueError(f"grid parameter {k!r} must have a non-empty list of values, got {v!r}")
        if len(set(map(repr, v))) != len(v):
            raise ValueError(f"grid parameter {k!r} lists a value twice: {v!r}")
    n = math.prod(len(v) for v in grid.values())
    if n > MAX_GRID_POINTS:
        raise ValueError(f"the grid has {n} points, more than {MAX_GRID_POINTS}: make it smaller")
    names = list(grid)
    return [dict(zip(names, combo, strict=False)) for combo in itertools.product(*(grid[k] for k in names))]


def plan_sweep(
    *,
    controller: str,
    grid: dict[str, list[Any]],
    fixed: dict[str, Any] | None = None,
    quick: bool = False,
    frequencies: Any = None,
    seeds: Any = None,
    episode: dict[str, Any] | None = None,
    plugins: Sequence[str] = (),
    reference: str = REFERENCE_CONTROLLER,
    preset: str | None = None,
    rig: str = "paper",
) -> tuple[list[Task], dict[str, Any]]:
    """The tasks and manifest of ``gear-bench sweep``; raises ``ValueError`` on bad arguments.

    ``preset``: the tuned settings the fixed and swept keywords are merged onto (default
    ``None``: the class defaults, as in the paper's Figs. 12-13). ``rig``: the one rig the sweep
    runs on (``paper`` or ``realistic``).
    """
    rigs = parse_rigs(rig)
    if len(rigs) != 1:
        raise ValueError(f"rig {rig!r}: a sweep runs on one rig, paper or realistic")
    if preset is not None:
        from controllers.presets import PRESETS

        if preset not in PRESETS:
            raise ValueError(f"preset {preset!r} is unknown: choose from {sorted(PRESETS)} (or none)")
    plugins = tuple(plugins)
    check_controllers([controller, reference], plugins)
    fixed = dict(fixed or {})
    both = set(fixed) & set(grid)
    if both:
        raise ValueError(f"parameter(s) {sorted(both)} are both fixed and swept")
    points = expand_grid(grid)
    bench = QUICK if quick else STANDARD
    freqs, seed_list, base = episode_grid(bench, frequencies, seeds, episode, rig=rigs[0])
    tasks, entries = [], []
    for spec, s, ref in with_references(base, freqs, seed_list, reference, plugins):
        tasks.append(ref)
        entries.append(manifest_entry(ref, ref, group="reference"))
        for pt in points:
            kw = fixed | pt
            t = Task(
                controller,
                spec,
                s,
                kw,
                plugins,
                label=label_of(controller, kw, preset),
                group="sweep",
                preset=preset,
            )
            tasks.append(t)
            entries.append(manifest_entry(t, ref, point=pt))
    specific = {"controller": controller, "controller_preset": preset, "grid": grid, "fixed": fixed}
    return tasks, plan_manifest("sweep", bench.name, reference, base, freqs, seed_list, plugins, entries, specific)
