"""``gear-bench``: the standard benchmark, sweeps and reports from the command line.

::

    gear-bench run                       # every registered controller, 0.52/1.05/2.49, seeds 0-2
    gear-bench run --quick --out /tmp/q  # short smoke run (CI)
    gear-bench run --controllers none,fxlms --frequencies 0.52 --seeds 2 --set fxlms.step_size=1e-4
    gear-bench run --backend ray --address auto
    gear-bench sweep --controller fxlms --grid step_size=1e-6,1e-3 --grid momentum=0,0.5,0.8
    gear-bench fronts                    # each controller's effort knob swept: error vs TE fronts
    gear-bench claims-scan               # the claims C1-C10 at displacement scales b_c = 1 ... 100 um
    gear-bench scenarios                 # the non-stationary scenarios: run-up, load step, ...
    gear-bench sizing                    # the smallest actuator reaching -10 dB housing acceleration
    gear-bench report gear-bench-results

Each command and mode writes its own default folder, so none replaces another's results:
``gear-bench-results`` (run), ``gear-bench-sweep``, ``gear-bench-fronts``,
``gear-bench-claims-scan``, ``gear-bench-scenarios``, ``gear-bench-sizing``, and with ``--quick`` the same names
with ``-quick``. A run's report draws the fronts' headline and the claims-scan column from
its own folder or, failing that, from the fronts / claims-scan default folder beside it.
A ``--quick`` run into a folder that holds a full run (or the other way round) is refused.

Exit status: 0 when every task ran (or was skipped: an optional dependency is missing), 1 when
a task failed (each failure is printed with its message), 2 on a bad argument or config file
(one line naming the flag or the file and key, and what is expected).

``--set NAME.KEY=VALUE`` overrides single keys of the controller's tuned settings at each
frequency (``controllers.make(name, env=env, preset="standard", KEY=VALUE)``); the claims'
runs are the paper's literal settings (no preset).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any

from gear_bench.core import options as opt
from gear_bench.core.episodes import REFERENCE_CONTROLLER
from gear_bench.core.runner import BACKENDS
from gear_bench.execute import EXIT_OK, EXIT_TASK_FAILED, check_out, print_claims, report_failures
from gear_bench.execute import execute as _execute
from gear_bench.scenarios.cli import add_scenarios, cmd_scenarios
from gear_bench.sizing.cli import add_sizing, cmd_sizing
from gear_bench.standard.plan import plan_run
from gear_bench.sweeps.plan import PAPER_GRID, parse_grid_item, plan_sweep

__all__ = ["main", "plan_run", "plan_sweep", "build_parser", "check_out", "EXIT_OK", "EXIT_TASK_FAILED"]

DEFAULT_OUT = "gear-bench-results"
DEFAULT_SWEEP_OUT = "gear-bench-sweep"
DEFAULT_FRONTS_OUT = "gear-bench-fronts"
DEFAULT_SCAN_OUT = "gear-bench-claims-scan"
DEFAULT_SCENARIOS_OUT = "gear-bench-scenarios"
DEFAULT_SIZING_OUT = "gear-bench-sizing"
QUICK_SUFFIX = "-quick"  # a --quick run's default folder: the command's own with this suffix


EXIT_BAD_ARGUMENTS = 2
EXIT_HELP = (
    "exit status: 0 = every task ran (or was skipped: an optional dependency is missing); "
    "1 = a task failed (each failure is printed with its message; the report is still written); "
    "2 = a bad argument or config file."
)


# -- argument parsing ----------------------------------------------------------------------------------
def _repeatable(p: argparse.ArgumentParser, flag: str, metavar: str, help_text: str) -> None:
    """A flag that may be given several times (its values collect in a list)."""
    p.add_argument(flag, action="append", default=[], metavar=metavar, help=help_text)


def _subcommand(sub: Any, name: str, help_text: str, description: str) -> argparse.ArgumentParser:
    return sub.add_parser(name, help=help_text, epilog=EXIT_HELP, description=description)


def _add_common(p: argparse.ArgumentParser, default_out: str) -> None:
    p.add_argument(
        "--quick",
        action="store_true",
        help="short episodes (60 mesh periods), one seed, a subset of controllers: a smoke run",
    )
    p.add_argument(
        "--out",
        default=None,
        help=f"output folder (default: {default_out}; with --quick: {default_out}{QUICK_SUFFIX})",
    )
    p.add_argument("--frequencies", help="comma-separated excitation frequencies Omega (default: 0.52,1.05,2.49)")
    p.add_argument("--seeds", help="a number N of seeds (0..N-1) or a list like 0,3,7 (default: 3; quick: 1)")
    p.add_argument("--jobs", type=int, default=None, help="parallel workers (default: all cores; 1 = in process)")
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="joblib",
        help="joblib = local processes (default); ray = a Ray cluster (the ray extra: pip install -e '.[ray]')",
    )
    p.add_argument(
        "--address",
        default=None,
        help="Ray cluster address (e.g. auto or ray://host:10001); default: start a local Ray",
    )
    _repeatable(
        p,
        "--episode",
        "KEY=VALUE",
        "change a setting of the standard episode, e.g. n_mesh_periods=200 or sensor_noise=0.01",
    )
    p.add_argument("--config", help="YAML or TOML file with the same settings (command-line flags win)")
    _repeatable(
        p,
        "--plugin",
        "FILE.py|MODULE",
        "import a Python file or module that registers extra controllers (in every worker)",
    )
    p.add_argument(
        "--reference",
        default=None,
        help=f"controller of the uncontrolled reference episode (default: {REFERENCE_CONTROLLER})",
    )
    p.add_argument(
        "--rig",
        default=None,
        help="the rig(s) to score on: paper (rigid ground, ideal actuator, shaft probe y1), realistic "
        "(housing, accelerometers, piezo actuator, 100 kHz with one sample of latency) or all "
        "(run, fronts and scenarios: default all, the claims on the paper rig; sweep: one rig, default paper; "
        "claims-scan: paper)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the figures in the report")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def build_parser() -> argparse.ArgumentParser:
    from gear_env.cli import ErrorFirstParser

    parser = ErrorFirstParser(
        prog="gear-bench",
        epilog=EXIT_HELP,
        description="Benchmark vibration controllers of the gear pair on standard episodes "
        "(Omega = 0.52 / 1.05 / 2.49) and write results.csv, results.json and report.md.",
    )
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="{run,sweep,fronts,claims-scan,scenarios,sizing,report}"
    )
    p = _subcommand(
        sub,
        "run",
        "run the standard benchmark and write the report",
        "Run every (or the given) registered controller on the standard episodes, "
        "plus the runs behind the paper's claims C1-C10; write results.csv, "
        "results.json, report.md and figures/ into --out; print the summary table. "
        "Finished episodes are cached in OUT/cache: a rerun computes only what is "
        "missing (or damaged).",
    )
    p.add_argument(
        "--controllers",
        help="comma-separated controller names (default: every registered controller of the standard set)",
    )
    _repeatable(
        p,
        "--set",
        "NAME.KEY=VALUE",
        "a controller keyword argument, e.g. fxlms.step_size=1e-4 (repeatable); it overrides "
        "that key of the controller's tuned settings (controllers.presets 'standard'), "
        "the others stay",
    )
    p.add_argument(
        "--claims",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="run the extra episodes behind the claims table C1-C10 (default: on, off with --quick)",
    )
    _add_common(p, DEFAULT_OUT)
    p = _subcommand(
        sub,
        "sweep",
        "sweep controller parameters over a grid per frequency (Figs. 12-13)",
        "Run a controller over the Cartesian product of parameter values at each "
        "frequency; write sweep_results.csv/.json and sweep.md with heat maps and "
        "40-group RMS figures. Default grid: the paper's step_size x momentum for "
        "fxlms.",
    )
    p.add_argument("--controller", default=None, help="controller to sweep (default: fxlms)")
    _repeatable(
        p,
        "--grid",
        "NAME=V1,V2,...",
        "a swept keyword argument and its values (repeatable; default: "
        f"{', '.join(f'{k}={v}' for k, v in PAPER_GRID.items())})",
    )
    _repeatable(p, "--set", "KEY=VALUE", "a fixed keyword argument of the swept controller (repeatable)")
    p.add_argument(
        "--preset",
        default=None,
        help="start the swept controller from these tuned settings (e.g. standard; default: "
        "none, the class defaults as in the paper's figures); --set and --grid override keys",
    )
    _add_common(p, DEFAULT_SWEEP_OUT)
    _add_fronts(sub)
    _add_claims_scan(sub)
    add_scenarios(sub, EXIT_HELP, DEFAULT_SCENARIOS_OUT, QUICK_SUFFIX)
    add_sizing(sub, EXIT_HELP, DEFAULT_SIZING_OUT, QUICK_SUFFIX)
    p = _subcommand(
        sub,
        "report",
        "rebuild report.md / sweep.md and the tables from an output folder",
        "Rebuild results.csv, results.json, report.md (and sweep_*.csv/json, "
        "sweep.md) from the cached runs of an output folder. A damaged cache "
        "entry is reported and moved aside (rerun gear-bench run to recompute it).",
    )
    p.add_argument("dir", help="output folder of gear-bench run, sweep, fronts or claims-scan")
    p.add_argument("--fronts", help="folder of a gear-bench fronts result for the summary's headline (default: DIR)")
    p.add_argument(
        "--claims-scan", help="folder of a gear-bench claims-scan result for the claims table (default: DIR)"
    )
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return parser


def _add_fronts(sub: Any) -> None:
    p = _subcommand(
        sub,
        "fronts",
        "sweep each controller's effort knob: error against transmission-error fronts",
        "Sweep each controller's effort-like knob (gear_bench/fronts.py KNOBS) on top of its "
        "standard preset at each frequency; write fronts.csv/.json, fronts.md (best error at TE "
        "change <= 0/+3/+6 dB, dominated controllers, gap to the optimum) and figures/front_*.png. "
        f"Its default folder is {DEFAULT_FRONTS_OUT}: the report of gear-bench run in the folder beside it "
        "then heads the summary with each controller's best point at TE change <= 0 dB.",
    )
    p.add_argument("--controllers", help="comma-separated controller names (default: those of the knob table)")
    _repeatable(p, "--knob", "NAME.KEY=V1,V2,...", "replace a controller's knobs, e.g. fxlms.step_size=1e-4,1e-3")
    p.add_argument("--optimum", help="a file optimum_front_<Omega>.csv, a folder of them, or none " + OPT_DEFAULT)
    _add_common(p, DEFAULT_FRONTS_OUT)


OPT_DEFAULT = "(default: the installed gear_bench/data/optimum)"


def _add_claims_scan(sub: Any) -> None:
    p = _subcommand(
        sub,
        "claims-scan",
        "judge the claims C1-C10 at several displacement scales b_c",
        "Run only the claim runs (and their references) at each displacement scale b_c; write "
        f"claims_scan.csv and claims_scan.md (claims x scales). Its default folder is {DEFAULT_SCAN_OUT}: "
        "the claims table of gear-bench run in the folder beside it then says at which scales each "
        "claim is reproduced.",
    )
    p.add_argument("--scales", default=None, help="displacement scales in um (default: 1,3,5,10,20,30,100)")
    _add_common(p, DEFAULT_SCAN_OUT)


def _pick(cli: Any, cfg: dict[str, Any], key: str, default: Any = None) -> Any:
    return cli if cli is not None else cfg.get(key, default)


def _quick(a: argparse.Namespace, cfg: dict[str, Any]) -> bool:
    """``--quick`` on the command line, else the config file's ``quick``."""
    return bool(a.quick or cfg.get("quick", False))


