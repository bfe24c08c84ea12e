"""Wall time of the whole scenario set: every scenario x the standard controllers (RL included) x 3 seeds.

``--rig all`` (default): both rigs, target <= 15 minutes wall on 2 cores; ``--rig paper`` or ``--rig
realistic``: one of them. Each repeat starts from an empty cache in a
fresh temporary folder, so every episode, burn-in and identification is computed; numba
kernels come from their on-disk cache as in any run after the first. The report and its
figures are timed separately. The line printed also gives the CPU time of the run (this
process and its workers, which are ended for the count: Unix resource usage), that time over the
workers (the wall time on idle cores with the work evenly shared), the episodes' and preparations'
(identification) own clock times summed per rig, and the load average of the machine at the start
and the end (other processes on the cores stretch the wall time, not the CPU time).
``--keep DIR`` writes the (last) run's output into ``DIR`` (e.g. ``benchmarks/results/scenarios``,
without the cache).

Usage::

    python benchmarks/scenarios_timing.py [--rig all] [--jobs 2] [--repeats 1] [--keep benchmarks/results/scenarios]

Scenarios the environment cannot run yet (a setting missing) plan no task; they are listed.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import tempfile
import time
from pathlib import Path

TARGET_S = {"all": 900.0, "paper": 300.0, "realistic": 300.0}  # s wall on 2 cores


def one_run(jobs: int, keep: str | None, rig: str = "all") -> str:
    from gear_bench.core.runner import run_tasks
    from gear_bench.scenarios.plan import MANIFEST, plan_scenarios, rig_infos
    from gear_bench.scenarios.report import write_scenario_report

    tasks, manifest = plan_scenarios(rig=rig)
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="gear-scenarios-timing-") as tmp:
        cpu0 = _cpu_seconds()
        t0 = time.perf_counter()
        results = run_tasks(tasks, tmp, jobs=jobs, progress=False)
        wall = time.perf_counter() - t0
        _end_workers()
        cpu = _cpu_seconds() - cpu0
        manifest.update(run_wall_s=wall, jobs=jobs, backend="joblib", n_computed=len(results))
        (Path(tmp) / MANIFEST).write_text(json.dumps(manifest, indent=1, default=str))
        t1 = time.perf_counter()
        write_scenario_report(tmp, progress=False, figures=True)
        report = time.perf_counter() - t1
        if keep:
            dest = Path(keep)
            dest.mkdir(parents=True, exist_ok=True)
            for name in ("scenarios.md", "scenarios.csv", "scenarios.json", MANIFEST):
                shutil.copy2(Path(tmp) / name, dest / name)
            shutil.copytree(Path(tmp) / "figures", dest / "figures", dirs_exist_ok=True)
    infos = rig_infos(manifest)
    unavailable = [f"{n} ({r})" for r, info in infos.items() for n, s in info.items() if "unavailable" in s]
    loads = (load0, os.getloadavg()[0])
    return _summary(wall, report, list(results.values()), unavailable, TARGET_S[rig], loads, (cpu, jobs))


def _cpu_seconds() -> float:
    """CPU seconds (user + system) of this process and of its ended child processes (the runner's workers)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _end_workers() -> None:
    """End joblib's worker processes, so that their CPU time is counted among the ended children."""
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor().shutdown(wait=True)


def _summary(
    wall: float,
    report: float,
    results: list[dict],
    unavailable: list[str],
    target: float,
    loads: tuple[float, float],
    cpu: tuple[float, int],
) -> str:
    ok = [r for r in results if r["status"] == "ok"]
    per_rig = {}
    for r in ok:
        rig = r["config"]["episode"].get("rig", "paper")
        episodes, prep = per_rig.get(rig, (0.0, 0.0))
        per_rig[rig] = (episodes + r.get("wall_s", 0.0), prep + r.get("prepare_wall_s", 0.0))
    cpu_text = "; ".join(f"{rig}: episodes {c:.0f} s, prepare {p:.0f} s" for rig, (c, p) in per_rig.items())
    total, jobs = cpu
    return (
        f"wall {wall:.1f} s (target <= {target:.0f} s), report {report:.1f} s; {len(ok)}/{len(results)} episodes ok; "
        f"CPU of the run {total:.0f} s in all ({total / jobs:.0f} s per worker: the wall time on {jobs} idle cores "
        f"with the work evenly shared); per task (their own clocks) {cpu_text}; "
        f"load average {loads[0]:.1f} at the start, {loads[1]:.1f} at the end; "
        f"unavailable: {', '.join(unavailable) or '-'}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--keep", default=None, help="copy the last run's report, tables and figures here")
    ap.add_argument("--rig", choices=tuple(TARGET_S), default="all", help="the rig(s) to run on (default: all)")
    a = ap.parse_args()
    for i in range(a.repeats):
        print(one_run(a.jobs, a.keep if i == a.repeats - 1 else None, a.rig), flush=True)


if __name__ == "__main__":
    main()
