"""Results tables: one row per episode, seed means, the summary table, ``*.csv`` / ``*.json``.

Every number comes from the stored results of the runs a manifest lists (``run.json`` of
``gear-bench run``, ``sweep.json`` of ``gear-bench sweep``) and from :func:`gear_bench.core.metrics.compare`;
none is typed in. :func:`load_rows` reads a manifest and its rows for both reports.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from gear_bench.claims import catalog as claims_mod
from gear_bench.core.cache import check_entry
from gear_bench.core.metrics import compare, number

__all__ = [
    "SUMMARY_COLUMNS",
    "best_sentence",
    "best_tuned_point",
    "INTERVAL_KEYS",
    "load_manifest",
    "load_rows",
    "build_rows",
    "aggregate",
    "interval95",
    "claims_rows",
    "summary_table",
    "write_tables",
    "damping_line",
]

SUMMARY_COLUMNS: tuple[tuple[str, str, str], ...] = (
    # (aggregate key, header, format)
    ("rms_reduction_db", "RMS dB (AC)", "{:+.1f}"),
    ("rms_reduction_full_db", "RMS dB (full)", "{:+.1f}"),
    ("dte_rms_change_db", "DTE dB (AC)", "{:+.1f}"),
    ("mesh_force_rms_change_db", "mesh force dB (AC)", "{:+.1f}"),
    ("peak_reduction_db", "peak dB", "{:+.1f}"),
    ("convergence_periods", "conv. (mesh per.)", "{:.0f}"),
    ("control_rms", "force RMS N", "{:.0f}"),
    ("saturation_fraction", "sat. %", "{:.1%}"),
    ("prepare_cost_samples", "prep. samples", "{:.0f}"),
    ("prepare_wall_s", "prep. s", "{:.2f}"),
    ("wall_s", "episode s", "{:.2f}"),
)

# metrics reported as mean +- the half-width of a 95 % interval over the seeds (``<key>_ci95``)
INTERVAL_KEYS = (
    "rms_reduction_db",
    "rms_reduction_full_db",
    "dte_rms_change_db",
    "mesh_force_rms_change_db",
    "housing_acc_orders_change_db",  # the realistic rig's table (gear_bench.standard.rigs)
    "mount_force_rms_change_db",
    "shaft_y1_change_db",
)

SCALAR_STATS = (
    "rms",
    "rms_full",
    "rms_all_sensors",
    "dte_rms",
    "dte_rms_full",
    "mesh_force_rms",
    "mesh_force_rms_full",
    "control_rms",
    "control_rms_episode",
    "control_peak",
    "saturation_fraction",
    "peak_amplitude",
    "peak_order",
    "off_harmonic_rms",
    "harmonic1_amplitude",
    "harmonic2_amplitude",
    "harmonic3_amplitude",
    "convergence_periods",
    "convergence_s",
    "late_growth_db",
    "unstable",
    "diverged",
    "controller_diverged",
    "n_done",
    "n_requested",
    "demand_force_rms_N",
    "demand_force_peak_N",
    "demand_slew_peak_N_per_s",
    "demand_stroke_peak_um",
    "demand_power_W",
    "demand_force_ratio",
    "demand_slew_ratio",
    "demand_stroke_ratio",
    "demand_power_ratio",
)


_TASK_KEYS = ("key", "label", "controller", "frequency", "seed")


def load_manifest(out: Path, name: str) -> dict[str, Any] | None:
    """The manifest ``name`` of ``out`` (``None`` if there is none), checked.

    A manifest that is not valid JSON, not an object, or has no ``tasks`` list of entries
    with ``key``, ``label``, ``controller``, ``frequency`` and ``seed`` raises a ``ValueError``
    naming the file and what is expected (the command that writes it, rerun, rewrites it).
    """
    path = Path(out) / name
    if not path.is_file():
        return None
    expected = "a JSON object with a 'tasks' list, as gear-bench writes it (rerun the command to rewrite it)"
    try:
        with open(path, encoding="utf-8") as fh:
            manifest = json.load(fh)
    except (OSError, ValueError) as exc:
        raise ValueError(f"manifest {str(path)!r} is not readable JSON ({exc}): expected {expected}") from None
    if not isinstance(manifest, dict):
        raise ValueError(f"manifest {str(path)!r} holds a {type(manifest).__name__}: expected {expected}")
    tasks = manifest.get("tasks")
    if not isinstance(tasks, list):
        raise ValueError(f"manifest {str(path)!r} has no 'tasks' list: expected {expected}")
    for i, t in enumerate(tasks):
        if not isinstance(t, dict) or any(k not in t for k in _TASK_KEYS):
            raise ValueError(f"manifest {str(path)!r}: task {i} is not an entry with {list(_TASK_KEYS)}")
    return manifest


def load_rows(out: str | Path, manifest_name: str) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The manifest ``manifest_name`` (``run.json`` / ``sweep.json``) of ``out`` and its :func:`build_rows`.

    Raises ``ValueError`` saying which command writes the manifest when ``out`` holds none.
    """
    manifest = load_manifest(Path(out), manifest_name)
    if manifest is None:
        command = Path(manifest_name).stem  # run.json -> gear-bench run
        raise ValueError(f"{out} holds no {manifest_name}: run `gear-bench {command} --out {out}` first")
    return manifest, build_rows(Path(out), manifest)


