"""``scenarios.csv``, ``scenarios.json`` and ``scenarios.md`` from the cached scenario runs.

Every number is computed from the results stored for the tasks of the manifest
``scenarios_run.json`` (:mod:`gear_bench.scenarios.plan`) with :mod:`gear_bench.scenarios.metrics`;
``gear-bench report DIR`` rebuilds it. Seed statistics are the mean and the 95 % interval
of the mean (Student t over the seeds). The scenario targets are checked in
:mod:`gear_bench.scenarios.targets`.
"""

from __future__ import annotations

import math
import warnings
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from gear_bench.core.cache import atomic_write_text, check_entry, load_arrays
from gear_bench.scenarios.catalog import get_scenario
from gear_bench.scenarios.figures import figure_prefix
from gear_bench.scenarios.metrics import AUTHORITY_OMEGA, SCENARIO_METRICS, SCORES, scenario_numbers
from gear_bench.scenarios.plan import MANIFEST, rig_infos
from gear_bench.standard.tables import damping_line, load_manifest, write_tables

__all__ = ["scenario_rows", "seed_stats", "aggregate_scenarios", "rows_of_rig", "write_scenario_report", "MANIFEST"]

_SERIES = ("error_group_db", "te_group_db", "group_periods", "orders_group_db", "group_speed")


def _row_head(t: dict[str, Any]) -> dict[str, Any]:
    keys = ("scenario", "case", "role", "label", "group", "controller", "frequency", "seed", "key", "reference_key")
    return {"rig": t.get("rig") or "paper", **{k: t.get(k) for k in keys}}


