"""Spectra of sampled sequences and the 0-1 test for chaos (Gottwald and Melbourne).

:func:`sequence_spectrum` is the power spectrum of a Poincare sequence (one value per mesh
period) used by the classifier (Hann window, mean removed). The amplitude spectrum of a TE
time history, used by the sweeps and figures, is the project's one
:func:`gear_env.metrics.amplitude_spectrum`.
"""

from __future__ import annotations

import math

import numpy as np

from .sections import POINT_TOL

__all__ = [
    "RATIONAL_Q",
    "sequence_spectrum",
    "spectral_peaks",
    "line_fraction",
    "rational_distance",
    "zero_one_test",
]

RATIONAL_Q = 12  # largest denominator of a "simple fraction"


def sequence_spectrum(seq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One-sided power spectrum of a sequence (mean removed, Hann window): ``(freq, power)``.

    ``freq`` is in cycles per sample (for a Poincare sequence: per mesh period), 0..0.5.
    """
    seq = np.asarray(seq, dtype=np.float64)
    w = np.hanning(len(seq))
    spec = np.abs(np.fft.rfft((seq - seq.mean()) * w)) ** 2
    return np.fft.rfftfreq(len(seq)), spec


def spectral_peaks(power: np.ndarray, n: int, guard: int = 3) -> list[int]:
    """Indices of the ``n`` strongest local maxima (excluding DC), at least ``guard`` bins apart."""
    p = power.copy()
    p[0] = 0.0
    order = np.argsort(p)[::-1]
    out: list[int] = []
    for i in order:
        if p[i] <= 0.0 or len(out) >= n:
            break
        if all(abs(int(i) - j) > guard for j in out):
            out.append(int(i))
    return out


def rational_distance(f: float, q_max: int = RATIONAL_Q) -> tuple[float, str]:
    """Distance of ``f`` to the nearest fraction ``p/q`` (``q <= q_max``) and that fraction."""
    best, name = math.inf, ""
    for q in range(1, q_max + 1):
        pn = round(f * q)
        d = abs(f - pn / q)
        if d < best - 1e-15:
            best, name = d, f"{pn}/{q}"
    return best, name


def line_fraction(power: np.ndarray, peaks: list[int], half: int = 3) -> float:
    """Share of the power (DC excluded) within ``+-half`` bins of the ``peaks``."""
    total = float(power[1:].sum())
    if total <= 0.0:
        return 1.0
    mask = np.zeros(power.shape, dtype=bool)
    for i in peaks:
        mask[max(i - half, 1) : i + half + 1] = True
    return float(power[mask].sum() / total)


def zero_one_test(seq: np.ndarray, n_c: int = 100, seed: int = 0, min_std: float = POINT_TOL) -> float:
    """0-1 test for chaos (Gottwald and Melbourne 2009, correlation method): median ``K``.

    ``K`` near 0 for regular motion, near 1 for chaos. ``c`` drawn in ``(pi/5, 4 pi/5)``.
    A sequence with standard deviation ``<= min_std`` is constant: ``K = 0``.
    """
    phi = np.asarray(seq, dtype=np.float64)
    phi = phi - phi.mean()
    std = phi.std()
    if std <= min_std:  # a constant sequence (a period-1 orbit): round-off is not chaos
        return 0.0
    phi = phi / std
    n_tot = len(phi)
    n_cut = n_tot // 10
    rng = np.random.default_rng(seed)
    cs = rng.uniform(math.pi / 5, 4 * math.pi / 5, n_c)
    j = np.arange(1, n_tot + 1)
    ns = np.arange(1, n_cut + 1)
    ks = []
    for c in cs:
        pc = np.cumsum(phi * np.cos(j * c))
        qc = np.cumsum(phi * np.sin(j * c))
        m = np.array([np.mean((pc[n:] - pc[:-n]) ** 2 + (qc[n:] - qc[:-n]) ** 2) for n in ns])
        osc = np.mean(phi) ** 2 * (1 - np.cos(ns * c)) / (1 - np.cos(c))
        d = m - osc
        if np.std(d) == 0.0:
            ks.append(0.0)
            continue
        ks.append(float(np.corrcoef(ns, d)[0, 1]))
    return float(np.median(ks))
