"""The scenario figures: the windowed RMS against time, and the run-up order maps.

- ``scenario_<name>_groups.png``: the 40-group error (and transmission-error) RMS change
  against the uncontrolled run, against time in mesh periods, one line per controller
  (seed means), the changes marked;
- ``scenario_<name>_order_map.png`` (run-up, run-down): the order map gear engineers read
  (a Campbell / waterfall picture): the amplitude spectrum of ``y1`` in windows of 20 mesh
  periods against the speed ``Omega`` at the window's centre and the mesh order (sampling is
  tachometer-synchronous, so the spectrum's axis is in mesh orders), uncontrolled and
  with VSMFxLMS (as tuned, and scheduled by speed) and velocity feedback (first seed).

- ``scenario_<name>_vs_rpm.png`` (run-up, run-down): the group change (dB, seed means) against the group's
  mean pinion speed in rpm (:func:`gear_env.rig.operating_point`), one line per controller, velocity feedback
  drawn heavier and the uncontrolled run the 0 dB line: on the realistic rig the housing acceleration's mesh
  orders 1-3 (the actuator's authority limit marked), on the paper rig ``y1``.

The realistic rig's figures are ``scenario_realistic_<name>_*.png`` (:func:`figure_prefix`): its scored
signal is the housing acceleration, its groups are equal in time (drawn at their mesh periods, from the
stored mesh phases), and its order map is order tracking: the housing acceleration in ``y`` at the pinion
bearing, sampled at a fixed 100 kHz, interpolated onto 20 points per mesh period of the recorded mesh phase
(:func:`order_resample`) before the same spectra.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from gear_bench.core.cache import load_arrays
from gear_bench.scenarios.metrics import AUTHORITY_OMEGA, mesh_periods, speed_profile
from gear_bench.standard.figures import pyplot

__all__ = ["scenario_figures", "speed_profile", "order_map", "order_resample", "figure_prefix", "speed_figure"]

ORDER_WINDOW_PERIODS = 20  # mesh periods per spectrum of the order map
ORDER_MAP_LABELS = ("uncontrolled", "vsmfxlms", "vsmfxlms-scheduled", "velocity-feedback")
TRACKED_SAMPLES_PER_MESH = 20  # points per mesh period of the order-tracked signal (the paper rig's sampling)
# rig -> (the order map's signal, its label)
ORDER_SIGNALS = {"paper": "y1 amplitude [dB re 1 b_c]", "realistic": "housing acceleration y1 [dB re 1 m/s^2]"}


def figure_prefix(name: str, rig: str = "paper") -> str:
    """The start of the file names of scenario ``name``'s figures on rig ``rig``."""
    return f"scenario_{name}" if rig == "paper" else f"scenario_{rig}_{name}"


def order_resample(x: np.ndarray, periods: np.ndarray, per_mesh: int = TRACKED_SAMPLES_PER_MESH) -> np.ndarray:
    """``x`` (sampled in time) at ``per_mesh`` equally spaced points per mesh period of ``periods`` (the mesh
    periods elapsed at each sample, increasing): order tracking, so that a spectrum's axis is in mesh orders."""
    grid = np.arange(math.ceil(periods[0] * per_mesh), math.floor(periods[-1] * per_mesh) + 1) / per_mesh
    return np.interp(grid, periods, x)


def order_map(e: np.ndarray, samples_per_mesh: int, window_periods: int = ORDER_WINDOW_PERIODS):
    """``(centres in mesh periods, orders, amplitude dB (windows x orders))`` of ``e``, half-overlapping windows."""
    w = window_periods * samples_per_mesh
    hop = w // 2
    starts = np.arange(0, max(0, e.shape[0] - w) + 1, hop)
    hann = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(w) / w)
    rows = []
    for s in starts:
        seg = np.asarray(e[s : s + w], dtype=np.float64)
        spec = np.abs(np.fft.rfft((seg - seg.mean()) * hann)) * 2.0 / hann.sum()
        rows.append(20.0 * np.log10(np.maximum(spec, 1e-12)))
    orders = np.fft.rfftfreq(w, d=1.0 / samples_per_mesh)
    return (starts + w / 2) / samples_per_mesh, orders, np.array(rows)


