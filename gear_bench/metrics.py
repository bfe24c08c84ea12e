"""Every metric of the benchmark, defined once (``../shared/design/BENCHMARK.md``).

Signals of an episode (``EpisodeRecord`` of :func:`controllers.run_episode`):

- ``e``: the error signal, the first sensor (``y1`` by default: the paper's dimensionless
  ``q2 = y1 / b_c``, the pinion-bearing displacement about its loaded rest position), as
  the controller saw it (observation units ``b_c``; equal to the true signal without
  sensor noise). ``e_all``: all ``K`` sensors pooled.
- ``dte``: the dynamic transmission error ``Y`` (m), from the recorded states with
  :func:`gear_env.dynamics.transmission_error`.
- ``mesh_force``: the total dynamic mesh force ``F_m1 + F_m2`` (N), from
  :func:`gear_env.dynamics.mesh_force`.
- ``forces``: the applied (clipped) actuator forces (N).

Two variants of every RMS are kept and labelled: **AC** = mean removed over the window
(the vibration a gear engineer measures with an accelerometer or a high-passed probe) and
**full** = the signal about its reference (the loaded rest position for the sensors, zero
for the transmission error and the mesh force, so "full" includes the static deflection
and the mean mesh force: it shows a controller that shifts the mean).

Windows: the **final window** is the last ``final_fraction`` of the requested episode
(``EpisodeSpec.final_window_samples``); the **groups** are ``n_groups`` (40) equal,
consecutive parts of the whole controlled episode (the paper's Figs. 12-13), each with
its own mean removed (AC) or not (full).

Spectra: the one-sided amplitude spectrum of the final window, mean removed, Hann
window, amplitude-corrected (a sine of amplitude ``A`` on a bin reads ``A``). Sampling is
tachometer-synchronous and the window holds a whole number of mesh periods, so mesh
order ``h`` sits exactly on bin ``h * periods_in_window``; the axis is in mesh orders (the
paper's FFT panels). "Off-harmonic" content = the spectrum without the DC and mesh-harmonic
bins (+-2 bins, the Hann main lobe): the sidebands of quasi-periodic and chaotic motion.

Per-episode numbers come in two kinds: :func:`episode_stats` gives absolute values of
one episode; :func:`compare` turns a controlled episode's stats and those of its
uncontrolled reference (same episode, controller ``"none"``) into the dB changes of the
results table. :data:`METRICS` documents every column.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["METRICS", "episode_stats", "episode_arrays", "compare", "group_rms", "convergence_index",
           "amplitude_spectrum", "db", "UNSTABLE_GROWTH_DB", "CONVERGENCE_BAND_DB"]

CONVERGENCE_BAND_DB = 1.0  # convergence: group RMS stays within this band of its final value
UNSTABLE_GROWTH_DB = 6.0  # instability: the last group's RMS this far above the episode's lowest group
SIDE_BINS = 2  # Hann main lobe half-width around a harmonic / DC bin

# column -> (variant, unit, definition); the report renders this table.
METRICS: dict[str, tuple[str, str, str]] = {
    "rms_reduction_db": ("AC", "dB", "20 log10(rms(e) / rms(e_ref)) over the final window, first sensor "
                                     "(paper's q2); negative is better"),
    "rms_reduction_full_db": ("full", "dB", "the same with the full signal about the loaded rest position"),
    "rms_reduction_all_sensors_db": ("AC", "dB", "the same over all error sensors pooled"),
    "peak_reduction_db": ("AC", "dB", "change of the largest final-window spectrum peak (DC excluded)"),
    "harmonic{h}_reduction_db": ("AC", "dB", "change of the spectrum at mesh order h (h = 1..3)"),
    "off_harmonic_change_db": ("AC", "dB", "change of the off-harmonic (sideband) spectrum content"),
    "dte_rms_change_db": ("AC", "dB", "RMS change of the dynamic transmission error, final window"),
    "dte_rms_change_full_db": ("full", "dB", "the same with the full transmission error"),
    "mesh_force_rms_change_db": ("AC", "dB", "RMS change of the dynamic mesh force, final window"),
    "mesh_force_rms_change_full_db": ("full", "dB", "the same with the full mesh force (incl. mean load)"),
    "convergence_periods": ("AC", "mesh periods", "first time after which the 40-group RMS stays within "
                                                  "1 dB of its final value"),
    "convergence_s": ("AC", "s", "the same in seconds"),
    "late_growth_db": ("AC", "dB", "last group's RMS over the lowest group's RMS; > 6 dB = unstable"),
    "unstable": ("-", "-", "diverged, or the controller reports its filter diverged, or late_growth_db > 6 dB "
                           "(the filter helps first, then blows up)"),
    "controller_diverged": ("-", "-", "the controller's own divergence flag (its filter blew up and stopped)"),
    "control_rms": ("full", "N", "RMS actuator force over the final window, all actuators pooled"),
    "control_peak": ("full", "N", "largest |force| in the episode"),
    "saturation_fraction": ("-", "-", "share of (sample, actuator) pairs at the force limit"),
    "diverged": ("-", "-", "the episode ended early: the response left the physical range"),
    "rms": ("AC", "b_c", "absolute RMS of e over the final window"),
    "rms_full": ("full", "b_c", "absolute RMS of e about the rest position over the final window"),
    "group_rms": ("AC", "b_c", "RMS of e in each of the 40 groups (results.json)"),
    "wall_s": ("-", "s", "wall time of the episode (reset + control loop)"),
    "samples_per_s": ("-", "1/s", "control samples per second of wall time"),
    "prepare_wall_s": ("-", "s", "wall time of building the controller and its prepare (identification)"),
    "prepare_cost_*": ("-", "-", "the cost the controller's prepare(env, seed) reported (samples, injected "
                                 "force RMS N, ...)"),
}


def db(ratio_num: float, ratio_den: float) -> float:
    """``20 log10(num / den)``; NaN when either is not a positive finite number."""
    if not (np.isfinite(ratio_num) and np.isfinite(ratio_den)) or ratio_num <= 0 or ratio_den <= 0:
        return math.nan
    return float(20.0 * math.log10(ratio_num / ratio_den))


def _rms(x: np.ndarray, ac: bool) -> float:
    if x.size == 0:
        return math.nan
    x = np.asarray(x, dtype=np.float64)
    if ac:
        x = x - x.mean(axis=0)
    return float(np.sqrt(np.mean(x * x)))


def group_rms(x: np.ndarray, n_groups: int, n_requested: int, ac: bool = True) -> np.ndarray:
    """RMS of each of ``n_groups`` equal groups of an ``n_requested``-sample episode.

    The last group takes the remainder; groups the episode never reached (it diverged)
    are NaN, and a partly reached group is computed from the samples it has.
    """
    size = n_requested // n_groups
    out = np.full(n_groups, np.nan)
    for g in range(n_groups):
        lo = g * size
        hi = n_requested if g == n_groups - 1 else lo + size
        seg = x[lo:min(hi, x.shape[0])]
        if seg.shape[0] > 0:
            out[g] = _rms(seg, ac)
    return out


def convergence_index(groups: np.ndarray, band_db: float = CONVERGENCE_BAND_DB) -> int | None:
    """First group index after which every group RMS stays within ``band_db`` of the last one.

    ``None`` when the last group is not finite (the episode diverged).
    """
    g = np.asarray(groups, dtype=np.float64)
    if g.size == 0 or not np.isfinite(g[-1]) or g[-1] <= 0:
        return None
    with np.errstate(divide="ignore", invalid="ignore"):
        dev = np.abs(20.0 * np.log10(np.maximum(g, 1e-300) / g[-1]))
    outside = np.nonzero(~(dev <= band_db))[0]
    return 0 if outside.size == 0 else int(outside[-1]) + 1


def amplitude_spectrum(x: np.ndarray, samples_per_mesh: int) -> tuple[np.ndarray, np.ndarray]:
    """``(orders, amplitude)`` of ``x`` (mean removed, Hann window, amplitude-corrected)."""
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[0]
    w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)  # periodic Hann: exact on the bins
    spec = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    orders = np.fft.rfftfreq(n, d=1.0 / samples_per_mesh)  # cycles per mesh period = mesh order
    return orders, spec


def _spectrum_stats(x: np.ndarray, samples_per_mesh: int, n_harmonics: int) -> dict[str, float]:
    orders, a = amplitude_spectrum(x, samples_per_mesh)
    periods = x.shape[0] / samples_per_mesh
    out: dict[str, float] = {}
    masked = np.zeros(a.shape[0], dtype=bool)
    masked[:SIDE_BINS + 1] = True
    for h in range(1, n_harmonics + 1):
        k = int(round(h * periods))
        if k < a.shape[0]:
            out[f"harmonic{h}_amplitude"] = float(a[k])
            masked[max(0, k - SIDE_BINS):k + SIDE_BINS + 1] = True
        else:
            out[f"harmonic{h}_amplitude"] = math.nan
    rest = a[1:]
    out["peak_amplitude"] = float(rest.max()) if rest.size else math.nan
    out["peak_order"] = float(orders[1 + int(np.argmax(rest))]) if rest.size else math.nan
    off = a[~masked]
    out["off_harmonic_rms"] = float(np.sqrt(np.sum(off * off) / 2.0)) if off.size else math.nan
    return out


N_HARMONICS = 3


def _signals(rec, env) -> dict[str, np.ndarray]:
    from gear_env.dynamics import mesh_force, transmission_error

    p = env.unwrapped.system.p
    obs = np.asarray(rec.observations, dtype=np.float64)
    n = rec.n_done
    if n:
        dte = transmission_error(rec.states, rec.phases, p)
        mf = mesh_force(rec.states, rec.phases, p)
    else:
        dte = mf = np.zeros(0)
    return {"e": obs[:, 0] if n else np.zeros(0), "e_all": obs, "dte": np.asarray(dte),
            "mesh_force": np.asarray(mf), "forces": np.asarray(rec.forces, dtype=np.float64)}


def episode_stats(rec, env, spec) -> dict[str, Any]:
    """Absolute numbers of one episode (no reference needed); NaN where the episode is too short."""
    sig = _signals(rec, env)
    n_req, n = spec.n_samples, rec.n_done
    complete = (n == n_req) and not rec.diverged
    win = spec.final_window_samples
    lo = n_req - win
    out: dict[str, Any] = {"n_done": n, "n_requested": n_req, "diverged": bool(rec.diverged)}
    nan_keys = ["rms", "rms_full", "rms_all_sensors", "dte_rms", "dte_rms_full", "mesh_force_rms",
                "mesh_force_rms_full", "control_rms"]
    if complete:
        e = sig["e"][lo:]
        out["rms"] = _rms(e, True)
        out["rms_full"] = _rms(e, False)
        out["rms_all_sensors"] = _rms(sig["e_all"][lo:], True)  # each sensor's own mean removed
        out["dte_rms"] = _rms(sig["dte"][lo:], True)
        out["dte_rms_full"] = _rms(sig["dte"][lo:], False)
        out["mesh_force_rms"] = _rms(sig["mesh_force"][lo:], True)
        out["mesh_force_rms_full"] = _rms(sig["mesh_force"][lo:], False)
        out["control_rms"] = _rms(sig["forces"][lo:], False)
        out.update(_spectrum_stats(e, spec.samples_per_mesh, N_HARMONICS))
    else:
        for k in nan_keys:
            out[k] = math.nan
        out.update({f"harmonic{h}_amplitude": math.nan for h in range(1, N_HARMONICS + 1)})
        out.update(peak_amplitude=math.nan, peak_order=math.nan, off_harmonic_rms=math.nan)
    groups = group_rms(sig["e"], spec.n_groups, n_req, ac=True)
    out["group_rms"] = [float(v) for v in groups]
    out["group_rms_full"] = [float(v) for v in group_rms(sig["e"], spec.n_groups, n_req, ac=False)]
    gi = convergence_index(groups) if complete else None
    if gi is None:
        out["convergence_periods"] = out["convergence_s"] = math.nan
    else:
        samples = gi * spec.group_samples
        out["convergence_periods"] = samples / spec.samples_per_mesh
        out["convergence_s"] = samples * env.unwrapped.sample_time
    finite = groups[np.isfinite(groups)]
    out["late_growth_db"] = db(groups[-1], finite.min()) if complete and finite.size else math.nan
    out["unstable"] = bool(rec.diverged or (np.isfinite(out["late_growth_db"])
                                            and out["late_growth_db"] > UNSTABLE_GROWTH_DB))
    f = sig["forces"]
    out["control_peak"] = float(np.abs(f).max()) if f.size else 0.0
    out["control_rms_episode"] = _rms(f, False) if f.size else 0.0
    out["saturation_fraction"] = float(np.mean(np.abs(f) >= spec.force_limit * (1.0 - 1e-9))) if f.size else 0.0
    return out


def episode_arrays(rec, env) -> dict[str, np.ndarray]:
    """The time histories the report plots (float32): e (b_c), dte (um), mesh force (N), forces (N)."""
    sig = _signals(rec, env)
    return {"e": sig["e"].astype(np.float32), "e_all": sig["e_all"].astype(np.float32),
            "dte_um": (sig["dte"] * 1e6).astype(np.float32), "mesh_force": sig["mesh_force"].astype(np.float32),
            "forces": sig["forces"].astype(np.float32), "phases": np.asarray(rec.phases, dtype=np.float32)}


def compare(stats: dict[str, Any], ref: dict[str, Any]) -> dict[str, float]:
    """The dB changes of a controlled episode against its uncontrolled reference (see :data:`METRICS`)."""
    pairs = {
        "rms_reduction_db": "rms",
        "rms_reduction_full_db": "rms_full",
        "rms_reduction_all_sensors_db": "rms_all_sensors",
        "peak_reduction_db": "peak_amplitude",
        "off_harmonic_change_db": "off_harmonic_rms",
        "dte_rms_change_db": "dte_rms",
        "dte_rms_change_full_db": "dte_rms_full",
        "mesh_force_rms_change_db": "mesh_force_rms",
        "mesh_force_rms_change_full_db": "mesh_force_rms_full",
    }
    for h in range(1, N_HARMONICS + 1):
        pairs[f"harmonic{h}_reduction_db"] = f"harmonic{h}_amplitude"
    return {name: db(_num(stats.get(k)), _num(ref.get(k))) for name, k in pairs.items()}


def _num(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan
