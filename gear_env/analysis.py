"""Nonlinear-dynamics analysis of the gear pair: Poincare sections, Lyapunov exponent, spectra,
a motion-state classifier, bifurcation sweeps and their figures.

Everything here works on the *elastic* coordinates only (the rigid rotation is a free mode that
drifts): the geometric transmission error ``y1 - y2 + rb1 th1 - rb2 th2``, the shaft twists
``rb1 (th_m - th1)`` and ``rb2 (th2 - th_T)``, the bearing displacements ``x1, y1, x2, y2`` and
the seven velocities. Displacements are scaled by the static deflection ``delta = F0 / k_mean``,
velocities by ``delta * omega_n``, so one tolerance serves all of them.

All integration uses the compiled RK4 kernel of :mod:`gear_env.dynamics` on the environment's
phase grid, ``samples_per_mesh = 20`` control samples of ``substeps`` RK4 steps per mesh period
(``substeps = 10`` is what the environment uses; ``20`` doubles the steps). The Poincare section
is taken once per mesh period at mesh phase ``s = 0``; there ``e(t) = 0``, so the geometric and
the dynamic transmission error coincide.

Classifier (:func:`classify`) and its thresholds
------------------------------------------------
``N`` Poincare points (default 2048) are recorded after a transient (default 1500 mesh periods,
the environment's burn-in), together with a twin trajectory for the largest Lyapunov exponent.
``z`` below are the scaled elastic coordinates at the section.

* **Periodic.** The smallest ``n <= N/4`` with ``max_i |z_{i+n} - z_i| <= POINT_TOL = 1e-3``
  (static deflections, ~4 nm; the same in scaled velocities) over the whole record, and the
  *same* ``n`` found in the first half of the record alone (the record-doubling check: a slow
  transient or an orbit still being approached gives a different or no period). Reason: an RK4
  orbit on the integer phase grid repeats to round-off (~1e-12) once converged; 1500 transient
  periods at the contraction measured here (0.005-0.02 per period) leave < 1e-3; a torus or a
  chaotic set has return distances of order 0.01-1. Distinct points (greedy max-norm clusters
  at ``POINT_TOL``) are reported for both halves. Long periods are reported as such
  (``"period-68"`` is a phase-locked orbit, not a torus).
* **Lyapunov exponent** ``lambda`` per mesh period: two trajectories ``LYAP_D0 = 1e-7`` apart
  in the scaled elastic norm, renormalised every mesh period; mean log growth, also per half
  of the record. ``LYAP_TOL = 0.02``: chaos needs ``lambda > 0.02`` in *both* halves. Measured
  on this model: chaotic attractors 0.04-0.10; periodic orbits -0.005 to -0.028 (checked
  against the Floquet multipliers at 0.52 of set C: -0.020 vs -0.022); tori of the default
  (Kahraman-Singh) mesh damping 0.0000 +- 0.002. With contact-only mesh damping
  (``mesh.damping_when_separated = False``, set C) the mesh force jumps when the teeth
  separate and the torus-like states give -0.004 to -0.012: those turned out to be slow
  approaches to long phase-locked orbits (period 580 at 1.05 after 10000 periods). So
  ``|lambda| <= 0.02`` means "not chaotic"; torus and periodic orbit are told apart by the
  points and the spectrum, and the calibration also checks long transients.
* **Poincare-sequence spectrum** of the scaled TE at the section (Hann window). A torus has
  discrete lines; among the 10 strongest lines with at least ``LINE_SIGNIFICANT = 1e-6`` of the
  top line's power (a torus around a period-2 orbit has its top line at 1/2 and the torus
  lines ~35-40 dB lower, at 1.05 here; the round-off floor is below -120 dB) one must lie
  more than ``RATIONAL_BINS = 3`` bins from every fraction
  ``p/q`` with ``q <= RATIONAL_Q = 12`` (the Hann main lobe is +-2 bins; periodic orbits have
  their lines exactly on such fractions). ``line_fraction`` = power share within +-3 bins of
  those 10 lines; a torus needs ``> LINE_FRACTION_TORUS = 0.8``.
* **Growth and stationarity** (torus only): the distinct-point count at ``FINE_TOL = 1e-6``
  must grow by >= 1.5x from the first half to the whole record (a torus curve is never covered
  at 1e-6; at 1e-3 a small torus saturates, which is why a finer tolerance is used here); and
  the modulation ``mean |z_{i+q} - z_i|`` about the strongest line's fraction ``1/q`` must not
  decay: second half >= ``STATIONARY_RATIO = 0.8`` x first half (a slowly decaying transient
  onto a period-q orbit otherwise looks like a torus).
* **0-1 test for chaos** (Gottwald and Melbourne) on the same sequence, ``K`` in [0, 1]: the
  independent second criterion. Chaos needs ``K > K_CHAOS = 0.5``, a torus ``K < 0.5``. A
  constant sequence (period-1; std <= ``POINT_TOL``) has ``K = 0`` by definition.

States: ``"period-n"``; ``"quasi-periodic"`` (no period, every torus check above passes);
``"chaotic"`` (``lambda > LYAP_TOL`` in both halves *and* ``K > K_CHAOS``); otherwise
``"unresolved"`` with the reason in ``notes`` (e.g. criteria that disagree), or ``"diverged"``.
Without a Lyapunov record (synthetic signals) chaos is called from ``K`` and a broadband
spectrum.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

from .dynamics import N_STATE, STATUS_OK, GearSystem, advance, is_diverged, remove_rigid_rotation
from .params import GearParams

__all__ = [
    "SAMPLES_PER_MESH",
    "POINT_TOL",
    "PERIOD_MAX",
    "LYAP_TOL",
    "K_CHAOS",
    "elastic_matrix",
    "elastic_coordinates",
    "make_system",
    "twin_sections",
    "poincare_section",
    "lyapunov_exponent",
    "detect_period",
    "count_distinct",
    "sequence_spectrum",
    "rational_distance",
    "zero_one_test",
    "Classification",
    "classify",
    "classify_series",
    "BifurcationResult",
    "bifurcation_sweep",
    "parse_omega_range",
    "te_history",
    "plot_state",
    "plot_bifurcation",
    "plot_waterfall",
]

SAMPLES_PER_MESH = 20  # the environment's sampling; substeps set the RK4 steps per mesh period
POINT_TOL = 1e-3  # distinct-point / period tolerance in static deflections (see module doc)
PERIOD_MAX = 32  # longest period tracked in bifurcation sweeps (classify searches up to N/4)
LYAP_TOL = 0.02  # |lambda| per mesh period below which the exponent counts as zero
LYAP_D0 = 1e-7  # twin-trajectory separation, scaled elastic norm
K_CHAOS = 0.5  # 0-1 test threshold
RATIONAL_Q = 12  # largest denominator of a "simple fraction"
RATIONAL_BINS = 3.0  # distance in frequency bins from a simple fraction for a torus line
LINE_FRACTION_TORUS = 0.8  # power share of the 10 strongest lines for a torus
FINE_TOL = 1e-6  # point tolerance of the torus growth check (a torus curve never saturates it)
LINE_SIGNIFICANT = 1e-6  # a spectral line counts if it has >= 1e-6 of the strongest line's power
STATIONARY_RATIO = 0.8  # torus: the modulation in the second half >= 0.8 x that in the first
N_ELASTIC = 14


# -- elastic coordinates ------------------------------------------------------------------------
def elastic_matrix(params: GearParams, p: np.ndarray) -> np.ndarray:
    """Linear map (14, 16) from the state to the scaled elastic coordinates.

    Rows: ``Y_geo, rb1 (th_m - th1), rb2 (th2 - th_T), x1, y1, x2, y2`` / delta, then the same
    velocities / (delta omega_n). It is injective on states without rigid rotation.
    """
    from .dynamics import P

    rb1, rb2 = p[P.rb1], p[P.rb2]
    pos = np.zeros((7, 8))
    pos[0, [2, 5, 3, 6]] = [1.0, -1.0, rb1, -rb2]
    pos[1, [0, 3]] = [rb1, -rb1]
    pos[2, [6, 7]] = [rb2, -rb2]
    for r, c in zip(range(3, 7), (1, 2, 4, 5), strict=True):
        pos[r, c] = 1.0
    delta = params.static_deflection
    E = np.zeros((N_ELASTIC, N_STATE))
    E[:7, :8] = pos / delta
    E[7:, 8:] = pos / (delta * params.natural_frequency)
    return E


def elastic_coordinates(states: np.ndarray, params: GearParams, p: np.ndarray) -> np.ndarray:
    """Scaled elastic coordinates (..., 14) of states (..., 16); see :func:`elastic_matrix`."""
    return np.asarray(states) @ elastic_matrix(params, p).T


def make_system(params: GearParams | None, omega: float, substeps: int = 10) -> GearSystem:
    """The gear pair on the environment's phase grid (20 samples x ``substeps`` per mesh period)."""
    return GearSystem(params, omega, SAMPLES_PER_MESH, substeps)


