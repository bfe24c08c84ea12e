"""``gear-bench sizing``: the smallest actuator at which each controller reaches the housing target.

::

    gear-bench sizing                                     # the default grid, controllers and frequencies
    gear-bench sizing --controllers fxlms,vsmfxlms+vfb --frequencies 1.05,2.49 --seeds 2
    gear-bench sizing --slew-rates 1.2e7,1.2e8,0 --force-limits 5000,20000 --target-db -6
    gear-bench sizing --quick --out /tmp/s                # 60 mesh periods, seed 0, a 2-point grid

Parallel and resumable as ``gear-bench run`` (finished episodes cached in ``OUT/cache``), in a
folder of its own (default ``gear-bench-sizing``, with ``--quick`` ``gear-bench-sizing-quick``).
Writes ``sizing_run.json`` (the manifest), ``sizing.md``, ``sizing.csv`` / ``.json``,
``sizing_points.csv``, ``sizing_episodes.csv`` / ``.json`` and ``figures/sizing_<Omega>.png``; prints the
answers.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gear_bench.core import options as opt
from gear_bench.sizing.plan import BANDWIDTH_RULES, DEFAULT_TARGET_DB, FORCE_LIMITS, SLEW_RATES

__all__ = ["add_sizing", "cmd_sizing"]


def add_sizing(sub: Any, epilog: str, default_out: str, quick_suffix: str) -> None:
    """The ``sizing`` subcommand's parser."""
    p = sub.add_parser(
        "sizing",
        help="the smallest actuator (slew rate, force limit) each controller needs on the realistic rig",
        epilog=epilog,
        description="Run each controller on the realistic rig's standard episodes over a grid of actuator "
        "slew rates and force limits; write sizing.md and sizing.csv: per controller and frequency the "
        "smallest slew rate (and force limit) at which the housing acceleration reaches --target-db, or the "
        "best it reaches, and the amplifier that actuator needs.",
    )
    p.add_argument("--controllers", help="comma-separated controller names (default: the standard set)")
    p.add_argument("--frequencies", help="comma-separated excitation frequencies Omega (default: 0.52,1.05,2.49)")
    p.add_argument("--seeds", help="a number N of seeds (0..N-1) or a list like 0,3,7 (default: 3; quick: 1)")
    p.add_argument(
        "--slew-rates",
        help="comma-separated slew limits in N/s, 0 = no limit "
        f"(default: {','.join(f'{s:.3g}' for s in SLEW_RATES)}; quick: 1.2e7,0)",
    )
    p.add_argument(
        "--force-limits",
        help=f"comma-separated force limits in N (default: {','.join(f'{f:g}' for f in FORCE_LIMITS)}; quick: 5000)",
    )
    p.add_argument(
        "--target-db",
        default=str(DEFAULT_TARGET_DB),
        help=f"the housing acceleration change to reach, dB (default: {DEFAULT_TARGET_DB:g})",
    )
    p.add_argument(
        "--bandwidth-rule",
        choices=BANDWIDTH_RULES,
        default="scaled",
        help="scaled (default): the bandwidth rises with the amplifier current, as PD200 channels in parallel "
        "give; pd200: one PD200's bandwidth on the stack whatever the current (only the slew limit grows)",
    )
    p.add_argument("--jobs", type=int, default=None, help="parallel workers (default: all cores; 1 = in process)")
    p.add_argument("--quick", action="store_true", help="60 mesh periods, seed 0, a 2-point grid: a smoke run")
    p.add_argument(
        "--out",
        default=None,
        help=f"output folder (default: {default_out}; with --quick: {default_out}{quick_suffix})",
    )
    p.add_argument("--plugin", action="append", default=[], metavar="FILE.py|MODULE", help="extra controllers")
    p.add_argument(
        "--episode",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an episode or environment setting on top of the realistic rig's (not the actuator's: the grid "
        "sets it), e.g. n_mesh_periods=200 (repeatable)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(default_out=default_out, quick_suffix=quick_suffix, backend="joblib", address=None)


def cmd_sizing(a: argparse.Namespace, execute) -> int:
    """Plan the sizing runs and hand them to ``execute`` (``gear_bench.cli._execute``)."""
    from gear_bench.sizing.plan import plan_sizing
    from gear_bench.sizing.report import MANIFEST, write_sizing_report

    controllers = opt.controller_names(a.controllers, "--controllers") if a.controllers is not None else None
    seeds = opt.check_seeds(a.seeds, "--seeds") if a.seeds is not None else None
    tasks, manifest = plan_sizing(
        quick=a.quick,
        controllers=controllers,
        frequencies=a.frequencies,
        seeds=seeds,
        slew_rates=a.slew_rates,
        force_limits=a.force_limits,
        target_db=a.target_db,
        episode=opt.episode_from_cli(a.episode),
        plugins=list(a.plugin),
        bandwidth_rule=a.bandwidth_rule,
    )
    out = Path(a.out) if a.out is not None else Path(a.default_out + (a.quick_suffix if a.quick else ""))
    return execute(a, {}, out, tasks, manifest, MANIFEST, write_sizing_report)
