"""The report's figures: time histories, FFT spectra and 40-group RMS (the paper's Figs. 12-16).

Each figure is drawn from the stored time histories (``cache/<key>.npz``) of the smallest
seed, or from the seed means of :func:`.tables.aggregate`; :func:`make_figures` writes them to
``<out>/figures`` and returns the report's Markdown lines that show them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from gear_bench.claims import catalog as claims_mod
from gear_bench.core.episodes import EpisodeSpec
from gear_bench.core.runner import load_arrays
from gear_bench.standard.tables import aggregate
from gear_env.metrics import amplitude_spectrum, final_window

__all__ = ["pyplot", "fig_groups", "fig_front", "final_spectrum", "make_figures"]


def pyplot():
    """``matplotlib.pyplot`` on the file-only Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


REF_STYLE = {"color": "0.6", "lw": 0.8, "label": "uncontrolled"}


def _time_axis(n: int, spm: float) -> np.ndarray:
    return np.arange(1, n + 1) / spm


def _fig_time(plt, path, title, series, ref, spm):
    def panel(ax, lab, arr):
        ax.plot(_time_axis(ref.shape[0], spm), ref, **REF_STYLE)
        ax.plot(_time_axis(arr.shape[0], spm), arr, lw=0.8, color="C0", label=lab)
        ax.set_ylabel("y1 [b_c]")

    _stacked_figure(plt, path, title, series, panel, "time [mesh periods]")


def _stacked_figure(plt, path, title, series, panel, xlabel, sharey=False):
    """One panel per ``(label, array)`` of ``series``, stacked with a shared x axis, saved to ``path``.

    ``sharey``: one y range for all panels, so that their levels compare at a glance.
    """
    n = max(1, len(series))
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.7 * n + 0.6), sharex=True, sharey=sharey, squeeze=False)
    for ax, (lab, arr) in zip(axes[:, 0], series, strict=False):
        panel(ax, lab, arr)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel(xlabel)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _final(arr: np.ndarray, spec: EpisodeSpec) -> np.ndarray | None:
    """The final window of a time history, or None when the episode stopped early."""
    if arr.shape[0] < spec.n_samples:
        return None
    return final_window(arr, spec.final_window_samples, spec.n_samples)


def final_spectrum(arr: np.ndarray, spec: EpisodeSpec) -> tuple[np.ndarray, np.ndarray] | None:
    """``(mesh orders, amplitude)`` of the final window of a time history of an episode of ``spec``
    (:func:`gear_env.metrics.amplitude_spectrum`), or None when the episode stopped early.

    The orders are at the episode's own sampling: ``spec.samples_per_mesh_period`` samples per mesh
    period (``samples_per_mesh`` when tachometer-synchronous, ``sample_rate / f_mesh`` at a fixed rate).
    """
    x = _final(arr, spec)
    return None if x is None else amplitude_spectrum(x, spec.samples_per_mesh_period)


def _fig_fft(plt, path, title, series, ref, spec):
    r = final_spectrum(ref, spec)

    def panel(ax, lab, arr):
        if r is not None:
            ax.semilogy(r[0][1:], r[1][1:], **REF_STYLE)
        x = final_spectrum(arr, spec)
        if x is not None:
            ax.semilogy(x[0][1:], x[1][1:], lw=0.8, color="C0", label=lab)
        else:
            ax.text(0.5, 0.5, f"{lab}: diverged", transform=ax.transAxes, ha="center")
        ax.set_ylabel("amplitude [b_c]")

    _stacked_figure(plt, path, title, series, panel, "frequency [mesh orders]", sharey=True)


