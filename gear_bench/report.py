"""Turn cached runs into ``results.csv``, ``results.json``, figures and ``report.md``.

Everything written here is computed from the stored results of the runs listed in the
output folder's manifest (``run.json`` of ``gear-bench run``, ``sweep.json`` of
``gear-bench sweep``); no number is typed in. ``gear-bench report DIR`` rebuilds it all.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from . import claims as claims_mod
from .episodes import EpisodeSpec
from .metrics import METRICS, amplitude_spectrum, compare
from .runner import load_arrays, load_result

__all__ = ["build_rows", "aggregate", "write_report", "summary_table", "load_manifest"]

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

SCALAR_STATS = ("rms", "rms_full", "rms_all_sensors", "dte_rms", "dte_rms_full", "mesh_force_rms",
                "mesh_force_rms_full", "control_rms", "control_rms_episode", "control_peak",
                "saturation_fraction", "peak_amplitude", "peak_order", "off_harmonic_rms",
                "harmonic1_amplitude", "harmonic2_amplitude", "harmonic3_amplitude", "convergence_periods",
                "convergence_s", "late_growth_db", "unstable", "diverged", "controller_diverged", "n_done",
                "n_requested")


def load_manifest(out: Path, name: str) -> dict[str, Any] | None:
    path = Path(out) / name
    if not path.is_file():
        return None
    with open(path) as fh:
        return json.load(fh)


# -- rows ---------------------------------------------------------------------------------------------
def build_rows(out: Path, manifest: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per manifest entry (label x frequency x seed) with all metrics of :mod:`.metrics`."""
    cache = Path(out) / "cache"
    loaded: dict[str, dict[str, Any] | None] = {}

    def get(key: str) -> dict[str, Any] | None:
        if key not in loaded:
            loaded[key] = load_result(cache, key) or _load_failed(cache, key)
        return loaded[key]

    rows = []
    for t in manifest["tasks"]:
        res = get(t["key"])
        ref = get(t["reference_key"])
        row: dict[str, Any] = {
            "label": t["label"], "group": t["group"], "controller": t["controller"],
            "kwargs": json.dumps(t["kwargs"], sort_keys=True), "frequency": t["frequency"], "seed": t["seed"],
            "claim_run": t.get("claim_run") or "", "key": t["key"], "reference_key": t["reference_key"],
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


def _load_failed(cache: Path, key: str) -> dict[str, Any] | None:
    try:
        with open(cache / f"{key}.json") as fh:
            res = json.load(fh)
    except (OSError, ValueError):
        return None
    return res if isinstance(res, dict) and res.get("key") == key else None


def _f(v: Any) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return math.nan
    return x


def aggregate(rows: list[dict[str, Any]], by: str = "label") -> dict[tuple[str, float], dict[str, Any]]:
    """Seed averages per (``by``, frequency): means over seeds (NaN-skipping) and counts."""
    groups: dict[tuple[str, float], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if by == "claim_run" and not r.get("claim_run"):
            continue
        groups[(r[by], float(r["frequency"]))].append(r)
    out = {}
    for k, rs in groups.items():
        ok = [r for r in rs if r["status"] == "ok"]
        agg: dict[str, Any] = {"n": len(rs), "n_ok": len(ok), "status": _status(rs),
                               "diverged_n": sum(bool(r.get("diverged")) for r in ok),
                               "unstable_n": sum(bool(r.get("unstable")) for r in ok),
                               "controller_diverged_n": sum(bool(r.get("controller_diverged")) for r in ok),
                               "message": "; ".join(sorted({r["message"] for r in rs if r.get("message")}))}
        keys = set().union(*(r.keys() for r in ok)) if ok else set()
        for key in keys:
            vals = [_f(r.get(key)) for r in ok]
            if key in ("group_rms",) or all(isinstance(r.get(key), str) for r in ok):
                continue
            finite = [v for v in vals if math.isfinite(v)]
            agg[key] = float(np.mean(finite)) if finite else math.nan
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


# -- tables ---------------------------------------------------------------------------------------------
def _cell(agg: dict[str, Any], key: str, fmt: str) -> str:
    v = agg.get(key, math.nan)
    return "n/a" if v is None or not math.isfinite(_f(v)) else fmt.format(v)


def summary_table(rows: list[dict[str, Any]], group: str = "standard", markdown: bool = True) -> str:
    """The summary table: seed means per controller and frequency."""
    sel = [r for r in rows if r["group"] == group]
    agg = aggregate(sel)
    labels = list(dict.fromkeys(r["label"] for r in sel))
    freqs = sorted({float(r["frequency"]) for r in sel})
    header = ["controller", "Omega", "seeds"] + [h for _, h, _ in SUMMARY_COLUMNS] + ["diverged", "filter div."]
    lines = []
    for f in freqs:
        for lab in labels:
            a = agg.get((lab, f))
            if a is None:
                continue
            if a["n_ok"] == 0:
                cells = [lab, f"{f:g}", f"0/{a['n']}"] + ["-"] * len(SUMMARY_COLUMNS) + [a["status"], "-"]
            else:
                cells = ([lab, f"{f:g}", f"{a['n_ok']}/{a['n']}"]
                         + [_cell(a, k, fmt) for k, _, fmt in SUMMARY_COLUMNS]
                         + [f"{a['diverged_n']}/{a['n_ok']}", f"{a['controller_diverged_n']}/{a['n_ok']}"])
            lines.append(cells)
    if markdown:
        out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        out += ["| " + " | ".join(c) + " |" for c in lines]
        return "\n".join(out)
    widths = [max(len(str(x)) for x in col) for col in zip(header, *lines, strict=True)]
    fmt_line = "  ".join("{:<" + str(w) + "}" for w in widths)
    return "\n".join([fmt_line.format(*header), fmt_line.format(*["-" * w for w in widths])]
                     + [fmt_line.format(*c) for c in lines])


def _write_tables(out: Path, rows: list[dict[str, Any]], stem: str) -> None:
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols and k != "group_rms":
                cols.append(k)
    with open(out / f"{stem}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _csv(r.get(k)) for k in cols})
    with open(out / f"{stem}.json", "w") as fh:
        json.dump([{k: _json(v) for k, v in r.items()} for r in rows], fh, indent=1)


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


# -- figures ---------------------------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


REF_STYLE = {"color": "0.6", "lw": 0.8, "label": "uncontrolled"}


def _time_axis(n: int, spm: int) -> np.ndarray:
    return np.arange(1, n + 1) / spm


def _fig_time(plt, path, title, series, ref, spm):
    def panel(ax, lab, arr):
        ax.plot(_time_axis(ref.shape[0], spm), ref, **REF_STYLE)
        ax.plot(_time_axis(arr.shape[0], spm), arr, lw=0.8, color="C0", label=lab)
        ax.set_ylabel("y1 [b_c]")

    _stacked_figure(plt, path, title, series, panel, "time [mesh periods]")


def _stacked_figure(plt, path, title, series, panel, xlabel):
    """One panel per ``(label, array)`` of ``series``, stacked with a shared x axis, saved to ``path``."""
    n = max(1, len(series))
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.7 * n + 0.6), sharex=True, squeeze=False)
    for ax, (lab, arr) in zip(axes[:, 0], series, strict=False):
        panel(ax, lab, arr)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel(xlabel)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _final(arr: np.ndarray, spec: EpisodeSpec) -> np.ndarray | None:
    if arr.shape[0] < spec.n_samples:
        return None
    return arr[spec.n_samples - spec.final_window_samples:]


def _fig_fft(plt, path, title, series, ref, spec):
    r = _final(ref, spec)

    def panel(ax, lab, arr):
        if r is not None:
            o, a = amplitude_spectrum(r, spec.samples_per_mesh)
            ax.semilogy(o[1:], a[1:], **REF_STYLE)
        x = _final(arr, spec)
        if x is not None:
            o, a = amplitude_spectrum(x, spec.samples_per_mesh)
            ax.semilogy(o[1:], a[1:], lw=0.8, color="C0", label=lab)
        else:
            ax.text(0.5, 0.5, f"{lab}: diverged", transform=ax.transAxes, ha="center")
        ax.set_ylabel("amplitude [b_c]")

    _stacked_figure(plt, path, title, series, panel, "frequency [mesh orders]")


def _fig_groups(plt, path, title, series, ylabel="group RMS [b_c]"):
    fig, ax = plt.subplots(figsize=(8, 3))
    n = max(1, len(series))
    width = 0.85 / n
    for i, (lab, g) in enumerate(series):
        g = np.asarray(g, dtype=float)
        x = np.arange(1, g.shape[0] + 1) + (i - (n - 1) / 2) * width
        ax.bar(x, g, width=width, label=lab, color="0.6" if lab == "uncontrolled" else f"C{i}")
    ax.set_yscale("log")
    ax.set_xlabel("group (40 equal parts of the episode)")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7, ncol=min(4, n))
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _fig_compare(plt, path, title, panels, spec):
    """Paper Figs. 14-16: per step size, time history and FFT of uncontrolled / FxLMS / VSMFxLMS."""
    fig, axes = plt.subplots(2, len(panels), figsize=(5.5 * len(panels), 5.5), squeeze=False)
    for j, (sub, series) in enumerate(panels):
        ax_t, ax_f = axes[0, j], axes[1, j]
        for i, (lab, arr) in enumerate(series):
            style = dict(REF_STYLE) if lab == "uncontrolled" else {"lw": 0.8, "color": f"C{i}", "label": lab}
            ax_t.plot(_time_axis(arr.shape[0], spec.samples_per_mesh), arr, **style)
            x = _final(arr, spec)
            if x is not None:
                o, a = amplitude_spectrum(x, spec.samples_per_mesh)
                ax_f.semilogy(o[1:], a[1:], **style)
        ax_t.set_title(sub, fontsize=9)
        ax_t.set_xlabel("time [mesh periods]")
        ax_t.set_ylabel("y1 [b_c]")
        ax_f.set_xlabel("frequency [mesh orders] (final window)")
        ax_f.set_ylabel("amplitude [b_c]")
        ax_t.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _first_seed_arrays(out: Path, rows: list[dict[str, Any]]):
    """{(label, frequency): (e, reference e)} for the smallest seed with a result."""
    cache = Path(out) / "cache"
    best: dict[tuple[str, float], dict[str, Any]] = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        k = (r["label"], float(r["frequency"]))
        if k not in best or r["seed"] < best[k]["seed"]:
            best[k] = r
    arrays = {}
    for k, r in best.items():
        a, ref = load_arrays(cache, r["key"]), load_arrays(cache, r["reference_key"])
        if a is not None and ref is not None:
            arrays[k] = (a["e"], ref["e"])
    return arrays


