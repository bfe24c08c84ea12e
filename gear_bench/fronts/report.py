"""The report of ``gear-bench fronts``: ``fronts.csv`` / ``fronts.json``, ``fronts.md`` and ``figures/front_*.png``.

Every number comes from the cached runs the manifest (``fronts_manifest.json``) lists and from
the optimum file(s) it names; the definitions are in :mod:`.plan`. ``fronts.json`` also holds
the best points per controller that ``gear-bench report`` puts into the summary table
(:func:`load_headline`).
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

from gear_bench.core.cache import atomic_write_text
from gear_bench.core.episodes import EpisodeSpec
from gear_bench.fronts.plan import (
    DEFAULT_OPTIMUM,
    RIG_SCORES,
    TE_BOUNDS,
    TUNED,
    Point,
    best_at,
    dominated_by,
    front,
    load_rig_optimum,
    optimum_gap,
)
from gear_bench.standard.tables import aggregate, damping_line, load_rows
from gear_env.rig import RIGS

__all__ = ["MANIFEST", "collect_points", "write_fronts_report", "load_headline", "POINT_COLUMNS"]

MANIFEST = "fronts_manifest.json"
POINT_COLUMNS = (
    "rig",
    "controller",
    "knob",
    "value",
    "frequency",
    "seeds",
    "error_change_db",
    "te_change_db",
    "force_rms_N",
    "saturation_fraction",
    "unstable_seeds",
    "tuned",
    "on_front",
    "optimum_gap_db",
)


def collect_points(out: Path) -> tuple[dict[str, Any], dict[str, dict[float, dict[str, list[Point]]]]]:
    """The manifest and ``{rig: {Omega: {controller: [points]}}}`` (seed means) of a fronts folder.

    A point's error is its rig's score (:data:`gear_bench.fronts.plan.RIG_SCORES`); an entry without a rig
    (a manifest written before the rigs) is the paper rig's.
    """
    manifest, rows = load_rows(out, MANIFEST)
    meta: dict[tuple[str, float], dict[str, Any]] = {}
    for entry, row in zip(manifest["tasks"], rows, strict=True):
        rig = entry.get("rig") or "paper"
        row["point"] = f"{rig}/{entry['point']}"  # one point per rig: the same setting on two rigs differs
        meta[(row["point"], float(entry["frequency"]))] = entry
    agg = aggregate([r for r in rows if r["group"] == "fronts"], by="point")
    out_pts: dict[str, dict[float, dict[str, list[Point]]]] = {}
    for (pid, f), a in agg.items():
        e = meta[(pid, f)]
        rig = e.get("rig") or "paper"
        p = Point(
            e["controller"],
            e.get("knob") or TUNED,
            e.get("value"),
            f,
            a.get(RIG_SCORES[rig][0], math.nan),
            a.get("dte_rms_change_db", math.nan),
            a.get("control_rms", math.nan),
            a.get("saturation_fraction", math.nan),
            a["n_ok"],
            a["unstable_n"] + (a["n"] - a["n_ok"]),
            not e["kwargs"],
            rig,
        )
        out_pts.setdefault(rig, defaultdict(lambda: defaultdict(list)))[f][p.controller].append(p)
    order = [r for r in RIGS if r in out_pts]
    return manifest, {r: {f: dict(v) for f, v in sorted(out_pts[r].items())} for r in order}


def _summary(by_ctl: dict[str, list[Point]], opt_rows, reference: str) -> list[dict[str, Any]]:
    """One row per controller at a frequency: best points, tuned point, dominance, optimum gaps."""
    dom = dominated_by(by_ctl, reference)
    out = []
    for name, pts in by_ctl.items():
        tuned = next((p for p in pts if p.knob == TUNED), None)
        row: dict[str, Any] = {
            "rig": pts[0].rig,
            "controller": name,
            "frequency": pts[0].frequency,
            "dominated_by": dom[name],
        }
        for b in TE_BOUNDS:
            best = best_at(pts, b)
            row[f"best_{b:g}"] = _as_dict(best)
            if opt_rows:
                row[f"optimum_gap_{b:g}"] = optimum_gap(best, opt_rows, b)
        row["tuned"] = _as_dict(tuned)
        row["front"] = [_as_dict(p) for p in front(pts)]
        if opt_rows:
            gaps = [optimum_gap(p, opt_rows) for p in front(pts)]
            gaps = [g for g in gaps if math.isfinite(g)]
            row["optimum_gap_min"] = min(gaps) if gaps else math.nan
        out.append(row)
    return out


def _as_dict(p: Point | None) -> dict[str, Any] | None:
    if p is None:
        return None
    return {
        "setting": p.setting,
        "error_change_db": p.error_db,
        "te_change_db": p.te_db,
        "force_rms_N": p.force_rms,
        "saturation_fraction": p.saturation,
        "stable": p.stable,
    }


def _point_rows(points: dict[float, dict[str, list[Point]]], optimum) -> list[dict[str, Any]]:
    rows = []
    for f, by_ctl in points.items():
        for pts in by_ctl.values():
            on = set(map(id, front(pts)))
            for p in pts:
                gap = optimum_gap(p, optimum.get(f, [])) if p.stable else math.nan
                vals = (p.rig, p.controller, p.knob, p.value, f, p.n_seeds, p.error_db, p.te_db, p.force_rms)
                vals += (p.saturation,)
                rows.append(dict(zip(POINT_COLUMNS, (*vals, p.unstable_n, p.tuned, id(p) in on, gap), strict=True)))
    return rows


def _cell(v: float, fmt: str = "{:+.1f}") -> str:
    return "n/a" if v is None or not math.isfinite(v) else fmt.format(v)


def _best_cell(d: dict[str, Any] | None) -> str:
    if d is None:
        return "-"
    note = "" if d["stable"] else ", unstable"
    return f"{_cell(d['error_change_db'])} at {_cell(d['te_change_db'])} ({d['setting']}{note})"


def _table(summary: list[dict[str, Any]], has_optimum: bool) -> list[str]:
    head = ["controller"] + [f"best at TE <= {b:+g} dB" for b in TE_BOUNDS] + ["tuned point", "dominated by"]
    if has_optimum:
        head += [f"gap to optimum at TE <= {b:+g}" for b in TE_BOUNDS] + ["least gap on its front"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in summary:
        cells = [f"`{r['controller']}`"] + [_best_cell(r[f"best_{b:g}"]) for b in TE_BOUNDS]
        dom = ", ".join(f"`{d}`" for d in r["dominated_by"]) or (
            "-" if r["best_6"] or r["front"] else "no stable point"
        )
        cells += [_best_cell(r["tuned"]), dom]
        if has_optimum:
            cells += [_cell(r[f"optimum_gap_{b:g}"]) for b in TE_BOUNDS] + [_cell(r["optimum_gap_min"])]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _points_table(by_ctl: dict[str, list[Point]]) -> list[str]:
    lines = ["<details><summary>every point</summary>\n"]
    lines += ["| controller | setting | error dB | TE dB | force RMS N | sat. % | unstable or failed seeds |"]
    lines.append("|---|---|---|---|---|---|---|")
    for name, pts in by_ctl.items():
        for p in pts:
            sat = _cell(100 * p.saturation, "{:.1f}")
            cells = [f"`{name}`", p.setting, _cell(p.error_db), _cell(p.te_db), _cell(p.force_rms, "{:.0f}"), sat]
            lines.append("| " + " | ".join([*cells, str(p.unstable_n)]) + " |")
    return lines + ["\n</details>\n"]


def write_fronts_report(out: str | Path, progress: bool = True, figures: bool = True) -> str:
    """Write ``fronts.csv`` / ``fronts.json`` / ``fronts.md`` (and the figures); return the text tables.

    One part per rig (the paper rig's first): its fronts on its score (:data:`gear_bench.fronts.plan.RIG_SCORES`:
    ``y1`` against TE on the paper rig, the housing acceleration at mesh orders 1-3 against TE on the
    realistic rig); every CSV and JSON row names its rig.
    """
    out = Path(out)
    manifest, by_rig = collect_points(out)
    optimum = {rig: load_rig_optimum(manifest.get("optimum"), rig) for rig in by_rig}
    point_rows = [row for rig, points in by_rig.items() for row in _point_rows(points, optimum[rig])]
    with open(out / "fronts.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=POINT_COLUMNS)
        w.writeheader()
        w.writerows(
            {k: ("nan" if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()}
            for r in point_rows
        )
    summaries = {
        rig: {f: _summary(by_ctl, optimum[rig].get(f, []), manifest["reference"]) for f, by_ctl in points.items()}
        for rig, points in by_rig.items()
    }
    best = [r for rig in summaries for f in summaries[rig] for r in summaries[rig][f]]
    data = {"points": point_rows, "best": best, "te_bounds": list(TE_BOUNDS)}
    atomic_write_text(out / "fronts.json", json.dumps(_jsonable(data), indent=1))
    md, text = _header(manifest, optimum), []
    for rig, points in by_rig.items():
        for f, by_ctl in points.items():
            where = "" if rig == "paper" else f", {rig} rig"
            md.append(f"## {RIG_TITLES[rig]}: Omega = {f:g}\n")
            md.append(f"Error: {RIG_SCORES[rig][1]}.\n")
            if figures:
                from gear_bench.standard.figures import fig_front, pyplot

                stem = f"front_{f:g}" if rig == "paper" else f"front_{rig}_{f:g}"
                name = stem.replace(".", "p") + ".png"
                (out / "figures").mkdir(exist_ok=True)
                plt = pyplot() if rig == "paper" else _Relabelled(pyplot(), RIG_AXIS[rig], f"{RIG_TITLES[rig]}, ")
                fig_front(plt, out / "figures" / name, f, by_ctl, optimum[rig].get(f, []))
                md.append(f"![error against transmission error at {f:g}{where}](figures/{name})\n")
            table = _table(summaries[rig][f], f in optimum[rig])
            md += table + [""] + _points_table(by_ctl)
            text += [f"Omega = {f:g}" if rig == "paper" else f"{RIG_TITLES[rig]}, Omega = {f:g}", *table, ""]
    atomic_write_text(out / "fronts.md", "\n".join(md))
    return "\n".join(text)


RIG_TITLES = {"paper": "Paper rig", "realistic": "Realistic rig"}
RIG_AXIS = {"realistic": "housing acceleration change, mesh orders 1-3 [dB]"}  # the y axis of its figure


class _Relabelled:
    """A stand-in for pyplot whose axes take another y label and a title prefix: the figure of
    :func:`gear_bench.standard.figures.fig_front` (which labels the paper rig's ``y1``) on another rig's score."""

    def __init__(self, plt: Any, ylabel: str, title_prefix: str) -> None:
        self._plt, self._ylabel, self._prefix = plt, ylabel, title_prefix

    def subplots(self, *args: Any, **kwargs: Any) -> tuple[Any, Any]:
        fig, ax = self._plt.subplots(*args, **kwargs)
        return fig, _RelabelledAxes(ax, self._ylabel, self._prefix)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._plt, name)


class _RelabelledAxes:
    """Axes that draw :class:`_Relabelled`'s y label and title prefix; everything else is the axes' own."""

    def __init__(self, ax: Any, ylabel: str, title_prefix: str) -> None:
        self._ax, self._ylabel, self._prefix = ax, ylabel, title_prefix

    def set_ylabel(self, _label: str, *args: Any, **kwargs: Any) -> Any:
        return self._ax.set_ylabel(self._ylabel, *args, **kwargs)

    def set_title(self, title: str, *args: Any, **kwargs: Any) -> Any:
        return self._ax.set_title(self._prefix + title, *args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._ax, name)


def _header(manifest: dict[str, Any], optimum: dict[str, dict[float, Any]]) -> list[str]:
    rigs = list(optimum) or ["paper"]
    specs = manifest.get("rig_specs") or {rigs[0]: manifest["spec"]}
    md = ["# gear-bench fronts: error against transmission error\n"]
    for rig in rigs:
        spec = EpisodeSpec.from_dict(specs[rig])
        label = "Episodes" if rigs == ["paper"] else f"Episodes ({RIG_TITLES[rig].lower()})"
        md.append(f"{label}: {spec.describe()}.\n")
    errors = "; ".join(f"{RIG_TITLES[r].lower()}: {RIG_SCORES[r][1]}" for r in rigs)
    md.append(
        f"Seeds {', '.join(map(str, manifest['seeds']))} (every number a seed mean). "
        f"Error = the rig's score ({errors}); TE = RMS change of the dynamic "
        "transmission error (AC); both against the uncontrolled episode (the origin). Each knob is set on "
        "top of the controller's preset of its rig at each frequency; `tuned` = the preset alone "
        "(the point of `gear-bench run`). Unstable points (any seed) are drawn as crosses and never count. "
        "Dominated: every stable point of the controller is beaten by a point of the other (no more TE, "
        "lower error); definitions in `gear_bench/fronts/plan.py`.\n"
    )
    md.append(damping_line(EpisodeSpec.from_dict(manifest["spec"]).env.params))
    if manifest.get("preset") == "quick":
        md.append("**Quick run**: short episodes and one seed, for smoke tests; do not draw conclusions.\n")
    md.append("| controller | knob: values |\n|---|---|")
    for name, knobs in manifest["knobs"].items():
        cell = "; ".join(f"`{k}`: {', '.join(f'{v:g}' for v in vs)}" for k, vs in knobs.items()) or "tuned point only"
        md.append(f"| `{name}` | {cell} |")
    md.append("")
    source = _shown(manifest.get("optimum"))
    for rig in rigs:
        where = ", ".join(f"{f:g}" for f in optimum.get(rig, {}))
        on = "" if rigs == ["paper"] else f" ({RIG_TITLES[rig].lower()})"
        md.append(
            f"Optimum{on} (offline, not causal): `{source}` at Omega = {where}; gap = error dB above the optimum "
            "at equal TE.\n"
            if optimum.get(rig)
            else f"No optimum front found{on} (`{source}`): no gaps to it.\n"
        )
    return md


def _shown(path: str | None) -> str:
    """A path inside the source tree relative to it (the committed reports do not name a checkout)."""
    if path is None:
        return "none"
    try:
        return str(Path(path).resolve().relative_to(DEFAULT_OPTIMUM.parents[2]))
    except ValueError:
        return str(path)


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def load_headline(folder: str | Path | None) -> dict[tuple[str, float], dict[str, Any]] | None:
    """``{(controller, Omega): best point at TE change <= 0}`` of the paper rig from a folder's ``fronts.json``
    (None: none); the run's summary table it heads is the paper rig's."""
    if folder is None or not (Path(folder) / "fronts.json").is_file():
        return None
    with open(Path(folder) / "fronts.json") as fh:
        data = json.load(fh)
    best = [r for r in data.get("best", []) if (r.get("rig") or "paper") == "paper"]  # the summary is the paper's
    return {(r["controller"], float(r["frequency"])): r.get("best_0") for r in best}