def fig_front(plt, path, frequency, by_controller, optimum_rows=()):
    """Error change against TE change, one curve per controller and knob (points of :mod:`gear_bench.fronts.plan`).

    Knob values in their order joined by a line, the tuned point a star, unstable points crosses;
    the uncontrolled episode at the origin; the optimum's rows, if any, a dashed black line.
    """
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    for b in (0.0, 3.0, 6.0):
        ax.axvline(b, color="0.85", lw=0.8, zorder=0)
    ax.axhline(0.0, color="0.85", lw=0.8, zorder=0)
    for i, (name, pts) in enumerate(by_controller.items()):
        color = f"C{i % 10}"
        knobs = list(dict.fromkeys(p.knob for p in pts if p.knob != "tuned"))
        for j, knob in enumerate(knobs):
            ok = [p for p in pts if p.knob == knob and p.stable]
            ax.plot(
                [p.te_db for p in ok],
                [p.error_db for p in ok],
                ("-", "--", ":")[j % 3],
                marker="o",
                ms=3.5,
                lw=1.0,
                color=color,
                label=f"{name} ({knob})",
            )
        bad = [p for p in pts if not p.stable and math.isfinite(p.te_db) and math.isfinite(p.error_db)]
        ax.plot([p.te_db for p in bad], [p.error_db for p in bad], "x", color=color, ms=5)
        for p in pts:
            if p.knob == "tuned" and p.stable:
                ax.plot(
                    p.te_db,
                    p.error_db,
                    "*",
                    ms=11,
                    color=color,
                    mec="k",
                    mew=0.5,
                    label=None if knobs else f"{name} (tuned)",
                )
    if len(optimum_rows):
        opt = sorted((r["te_change_db"], r["error_change_db"]) for r in optimum_rows)
        ax.plot(*zip(*opt, strict=True), "k--", marker="D", ms=3, lw=1.2, label="optimum (offline)")
    ax.plot(0.0, 0.0, "o", color="k", ms=6, mfc="w", label="uncontrolled", zorder=5)
    ax.set_xlabel("transmission-error RMS change [dB]")
    ax.set_ylabel("error RMS change, y1 [dB]")
    ax.set_title(f"Omega = {frequency:g}: trade-off fronts (seed means; star = tuned point, x = unstable)", fontsize=9)
    ax.legend(fontsize=7, loc="best", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


MARKERS = "osD^v<>ph*"


def fig_groups(plt, path, title, series, ylabel="group RMS [b_c]"):
    """The 40-group RMS: one line per series over the groups, the uncontrolled one a thick grey line.

    A log y axis whose range holds every finite positive value of every series (the best
    controllers included); the legend beside the axes, so it covers no line.
    """
    fig, ax = plt.subplots(figsize=(9.5, 3.6))
    values = []
    colour = 0
    for i, (lab, g) in enumerate(series):
        g = np.asarray(g, dtype=float)
        x = np.arange(1, g.shape[0] + 1)
        if lab == "uncontrolled":
            ax.plot(x, g, color="0.55", lw=2.6, label=lab, zorder=1)
        else:
            ax.plot(x, g, color=f"C{colour % 10}", lw=1.1, marker=MARKERS[i % len(MARKERS)], ms=3, label=lab, zorder=2)
            colour += 1
        values += [v for v in g if math.isfinite(v) and v > 0]
    ax.set_yscale("log")
    if values:
        ax.set_ylim(min(values) / 1.5, max(values) * 1.5)
    ax.set_xlabel("group (40 equal parts of the episode)")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="major", color="0.9", lw=0.6)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _fig_compare(plt, path, title, panels, spec):
    """Paper Figs. 14-16: per step size, time history and FFT of uncontrolled / FxLMS / VSMFxLMS.

    A series is ``(label, array)`` or ``(label, array, stop)``: ``stop`` (mesh periods) is where
    the controller's divergence guard stopped its filter; the trace after it is the uncontrolled
    gear's, so it is drawn dashed with a marked stop and the label says so.
    """
    fig, axes = plt.subplots(2, len(panels), figsize=(5.5 * len(panels), 5.5), squeeze=False)
    for j, (sub, series) in enumerate(panels):
        ax_t, ax_f = axes[0, j], axes[1, j]
        for i, (lab, arr, *rest) in enumerate(series):
            stop = rest[0] if rest else None
            style = dict(REF_STYLE) if lab == "uncontrolled" else {"lw": 0.8, "color": f"C{i}", "label": lab}
            if stop is not None:
                style.update(ls="--", label=f"{lab}: filter stopped at {stop:.0f} mesh periods, no force after")
                ax_t.axvline(stop, color=style["color"], lw=1.0, ls=":")
                ax_t.plot([stop], [0.0], marker="X", ms=8, color=style["color"], mec="k", zorder=5)
            ax_t.plot(_time_axis(arr.shape[0], spec.samples_per_mesh_period), arr, **style)
            x = final_spectrum(arr, spec)
            if x is not None:
                ax_f.semilogy(x[0][1:], x[1][1:], **style)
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