def _out(a: argparse.Namespace, cfg: dict[str, Any], default: str, quick: bool) -> Path:
    """The output folder: ``--out`` when given, else the config file's ``out``, else the command's default.

    Each command has its own default folder, and a ``--quick`` run the command's with
    :data:`QUICK_SUFFIX`, so that no two commands or modes write into the same folder by default.
    """
    if a.out is not None:
        return Path(a.out)
    if "out" in cfg:
        return Path(cfg["out"])
    return Path(default + (QUICK_SUFFIX if quick else ""))


def _check_config_names(a: argparse.Namespace, cfg: dict[str, Any], key: str, names: Sequence[str]) -> None:
    """The controllers a config file names are registered: else one line naming the file and the key."""
    from gear_bench.core.runner import check_controllers

    try:
        check_controllers(list(names), list(cfg.get("plugins") or []) + list(a.plugin))
    except ValueError as exc:
        if str(exc).startswith("plugin"):
            raise
        raise ValueError(f"config file {a.config!r}: key {key}: {exc}") from None


def _common(a: argparse.Namespace, cfg: dict[str, Any]) -> dict[str, Any]:
    """The settings shared by run and sweep: flags win over the config file."""
    seeds = opt.check_seeds(a.seeds, "--seeds") if a.seeds is not None else cfg.get("seeds")
    return {
        "frequencies": _pick(a.frequencies, cfg, "frequencies"),
        "seeds": seeds,
        "episode": dict(cfg.get("episode") or {}) | opt.episode_from_cli(a.episode),
        "plugins": list(cfg.get("plugins") or []) + list(a.plugin),
        "reference": _pick(a.reference, cfg, "reference", REFERENCE_CONTROLLER),
        **({"rig": rig} if (rig := _pick(a.rig, cfg, "rig")) is not None else {}),
    }


