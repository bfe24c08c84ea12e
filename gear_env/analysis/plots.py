"""Figures of the analysis: one motion state, the bifurcation diagram, the spectrum waterfall.

matplotlib (Agg backend) is imported only when a figure is drawn, so importing
:mod:`gear_env.analysis` does not load it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..metrics import amplitude_spectrum
from .bifurcation import BifurcationResult
from .classifier import Classification
from .sections import te_history
from .spectra import sequence_spectrum

__all__ = ["plot_state", "plot_bifurcation", "plot_waterfall"]


def _pyplot():  # noqa: ANN202
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_state(res: Classification, data: dict[str, Any], path: str | Path) -> None:
    """Time history, TE spectrum, Poincare section and Poincare-sequence spectrum of one state."""
    plt = _pyplot()
    system, z = data["system"], data["z"]
    t, y = te_history(system, data["state"], data["step"], 512)
    fig, ax = plt.subplots(2, 2, figsize=(9, 6.2))
    n_show = 30 * system.samples_per_mesh
    ax[0, 0].plot(t[-n_show:] - t[-n_show], y[-n_show:], lw=0.8)
    ax[0, 0].set(xlabel="time (mesh periods)", ylabel="dynamic TE $Y/\\delta_{st}$", title="time history")
    f, amp = amplitude_spectrum(y, system.samples_per_mesh)
    keep = f <= 4.0
    ax[0, 1].semilogy(f[keep], np.maximum(amp[keep], 1e-8), lw=0.8)
    ax[0, 1].set(xlabel="frequency / mesh frequency", ylabel="TE amplitude", title="TE spectrum", ylim=(1e-6, None))
    ax[1, 0].plot(z[:, 0], z[:, 7], ".", ms=1.5, rasterized=True)
    ax[1, 0].set(
        xlabel="$Y/\\delta_{st}$ at $s=0$",
        ylabel="$\\dot Y/(\\delta_{st}\\omega_n)$",
        title=f"Poincare section ({len(z)} points)",
    )
    fq, pw = sequence_spectrum(z[:, 0])
    ax[1, 1].semilogy(fq, np.maximum(pw / max(pw.max(), 1e-300), 1e-16), lw=0.8)
    ax[1, 1].set(
        xlabel="frequency (cycles per mesh period)",
        ylabel="relative power",
        title="Poincare-sequence spectrum",
        ylim=(1e-12, 2),
    )
    lam = res.lyapunov
    fig.suptitle(
        f"$\\Omega$ = {res.excitation_frequency:.2f}: {res.state}   ($\\lambda$ = {lam:+.3f}/mesh "
        f"period, 0-1 K = {res.zero_one_k:.2f}, points {res.points_half}/{res.points_full})",
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plot_bifurcation(
    results: dict[str, BifurcationResult], path: str | Path, marks: tuple[float, ...] = (0.52, 1.05, 2.49)
) -> None:
    """Poincare points of the TE against Omega, one colour per sweep direction."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    colours = {"up": "tab:blue", "down": "tab:red"}
    for d, r in results.items():
        om = np.repeat(r.excitation_frequencies, r.poincare_te.shape[1])
        ax.plot(om, r.poincare_te.ravel(), ",", color=colours[d], alpha=0.6, rasterized=True)
    for m in marks:
        ax.axvline(m, color="0.5", lw=0.6, ls="--")
    ax.set(
        xlabel="excitation frequency $\\Omega$",
        ylabel="$Y/\\delta_{st}$ at the Poincare section",
        title="Bifurcation diagram (dashed: the standard frequencies 0.52, 1.05, 2.49)",
    )
    from matplotlib.lines import Line2D

    ax.legend(
        handles=[Line2D([], [], ls="", marker="o", ms=4, color=colours[d], label=f"sweep {d}") for d in results],
        loc="upper right",
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_waterfall(results: dict[str, BifurcationResult], path: str | Path, f_max: float = 3.0) -> None:
    """TE amplitude spectrum against Omega as a log-colour map, one panel per sweep direction."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(results), 1, figsize=(8, 1.6 + 2.2 * len(results)), squeeze=False, sharex=True)
    for ax, r in zip(axes[:, 0], results.values(), strict=True):
        order = np.argsort(r.excitation_frequencies)
        keep = r.spectrum_freq <= f_max
        amp = np.nan_to_num(r.spectrum[order][:, keep], nan=1e-9)
        m = amp.shape[1] // 4 * 4  # max over groups of 4 bins: fewer pixels, lines kept (small PNG)
        amp = amp[:, :m].reshape(amp.shape[0], -1, 4).max(axis=2)
        spec = np.log10(np.maximum(amp, 1e-6))
        om = r.excitation_frequencies[order]
        h = float(np.median(np.diff(om))) if len(om) > 1 else 0.01
        im = ax.imshow(
            spec.T,
            origin="lower",
            aspect="auto",
            cmap="magma",
            vmin=-5,
            extent=(om[0] - h / 2, om[-1] + h / 2, 0.0, r.spectrum_freq[keep][m - 1]),
            interpolation="nearest",
        )
        fig.colorbar(im, ax=ax, label="log10 TE amp. / $\\delta_{st}$")
        ax.set(ylabel="freq. / mesh freq.", title=f"TE spectrum waterfall (sweep {r.direction})")
    axes[-1, 0].set_xlabel("excitation frequency $\\Omega$")
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)
