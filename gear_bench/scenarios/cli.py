"""``gear-bench scenarios``: every controller on the non-stationary scenarios (:mod:`gear_bench.scenarios`).

::

    gear-bench scenarios                          # all scenarios, the standard controllers, 3 seeds
    gear-bench scenarios --scenarios run-up,load-step --controllers none,vsmfxlms --seeds 1
    gear-bench scenarios --quick --out /tmp/s     # 1/5 of every length, one seed: a smoke run
    gear-bench scenarios --rig realistic          # only the realistic rig (default: both rigs)
    gear-bench scenarios --list                   # the scenarios and what happens in them

The runs are parallel and resumable as those of ``gear-bench run`` (finished episodes cached in
``OUT/cache``), in a folder of their own (default ``gear-bench-scenarios``, with ``--quick``
``gear-bench-scenarios-quick``). Writes ``scenarios_run.json`` (the manifest), ``scenarios.csv`` /
``.json``, ``scenarios.md`` (the scenario targets checked) and ``figures/scenario_*.png``; prints
a short summary and the path of ``scenarios.md``.
"""

from __future__ import annotations

import argparse
from typing import Any

from gear_bench.core import options as opt
from gear_bench.core.episodes import REFERENCE_CONTROLLER
from gear_bench.core.runner import BACKENDS

__all__ = ["add_scenarios", "cmd_scenarios", "list_scenarios"]


def add_scenarios(sub: Any, epilog: str, default_out: str, quick_suffix: str) -> None:
    """The ``scenarios`` subcommand's parser."""
    p = sub.add_parser(
        "scenarios",
        help="run every controller on the non-stationary scenarios (run-up, load step, ...)",
        epilog=epilog,
        description="Run every (or the given) controller on the named scenarios of gear_bench.scenarios "
        "with 3 seeds; write scenarios.csv, scenarios.md and figures into --out. Finished episodes are "
        "cached in OUT/cache: a rerun computes only what is missing.",
    )
    p.add_argument("--scenarios", default="all", help="comma-separated scenario names, or all (default)")
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.add_argument("--controllers", help="comma-separated controller names (default: the standard set)")
    p.add_argument("--quick", action="store_true", help="every scenario at 1/5 of its length, one seed")
    p.add_argument(
        "--rig",
        default="all",
        help="the rig(s) to run on: paper (rigid ground, ideal actuator, scored on y1), realistic (housing, "
        "accelerometers, piezo actuator, 100 kHz; scored on the housing acceleration) or all (default)",
    )
    p.add_argument(
        "--out",
        default=None,
        help=f"output folder (default: {default_out}; with --quick: {default_out}{quick_suffix})",
    )
    p.set_defaults(default_out=default_out, quick_suffix=quick_suffix)
    p.add_argument("--seeds", help="a number N of seeds (0..N-1) or a list like 0,3,7 (default: 3; quick: 1)")
    p.add_argument("--jobs", type=int, default=None, help="parallel workers (default: all cores; 1 = in process)")
    p.add_argument("--backend", choices=BACKENDS, default="joblib", help="joblib (default) or ray")
    p.add_argument("--address", default=None, help="Ray cluster address (with --backend ray)")
    p.add_argument("--plugin", action="append", default=[], metavar="FILE.py|MODULE", help="extra controllers")
    p.add_argument(
        "--episode",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an episode or environment setting applied on top of every scenario's episodes, "
        "e.g. housing=flexible (repeatable)",
    )
    p.add_argument(
        "--rl-model",
        metavar="DIR",
        help="the rl controller's model directory, written by gear-train (default: the shipped model)",
    )
    p.add_argument("--reference", default=REFERENCE_CONTROLLER, help="controller of the uncontrolled runs")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def list_scenarios() -> str:
    """One line per scenario and rig: its name, the rig, what happens, and whether it runs there."""
    from gear_bench.scenarios.catalog import SCENARIOS, Unavailable, get_scenario
    from gear_env.rig import RIGS

    lines = []
    for name in SCENARIOS:
        for rig in RIGS:
            sc = get_scenario(name, rig)
            try:
                sc.cases(rig=rig)
                state = ""
            except Unavailable as exc:
                state = f"  [unavailable: {exc}]"
            lines.append(f"{name:<16} {rig:<10} {sc.summary}{state}")
    return "\n".join(lines)


def cmd_scenarios(a: argparse.Namespace, execute) -> int:
    """Plan the scenario runs and hand them to ``execute`` (``gear_bench.cli._execute``)."""
    from pathlib import Path

    from gear_bench.scenarios.plan import MANIFEST, plan_scenarios
    from gear_bench.scenarios.report import write_scenario_report

    if a.list:
        print(list_scenarios())
        return 0
    from gear_bench.core.episodes import parse_rigs

    try:
        parse_rigs(a.rig)
    except ValueError as exc:
        raise ValueError(f"--rig: {exc}") from None
    controllers = opt.controller_names(a.controllers, "--controllers") if a.controllers is not None else None
    seeds = opt.check_seeds(a.seeds, "--seeds") if a.seeds is not None else None
    episode = opt.episode_from_cli(a.episode)
    tasks, manifest = plan_scenarios(
        scenarios=a.scenarios,
        controllers=controllers,
        seeds=seeds,
        quick=a.quick,
        plugins=list(a.plugin),
        reference=a.reference,
        rl_model=a.rl_model,
        episode=episode,
        rig=a.rig,
    )
    out = Path(a.out) if a.out is not None else Path(a.default_out + (a.quick_suffix if a.quick else ""))
    return execute(a, {}, out, tasks, manifest, MANIFEST, write_scenario_report)