# -- rows ---------------------------------------------------------------------------------------------
def build_rows(out: Path, manifest: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per manifest entry (label x frequency x seed) with all metrics of :mod:`gear_bench.core.metrics`."""
    cache = Path(out) / "cache"
    loaded: dict[str, dict[str, Any] | None] = {}

    def get(key: str) -> dict[str, Any] | None:
        if key not in loaded:
            loaded[key] = check_entry(cache, key).result  # checked, of any status (failed ones too)
        return loaded[key]

    rows = []
    for t in manifest["tasks"]:
        res = get(t["key"])
        ref = get(t["reference_key"])
        row: dict[str, Any] = {
            "label": t["label"],
            "group": t["group"],
            "controller": t["controller"],
            "kwargs": json.dumps(t["kwargs"], sort_keys=True),
            "frequency": t["frequency"],
            "seed": t["seed"],
            "claim_run": t.get("claim_run") or "",
            "rig": t.get("rig") or "paper",
            "key": t["key"],
            "reference_key": t["reference_key"],
        }
        if res is None:
            row.update(status="missing", message="no result in the cache (run interrupted?)")
            rows.append(row)
            continue
        row.update(status=res["status"], message=res.get("message", ""))
        if res["status"] == "ok":
            st = res["stats"]
            for k in SCALAR_STATS:
                row[k] = st.get(k)
            row["group_rms"] = st.get("group_rms")
            for k in ("wall_s", "samples_per_s", "prepare_wall_s"):
                row[k] = res.get(k)
            for k, v in (res.get("prepare") or {}).items():
                if isinstance(v, (int, float, str, bool)) or v is None:
                    row["prepare_cost_" + k] = v
            if ref is not None and ref.get("status") == "ok":
                row.update(compare(st, ref["stats"]))
            else:
                row["message"] = (row["message"] + "; " if row["message"] else "") + "reference run missing"
        rows.append(row)
    return rows


def claims_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The claims C1-C10 judged on the claim runs among ``rows`` by their seed means (none finished: not evaluated)."""
    agg = aggregate(rows, by="claim_run")

    def getter(name: str, f: float):
        a = agg.get((name, float(f)))
        return a if a is not None and a["n_ok"] > 0 else None

    return claims_mod.evaluate_claims(getter)


def interval95(values: list[float]) -> float:
    """Half-width of the 95 % interval of the mean: ``t_{0.975, n-1} s / sqrt(n)`` (NaN for n < 2).

    ``s`` is the sample standard deviation (``ddof=1``) of the finite ``values``; Student's t
    with ``n - 1`` degrees of freedom, as the seeds are few and their spread is estimated.
    """
    v = [x for x in values if math.isfinite(x)]
    if len(v) < 2:
        return math.nan
    from scipy.stats import t

    return float(t.ppf(0.975, len(v) - 1) * np.std(v, ddof=1) / math.sqrt(len(v)))


def aggregate(rows: list[dict[str, Any]], by: str = "label") -> dict[tuple[str, float], dict[str, Any]]:
    """Seed averages per (``by``, frequency): means over seeds (NaN-skipping) and counts.

    For :data:`INTERVAL_KEYS` also ``<key>_ci95``, the half-width of the 95 % interval of the
    mean over the seeds (:func:`interval95`).
    """
    groups: dict[tuple[str, float], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if by == "claim_run" and not r.get("claim_run"):
            continue
        groups[(r[by], float(r["frequency"]))].append(r)
    out = {}
    for k, rs in groups.items():
        ok = [r for r in rs if r["status"] == "ok"]
        agg: dict[str, Any] = {
            "n": len(rs),
            "n_ok": len(ok),
            "status": _status(rs),
            "diverged_n": sum(bool(r.get("diverged")) for r in ok),
            "unstable_n": sum(bool(r.get("unstable")) for r in ok),
            "controller_diverged_n": sum(bool(r.get("controller_diverged")) for r in ok),
            "message": "; ".join(sorted({r["message"] for r in rs if r.get("message")})),
        }
        keys = set().union(*(r.keys() for r in ok)) if ok else set()
        for key in keys:
            vals = [number(r.get(key)) for r in ok]
            if key in ("group_rms",) or all(isinstance(r.get(key), str) for r in ok):
                continue
            finite = [v for v in vals if math.isfinite(v)]
            agg[key] = float(np.mean(finite)) if finite else math.nan
            if key in INTERVAL_KEYS:
                agg[key + "_ci95"] = interval95(finite)
        g = [np.asarray(r["group_rms"], dtype=float) for r in ok if r.get("group_rms")]
        if g:
            q = max(1, g[0].shape[0] // 4)
            agg["group_rms"] = np.nanmean(np.vstack(g), axis=0).tolist()
            agg["first_quarter_rms"] = float(np.nanmean([np.nanmean(x[:q]) for x in g]))
        else:
            agg["first_quarter_rms"] = math.nan
        out[k] = agg
    return out


def _status(rs: list[dict[str, Any]]) -> str:
    s = {r["status"] for r in rs}
    return "ok" if s == {"ok"} else "/".join(sorted(s))


# -- tables and files ---------------------------------------------------------------------------------------------
def _cell(agg: dict[str, Any], key: str, fmt: str) -> str:
    """``fmt`` of the mean; ``mean +- half-width`` for :data:`INTERVAL_KEYS` over two seeds or more."""
    v = agg.get(key, math.nan)
    if v is None or not math.isfinite(number(v)):
        return "n/a"
    hw = agg.get(key + "_ci95", math.nan)
    return fmt.format(v) + (f" ± {hw:.1f}" if math.isfinite(number(hw)) else "")


HEADLINE_COLUMNS = ("best RMS dB at DTE <= 0 (fronts)", "its DTE dB, setting")


def _headline_cells(best: dict[str, Any] | None) -> list[str]:
    if not best:
        return ["-", "-"]
    te = best["te_change_db"]
    return [f"{best['error_change_db']:+.1f}", f"{te:+.1f}, {best['setting']}" if te is not None else best["setting"]]


TE_TOLERANCE_DB = 0.05  # a TE change that the summary table shows as +0.0 dB counts as no rise


def best_tuned_point(
    agg: dict[tuple[str, float], dict[str, Any]],
    controller: dict[str, str],
    frequency: float,
    score: str,
    te_tolerance: float = TE_TOLERANCE_DB,
    exclude: tuple[str, ...] = (),
) -> tuple[float, str, float] | None:
    """``(score, label, TE change)`` of the tuned point with the lowest seed-mean ``score`` at ``frequency``.

    Candidates (of :func:`aggregate`'s ``agg``; ``controller``: label -> controller name): at least one
    seed done, none diverged, the controller not in ``exclude``, both numbers finite and the TE change
    below ``te_tolerance``. None when none qualifies.
    """
    best: tuple[float, str, float] | None = None
    for (lab, g), a in agg.items():
        if g != frequency or controller.get(lab) in exclude or a["n_ok"] == 0 or a.get("diverged_n"):
            continue
        err, te = number(a.get(score)), number(a.get("dte_rms_change_db"))
        if math.isfinite(err) and math.isfinite(te) and te < te_tolerance and (best is None or err < best[0]):
            best = (err, lab, te)
    return best


def best_sentence(
    rows: list[dict[str, Any]],
    reference: str,
    headline: dict[tuple[str, float], dict[str, Any] | None] | None = None,
    group: str = "standard",
) -> str:
    """One sentence: the controller with the lowest y1 RMS change (AC) per frequency at TE change <= 0 dB.

    The candidates are the tuned points (seed means, no diverged seed) whose transmission-error
    change is at most 0 dB as the table shows it (below :data:`TE_TOLERANCE_DB`) and, with
    ``headline`` (``gear-bench fronts``), each controller's
    best point at TE change <= 0 dB over its effort knob. The ``reference`` is no candidate.
    """
    sel = [r for r in rows if r["group"] == group]
    agg = aggregate(sel)
    controller = {r["label"]: r["controller"] for r in sel}
    parts = []
    for f in sorted({float(r["frequency"]) for r in sel}):
        tuned = best_tuned_point(agg, controller, f, "rms_reduction_db", exclude=(reference,))
        best = None if tuned is None else (tuned[0], f"`{tuned[1]}`", tuned[2])
        for (lab, g), a in agg.items():
            if g != f or controller.get(lab) == reference or a["n_ok"] == 0 or a.get("diverged_n"):
                continue
            point = (headline or {}).get((controller.get(lab), f))
            if point and point.get("te_change_db") is not None and point["te_change_db"] < TE_TOLERANCE_DB:
                e = number(point.get("error_change_db"))
                if math.isfinite(e) and (best is None or e < best[0]):
                    best = (e, f"`{controller[lab]}` ({point.get('setting')})", float(point["te_change_db"]))
        parts.append(
            f"Omega = {f:g}: " + ("none" if best is None else f"{best[1]}, {best[0]:+.1f} dB (TE {best[2]:+.1f} dB)")
        )
    what = "tuned points and fronts" if headline is not None else "tuned points"
    return (
        f"**Best controller at transmission-error change <= 0 dB** (y1 RMS change, AC, seed means of the "
        f"{what}): " + "; ".join(parts) + "."
    )


def summary_table(
    rows: list[dict[str, Any]],
    group: str = "standard",
    markdown: bool = True,
    headline: dict[tuple[str, float], dict[str, Any] | None] | None = None,
) -> str:
    """The summary table: seed means per controller and frequency (``± 95 %`` half-widths over seeds).

    ``headline`` (``{(controller, Omega): best point}`` of ``gear-bench fronts``, see
    :func:`gear_bench.fronts.report.load_headline`): when given, each row starts with the
    controller's best point at TE change <= 0 dB, beside its tuned point (the other columns).
    """
    sel = [r for r in rows if r["group"] == group]
    agg = aggregate(sel)
    labels = list(dict.fromkeys(r["label"] for r in sel))
    controller = {r["label"]: r["controller"] for r in sel}
    freqs = sorted({float(r["frequency"]) for r in sel})
    extra = list(HEADLINE_COLUMNS) if headline is not None else []
    header = ["controller", "Omega", "seeds"] + extra + [h for _, h, _ in SUMMARY_COLUMNS] + ["diverged", "filter div."]
    lines = []
    for f in freqs:
        for lab in labels:
            a = agg.get((lab, f))
            if a is None:
                continue
            head = [lab, f"{f:g}", f"{a['n_ok']}/{a['n']}"]
            if headline is not None:
                head += _headline_cells(headline.get((controller[lab], f)))
            if a["n_ok"] == 0:
                cells = head + ["-"] * len(SUMMARY_COLUMNS) + [a["status"], "-"]
            else:
                cells = (
                    head
                    + [_cell(a, k, fmt) for k, _, fmt in SUMMARY_COLUMNS]
                    + [f"{a['diverged_n']}/{a['n_ok']}", f"{a['controller_diverged_n']}/{a['n_ok']}"]
                )
            lines.append(cells)
    if markdown:
        out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        out += ["| " + " | ".join(c) + " |" for c in lines]
        return "\n".join(out)
    widths = [max(len(str(x)) for x in col) for col in zip(header, *lines, strict=True)]
    fmt_line = "  ".join("{:<" + str(w) + "}" for w in widths)
    return "\n".join(
        [fmt_line.format(*header), fmt_line.format(*["-" * w for w in widths])] + [fmt_line.format(*c) for c in lines]
    )


def write_tables(out: Path, rows: list[dict[str, Any]], stem: str) -> None:
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols and k != "group_rms":
                cols.append(k)
    import io

    from gear_bench.core.cache import atomic_write_text

    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: _csv(r.get(k)) for k in cols})
    atomic_write_text(out / f"{stem}.csv", buf.getvalue())  # readers see the old tables or the new, whole
    atomic_write_text(out / f"{stem}.json", json.dumps([{k: _json(v) for k, v in r.items()} for r in rows], indent=1))


def _csv(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, float) and not math.isfinite(v):
        return "nan"
    return v


def _json(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, list):
        return [_json(x) for x in v]
    return v


def damping_line(params: Any) -> str:
    """One line naming the mesh-damping setting of the runs behind a table (``params``: their ``GearParams``).

    The 1.05 torus depends on it (``docs/calibration.md``), so every table says which form produced it.
    """
    from gear_env.params import MeshParams

    on = bool(params.mesh.damping_when_separated)
    form = (
        "Kahraman-Singh form, `c_m dY/dt` acting also across the backlash gap"
        if on
        else "in contact only, none while the teeth are apart"
    )
    default = ", the default" if on == MeshParams().damping_when_separated else ""
    return f"Mesh damping: {form} (`mesh.damping_when_separated = {on}`{default}).\n"