def scenario_rows(out: Path, manifest: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per manifest entry (reference runs included) with the columns of ``SCENARIO_METRICS``."""
    cache = Path(out) / "cache"
    results: dict[str, Any] = {}
    arrays: dict[str, Any] = {}

    def get(key: str):
        if key not in results:
            results[key] = check_entry(cache, key).result
            ok = results[key] is not None and results[key].get("status") == "ok"
            arrays[key] = load_arrays(cache, key) if ok else None
        return results[key], arrays[key]

    infos = rig_infos(manifest)
    rows = []
    for t in manifest["tasks"]:
        row = _row_head(t)
        res, arr = get(t["key"])
        ref, ref_arr = get(t["reference_key"])
        if res is None:
            row.update(status="missing", message="no result in the cache (run interrupted?)")
        elif res["status"] != "ok":
            row.update(status=res["status"], message=res.get("message", ""))
        elif ref_arr is None or arr is None:
            row.update(status="error", message="the reference run (or the run's signals) is missing")
        else:
            spec = res["config"]["episode"]
            info = infos[row["rig"]][t["scenario"]]
            try:
                numbers = scenario_numbers(arr, ref_arr, res["stats"], info, spec)
            except ValueError as exc:  # a stored signal the rig's score needs is missing
                row.update(status="error", message=str(exc))
            else:
                row.update(status="ok", message="", **numbers)
                row["wall_s"] = res.get("wall_s")
        rows.append(row)
    return rows


def seed_stats(values: list[float]) -> tuple[float, float, int]:
    """``(mean, half-width of the 95 % interval of the mean, n)`` of the finite values (NaN if none)."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(float(x))], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, 0
    if v.size == 1:
        return float(v[0]), math.nan, 1
    from scipy.stats import t as student

    half = float(student.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return float(v.mean()), half, int(v.size)


def aggregate_scenarios(rows: list[dict[str, Any]]) -> dict[tuple[str, str, str], dict[str, Any]]:
    """Per (scenario, case, label): seed statistics of every numeric column, counts, mean series.

    The rows of one rig (:func:`rows_of_rig`): the keys do not name the rig.
    """
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[(r["scenario"], r["case"], r["label"])].append(r)
    out = {}
    for k, rs in groups.items():
        ok = [r for r in rs if r["status"] == "ok"]
        agg: dict[str, Any] = {"n": len(rs), "n_ok": len(ok), "controller": rs[0]["controller"], "role": rs[0]["role"]}
        agg["messages"] = sorted({r["message"] for r in rs if r.get("message")})
        agg["diverged_n"] = sum(bool(r.get("diverged")) for r in ok)
        agg["controller_diverged_n"] = sum(bool(r.get("controller_diverged")) for r in ok)
        numeric = {c for r in ok for c, v in r.items() if isinstance(v, float) and c != "frequency"}
        for c in numeric:
            vals = [r.get(c, math.nan) for r in ok]
            agg[c], agg[c + "_ci"], _ = seed_stats(vals)
            agg[c + "_max"] = max((float(v) for v in vals if v is not None and math.isfinite(v)), default=math.nan)
        for c in _SERIES:
            s = [np.asarray(r[c], dtype=float) for r in ok if r.get(c)]
            with warnings.catch_warnings():  # a group no seed measured stays NaN
                warnings.simplefilter("ignore", RuntimeWarning)
                agg[c] = np.nanmean(np.vstack(s), axis=0).tolist() if s else []
        out[k] = agg
    return out


def _fmt(a: dict[str, Any], key: str, fmt: str = "{:+.1f}", ci: bool = True) -> str:
    v = a.get(key, math.nan)
    if v is None or not math.isfinite(v):
        return "n/a"
    text = fmt.format(v)
    h = a.get(key + "_ci", math.nan)
    return text + (f" ± {h:.1f}" if ci and h is not None and math.isfinite(h) else "")


def rows_of_rig(rows: list[dict[str, Any]], rig: str) -> list[dict[str, Any]]:
    """The rows of rig ``rig`` (a row without one is the paper rig's)."""
    return [r for r in rows if (r.get("rig") or "paper") == rig]


def _scenario_table(name: str, info: dict[str, Any], agg: dict, labels: list[str], rig: str = "paper") -> list[str]:
    n_changes = len(info["changes"]) if info.get("steps") else 0
    score = "error dB" if rig == "paper" else "housing acc. dB"
    orders = rig == "realistic"  # the whine: the housing acceleration's mesh orders, all groups and with authority
    head = ["case", "controller", "seeds", score, "worst group dB"]
    if orders:
        below = f"Omega < {AUTHORITY_OMEGA:g}"
        head += ["orders dB", "orders worst dB", f"orders {below} dB", f"orders {below} worst dB"]
    head += ["TE dB", "TE worst dB"]
    head += [f"re-conv. {i + 1} (max, mesh per.)" for i in range(n_changes)]
    head += ["sat. %", "diverged", "filter div."]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    cases = list(dict.fromkeys(k[1] for k in agg if k[0] == name))
    for case in cases:
        for lab in labels:
            a = agg.get((name, case, lab))
            if a is None:
                continue
            if a["n_ok"] == 0:
                lines.append(f"| {case} | {lab} | 0/{a['n']} | " + " | ".join(["-"] * (len(head) - 3)) + " |")
                continue
            cells = [case, lab, f"{a['n_ok']}/{a['n']}"]
            if lab == "uncontrolled":  # the reference itself: its error RMS, no change
                unit = SCORES[rig][2]
                cells += [f"RMS {_fmt(a, 'final_error_rms', '{:.3g}', False)} {unit} (final)", "-", "-", "-"]
                cells += ["-"] * (4 if orders else 0)
            else:
                cells += [_fmt(a, "error_change_db"), _fmt(a, "error_worst_group_db")]
                if orders:
                    cells += [_fmt(a, "orders_change_db"), _fmt(a, "orders_worst_group_db")]
                    cells += [_fmt(a, "orders_authority_change_db"), _fmt(a, "orders_authority_worst_db")]
                cells += [_fmt(a, "te_change_db"), _fmt(a, "te_worst_group_db")]
            cells += [_fmt(a, f"reconvergence_periods_{i + 1}_max", "{:.0f}", False) for i in range(n_changes)]
            cells += [_fmt(a, "saturation_fraction", "{:.1%}", False)]
            cells += [f"{a['diverged_n']}/{a['n_ok']}", f"{a['controller_diverged_n']}/{a['n_ok']}"]
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def _definitions() -> list[str]:
    lines = ["| column | unit | definition |", "|---|---|---|"]
    lines += [f"| `{k}` | {u} | {d} |" for k, (u, d) in SCENARIO_METRICS.items()]
    return lines


def write_scenario_report(out: str | Path, progress: bool = True, figures: bool = True) -> str:
    """Write ``scenarios.csv``/``.json``, figures and ``scenarios.md`` into ``out``; return the markdown.

    One part per rig of the run (the paper rig's first): its targets (:mod:`gear_bench.scenarios.targets`, the
    criteria set on the paper rig, applied to each rig's score) and a table per scenario.
    """
    from gear_bench.scenarios.figures import scenario_figures
    from gear_bench.scenarios.targets import overall_rows, target_rows, targets_table

    out = Path(out)
    manifest = load_manifest(out, MANIFEST)
    if manifest is None:
        raise ValueError(f"{out} holds no {MANIFEST}: run `gear-bench scenarios --out {out}` first")
    rows = scenario_rows(out, manifest)
    labels = ["uncontrolled"] + list(dict.fromkeys(r["label"] for r in rows if r["group"] != "reference"))
    for r in rows:
        if r["group"] == "reference":
            r["label"] = "uncontrolled"
    write_tables(out, [{k: v for k, v in r.items() if k not in _SERIES} for r in rows], "scenarios")
    infos = rig_infos(manifest)
    aggs = {rig: aggregate_scenarios(rows_of_rig(rows, rig)) for rig in infos}
    md = _header(manifest, labels)
    md += ["## Targets (both rigs)", "", *targets_table(overall_rows(aggs, manifest)), ""]
    for rig, info_of in infos.items():
        rig_rows = rows_of_rig(rows, rig)
        agg = aggs[rig]
        sub = {**manifest, "scenarios": info_of}
        figs = scenario_figures(out, rig_rows, agg, sub, rig) if figures else []
        where = RIG_TITLES[rig]
        md += [f"## Targets ({where})", "", RIG_SCORES[rig], ""]
        md += [*targets_table(target_rows(agg, sub, rig)), ""]
        for name, info in info_of.items():
            md += [f"## {name} ({where})", "", info["summary"] + ".", ""]
            if "unavailable" in info:
                md += [f"**Not measured**: {info['unavailable']}.", ""]
                continue
            md += _scenario_table(name, info, agg, labels, rig) + [""]
            md += [damping_line(get_scenario(name, rig).cases(manifest["scale"], rig)[0][1].env.params)]
            md += [f"![{name}](figures/{p})" for p in figs if p.startswith(figure_prefix(name, rig))] + [""]
    md += ["## Notes", "", *NOTES, "", "## Columns", "", *_definitions(), ""]
    text = "\n".join(md)
    atomic_write_text(out / "scenarios.md", text)
    return text


RIG_TITLES = {"paper": "paper rig", "realistic": "realistic rig"}
RIG_SCORES = {
    "paper": "Scored on the shaft probe `y1` as the controller saw it (the paper's score); rigid ground, ideal "
    "actuators, 20 samples per mesh period locked to the tachometer.",
    "realistic": "Scored on the true housing acceleration at the bearings (4 directions pooled; "
    "`gear_bench.scenarios.metrics`); the filters adapt on the noisy accelerometers `ahy1, ahy2`. Housing on "
    "mounts, piezo stack actuators, a fixed 100 kHz with one sample of latency (`gear_env.rig.realistic_rig`). "
    "The ramps are scored at the mesh orders 1-3 of that acceleration (the whine, each group's lines fitted "
    "against the recorded mesh phase): over all 40 groups and over the groups whose mean speed is below "
    f"Omega {AUTHORITY_OMEGA:g}, where the rig's piezo amplifier has authority over the housing "
    "(`benchmarks/results/sizing`: its 1.2e7 N/s takes 12-16 dB off at 0.52, while -10 dB at 1.05 takes 3-10 "
    "times that slew rate).",
}


NOTES = [
    "- **Settings under a changing speed.** Every controller runs its `standard` preset; a case that "
    "starts between the tuned frequencies (run-up at 0.4, run-down at 2.6) runs the preset tuned nearest "
    "its start (0.52, 2.49), the rule of `controllers.make(name, env=env)`, and nothing re-tunes it on the way.",
    "- **What a run-up needs.** Sampling is tachometer-synchronous, so the secondary path *in samples* "
    "changes with the speed: its order-1 gain is +3.9 at 0.52 and -1.6 at 0.8 (a phase error near 180 "
    "degrees), and near the resonances it turns by 100+ degrees per 0.05 of speed. A filter identified "
    "at the start speed sees a wrong path for most of the ramp, and settings tuned at one speed do not "
    "suit another. `vsmfxlms-scheduled` (`controllers.scheduled`) is the practitioner's answer: a "
    "filter per speed of a 0.05 grid, each identified at its speed with the preset tuned nearest (fixed "
    "identification seed), the active one picked by the tachometer every 5 mesh periods, the weights handed "
    "over at a switch where they mean the same force (the same mesh orders; the same reference and taps), every "
    "filter with back-calculation anti-windup (a filter its divergence guard stopped is restarted by the next "
    "one; `filter div.` counts the runs in which that happened). "
    "`vsmfxlms+online` adapts the notch's harmonic matrix online: the path's gains at the mesh orders estimated "
    "jointly with the disturbance phasors (Pigg & Bodson 2010; `controllers.online_modelling`, no auxiliary "
    "noise in its presets). `vsmfxlms-tracking` and `vsmfxlms+vfb-tracking` (`controllers.path_tracking`, "
    "docs/tracking.md) keep one filter whose path model (FIR and the notch's harmonic matrix) follows the "
    "tachometer speed every sample; the second runs it around collocated velocity feedback. A controller "
    "without settings of the rig's preset runs its class settings.",
    "- **Velocity feedback** differentiates the displacement over the sample time at the start speed; "
    "under tachometer sampling the sample time shrinks as the speed rises, so its effective gain falls "
    "with the speed (to 0.4 / 2.6 of the nominal at the end of the run-up).",
    "- **Sensor noise**: `error dB` is taken on the signal the controller saw (noise included), the "
    "transmission error on the true state.",
    "- **Identification** runs on a copy of the env held at the schedule's values at time 0: a filter "
    "identified once knows the plant before the change (the bearing-change yardstick is identified on the "
    "changed plant).",
    "- **RL** runs its numpy actor (`fast_eval=True`: the same policy to float32 round-off, >= 10x faster).",
    "- **The realistic rig** samples at a fixed 100 kHz: a speed ramp is 100,000 samples a second at any speed, "
    "its groups are equal in time (drawn at their mesh periods), the secondary path in samples does not move "
    "with the speed (the mesh orders move through it instead), and velocity feedback keeps its gain. Its "
    "`housing acc. dB` is the true housing acceleration (no sensor noise), while the filters adapt on the "
    "noisy accelerometers; its order maps are order-tracked (the signal interpolated onto 20 points per "
    "mesh period of the recorded mesh phase), and its `orders` columns fit the lines of orders 1-3 to each "
    "group's samples against that phase (least squares, no resampling: order 3 at 2.6 lies at 47 kHz, near the "
    "Nyquist frequency of 50 kHz, where an interpolation would lose it).",
    "- **Speed and rpm**: a group's speed is the mean of the scheduled `Omega` over its samples, its rpm that of "
    "the pinion (`gear_env.rig.operating_point`).",
]


def short_summary(out: str | Path) -> str:
    """A few lines for the terminal: what ran, how many targets are met, and where the report is.

    The full tables are in ``scenarios.md`` (written by :func:`write_scenario_report`).
    """
    from gear_bench.scenarios.targets import overall_rows, target_rows

    out = Path(out)
    manifest = load_manifest(out, MANIFEST)
    rows = scenario_rows(out, manifest)
    infos = rig_infos(manifest)
    names = list(dict.fromkeys(n for info in infos.values() for n in info))
    labels = list(dict.fromkeys(r["label"] for r in rows if r["group"] != "reference"))
    lines = [
        f"scenarios: {', '.join(names)} ({len(names)}); rigs: {', '.join(infos)}; controllers: {', '.join(labels)}; "
        f"seeds {len(manifest['seeds'])}",
    ]
    aggs = {rig: aggregate_scenarios(rows_of_rig(rows, rig)) for rig in infos}
    parts = [("both rigs", overall_rows(aggs, manifest))]
    parts += [(RIG_TITLES[rig], target_rows(aggs[rig], {"scenarios": info}, rig)) for rig, info in infos.items()]
    for where, targets in parts:
        verdicts = [v for _, _, v in targets]
        lines.append(
            f"targets ({where}): {verdicts.count('met')} met, {verdicts.count('MISSED')} missed, "
            f"{verdicts.count('not measured')} not measured (of {len(targets)})"
        )
        lines += [f"  {v:<12} {t}" for t, _, v in targets]
    lines.append(f"tables, targets and figures: {out / 'scenarios.md'}")
    return "\n".join(lines)


def _header(manifest: dict[str, Any], labels: list[str]) -> list[str]:
    seeds = manifest["seeds"]
    shown = [lb for lb in labels if lb != "uncontrolled"]
    lines = [
        "# Scenario benchmark (non-stationary operation)",
        "",
        f"Controllers: {', '.join(shown)}; seeds {seeds} ({len(seeds)}); "
        f"preset {manifest['preset']} (scale {manifest['scale']:g} of the scenario lengths); "
        f"rigs: {', '.join(rig_infos(manifest))}.",
        "",
        "Each run is compared with the uncontrolled run of the same scenario, case and seed, group by "
        "group (40 groups): `error dB` is the mean group change of the RMS (AC) of the rig's scored signal "
        "(`y1` on the paper rig, `housing acc. dB`: the housing acceleration on the realistic rig), "
        "`worst group dB` the largest; `TE` the same for the dynamic transmission error. Means over "
        "the seeds with the 95 % interval of the mean (Student t). Re-convergence: the largest over "
        "the seeds. Velocity feedback stands beside every result. On the realistic rig `orders` is the same "
        "change for the housing acceleration's mesh-order lines 1-3 (the whine), over all 40 groups and over "
        f"the groups whose mean speed is below Omega {AUTHORITY_OMEGA:g} (where its actuator has authority); the "
        "ramps' `*_vs_rpm.png` draw each controller's group change against the pinion speed.",
        "",
    ]
    if "run_wall_s" in manifest:
        lines += [
            f"Wall time of the episodes: {manifest['run_wall_s']:.0f} s ({manifest.get('n_computed')} computed, "
            "the rest from the cache; the tables and figures come on top).",
            "",
        ]
    return lines