def _first_seed_arrays(out: Path, rows: list[dict[str, Any]], spec: EpisodeSpec):
    """``({(label, frequency): (e, reference e)}, {(label, frequency): stop})`` of the smallest seed.

    ``stop``: the mesh period at which that run's filter was stopped by its divergence guard
    (its last sample with a force), for the runs whose controller reported it; counted at the
    samples per mesh period of ``spec`` at that frequency.
    """
    cache = Path(out) / "cache"
    best: dict[tuple[str, float], dict[str, Any]] = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        k = (r["label"], float(r["frequency"]))
        if k not in best or r["seed"] < best[k]["seed"]:
            best[k] = r
    arrays, stops = {}, {}
    for k, r in best.items():
        a, ref = load_arrays(cache, r["key"]), load_arrays(cache, r["reference_key"])
        if a is not None and ref is not None:
            arrays[k] = (a["e"], ref["e"])
            if r.get("controller_diverged") in (True, 1, "True", "true") and "forces" in a:
                acting = np.flatnonzero(np.any(np.asarray(a["forces"]) != 0.0, axis=-1))
                spm = spec.with_(frequency=k[1]).samples_per_mesh_period
                stops[k] = float((acting[-1] + 1 if acting.size else 0) / spm)
    return arrays, stops


def make_figures(out: Path, rows: list[dict[str, Any]], manifest: dict[str, Any], progress: bool) -> list[str]:
    """Draw every figure of the report into ``out/figures``; return the Markdown lines that show them."""
    from tqdm.auto import tqdm

    plt = pyplot()
    fig_dir = out / "figures"
    fig_dir.mkdir(exist_ok=True)
    spec0 = EpisodeSpec.from_dict(manifest["spec"])
    std = [r for r in rows if r["group"] == "standard"]
    arrays, stops = _first_seed_arrays(out, rows, spec0)
    ctx = {
        "plt": plt,
        "dir": fig_dir,
        "arrays": arrays,
        "stops": stops,
        "rows": rows,
        "std": std,
        "reference": manifest["reference"],
        "agg": aggregate(std),
        "labels": [lab for lab in dict.fromkeys(r["label"] for r in std) if lab != manifest["reference"]],
        "claim_agg": aggregate(rows, by="claim_run"),
        "claim_label": {r["claim_run"]: r["label"] for r in rows if r.get("claim_run")},
    }
    jobs = [(_standard_figures, f) for f in sorted({float(r["frequency"]) for r in std})]
    jobs += [(_compare_figure, f) for f in claims_mod.ALL]
    jobs += [(_momentum_figures, f) for f in claims_mod.ALL]
    lines: list[str] = []
    for draw, f in tqdm(jobs, desc="figures", disable=not progress, leave=False):
        lines += draw(ctx, spec0.with_(frequency=f), f, f"{f:g}".replace(".", "p"))
    return lines


def _reference_groups(ctx: dict[str, Any], f: float) -> list[tuple[str, Any]]:
    ref_agg = ctx["agg"].get((ctx["reference"], f))
    return [("uncontrolled", ref_agg["group_rms"])] if ref_agg and ref_agg.get("group_rms") else []