# -- compiled twin-trajectory kernel ------------------------------------------------------------
@nb.njit(cache=True)
def _twin_kernel(x, xp, step, n_periods, steps_per_mesh, p, grid, E, d0, sections, logs):
    """Advance ``x`` (and its twin ``xp`` when ``logs`` is non-empty) by whole mesh periods.

    Writes the state at every section into ``sections[i]`` (if non-empty) and the log growth
    of the twin separation (scaled elastic norm ``|E (xp - x)|``) into ``logs[i]``, then
    renormalises the twin to distance ``d0``. Returns ``(step, n_done, status)``.
    """
    work = np.empty((5, N_STATE))
    u = np.zeros(4)
    twin = logs.shape[0] > 0
    rec = sections.shape[0] > 0
    diff = np.empty(N_STATE)
    for i in range(n_periods):
        s_start = step
        step = advance(x, step, steps_per_mesh, u, p, grid, work)
        remove_rigid_rotation(x, p)
        if rec:
            for c in range(N_STATE):
                sections[i, c] = x[c]
        if is_diverged(x, p):
            return step, i + 1, 1
        if twin:
            advance(xp, s_start, steps_per_mesh, u, p, grid, work)
            remove_rigid_rotation(xp, p)
            for c in range(N_STATE):
                diff[c] = xp[c] - x[c]
            d2 = 0.0
            for r in range(E.shape[0]):
                acc = 0.0
                for c in range(N_STATE):
                    acc += E[r, c] * diff[c]
                d2 += acc * acc
            d = math.sqrt(d2)
            if not (d > 0.0) or not math.isfinite(d):
                return step, i + 1, 2
            logs[i] = math.log(d / d0)
            f = d0 / d
            for c in range(N_STATE):
                xp[c] = x[c] + diff[c] * f
    return step, n_periods, 0