def _groups_figure(
    plt, path: Path, name: str, info: dict[str, Any], series: dict[str, dict[str, list[float]]], score: str = "error"
):
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    n = info["n_mesh_periods"]
    for ax, key, what in zip(axes, ("error_group_db", "te_group_db"), (score, "transmission error"), strict=True):
        for i, (lab, s) in enumerate(series.items()):
            g = np.asarray(s.get(key) or [], dtype=float)
            if g.size:
                at = np.asarray(s.get("group_periods") or [], dtype=float)  # groups equal in time: their centres
                x = at if at.size == g.size else (np.arange(g.size) + 0.5) * n / g.size
                ax.plot(x, g, marker=".", lw=1, label=lab, color=f"C{i}")
        for t in info["changes"]:
            ax.axvline(t, color="0.5", ls="--", lw=0.8)
        ax.axhline(0.0, color="0.3", lw=0.6)
        ax.set_ylabel(f"{what} RMS change [dB]", fontsize=8)
    if info.get("speed"):
        _speed_axis(axes[0], info["speed"], n)
    axes[0].legend(fontsize=7, ncol=4)
    axes[0].set_title(f"{name}: group RMS against the uncontrolled run (seed means)", fontsize=10)
    axes[1].set_xlabel("mesh periods")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _speed_axis(ax, table: list[list[float]], n_periods: int) -> None:
    """A top axis with the speed ``Omega`` of a ramp at its mesh periods."""
    t = np.linspace(0.0, n_periods, 2001)
    omega = np.interp(t, *zip(*table, strict=True))
    top = ax.twiny()
    top.set_xlim(ax.get_xlim())
    marks = [w for w in (0.5, 1.0, 1.5, 2.0, 2.5) if omega.min() <= w <= omega.max()]
    top.set_xticks([float(t[np.argmin(np.abs(omega - w))]) for w in marks])
    top.set_xticklabels([f"{w:g}" for w in marks], fontsize=7)
    top.set_xlabel("speed Omega", fontsize=8)


def _order_figure(plt, path: Path, name: str, maps: list[tuple[str, Any]], what: str = ORDER_SIGNALS["paper"]):
    fig, axes = plt.subplots(1, len(maps), figsize=(3.6 * len(maps), 4.5), sharey=True, squeeze=False)
    top = max(float(np.max(m[2])) for _, m in maps)
    for ax, (lab, (omega, orders, amp)) in zip(axes[0], maps, strict=True):
        mesh = ax.pcolormesh(orders, omega, amp, shading="nearest", vmin=top - 80.0, vmax=top, cmap="viridis")
        ax.set_title(lab, fontsize=9)
        ax.set_xlabel("mesh order")
    axes[0][0].set_ylabel("speed Omega (window centre)")
    fig.colorbar(mesh, ax=axes[0].tolist(), label=what)
    signal = what.split(" [")[0].removesuffix(" amplitude")
    fig.suptitle(f"{name}: order map of {signal} (windows of {ORDER_WINDOW_PERIODS} mesh periods)", fontsize=10)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _order_maps(out: Path, rows: list[dict[str, Any]], name: str, rig: str = "paper") -> list[tuple[str, Any]]:
    from gear_bench.core.cache import check_entry

    main = [r for r in rows if r["scenario"] == name and r["role"] == "main" and r["status"] == "ok"]
    if not main:
        return []
    seed = min(r["seed"] for r in main)
    order = ORDER_MAP_LABELS
    picked = sorted(
        (r for r in main if r["seed"] == seed and r["label"] in order), key=lambda r: order.index(r["label"])
    )
    maps = []
    for r in picked:
        arr = load_arrays(out / "cache", r["key"])
        res = check_entry(out / "cache", r["key"]).result
        if arr is None or res is None:
            continue
        episode = res["config"]["episode"]
        if rig == "paper":
            centres, orders, amp = order_map(arr["e"], int(episode["samples_per_mesh"]))
        else:  # fixed rate: order tracking of the housing acceleration (y at the pinion bearing)
            periods = mesh_periods(arr)
            tracked = order_resample(np.asarray(arr["housing_acc"][:, 1], dtype=np.float64), periods)
            centres, orders, amp = order_map(tracked, TRACKED_SAMPLES_PER_MESH)
            centres = centres + math.ceil(periods[0] * TRACKED_SAMPLES_PER_MESH) / TRACKED_SAMPLES_PER_MESH
        maps.append((r["label"], (speed_profile(episode, centres), orders, amp)))
    return maps


# rig -> (the series of the error-against-speed figure, its axis label)
SPEED_SERIES = {
    "paper": ("error_group_db", "y1 group RMS change [dB]"),
    "realistic": ("orders_group_db", "housing acc. mesh orders 1-3 change [dB]"),
}