def _standard_figures(ctx: dict[str, Any], spec: EpisodeSpec, f: float, tag: str) -> list[str]:
    """Time history, FFT and 40-group RMS of every standard controller at ``f``."""
    arrays, labels, agg, plt, fig_dir = ctx["arrays"], ctx["labels"], ctx["agg"], ctx["plt"], ctx["dir"]
    series = [(lab, arrays[(lab, f)][0]) for lab in labels if (lab, f) in arrays]
    ref = next((arrays[(lab, f)][1] for lab in labels if (lab, f) in arrays), None)
    if ref is None:
        ref_key = (ctx["reference"], f)
        ref = arrays[ref_key][1] if ref_key in arrays else None
    if ref is None:
        return []
    lines = [f"### Omega = {f:g}\n"]
    name = f"time_{tag}.png"
    _fig_time(
        plt,
        fig_dir / name,
        f"Omega = {f:g}: bearing displacement y1, seed {min(r['seed'] for r in ctx['std'])}",
        series,
        ref,
        spec.samples_per_mesh_period,
    )
    lines.append(f"![time history at {f:g}](figures/{name})\n")
    name = f"fft_{tag}.png"
    _fig_fft(plt, fig_dir / name, f"Omega = {f:g}: FFT spectrum of y1, final window", series, ref, spec)
    lines.append(f"![FFT spectrum at {f:g}](figures/{name})\n")
    gser = _reference_groups(ctx, f)
    gser += [(lab, agg[(lab, f)]["group_rms"]) for lab in labels if (lab, f) in agg and agg[(lab, f)].get("group_rms")]
    name = f"groups_{tag}.png"
    fig_groups(plt, fig_dir / name, f"Omega = {f:g}: 40-group RMS of y1 (seed mean)", gser)
    lines.append(f"![40-group RMS at {f:g}](figures/{name})\n")
    return lines


def _compare_figure(ctx: dict[str, Any], spec: EpisodeSpec, f: float, tag: str) -> list[str]:
    """Paper Figs. 14-16: FxLMS against VSMFxLMS at step sizes 1e-3 and 1e-6 (claim runs)."""
    arrays, claim_label, stops = ctx["arrays"], ctx["claim_label"], ctx["stops"]
    panels = []
    for step in ("1e-3", "1e-6"):
        kf, kv = (claim_label.get(f"fxlms_{step}"), f), (claim_label.get(f"vsm_{step}"), f)
        if kf in arrays and kv in arrays:
            series = [("uncontrolled", arrays[kf][1])]
            for lab, k in (("FxLMS", kf), ("VSMFxLMS", kv)):
                series.append((lab, arrays[k][0], stops[k]) if k in stops else (lab, arrays[k][0]))
            panels.append((f"step size {step}", series))
    if not panels:
        return []
    fig_no = {0.52: 14, 1.05: 15, 2.49: 16}[f]
    name = f"compare_{tag}.png"
    _fig_compare(
        ctx["plt"], ctx["dir"] / name, f"FxLMS vs VSMFxLMS at Omega = {f:g} (paper Fig. {fig_no})", panels, spec
    )
    return [f"![FxLMS vs VSMFxLMS at {f:g} (paper Fig. {fig_no})](figures/{name})\n"]


def _momentum_figures(ctx: dict[str, Any], spec: EpisodeSpec, f: float, tag: str) -> list[str]:
    """Paper Figs. 12-13: 40-group RMS of FxLMS with momentum (claim runs, seed means)."""
    claim_agg = ctx["claim_agg"]
    lines = []
    sets = [("1e-6", claims_mod.MOMENTA)] + ([("1e-3", (0.0, 0.8))] if f == claims_mod.F1 else [])
    for step, etas in sets:
        names = [(f"eta = {e:g}", f"fxlms_{step}_eta{e:g}") for e in etas]
        have = [(lab, n) for lab, n in names if (n, f) in claim_agg and claim_agg[(n, f)].get("group_rms")]
        if not have:
            continue
        gser = _reference_groups(ctx, f) + [(lab, claim_agg[(n, f)]["group_rms"]) for lab, n in have]
        fig_no = 13 if step == "1e-3" else 12
        name = f"momentum_{step}_{tag}.png"
        fig_groups(
            ctx["plt"],
            ctx["dir"] / name,
            f"FxLMS step {step} with momentum at Omega = {f:g} (paper Fig. {fig_no}, seed mean)",
            gser,
        )
        lines.append(f"![momentum, step {step}, {f:g} (paper Fig. {fig_no})](figures/{name})\n")
    return lines