def _make_figures(out: Path, rows: list[dict[str, Any]], manifest: dict[str, Any], progress: bool) -> list[str]:
    plt = _plt()
    from tqdm.auto import tqdm

    fig_dir = out / "figures"
    fig_dir.mkdir(exist_ok=True)
    spec0 = EpisodeSpec.from_dict(_spec_dict(manifest["spec"]))
    arrays = _first_seed_arrays(out, rows)
    std = [r for r in rows if r["group"] == "standard"]
    labels = [lab for lab in dict.fromkeys(r["label"] for r in std) if lab != manifest["reference"]]
    freqs = sorted({float(r["frequency"]) for r in std})
    agg = aggregate(std)
    lines: list[str] = []
    jobs = [("std", f) for f in freqs]
    claim_agg = aggregate(rows, by="claim_run")
    claim_label = {r["claim_run"]: r["label"] for r in rows if r.get("claim_run")}
    jobs += [("cmp", f) for f in claims_mod.ALL]
    jobs += [("mom", f) for f in claims_mod.ALL]
    for kind, f in tqdm(jobs, desc="figures", disable=not progress, leave=False):
        spec = spec0.with_(frequency=f)
        tag = f"{f:g}".replace(".", "p")
        if kind == "std":
            series = [(lab, arrays[(lab, f)][0]) for lab in labels if (lab, f) in arrays]
            ref = next((arrays[(lab, f)][1] for lab in labels if (lab, f) in arrays), None)
            if ref is None:
                ref_key = (manifest["reference"], f)
                ref = arrays[ref_key][1] if ref_key in arrays else None
            if ref is None:
                continue
            lines.append(f"### Omega = {f:g}\n")
            name = f"time_{tag}.png"
            _fig_time(plt, fig_dir / name, f"Omega = {f:g}: bearing displacement y1, seed "
                      f"{min(r['seed'] for r in std)}", series, ref, spec.samples_per_mesh)
            lines.append(f"![time history at {f:g}](figures/{name})\n")
            name = f"fft_{tag}.png"
            _fig_fft(plt, fig_dir / name, f"Omega = {f:g}: FFT spectrum of y1, final window", series, ref, spec)
            lines.append(f"![FFT spectrum at {f:g}](figures/{name})\n")
            gser = []
            ref_agg = agg.get((manifest["reference"], f))
            if ref_agg and ref_agg.get("group_rms"):
                gser.append(("uncontrolled", ref_agg["group_rms"]))
            gser += [(lab, agg[(lab, f)]["group_rms"]) for lab in labels
                     if (lab, f) in agg and agg[(lab, f)].get("group_rms")]
            name = f"groups_{tag}.png"
            _fig_groups(plt, fig_dir / name, f"Omega = {f:g}: 40-group RMS of y1 (seed mean)", gser)
            lines.append(f"![40-group RMS at {f:g}](figures/{name})\n")
        elif kind == "cmp":
            panels = []
            for step in ("1e-3", "1e-6"):
                fx, vs = f"fxlms_{step}", f"vsm_{step}"
                kf, kv = (claim_label.get(fx), f), (claim_label.get(vs), f)
                if kf in arrays and kv in arrays:
                    panels.append((f"step size {step}", [("uncontrolled", arrays[kf][1]), ("FxLMS", arrays[kf][0]),
                                                         ("VSMFxLMS", arrays[kv][0])]))
            if panels:
                fig_no = {0.52: 14, 1.05: 15, 2.49: 16}[f]
                name = f"compare_{tag}.png"
                _fig_compare(plt, fig_dir / name, f"FxLMS vs VSMFxLMS at Omega = {f:g} (paper Fig. {fig_no})",
                             panels, spec)
                lines.append(f"![FxLMS vs VSMFxLMS at {f:g} (paper Fig. {fig_no})](figures/{name})\n")
        else:
            sets = [("1e-6", claims_mod.MOMENTA)] + ([("1e-3", (0.0, 0.8))] if f == claims_mod.F1 else [])
            for step, etas in sets:
                names = [(f"eta = {e:g}", f"fxlms_{step}_eta{e:g}") for e in etas]
                have = [(lab, n) for lab, n in names if (n, f) in claim_agg and claim_agg[(n, f)].get("group_rms")]
                if not have:
                    continue
                gser = [(lab, claim_agg[(n, f)]["group_rms"]) for lab, n in have]
                ref_agg = agg.get((manifest["reference"], f))
                if ref_agg and ref_agg.get("group_rms"):
                    gser.insert(0, ("uncontrolled", ref_agg["group_rms"]))
                fig_no = 13 if step == "1e-3" else 12
                name = f"momentum_{step}_{tag}.png"
                _fig_groups(plt, fig_dir / name, f"FxLMS step {step} with momentum at Omega = {f:g} "
                            f"(paper Fig. {fig_no}, seed mean)", gser)
                lines.append(f"![momentum, step {step}, {f:g} (paper Fig. {fig_no})](figures/{name})\n")
    return lines