def speed_figure(
    plt, path: Path, title: str, series: dict[str, dict[str, Any]], rig: str = "paper", params: Any = None
) -> bool:
    """The group change against the group's mean pinion speed (rpm), one line per controller; False (nothing
    written) when no series has both the changes and the speeds.

    ``series``: ``{label: aggregate}`` (the seed means of :func:`gear_bench.scenarios.report.aggregate_scenarios`);
    ``params``: the gear's :class:`gear_env.params.GearParams` (the defaults if None), for the rpm.
    """
    from gear_env.rig import operating_point

    key, what = SPEED_SERIES[rig]
    per_omega = operating_point(1.0, params)[1]  # rpm per unit Omega
    fig, ax = plt.subplots(figsize=(8, 4.2))
    drawn = 0
    for i, (lab, a) in enumerate(series.items()):
        g = np.asarray(a.get(key) or [], dtype=float)
        omega = np.asarray(a.get("group_speed") or [], dtype=float)
        if not g.size or g.size != omega.size:
            continue
        order = np.argsort(omega)
        rpm = omega[order] * per_omega
        if lab == "velocity-feedback":
            ax.plot(rpm, g[order], color="k", lw=2.2, label=lab, zorder=5)
        else:
            ls = ("-", "--", ":", "-.")[(i // 10) % 4]
            ax.plot(rpm, g[order], lw=1.1, ls=ls, marker=".", ms=3, color=f"C{i % 10}", label=lab)
        drawn += 1
    if not drawn:
        plt.close(fig)
        return False
    ax.axhline(0.0, color="0.4", lw=1.2, label="uncontrolled (0 dB)")
    if rig == "realistic":
        ax.axvline(AUTHORITY_OMEGA * per_omega, color="0.5", ls="--", lw=0.9)
        ax.text(
            AUTHORITY_OMEGA * per_omega,
            ax.get_ylim()[1],
            f"actuator authority below Omega {AUTHORITY_OMEGA:g} ",
            fontsize=7,
            va="top",
            ha="right",
            color="0.3",
        )
    top = ax.secondary_xaxis("top", functions=(lambda r: r / per_omega, lambda w: w * per_omega))
    top.set_xlabel("speed Omega", fontsize=8)
    ax.set_xlabel("pinion speed [rpm] (group mean)")
    ax.set_ylabel(what, fontsize=8)
    ax.set_title(f"{title}: group change against speed (seed means)", fontsize=10)
    ax.legend(fontsize=6, ncol=3, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return True


def _episode_params(out: Path, rows: list[dict[str, Any]], name: str) -> Any:
    """The gear parameters of scenario ``name``'s episodes (its first stored run; the defaults without one)."""
    from gear_bench.core.cache import check_entry
    from gear_env.params import GearParams

    for r in rows:
        if r["scenario"] == name and r["status"] == "ok":
            res = check_entry(out / "cache", r["key"]).result
            if res is not None:
                return GearParams.from_dict(res["config"]["episode"].get("params") or {})
    return GearParams()


def scenario_figures(
    out: Path, rows: list[dict[str, Any]], agg: dict, manifest: dict[str, Any], rig: str = "paper"
) -> list[str]:
    """Write the figures of rig ``rig`` (``rows``, ``agg`` and ``manifest["scenarios"]`` of that rig) into
    ``out/figures``; return their file names."""
    plt = pyplot()
    fig_dir = Path(out) / "figures"
    fig_dir.mkdir(exist_ok=True)
    score = "error" if rig == "paper" else "housing acceleration"
    written = []
    for name, info in manifest["scenarios"].items():
        if "unavailable" in info:
            continue
        prefix = figure_prefix(name, rig)
        cases = list(dict.fromkeys(k[1] for k, a in agg.items() if k[0] == name and a["role"] == "main"))
        for case in cases:
            series = {k[2]: a for k, a in agg.items() if k[:2] == (name, case) and k[2] != "uncontrolled"}
            tag = "" if len(cases) == 1 else "_" + case.replace(" ", "_")
            fname = f"{prefix}{tag}_groups.png"
            title = f"{name} {case}" if rig == "paper" else f"{name} {case} ({rig} rig)"
            _groups_figure(plt, fig_dir / fname, title, info, series, score)
            written.append(fname)
        if not info.get("steps", True):
            maps = _order_maps(Path(out), rows, name, rig)
            if maps:
                fname = f"{prefix}_order_map.png"
                title = name if rig == "paper" else f"{name} ({rig} rig)"
                _order_figure(plt, fig_dir / fname, title, maps, ORDER_SIGNALS[rig])
                written.append(fname)
            for case in cases:
                series = {k[2]: a for k, a in agg.items() if k[:2] == (name, case) and k[2] != "uncontrolled"}
                tag = "" if len(cases) == 1 else "_" + case.replace(" ", "_")
                fname = f"{prefix}{tag}_vs_rpm.png"
                title = f"{name} {case}" if rig == "paper" else f"{name} {case} ({rig} rig)"
                if speed_figure(plt, fig_dir / fname, title, series, rig, _episode_params(Path(out), rows, name)):
                    written.append(fname)
    return written