def _cmd_run(a: argparse.Namespace) -> int:
    from gear_bench.standard.report import write_report

    cfg = opt.read_config(a.config, opt.RUN_KEYS)
    quick = _quick(a, cfg)
    cfg_ctl = cfg.get("controllers")
    overrides: dict[str, dict[str, Any]] = {}
    if isinstance(cfg_ctl, dict):  # controllers: {fxlms: {step_size: 1e-3}, none: {}}
        overrides = {k: dict(v) for k, v in cfg_ctl.items()}
        cfg_ctl = list(cfg_ctl)
    for name, kw in opt.overrides_from_cli(a.set).items():  # --set overrides single keys of the file's
        overrides[name] = overrides.get(name, {}) | kw
    controllers = opt.controller_names(a.controllers, "--controllers") if a.controllers is not None else cfg_ctl
    if a.controllers is None and cfg_ctl is not None:
        _check_config_names(a, cfg, "controllers", cfg_ctl)
    out = _out(a, cfg, DEFAULT_OUT, quick)
    claims = a.claims if a.claims is not None else cfg.get("claims", not quick)
    tasks, manifest = plan_run(
        quick=quick,
        controllers=controllers,
        overrides=overrides,
        claims=claims,
        **_common(a, cfg),
    )
    writer = partial(write_report, **_companions(out, quick))
    return _execute(a, cfg, out, tasks, manifest, "run.json", writer)


