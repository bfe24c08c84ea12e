"""``gear-bench``: the standard benchmark, sweeps and reports from the command line.

::

    gear-bench run                       # every registered controller, 0.52/1.05/2.49, seeds 0-2
    gear-bench run --quick --out /tmp/q  # short smoke run (CI)
    gear-bench run --controllers none,fxlms --frequencies 0.52 --seeds 2 --set fxlms.step_size=1e-4
    gear-bench run --backend ray --address auto
    gear-bench sweep --controller fxlms --grid step_size=1e-6,1e-3 --grid momentum=0,0.5,0.8
    gear-bench report gear-bench-results
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import claims as claims_mod
from .episodes import QUICK, REFERENCE_CONTROLLER, STANDARD, EpisodeSpec, parse_frequencies, parse_seeds
from .runner import BACKENDS, Task, check_controllers, label_of, load_plugins, run_tasks
from .sweeps import PAPER_GRID, expand_grid, load_config, parse_grid_item, parse_value

__all__ = ["main", "plan_run", "plan_sweep", "build_parser"]

DEFAULT_OUT = "gear-bench-results"
DEFAULT_SWEEP_OUT = "gear-bench-sweep"


# -- planning ---------------------------------------------------------------------------------------
def _spec(base: EpisodeSpec, episode: dict[str, Any] | None) -> EpisodeSpec:
    if not episode:
        return base
    d = base.to_dict() | dict(episode)
    d["sensors"] = tuple(d["sensors"])
    d["actuators"] = tuple(d["actuators"])
    return EpisodeSpec.from_dict(d)


def _ref_task(spec: EpisodeSpec, seed: int, reference: str, plugins: tuple[str, ...]) -> Task:
    return Task(reference, spec, seed, {}, plugins, label=reference, group="standard")


def _entry(t: Task, ref: Task, **extra: Any) -> dict[str, Any]:
    return {"key": t.key, "reference_key": ref.key, "label": t.display, "group": t.group,
            "controller": t.controller, "kwargs": t.kwargs, "frequency": t.spec.frequency, "seed": t.seed, **extra}


def plan_run(*, quick: bool = False, controllers: Sequence[str] | None = None,
             frequencies: Any = None, seeds: Any = None, overrides: dict[str, dict[str, Any]] | None = None,
             episode: dict[str, Any] | None = None, claims: bool = True, plugins: Sequence[str] = (),
             reference: str = REFERENCE_CONTROLLER) -> tuple[list[Task], dict[str, Any]]:
    """The tasks and manifest of ``gear-bench run``; raises ``ValueError`` on bad arguments."""
    import controllers as ctl

    preset = QUICK if quick else STANDARD
    plugins = tuple(plugins)
    load_plugins(plugins)
    registered = ctl.available()
    if reference not in registered:
        raise ValueError(f"the uncontrolled reference controller {reference!r} is not registered; "
                         f"registered: {registered}")
    not_registered: list[str] = []
    if controllers is None:
        names = [c for c in preset.controllers if c in registered]
        not_registered = [c for c in preset.controllers if c not in registered]
    else:
        names = list(dict.fromkeys(controllers))
        if not names:
            raise ValueError("no controller given: name at least one, e.g. --controllers none,fxlms")
        check_controllers(names, plugins)
    overrides = dict(overrides or {})
    for name in overrides:
        if name not in names:
            raise ValueError(f"--set names controller {name!r}, which is not in this run: {names}")
    freqs = parse_frequencies(preset.frequencies if frequencies is None else frequencies)
    seed_list = parse_seeds(preset.seeds if seeds is None else seeds)
    base = _spec(preset.spec, episode)
    tasks: list[Task] = []
    entries: list[dict[str, Any]] = []
    for f in freqs:
        spec = base.with_(frequency=f)
        for s in seed_list:
            ref = _ref_task(spec, s, reference, plugins)
            if reference not in names:
                tasks.append(ref)
                entries.append(_entry(ref, ref, group="reference"))
            for name in names:
                kw = overrides.get(name, {})
                t = Task(name, spec, s, kw, plugins, label=label_of(name, kw), group="standard")
                tasks.append(t)
                entries.append(_entry(t, ref))
            if claims:
                for run_name, cname, kw, cf in claims_mod.claim_tasks_needed():
                    if cf != f or cname not in registered:
                        continue
                    t = Task(cname, spec, s, kw, plugins, label=label_of(cname, kw), group="claims")
                    tasks.append(t)
                    entries.append(_entry(t, ref, claim_run=run_name))
    manifest = {"kind": "run", "preset": preset.name, "reference": reference, "spec": base.to_dict(),
                "frequencies": list(freqs), "seeds": list(seed_list), "controllers": names,
                "not_registered": not_registered, "plugins": list(plugins), "tasks": entries}
    return tasks, manifest


def plan_sweep(*, controller: str, grid: dict[str, list[Any]], fixed: dict[str, Any] | None = None,
               quick: bool = False, frequencies: Any = None, seeds: Any = None,
               episode: dict[str, Any] | None = None, plugins: Sequence[str] = (),
               reference: str = REFERENCE_CONTROLLER) -> tuple[list[Task], dict[str, Any]]:
    """The tasks and manifest of ``gear-bench sweep``; raises ``ValueError`` on bad arguments."""
    plugins = tuple(plugins)
    check_controllers([controller, reference], plugins)
    fixed = dict(fixed or {})
    both = set(fixed) & set(grid)
    if both:
        raise ValueError(f"parameter(s) {sorted(both)} are both fixed and swept")
    points = expand_grid(grid)
    preset = QUICK if quick else STANDARD
    freqs = parse_frequencies(preset.frequencies if frequencies is None else frequencies)
    seed_list = parse_seeds((1 if quick else preset.seeds) if seeds is None else seeds)
    base = _spec(preset.spec, episode)
    tasks, entries = [], []
    for f in freqs:
        spec = base.with_(frequency=f)
        for s in seed_list:
            ref = _ref_task(spec, s, reference, plugins)
            tasks.append(ref)
            entries.append(_entry(ref, ref, group="reference"))
            for pt in points:
                kw = fixed | pt
                t = Task(controller, spec, s, kw, plugins, label=label_of(controller, kw), group="sweep")
                tasks.append(t)
                entries.append(_entry(t, ref, point=pt))
    manifest = {"kind": "sweep", "preset": preset.name, "reference": reference, "controller": controller,
                "grid": grid, "fixed": fixed, "spec": base.to_dict(), "frequencies": list(freqs),
                "seeds": list(seed_list), "plugins": list(plugins), "tasks": entries}
    return tasks, manifest


# -- argument parsing ----------------------------------------------------------------------------------
def _add_common(p: argparse.ArgumentParser, default_out: str) -> None:
    p.add_argument("--quick", action="store_true",
                   help="short episodes (60 mesh periods), one seed, a subset of controllers: a smoke run")
    p.add_argument("--out", default=default_out, help=f"output folder (default: {default_out})")
    p.add_argument("--frequencies", help="comma-separated excitation frequencies Omega (default: 0.52,1.05,2.49)")
    p.add_argument("--seeds", help="a number N of seeds (0..N-1) or a list like 0,3,7 (default: 3; quick: 1)")
    p.add_argument("--jobs", type=int, default=None, help="parallel workers (default: all cores; 1 = in process)")
    p.add_argument("--backend", choices=BACKENDS, default="joblib",
                   help="joblib = local processes (default); ray = a Ray cluster (pip install gear-avc[ray])")
    p.add_argument("--address", default=None,
                   help="Ray cluster address (e.g. auto or ray://host:10001); default: start a local Ray")
    p.add_argument("--episode", action="append", default=[], metavar="KEY=VALUE",
                   help="change a setting of the standard episode, e.g. n_mesh_periods=200 or sensor_noise=0.01")
    p.add_argument("--config", help="YAML or TOML file with the same settings (command-line flags win)")
    p.add_argument("--plugin", action="append", default=[], metavar="FILE.py|MODULE",
                   help="import a Python file or module that registers extra controllers (in every worker)")
    p.add_argument("--reference", default=None,
                   help=f"controller of the uncontrolled reference episode (default: {REFERENCE_CONTROLLER})")
    p.add_argument("--no-figures", action="store_true", help="skip the figures in the report")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gear-bench",
        description="Benchmark vibration controllers of the gear pair on standard episodes "
                    "(Omega = 0.52 / 1.05 / 2.49) and write results.csv, results.json and report.md.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="{run,sweep,report}")
    p = sub.add_parser("run", help="run the standard benchmark and write the report",
                       description="Run every (or the given) registered controller on the standard episodes, "
                                   "plus the runs behind the paper's claims C1-C10; write results.csv, "
                                   "results.json, report.md and figures/ into --out; print the summary table. "
                                   "Finished episodes are cached in OUT/cache: a rerun computes only what is "
                                   "missing.")
    p.add_argument("--controllers", help="comma-separated controller names (default: every registered "
                                         "controller of the standard set)")
    p.add_argument("--set", action="append", default=[], metavar="NAME.KEY=VALUE",
                   help="a controller keyword argument, e.g. fxlms.step_size=1e-4 (repeatable)")
    p.add_argument("--claims", action=argparse.BooleanOptionalAction, default=None,
                   help="run the extra episodes behind the claims table C1-C10 (default: on, off with --quick)")
    _add_common(p, DEFAULT_OUT)
    p = sub.add_parser("sweep", help="sweep controller parameters over a grid per frequency (Figs. 12-13)",
                       description="Run a controller over the Cartesian product of parameter values at each "
                                   "frequency; write sweep_results.csv/.json and sweep.md with heat maps and "
                                   "40-group RMS figures. Default grid: the paper's step_size x momentum for "
                                   "fxlms.")
    p.add_argument("--controller", default=None, help="controller to sweep (default: fxlms)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="a swept keyword argument and its values (repeatable; default: "
                        f"{', '.join(f'{k}={v}' for k, v in PAPER_GRID.items())})")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a fixed keyword argument of the swept controller (repeatable)")
    _add_common(p, DEFAULT_SWEEP_OUT)
    p = sub.add_parser("report", help="rebuild report.md / sweep.md and the tables from an output folder",
                       description="Rebuild results.csv, results.json, report.md (and sweep_*.csv/json, "
                                   "sweep.md) from the cached runs of an output folder.")
    p.add_argument("dir", help="output folder of gear-bench run or sweep")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return parser


def _kv(items: Sequence[str], what: str) -> dict[str, Any]:
    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"{what} {item!r} is invalid: write KEY=VALUE")
        k, _, v = item.partition("=")
        k = k.strip()
        if not k:
            raise ValueError(f"{what} {item!r} has no name before '='")
        out[k] = parse_value(v)
    return out


def _overrides(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for k, v in _kv(items, "--set").items():
        name, dot, key = k.rpartition(".")
        if not dot or not name or not key.isidentifier():
            raise ValueError(f"--set {k}={v!r} is invalid: write CONTROLLER.KEY=VALUE, e.g. fxlms.step_size=1e-4")
        out.setdefault(name, {})[key] = v
    return out


def _csv_list(v: Any) -> list[str] | None:
    if v is None:
        return None
    if isinstance(v, str):
        return [s.strip() for s in v.split(",") if s.strip()]
    return [str(s) for s in v]


def _pick(cli: Any, cfg: dict[str, Any], key: str, default: Any = None) -> Any:
    return cli if cli not in (None, [], {}) else cfg.get(key, default)


CONFIG_KEYS_RUN = {"controllers", "frequencies", "seeds", "episode", "claims", "plugins", "reference", "jobs",
                   "backend", "address", "out", "quick"}
CONFIG_KEYS_SWEEP = {"controller", "grid", "fixed", "frequencies", "seeds", "episode", "plugins", "reference",
                     "jobs", "backend", "address", "out", "quick"}


def _config(path: str | None, allowed: set[str]) -> dict[str, Any]:
    if not path:
        return {}
    cfg = load_config(path)
    unknown = set(cfg) - allowed
    if unknown:
        raise ValueError(f"config file {path!r}: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
    return cfg


def _cmd_run(a: argparse.Namespace) -> int:
    from .report import write_report

    cfg = _config(a.config, CONFIG_KEYS_RUN)
    quick = a.quick or bool(cfg.get("quick", False))
    cfg_ctl = cfg.get("controllers")
    overrides = _overrides(a.set)
    if isinstance(cfg_ctl, dict):  # controllers: {fxlms: {step_size: 1e-3}, none: {}}
        overrides = {k: dict(v or {}) for k, v in cfg_ctl.items()} | overrides
        cfg_ctl = list(cfg_ctl)
    controllers = _csv_list(a.controllers) or _csv_list(cfg_ctl)
    episode = dict(cfg.get("episode") or {}) | _kv(a.episode, "--episode")
    plugins = list(cfg.get("plugins") or []) + list(a.plugin)
    out = Path(a.out if a.out != DEFAULT_OUT else cfg.get("out", a.out))
    tasks, manifest = plan_run(quick=quick, controllers=controllers,
                               frequencies=_pick(a.frequencies, cfg, "frequencies"),
                               seeds=_pick(a.seeds, cfg, "seeds"), overrides=overrides, episode=episode,
                               claims=a.claims if a.claims is not None else bool(cfg.get("claims", not quick)),
                               plugins=plugins,
                               reference=a.reference or cfg.get("reference", REFERENCE_CONTROLLER))
    return _execute(a, cfg, out, tasks, manifest, "run.json", write_report)


def _cmd_sweep(a: argparse.Namespace) -> int:
    from .sweeps import write_sweep_report

    cfg = _config(a.config, CONFIG_KEYS_SWEEP)
    grid: dict[str, list[Any]] = {}
    for item in a.grid:
        k, v = parse_grid_item(item)
        if k in grid:
            raise ValueError(f"--grid {k} is given twice")
        grid[k] = v
    if not grid:
        grid = {str(k): list(v) if isinstance(v, (list, tuple)) else [v] for k, v in (cfg.get("grid") or {}).items()}
    controller = a.controller or cfg.get("controller", "fxlms")
    if not grid:
        grid = dict(PAPER_GRID)
    fixed = dict(cfg.get("fixed") or {}) | _kv(a.set, "--set")
    out = Path(a.out if a.out != DEFAULT_SWEEP_OUT else cfg.get("out", a.out))
    tasks, manifest = plan_sweep(controller=controller, grid=grid, fixed=fixed, quick=a.quick or bool(cfg.get("quick")),
                                 frequencies=_pick(a.frequencies, cfg, "frequencies"),
                                 seeds=_pick(a.seeds, cfg, "seeds"),
                                 episode=dict(cfg.get("episode") or {}) | _kv(a.episode, "--episode"),
                                 plugins=list(cfg.get("plugins") or []) + list(a.plugin),
                                 reference=a.reference or cfg.get("reference", REFERENCE_CONTROLLER))
    return _execute(a, cfg, out, tasks, manifest, "sweep.json", write_sweep_report)


def _execute(a, cfg, out: Path, tasks, manifest, manifest_name: str, writer) -> int:
    jobs = a.jobs if a.jobs is not None else cfg.get("jobs")
    backend = a.backend if a.backend != "joblib" else cfg.get("backend", "joblib")
    address = a.address or cfg.get("address")
    if address is not None and backend != "ray":
        raise ValueError("--address is for the ray backend: add --backend ray")
    out.mkdir(parents=True, exist_ok=True)
    manifest_path = out / manifest_name
    n_unique = len({t.key for t in tasks})
    print(f"gear-bench: {n_unique} episodes ({manifest['preset']}) -> {out}", file=sys.stderr)
    _write_json(manifest_path, manifest)
    t0 = time.perf_counter()
    from .runner import load_result

    cache = out / "cache"
    before = sum(load_result(cache, k) is not None for k in {t.key for t in tasks}) if cache.is_dir() else 0
    run_tasks(tasks, out, jobs=jobs, backend=backend, address=address, progress=not a.no_progress)
    manifest.update(run_wall_s=time.perf_counter() - t0, jobs=jobs or "all cores", backend=backend,
                    n_computed=n_unique - before)
    _write_json(manifest_path, manifest)
    text = writer(out, progress=not a.no_progress, figures=not a.no_figures)
    print(text)
    if manifest_name == "run.json":
        _print_claims(out)
    print(f"\nwall time {manifest['run_wall_s']:.1f} s ({manifest['n_computed']} episodes computed); "
          f"written: {out}/{'report.md' if manifest_name == 'run.json' else 'sweep.md'}", file=sys.stderr)
    return 0


def _print_claims(out: Path) -> None:
    from .report import build_rows, claims_rows, load_manifest

    manifest = load_manifest(out, "run.json")
    if not any(t.get("claim_run") for t in manifest["tasks"]):
        print("\nclaims C1-C10: their runs were not part of this run (add --claims)")
        return
    rows = build_rows(out, manifest)
    print("\nclaims:")
    for c in claims_rows(rows):
        v = {True: "reproduced", False: "NOT reproduced", None: "not evaluated"}[c["verdict"]]
        print(f"  {c['id']:<4} {v:<15} {c['numbers']}")


def _write_json(path: Path, data: dict[str, Any]) -> None:
    import os

    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str))
    os.replace(tmp, path)


def _cmd_report(a: argparse.Namespace) -> int:
    from .report import write_report
    from .sweeps import write_sweep_report

    out = Path(a.dir)
    if not out.is_dir():
        raise ValueError(f"{str(out)!r} is not a folder")
    done = False
    if (out / "run.json").is_file():
        print(write_report(out, progress=not a.no_progress, figures=not a.no_figures))
        _print_claims(out)
        done = True
    if (out / "sweep.json").is_file():
        print(write_sweep_report(out, progress=not a.no_progress, figures=not a.no_figures))
        done = True
    if not done:
        raise ValueError(f"{str(out)!r} holds neither run.json nor sweep.json: is it a gear-bench output folder?")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return {"run": _cmd_run, "sweep": _cmd_sweep, "report": _cmd_report}[args.command](args)
    except (ValueError, ImportError) as exc:
        parser.exit(2, f"gear-bench {args.command}: error: {exc}\n")


if __name__ == "__main__":
    sys.exit(main())