def _spec_dict(d: dict[str, Any]) -> dict[str, Any]:
    d = dict(d)
    d["sensors"] = tuple(d["sensors"])
    d["actuators"] = tuple(d["actuators"])
    return d


# -- the report -----------------------------------------------------------------------------------------
def _verdict(v: bool | None) -> str:
    return {True: "reproduced", False: "not reproduced", None: "not evaluated"}[v]


def claims_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    agg = aggregate(rows, by="claim_run")

    def getter(name: str, f: float):
        a = agg.get((name, float(f)))
        return a if a is not None and a["n_ok"] > 0 else None

    return claims_mod.evaluate_claims(getter)


def write_report(out: str | Path, progress: bool = True, figures: bool = True) -> str:
    """Write results and ``report.md`` for the run in ``out``; return the plain-text summary table."""
    out = Path(out)
    manifest = load_manifest(out, "run.json")
    if manifest is None:
        raise ValueError(f"{out} holds no run.json: run `gear-bench run --out {out}` first")
    rows = build_rows(out, manifest)
    _write_tables(out, rows, "results")
    spec = EpisodeSpec.from_dict(_spec_dict(manifest["spec"]))
    md = [f"# gear-bench report ({manifest['preset']})\n"]
    md.append(f"Episodes: {spec.describe()}. Frequencies {', '.join(f'{f:g}' for f in manifest['frequencies'])}; "
              f"seeds {', '.join(str(s) for s in manifest['seeds'])}. Uncontrolled reference: the same episode "
              f"with controller `{manifest['reference']}`. Error signal: the first sensor "
              f"(`{spec.sensors[0]}`, dimensionless, b_c = 1 um: the paper's q2); step sizes are in this scale.\n")
    if manifest.get("preset") == "quick":
        md.append("**Quick run**: short episodes and one seed, for smoke tests; do not draw conclusions.\n")
    md.append("## Summary (seed means)\n")
    md.append(summary_table(rows) + "\n")
    notes = _notes(rows, manifest)
    if notes:
        md.append("## Notes\n")
        md += [f"- {n}" for n in notes]
        md.append("")
    md.append("## Paper claims C1-C10\n")
    md.append("Judged from the claim runs below (standard episodes, all seeds, seed means); the criterion "
              "of each verdict is stated. `diverged` = the plant left the physical range; `filter stopped` = "
              "the controller reported its filter diverged (it then stops and outputs nothing); `unstable` = "
              "either, or the last group's RMS > 6 dB above the episode's lowest.\n")
    if not any(t.get("claim_run") for t in manifest["tasks"]):
        md.append("*The claim runs were not part of this run (`gear-bench run --claims`): every claim is "
                  "not evaluated.*\n")
    md.append("| claim | paper | criterion | numbers | verdict |")
    md.append("|---|---|---|---|---|")
    for c in claims_rows(rows):
        md.append(f"| **{c['id']}** {c['text']} | {c['figure']} | {c['criterion']} | {c['numbers']} | "
                  f"**{_verdict(c['verdict'])}** |")
    md.append("")
    if figures:
        md.append("## Figures\n")
        md += _make_figures(out, rows, manifest, progress)
    md.append("## Timing\n")
    ok = [r for r in rows if r["status"] == "ok"]
    if "run_wall_s" in manifest:
        md.append(f"- last `gear-bench run` wall time: {manifest['run_wall_s']:.1f} s on "
                  f"{manifest.get('jobs')} worker(s), backend {manifest.get('backend')} "
                  f"({manifest.get('n_computed', 0)} episodes computed, the rest from the cache)")
    if ok:
        md.append(f"- episode wall time (reset + control loop), sum over all rows: "
                  f"{sum(_f(r.get('wall_s')) for r in ok):.1f} s; median samples/s "
                  f"{np.nanmedian([_f(r.get('samples_per_s')) for r in ok]):.3g}")
    md.append("")
    md.append("## Metric definitions (gear_bench/metrics.py)\n")
    md.append("| column | variant | unit | definition |")
    md.append("|---|---|---|---|")
    for k, (variant, unit, text) in METRICS.items():
        md.append(f"| `{k}` | {variant} | {unit} | {text} |")
    md.append("\nColumns `prepare_*` are the cost the controller's `prepare` reported (e.g. identification "
              "samples and injected force). Full rows: `results.csv`, `results.json`.\n")
    (out / "report.md").write_text("\n".join(md))
    return summary_table(rows, markdown=False)


def _notes(rows: list[dict[str, Any]], manifest: dict[str, Any]) -> list[str]:
    notes = []
    for name in manifest.get("not_registered", []):
        notes.append(f"controller `{name}` is not registered in this installation: not run")
    seen = set()
    for r in rows:
        if r["status"] in ("skipped", "error", "missing") and (r["label"], r["status"], r["message"]) not in seen:
            seen.add((r["label"], r["status"], r["message"]))
            notes.append(f"`{r['label']}` at {r['frequency']:g} seed {r['seed']}: {r['status']} -- {r['message']}")
    return notes