def _initial_twin(x: np.ndarray, E: np.ndarray, p: np.ndarray, d0: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    v = rng.normal(size=N_STATE)
    remove_rigid_rotation(v, p)
    d = float(np.linalg.norm(E @ v))
    return x + v * (d0 / d)


def twin_sections(system: GearSystem, x: np.ndarray, step: int, n_periods: int, *, lyapunov: bool = True,
                  d0: float = LYAP_D0, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Poincare states (n, 16) and per-period twin log growth (n,) from ``x`` at ``step``.

    ``step`` must sit on a mesh-period boundary. Returns ``(sections, logs, final_state, step)``;
    raises ``RuntimeError`` if the motion diverges.
    """
    if step % system.steps_per_mesh != 0:
        raise ValueError(f"step = {step} is not on a mesh-period boundary ({system.steps_per_mesh} steps)")
    if not isinstance(n_periods, (int, np.integer)) or n_periods < 1:
        raise ValueError(f"n_periods = {n_periods!r} is invalid: it must be a positive integer")
    x = np.array(x, dtype=np.float64, copy=True)
    E = elastic_matrix(system.params, system.p)
    xp = _initial_twin(x, E, system.p, d0, seed) if lyapunov else np.zeros(0)
    sections = np.empty((n_periods, N_STATE))
    logs = np.empty(n_periods if lyapunov else 0)
    step, n_done, status = _twin_kernel(x, xp, int(step), int(n_periods), system.steps_per_mesh, system.p,
                                        system.grid, E, float(d0), sections, logs)
    if status != 0:
        raise RuntimeError(f"motion diverged at Omega={system.omega} after {n_done} recorded mesh periods")
    return sections, logs, x, step


def _transient(system: GearSystem, n_periods: int, x0: np.ndarray | None) -> tuple[np.ndarray, int]:
    x = system.static_equilibrium() if x0 is None else np.array(x0, dtype=np.float64)
    if n_periods == 0:
        return x, 0
    xf, _, step, status = system.run(x, n_periods * system.samples_per_mesh, record=False)
    if status != STATUS_OK:
        raise RuntimeError(f"motion diverged during the transient at Omega={system.omega}")
    return xf, step


def poincare_section(params: GearParams | None, omega: float, n_points: int = 2048, transient: int = 1500,
                     substeps: int = 10, x0: np.ndarray | None = None) -> np.ndarray:
    """Scaled elastic coordinates (n_points, 14) at mesh phase 0 after ``transient`` mesh periods."""
    system = make_system(params, omega, substeps)
    x, step = _transient(system, transient, x0)
    sec, _, _, _ = twin_sections(system, x, step, n_points, lyapunov=False)
    return elastic_coordinates(sec, system.params, system.p)


def lyapunov_exponent(params: GearParams | None, omega: float, n_periods: int = 2048, transient: int = 1500,
                      substeps: int = 10, seed: int = 0) -> float:
    """Largest Lyapunov exponent per mesh period (twin trajectories on the elastic coordinates)."""
    system = make_system(params, omega, substeps)
    x, step = _transient(system, transient, None)
    _, logs, _, _ = twin_sections(system, x, step, n_periods, lyapunov=True, seed=seed)
    return float(np.mean(logs))


# -- point counts, periods ----------------------------------------------------------------------
def detect_period(z: np.ndarray, tol: float = POINT_TOL, n_max: int = PERIOD_MAX) -> int | None:
    """Smallest ``n <= n_max`` with ``max_i |z[i+n] - z[i]|_inf <= tol`` over the record, else None."""
    z = np.asarray(z, dtype=np.float64)
    if z.ndim == 1:
        z = z[:, None]
    for n in range(1, min(n_max, z.shape[0] // 2) + 1):
        if np.max(np.abs(z[n:] - z[:-n])) <= tol:
            return n
    return None


@nb.njit(cache=True)
def _count_distinct(z, tol, cap):
    centres = np.empty((cap, z.shape[1]))
    k = 0
    for i in range(z.shape[0]):
        new = True
        for j in range(k):
            close = True
            for c in range(z.shape[1]):
                if abs(z[i, c] - centres[j, c]) > tol:
                    close = False
                    break
            if close:
                new = False
                break
        if new:
            if k == cap:
                return cap + 1
            for c in range(z.shape[1]):
                centres[k, c] = z[i, c]
            k += 1
    return k


def count_distinct(z: np.ndarray, tol: float = POINT_TOL, cap: int = 4096) -> int:
    """Greedy count of distinct points (max-norm clusters of radius ``tol``); ``cap + 1`` means more."""
    z = np.ascontiguousarray(np.asarray(z, dtype=np.float64).reshape(len(z), -1))
    return int(_count_distinct(z, float(tol), int(cap)))


# -- spectra --------------------------------------------------------------------------------------
def sequence_spectrum(seq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One-sided power spectrum of a sequence (mean removed, Hann window): ``(freq, power)``.

    ``freq`` is in cycles per sample (for a Poincare sequence: per mesh period), 0..0.5.
    """
    seq = np.asarray(seq, dtype=np.float64)
    w = np.hanning(len(seq))
    spec = np.abs(np.fft.rfft((seq - seq.mean()) * w)) ** 2
    return np.fft.rfftfreq(len(seq)), spec


def _peaks(power: np.ndarray, n: int, guard: int = 3) -> list[int]:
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


def _line_fraction(power: np.ndarray, peaks: list[int], half: int = 3) -> float:
    total = float(power[1:].sum())
    if total <= 0.0:
        return 1.0
    mask = np.zeros(power.shape, dtype=bool)
    for i in peaks:
        mask[max(i - half, 1): i + half + 1] = True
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


# -- classification -------------------------------------------------------------------------------
@dataclass
class Classification:
    """Result of :func:`classify`; all numbers that led to ``state``."""

    state: str
    omega: float | None = None
    period: int | None = None
    points_half: int = 0  # distinct Poincare points in the first half of the record
    points_full: int = 0  # ... in the whole record (the "doubling" check)
    points_fine_half: int = 0  # the same at FINE_TOL (growth check for a torus)
    points_fine_full: int = 0
    lyapunov: float = math.nan  # per mesh period, whole record
    lyapunov_halves: tuple[float, float] = (math.nan, math.nan)
    zero_one_k: float = math.nan
    peak_frequency: float = math.nan  # strongest line of the Poincare-sequence spectrum, cycles/period
    peak_rational_bins: float = math.nan  # its distance to the nearest simple fraction, in bins
    peak_fraction: str = ""
    line_fraction: float = math.nan
    modulation_ratio: float = math.nan  # mean |z_{i+q} - z_i|, second half / first half
    n_points: int = 0
    transient: int = 0
    substeps: int = 0
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def summary(self) -> str:
        per = f"period {self.period}" if self.period else f"no period <= {self.n_points // 4}"
        return (f"Omega={self.omega}: {self.state} ({per}; points {self.points_half}/{self.points_full} "
                f"in N/2/N, {self.points_fine_half}/{self.points_fine_full} at {FINE_TOL:g}; "
                f"lambda={self.lyapunov:+.4f} per mesh period "
                f"[halves {self.lyapunov_halves[0]:+.4f}, {self.lyapunov_halves[1]:+.4f}]; "
                f"0-1 K={self.zero_one_k:.2f}; peak f={self.peak_frequency:.4f} "
                f"({self.peak_rational_bins:.1f} bins from {self.peak_fraction}), "
                f"line fraction {self.line_fraction:.2f})"
                + (f" -- {'; '.join(self.notes)}" if self.notes else ""))


def classify_series(z: np.ndarray, logs: np.ndarray | None = None, *, tol: float = POINT_TOL,
                    omega: float | None = None) -> Classification:
    """Classify a Poincare record ``z`` (n, d) (scaled elastic coordinates; column 0 = TE) and
    the twin log growth ``logs`` (n,) (None: no Lyapunov criterion, e.g. synthetic signals).
    """
    z = np.asarray(z, dtype=np.float64)
    if z.ndim == 1:
        z = z[:, None]
    n = z.shape[0]
    if n < 64:
        raise ValueError(f"a Poincare record needs at least 64 points, got {n}")
    if not np.all(np.isfinite(z)):
        return Classification(state="diverged", omega=omega, n_points=n, notes=["non-finite points"])
    half = n // 2
    res = Classification(state="unresolved", omega=omega, n_points=n)
    res.points_half = count_distinct(z[:half], tol, cap=n)
    res.points_full = count_distinct(z, tol, cap=n)
    res.period = detect_period(z, tol, n_max=n // 4)
    res.points_fine_half = count_distinct(z[:half], FINE_TOL, cap=n)
    res.points_fine_full = count_distinct(z, FINE_TOL, cap=n)
    if logs is not None and len(logs):
        logs = np.asarray(logs, dtype=np.float64)
        res.lyapunov = float(np.mean(logs))
        res.lyapunov_halves = (float(np.mean(logs[: len(logs) // 2])), float(np.mean(logs[len(logs) // 2:])))
    seq = z[:, 0]
    freq, power = sequence_spectrum(seq)
    peaks = _peaks(power, 10)
    res.line_fraction = _line_fraction(power, peaks)
    # the strongest significant line off the simple fractions (a torus around a period-q orbit
    # has its strongest line at a multiple of 1/q, the torus line beside it)
    best = None
    for i in peaks:
        if power[i] < LINE_SIGNIFICANT * power[peaks[0]]:
            continue
        d, frac = rational_distance(float(freq[i]))
        if best is None or d * n > RATIONAL_BINS:
            best = (float(freq[i]), d * n, frac)
            if d * n > RATIONAL_BINS:
                break
    if best is not None:
        res.peak_frequency, res.peak_rational_bins, res.peak_fraction = best
    res.zero_one_k = zero_one_test(seq)

    lyap_known = not math.isnan(res.lyapunov)
    period_half = detect_period(z[:half], tol, n_max=n // 8)
    if res.period is not None and period_half == res.period:
        res.state = f"period-{res.period}"
        if lyap_known and res.lyapunov > LYAP_TOL:
            res.state = "unresolved"
            res.notes.append("periodic points but positive Lyapunov exponent")
        return res
    if res.period is not None:
        res.notes.append(f"period {res.period} in the record but {period_half} in its first half")
        return res
    chaotic_lyap = lyap_known and min(res.lyapunov_halves) > LYAP_TOL
    if chaotic_lyap and res.zero_one_k > K_CHAOS:
        res.state = "chaotic"
        return res
    if chaotic_lyap:
        res.notes.append(f"lambda > {LYAP_TOL} but 0-1 K = {res.zero_one_k:.2f} <= {K_CHAOS}")
        return res
    # stationarity: the modulation about the dominant fraction p/q must not decay (a slow
    # transient onto a period-q orbit looks like a torus while it lasts)
    q = 1
    if peaks:
        d_top, frac_top = rational_distance(float(freq[peaks[0]]))
        if d_top * n <= RATIONAL_BINS:
            q = max(int(frac_top.split("/")[1]), 1)
    mod = np.max(np.abs(z[q:] - z[:-q]), axis=1)
    m1, m2 = float(np.mean(mod[: len(mod) // 2])), float(np.mean(mod[len(mod) // 2:]))
    res.modulation_ratio = m2 / m1 if m1 > 0 else math.nan
    small_lyap = (not lyap_known) or max(abs(v) for v in res.lyapunov_halves) <= LYAP_TOL
    torus_checks = {
        "Lyapunov exponent ~ 0": small_lyap,
        "point count grows with the record": res.points_fine_full >= 1.5 * res.points_fine_half,
        "line at a non-simple fraction": res.peak_rational_bins > RATIONAL_BINS,
        "discrete spectrum": res.line_fraction > LINE_FRACTION_TORUS,
        "0-1 test regular": res.zero_one_k < K_CHAOS,
        "stationary (not a decaying transient)": res.modulation_ratio > STATIONARY_RATIO,
    }
    failed = [k for k, ok in torus_checks.items() if not ok]
    if not failed:
        res.state = "quasi-periodic"
    elif not lyap_known and res.zero_one_k > K_CHAOS and res.line_fraction <= LINE_FRACTION_TORUS:
        res.state = "chaotic"
        res.notes.append("no Lyapunov exponent: classified by the 0-1 test and the broadband spectrum")
    else:
        res.notes.append("not a torus: " + ", ".join(f"fails '{k}'" for k in failed))
    return res


def classify(params: GearParams | None, omega: float, *, transient: int = 1500, n_points: int = 2048,
             substeps: int = 10, x0: np.ndarray | None = None, seed: int = 0,
             return_data: bool = False) -> Classification | tuple[Classification, dict[str, Any]]:
    """Classify the motion at ``Omega = omega`` (see the module docstring for the criteria).

    Starts at the static equilibrium under ``F0`` (or ``x0``), discards ``transient`` mesh periods
    and records ``n_points`` Poincare points with the twin trajectory. ``substeps`` RK4 steps per
    control sample, 20 samples per mesh period (``substeps = 10``: the environment's 200 steps).
    With ``return_data`` also returns ``{"sections", "z", "logs", "state", "step", "system"}``.
    """
    for name, v, lo in (("transient", transient, 0), ("n_points", n_points, 64), ("substeps", substeps, 1)):
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < lo:
            raise ValueError(f"{name} = {v!r} is invalid: it must be an integer >= {lo}")
    system = make_system(params, omega, substeps)
    try:
        x, step = _transient(system, transient, x0)
        sec, logs, xf, step = twin_sections(system, x, step, n_points, seed=seed)
    except RuntimeError as exc:
        res = Classification(state="diverged", omega=float(omega), notes=[str(exc)])
        return (res, {}) if return_data else res
    z = elastic_coordinates(sec, system.params, system.p)
    res = classify_series(z, logs, omega=float(omega))
    res.transient, res.substeps = int(transient), int(substeps)
    if return_data:
        return res, {"sections": sec, "z": z, "logs": logs, "state": xf, "step": step, "system": system}
    return res


# -- bifurcation sweep ------------------------------------------------------------------------------
def parse_omega_range(text: str) -> np.ndarray:
    """``"a:b:h"`` (inclusive of ``b``), ``"a,b,c"`` or ``"a"`` -> array of frequencies."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = [float(t) for t in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            a, b, h = parts
            if h <= 0 or b < a:
                raise ValueError
            n = int(math.floor((b - a) / h + 1e-9)) + 1
            values = a + h * np.arange(n)
        else:
            values = np.array([float(t) for t in text.split(",") if t.strip()])
    except ValueError:
        raise ValueError(f"invalid frequency range {text!r}: use 'start:stop:step' (step > 0, "
                         "stop >= start), a comma list or one value") from None
    values = np.round(values, 10)
    if values.size == 0 or np.any(values <= 0.0) or np.any(values > 20.0) or not np.all(np.isfinite(values)):
        raise ValueError(f"invalid frequency range {text!r}: frequencies must lie in (0, 20]")
    return values


def _sweep_chunk(params: GearParams | None, omegas: np.ndarray, transient: int, record: int, substeps: int,
                 first_transient: int, queue: Any = None) -> tuple[np.ndarray, ...]:
    """Sequential continuation over ``omegas``: each point starts from the previous final state."""
    from .dynamics import transmission_error

    n = len(omegas)
    te = np.full((n, record), np.nan)
    m = record * SAMPLES_PER_MESH // 2 + 1
    amp = np.full((n, m), np.nan)
    pts = np.zeros(n, dtype=np.int64)
    per = np.zeros(n, dtype=np.int64)
    x: np.ndarray | None = None
    for i, om in enumerate(omegas):
        system = make_system(params, float(om), substeps)
        n_tr = transient
        if x is None:  # first point, or restart after a divergence
            x, n_tr = system.static_equilibrium(), first_transient
        xt, _, _, status = system.run(x, n_tr * SAMPLES_PER_MESH, record=False)
        if status == STATUS_OK:
            xr, rec, _, status = system.run(xt, record * SAMPLES_PER_MESH, step=0, record=True)
        if status != STATUS_OK:
            x = None
        else:
            x = xr
            s = (np.arange(1, rec.shape[0] + 1) % SAMPLES_PER_MESH) / SAMPLES_PER_MESH
            y = transmission_error(rec, s, system.p) / system.params.static_deflection
            z = elastic_coordinates(rec[SAMPLES_PER_MESH - 1:: SAMPLES_PER_MESH], system.params, system.p)
            te[i] = z[:, 0]
            w = np.hanning(len(y))
            amp[i] = np.abs(np.fft.rfft((y - y.mean()) * w)) * 2.0 / w.sum()
            pts[i] = count_distinct(z, POINT_TOL, cap=PERIOD_MAX)
            per[i] = detect_period(z) or 0
        if queue is not None:
            queue.put(1)
    return te, amp, pts, per


@dataclass
class BifurcationResult:
    """Poincare points and TE spectra of a sweep in one direction (``omegas`` in sweep order)."""

    omegas: np.ndarray  # (n,)
    direction: str  # "up" or "down"
    poincare_te: np.ndarray  # (n, record) scaled TE at the section, NaN where diverged
    spectrum_freq: np.ndarray  # (m,) frequency in multiples of the mesh frequency
    spectrum: np.ndarray  # (n, m) amplitude spectrum of the TE (static deflections), Hann window
    points: np.ndarray  # (n,) distinct Poincare points (PERIOD_MAX + 1 = more)
    period: np.ndarray  # (n,) detected period, 0 = none


def bifurcation_sweep(params: GearParams | None, omegas: np.ndarray, *, directions: tuple[str, ...] = ("up",),
                      transient: int = 500, record: int = 200, substeps: int = 10, jobs: int = 1,
                      first_transient: int | None = None, progress: bool = False
                      ) -> dict[str, BifurcationResult]:
    """Bifurcation data over ``omegas`` with continuation, for each sweep direction ("up", "down").

    In each direction every point starts from the previous point's final state (after
    ``transient`` mesh periods; the first point starts from the static equilibrium with
    ``first_transient``, default ``3 * transient``). ``record`` mesh periods are kept per point:
    the Poincare points and the TE amplitude spectrum at 20 samples per mesh period.
    The directions run in parallel processes (joblib); with ``jobs`` larger than the number of
    directions each direction is also cut into contiguous pieces, each restarting from the
    static equilibrium. ``progress`` shows a tqdm bar (one tick per frequency).
    """
    omegas = np.unique(np.asarray(omegas, dtype=np.float64))
    if omegas.size == 0:
        raise ValueError("omegas is empty")
    for d in directions:
        if d not in ("up", "down"):
            raise ValueError(f"direction {d!r} is invalid: it must be 'up' or 'down'")
    if not directions:
        raise ValueError("directions is empty: give 'up', 'down' or both")
    for name, v, lo in (("transient", transient, 0), ("record", record, 16), ("jobs", jobs, 1),
                        ("substeps", substeps, 1)):
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < lo:
            raise ValueError(f"{name} = {v!r} is invalid: it must be an integer >= {lo}")
    ft = 3 * transient if first_transient is None else int(first_transient)
    pieces = max(1, jobs // len(directions))
    tasks = []
    for d in directions:
        order = omegas if d == "up" else omegas[::-1]
        for c in np.array_split(order, min(pieces, len(order))):
            tasks.append((d, c))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(omegas) * len(directions), desc="bifurcation", unit="pt")
    if jobs == 1 or len(tasks) == 1:
        results = []
        for _, c in tasks:
            q = _BarQueue(bar) if bar is not None else None
            results.append(_sweep_chunk(params, c, transient, record, substeps, ft, q))
    else:
        results = _run_parallel(params, tasks, transient, record, substeps, ft, min(jobs, len(tasks)), bar)
    if bar is not None:
        bar.close()
    freq = np.fft.rfftfreq(record * SAMPLES_PER_MESH, d=1.0 / SAMPLES_PER_MESH)
    out: dict[str, BifurcationResult] = {}
    for d in directions:
        parts = [r for (dd, _), r in zip(tasks, results, strict=True) if dd == d]
        order = omegas if d == "up" else omegas[::-1]
        out[d] = BifurcationResult(
            omegas=order, direction=d, poincare_te=np.concatenate([p[0] for p in parts]),
            spectrum_freq=freq, spectrum=np.concatenate([p[1] for p in parts]),
            points=np.concatenate([p[2] for p in parts]), period=np.concatenate([p[3] for p in parts]))
    return out


class _BarQueue:
    def __init__(self, bar: Any) -> None:
        self.bar = bar

    def put(self, n: int) -> None:
        self.bar.update(n)


def _run_parallel(params, tasks, transient, record, substeps, ft, n_jobs, bar):  # noqa: ANN001, ANN202
    import multiprocessing as mp
    import threading

    from joblib import Parallel, delayed

    manager = mp.Manager() if bar is not None else None
    queue = manager.Queue() if manager is not None else None
    stop = threading.Event()

    def drain() -> None:
        while not stop.is_set() or not queue.empty():
            try:
                bar.update(queue.get(timeout=0.1))
            except Exception:  # queue.Empty
                pass

    thread = None
    if queue is not None:
        thread = threading.Thread(target=drain, daemon=True)
        thread.start()
    try:
        results = Parallel(n_jobs=n_jobs)(
            delayed(_sweep_chunk)(params, c, transient, record, substeps, ft, queue) for _, c in tasks)
    finally:
        stop.set()
        if thread is not None:
            thread.join()
        if manager is not None:
            manager.shutdown()
    return results


# -- figures ----------------------------------------------------------------------------------------
def _pyplot():  # noqa: ANN202
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def te_history(system: GearSystem, x: np.ndarray, step: int, n_periods: int) -> tuple[np.ndarray, np.ndarray]:
    """Time (mesh periods) and dynamic TE (static deflections) at the 20 samples per mesh period."""
    from .dynamics import transmission_error

    _, rec, _, status = system.run(x, n_periods * system.samples_per_mesh, step=step)
    if status != STATUS_OK:
        raise RuntimeError(f"motion diverged at Omega={system.omega}")
    k = np.arange(1, rec.shape[0] + 1)
    s = (k % system.samples_per_mesh) / system.samples_per_mesh
    y = transmission_error(rec, s, system.p) / system.params.static_deflection
    return k / system.samples_per_mesh, y


def plot_state(res: Classification, data: dict[str, Any], path: str | Path) -> None:
    """Time history, TE spectrum, Poincare section and Poincare-sequence spectrum of one state."""
    plt = _pyplot()
    system, z = data["system"], data["z"]
    t, y = te_history(system, data["state"], data["step"], 512)
    fig, ax = plt.subplots(2, 2, figsize=(9, 6.2))
    n_show = 30 * system.samples_per_mesh
    ax[0, 0].plot(t[-n_show:] - t[-n_show], y[-n_show:], lw=0.8)
    ax[0, 0].set(xlabel="time (mesh periods)", ylabel="dynamic TE $Y/\\delta_{st}$", title="time history")
    w = np.hanning(len(y))
    amp = np.abs(np.fft.rfft((y - y.mean()) * w)) * 2 / w.sum()
    f = np.fft.rfftfreq(len(y), d=1.0 / system.samples_per_mesh)
    keep = f <= 4.0
    ax[0, 1].semilogy(f[keep], np.maximum(amp[keep], 1e-8), lw=0.8)
    ax[0, 1].set(xlabel="frequency / mesh frequency", ylabel="TE amplitude", title="TE spectrum",
                 ylim=(1e-6, None))
    ax[1, 0].plot(z[:, 0], z[:, 7], ".", ms=1.5, rasterized=True)
    ax[1, 0].set(xlabel="$Y/\\delta_{st}$ at $s=0$", ylabel="$\\dot Y/(\\delta_{st}\\omega_n)$",
                 title=f"Poincare section ({len(z)} points)")
    fq, pw = sequence_spectrum(z[:, 0])
    ax[1, 1].semilogy(fq, np.maximum(pw / max(pw.max(), 1e-300), 1e-16), lw=0.8)
    ax[1, 1].set(xlabel="frequency (cycles per mesh period)", ylabel="relative power",
                 title="Poincare-sequence spectrum", ylim=(1e-12, 2))
    lam = res.lyapunov
    fig.suptitle(f"$\\Omega$ = {res.omega:.2f}: {res.state}   ($\\lambda$ = {lam:+.3f}/mesh period, "
                 f"0-1 K = {res.zero_one_k:.2f}, points {res.points_half}/{res.points_full})", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plot_bifurcation(results: dict[str, BifurcationResult], path: str | Path,
                     marks: tuple[float, ...] = (0.52, 1.05, 2.49)) -> None:
    """Poincare points of the TE against Omega, one colour per sweep direction."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    colours = {"up": "tab:blue", "down": "tab:red"}
    for d, r in results.items():
        om = np.repeat(r.omegas, r.poincare_te.shape[1])
        ax.plot(om, r.poincare_te.ravel(), ",", color=colours[d], alpha=0.6, rasterized=True)
    for m in marks:
        ax.axvline(m, color="0.5", lw=0.6, ls="--")
    ax.set(xlabel="excitation frequency $\\Omega$", ylabel="$Y/\\delta_{st}$ at the Poincare section",
           title="Bifurcation diagram (dashed: the standard frequencies 0.52, 1.05, 2.49)")
    from matplotlib.lines import Line2D

    ax.legend(handles=[Line2D([], [], ls="", marker="o", ms=4, color=colours[d], label=f"sweep {d}")
                       for d in results], loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_waterfall(results: dict[str, BifurcationResult], path: str | Path, f_max: float = 3.0) -> None:
    """TE amplitude spectrum against Omega as a log-colour map, one panel per sweep direction."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(results), 1, figsize=(8, 1.6 + 2.2 * len(results)), squeeze=False,
                             sharex=True)
    for ax, r in zip(axes[:, 0], results.values(), strict=True):
        order = np.argsort(r.omegas)
        keep = r.spectrum_freq <= f_max
        amp = np.nan_to_num(r.spectrum[order][:, keep], nan=1e-9)
        m = amp.shape[1] // 4 * 4  # max over groups of 4 bins: fewer pixels, lines kept (small PNG)
        amp = amp[:, :m].reshape(amp.shape[0], -1, 4).max(axis=2)
        spec = np.log10(np.maximum(amp, 1e-6))
        om = r.omegas[order]
        h = float(np.median(np.diff(om))) if len(om) > 1 else 0.01
        im = ax.imshow(spec.T, origin="lower", aspect="auto", cmap="magma", vmin=-5,
                       extent=(om[0] - h / 2, om[-1] + h / 2, 0.0, r.spectrum_freq[keep][m - 1]),
                       interpolation="nearest")
        fig.colorbar(im, ax=ax, label="log10 TE amp. / $\\delta_{st}$")
        ax.set(ylabel="freq. / mesh freq.", title=f"TE spectrum waterfall (sweep {r.direction})")
    axes[-1, 0].set_xlabel("excitation frequency $\\Omega$")
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)