def _companions(out: Path, quick: bool, fronts: str | None = None, claims_scan: str | None = None) -> dict[str, Any]:
    """The folders of the fronts and claims-scan results a run's report draws on.

    Given ones win; else ``out`` itself when it holds that result, else the command's default
    folder beside ``out`` (``gear-bench-fronts``, ``gear-bench-claims-scan``; quick: ``-quick``).
    """
    from gear_bench.claims.scan import MANIFEST as SCAN
    from gear_bench.fronts.report import MANIFEST as FRONTS

    suffix = QUICK_SUFFIX if quick else ""
    found = {}
    for key, given, manifest_name, folder in (
        ("fronts", fronts, FRONTS, DEFAULT_FRONTS_OUT),
        ("claims_scan", claims_scan, SCAN, DEFAULT_SCAN_OUT),
    ):
        beside = out.parent / (folder + suffix)
        if given is not None:
            found[key] = given
        elif not (out / manifest_name).is_file() and (beside / manifest_name).is_file():
            found[key] = str(beside)
    return found


def _cmd_sweep(a: argparse.Namespace) -> int:
    from gear_bench.sweeps.report import write_sweep_report

    cfg = opt.read_config(a.config, opt.SWEEP_KEYS)
    grid: dict[str, list[Any]] = {}
    for item in a.grid:
        k, v = parse_grid_item(item)
        if k in grid:
            raise ValueError(f"--grid {k} is given twice")
        grid[k] = v
    grid = grid or cfg.get("grid") or dict(PAPER_GRID)
    controller = a.controller or cfg.get("controller", "fxlms")
    fixed = dict(cfg.get("fixed") or {}) | opt.kv_from_cli(a.set, "--set")
    out = _out(a, cfg, DEFAULT_SWEEP_OUT, _quick(a, cfg))
    preset = cfg.get("preset") if a.preset is None else opt.SWEEP_KEYS["preset"](a.preset, "--preset")
    tasks, manifest = plan_sweep(
        controller=controller,
        grid=grid,
        fixed=fixed,
        preset=preset,
        quick=_quick(a, cfg),
        **_common(a, cfg),
    )
    return _execute(a, cfg, out, tasks, manifest, "sweep.json", write_sweep_report)


def _cmd_fronts(a: argparse.Namespace) -> int:
    from gear_bench.fronts.plan import DEFAULT_OPTIMUM, plan_fronts
    from gear_bench.fronts.report import MANIFEST, write_fronts_report

    cfg = opt.read_config(a.config, opt.FRONTS_KEYS)
    given: dict[str, dict[str, list[Any]]] = {}  # a controller's --knob flags replace its knobs
    for item in a.knob:
        target, _, values = item.partition("=")
        name, dot, key = target.strip().rpartition(".")
        if not dot or not name:
            raise ValueError(f"--knob {item!r}: write CONTROLLER.KEY=V1,V2, e.g. fxlms.leakage=0,1e-3")
        given.setdefault(name, {})[key] = parse_grid_item(f"{key}={values}")[1]
    knobs = dict(cfg.get("knobs") or {}) | given
    controllers = opt.controller_names(a.controllers, "--controllers") if a.controllers else cfg.get("controllers")
    if not a.controllers and cfg.get("controllers") is not None:
        _check_config_names(a, cfg, "controllers", cfg["controllers"])
    optimum = _pick(a.optimum, cfg, "optimum", str(DEFAULT_OPTIMUM))
    optimum = None if str(optimum).lower() == "none" else optimum
    quick = _quick(a, cfg)
    out = _out(a, cfg, DEFAULT_FRONTS_OUT, quick)
    tasks, manifest = plan_fronts(quick=quick, controllers=controllers, knobs=knobs, optimum=optimum, **_common(a, cfg))
    return _execute(a, cfg, out, tasks, manifest, MANIFEST, write_fronts_report)


def _cmd_claims_scan(a: argparse.Namespace) -> int:
    from gear_bench.claims.scan import MANIFEST, plan_claims_scan, write_scan_report

    cfg = opt.read_config(a.config, opt.SCAN_KEYS)
    common = _common(a, cfg)
    if common.pop("frequencies") is not None:
        raise ValueError("claims-scan runs the claims' own frequencies: drop --frequencies")
    out = _out(a, cfg, DEFAULT_SCAN_OUT, _quick(a, cfg))
    scales = _pick(a.scales, cfg, "scales")
    tasks, manifest = plan_claims_scan(scales=scales, quick=_quick(a, cfg), **common)
    return _execute(a, cfg, out, tasks, manifest, MANIFEST, write_scan_report)


def _cmd_report(a: argparse.Namespace) -> int:
    from gear_bench.claims.scan import MANIFEST as SCAN
    from gear_bench.claims.scan import write_scan_report
    from gear_bench.core.runner import set_aside_damaged
    from gear_bench.fronts.report import MANIFEST as FRONTS
    from gear_bench.fronts.report import write_fronts_report
    from gear_bench.scenarios.report import MANIFEST as SCENARIOS
    from gear_bench.scenarios.report import write_scenario_report
    from gear_bench.sizing.report import MANIFEST as SIZING
    from gear_bench.sizing.report import write_sizing_report
    from gear_bench.standard.report import load_manifest, write_report
    from gear_bench.sweeps.report import write_sweep_report

    out = Path(a.dir)
    if not out.is_dir():
        raise ValueError(f"{str(out)!r} is not a folder")
    status, done = EXIT_OK, False
    run_quick = (load_manifest(out, "run.json") or {}).get("preset") == "quick"
    run_writer = partial(write_report, **_companions(out, run_quick, a.fronts, a.claims_scan))
    writers = ((FRONTS, write_fronts_report), (SCAN, write_scan_report), ("run.json", run_writer))
    writers += ((SIZING, write_sizing_report),)
    for name, writer in (*writers, ("sweep.json", write_sweep_report), (SCENARIOS, write_scenario_report)):
        if not (out / name).is_file():
            continue
        manifest = load_manifest(out, name)
        set_aside_damaged(out / "cache", [t["key"] for t in manifest["tasks"]])
        text = writer(out, progress=not a.no_progress, figures=not a.no_figures)
        if name == SCENARIOS:  # the tables are in scenarios.md: a short summary and its path
            from gear_bench.scenarios.report import short_summary

            text = short_summary(out)
        print(text)
        if name == "run.json":
            print_claims(out)
        status = max(status, report_failures(out, manifest, "report"))
        done = True
    if not done:
        raise ValueError(
            f"{str(out)!r} holds no manifest of gear-bench run, sweep, fronts, claims-scan, scenarios or sizing"
        )
    return status


def main(argv: Sequence[str] | None = None) -> int:
    started = time.perf_counter()
    parser = build_parser()
    args = parser.parse_args(argv)
    args.started = started
    try:
        commands = {"run": _cmd_run, "sweep": _cmd_sweep, "fronts": _cmd_fronts, "claims-scan": _cmd_claims_scan}
        commands |= {"scenarios": partial(cmd_scenarios, execute=_execute), "report": _cmd_report}
        commands["sizing"] = partial(cmd_sizing, execute=_execute)
        return commands[args.command](args)
    except (ValueError, ImportError) as exc:
        message = " ".join(str(exc).split())
        parser.exit(EXIT_BAD_ARGUMENTS, f"gear-bench {args.command}: error: {message}\n")


if __name__ == "__main__":
    sys.exit(main())
