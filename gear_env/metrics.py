"""Signal metrics of an episode, each defined once (plain numpy on arrays).

Every number the project reports about how strong a signal is, and how much a controller
changed it, comes from this module: the benchmark (:mod:`gear_bench.core.metrics`), the RL
evaluation (:mod:`controllers.rl.evaluate`) and the scripts in ``benchmarks/`` call these
functions and recompute none of them. Arrays hold time along axis 0 and, for several
channels (sensors, actuators), one channel per column.

**RMS.** :func:`rms` pools all channels: the root of the mean over samples *and* channels.
*AC* (``ac=True``) removes each channel's own mean over the samples first (the vibration an
accelerometer or a high-passed probe measures); *full* (``ac=False``) keeps it (the signal
about its reference: the loaded rest position for the sensors, zero for forces and the
transmission error). :func:`rms_per_channel` gives one RMS per channel.

**Change in dB.** :func:`db` is ``20 log10(num / den)`` (NaN unless both are positive and
finite); :func:`rms_change_db` is ``db(rms(controlled), rms(reference))``: negative means the
controlled signal is quieter than its reference (the same episode with zero force).

**Which samples.** :func:`final_window` takes the last ``window`` samples of an episode of
``n_requested`` samples (empty when the episode stopped before the window ended).

**Which sensors.** The observation's first ``K`` columns are the error sensors:

- :func:`first_sensor_rms_change_db`: the first sensor only (``y1`` by default, the paper's
  dimensionless ``q2``); the benchmark's ``rms_reduction_db`` column;
- :func:`all_sensors_rms_change_db`: all sensors pooled (what the env's reward penalises);
  the benchmark's ``rms_reduction_all_sensors_db``. A *sum* of squares over the sensors
  instead of their mean scales both RMS values by ``sqrt(K)`` and gives the same dB;
- :func:`per_sensor_rms_change_db`: one change per sensor.

**Over the episode.** :func:`group_rms` splits an episode into equal consecutive groups (the
paper's 40-group RMS, Figs. 12-13); :func:`convergence_index` is the first group after which
the group RMS stays within a band of its final value. :func:`window_rms` is the RMS of
consecutive windows of a fixed length (a time-varying episode's level against time);
:func:`db_per_window` their change against a reference, window by window; and
:func:`reconvergence_windows` counts the windows after a change in operation (speed, load,
plant) until the window RMS stays within a band of its new steady value.

**Spectrum.** :func:`amplitude_spectrum` is the one-sided amplitude spectrum (mean removed,
Hann window, amplitude-corrected, axis in mesh orders); :func:`mesh_spectrum_stats` reads the
mesh harmonics, the largest peak and the off-harmonic (sideband) content from it.

>>> t = np.arange(2000)
>>> quiet, loud = np.sin(t), 10 * np.sin(t)
>>> round(rms_change_db(quiet, loud), 6)
-20.0
>>> obs = np.column_stack([loud, quiet]) + 5.0  # two sensors about a rest position at 5
>>> round(first_sensor_rms_change_db(obs, obs, window=500), 6)
0.0
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "rms",
    "rms_per_channel",
    "db",
    "rms_change_db",
    "final_window",
    "first_sensor_rms_change_db",
    "all_sensors_rms_change_db",
    "per_sensor_rms_change_db",
    "group_rms",
    "convergence_index",
    "window_rms",
    "db_per_window",
    "reconvergence_windows",
    "amplitude_spectrum",
    "mesh_spectrum_stats",
    "CONVERGENCE_BAND_DB",
    "SIDE_BINS",
]

CONVERGENCE_BAND_DB = 1.0  # convergence: group RMS stays within this band of its final value
SIDE_BINS = 2  # Hann main lobe half-width around a harmonic / DC bin


def _ac(x: np.ndarray, ac: bool) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    return x - x.mean(axis=0) if ac else x


def rms(x: np.ndarray, ac: bool = True) -> float:
    """RMS over all samples and channels of ``x``; ``ac`` removes each channel's mean first. NaN if empty."""
    x = np.asarray(x)
    if x.size == 0:
        return math.nan
    x = _ac(x, ac)
    return float(np.sqrt(np.mean(x * x)))


def rms_per_channel(x: np.ndarray, ac: bool = True) -> np.ndarray:
    """:func:`rms` of each column of a ``(samples, channels)`` array (NaN for an empty one)."""
    x = np.asarray(x)
    return np.array([rms(x[:, k], ac) for k in range(x.shape[1])])


def db(num: float, den: float) -> float:
    """``20 log10(num / den)``; NaN when either is not a positive finite number."""
    if not (np.isfinite(num) and np.isfinite(den)) or num <= 0 or den <= 0:
        return math.nan
    return float(20.0 * math.log10(num / den))


def rms_change_db(controlled: np.ndarray, reference: np.ndarray, ac: bool = True) -> float:
    """``db(rms(controlled), rms(reference))``: the RMS change (all channels pooled); negative is quieter."""
    return db(rms(controlled, ac), rms(reference, ac))


def final_window(x: np.ndarray, window: int, n_requested: int | None = None) -> np.ndarray:
    """The last ``window`` samples of an episode of ``n_requested`` samples (default: ``len(x)``).

    When the episode stopped early (``len(x) < n_requested``), the part of the window it
    reached is returned (possibly empty); callers that need a complete window check the length.
    """
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError(f"window = {window!r} is invalid: it must be an integer >= 1")
    x = np.asarray(x)
    n = x.shape[0] if n_requested is None else int(n_requested)
    if window > n:
        raise ValueError(f"window = {window} is longer than the episode ({n} samples)")
    return x[n - window : n]


def first_sensor_rms_change_db(observations: np.ndarray, reference: np.ndarray, window: int, ac: bool = True) -> float:
    """RMS change (dB) of the first sensor (column 0) over the final ``window`` samples."""
    return rms_change_db(final_window(observations, window)[:, 0], final_window(reference, window)[:, 0], ac)


def all_sensors_rms_change_db(observations: np.ndarray, reference: np.ndarray, window: int, ac: bool = True) -> float:
    """RMS change (dB) of all sensors pooled (each its own mean removed when ``ac``), final ``window``."""
    return rms_change_db(final_window(observations, window), final_window(reference, window), ac)


def per_sensor_rms_change_db(
    observations: np.ndarray, reference: np.ndarray, window: int, ac: bool = True
) -> list[float]:
    """RMS change (dB) of each sensor over the final ``window`` samples."""
    c = rms_per_channel(final_window(observations, window), ac)
    r = rms_per_channel(final_window(reference, window), ac)
    return [db(a, b) for a, b in zip(c, r, strict=True)]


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
        seg = x[lo : min(hi, x.shape[0])]
        if seg.shape[0] > 0:
            out[g] = rms(seg, ac)
    return out


def convergence_index(groups: np.ndarray, band_db: float = CONVERGENCE_BAND_DB) -> int | None:
    """First group index after which every group RMS stays within ``band_db`` of the last one.

    ``None`` when the last group is not finite (the episode diverged).
    """
    g = np.asarray(groups, dtype=np.float64)
    if g.size == 0 or not np.isfinite(g[-1]) or g[-1] <= 0:
        return None
    return _settled_after(g, g[-1], band_db)


def _settled_after(g: np.ndarray, steady: float, band_db: float) -> int:
    """The count of leading entries of ``g`` up to its last one outside ``band_db`` of ``steady`` (0: none)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        dev = np.abs(20.0 * np.log10(np.maximum(g, 1e-300) / steady))
    outside = np.nonzero(~(dev <= band_db))[0]
    return 0 if outside.size == 0 else int(outside[-1]) + 1


def window_rms(x: np.ndarray, window: int, ac: bool = True) -> np.ndarray:
    """RMS of each consecutive ``window``-sample window of ``x`` (all channels pooled).

    ``len(x) // window`` values; a last partial window is left out.

    >>> window_rms(np.r_[np.ones(4), 3 * np.ones(4)], 4, ac=False).tolist()
    [1.0, 3.0]
    """
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError(f"window = {window!r} is invalid: it must be an integer >= 1")
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[0] // window
    return group_rms(x[: n * window], n, n * window, ac) if n else np.zeros(0)


def db_per_window(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """:func:`db` of two equally long arrays of window RMS values, window by window."""
    num, den = np.asarray(num, dtype=np.float64), np.asarray(den, dtype=np.float64)
    if num.shape != den.shape:
        raise ValueError(f"the window arrays differ in shape: {num.shape} and {den.shape}")
    return np.array([db(a, b) for a, b in zip(num.ravel(), den.ravel(), strict=True)]).reshape(num.shape)


def reconvergence_windows(
    windows: np.ndarray, start: int, stop: int | None = None, band_db: float = CONVERGENCE_BAND_DB
) -> int | None:
    """Windows after a change until the window RMS stays within ``band_db`` of its new steady value.

    ``windows``: window RMS values (:func:`window_rms`); the change happens at the start of
    window ``start``, and the operation stays as it is until window ``stop`` (default: the
    end). The *new steady value* is the RMS over the last half of ``windows[start:stop]``;
    the result ``k`` is the smallest count such that every window from ``start + k`` to
    ``stop - 1`` lies within the band (0: never left it). ``None`` when the segment holds a
    non-finite window (the episode diverged) or fewer than two windows.

    >>> reconvergence_windows(np.array([1.0, 1, 5, 3, 2, 2, 2, 2]), start=2)
    2
    """
    g = np.asarray(windows, dtype=np.float64)
    stop = g.shape[0] if stop is None else int(stop)
    seg = g[int(start) : stop]
    if seg.shape[0] < 2 or not np.all(np.isfinite(seg)) or np.any(seg <= 0):
        return None
    tail = seg[seg.shape[0] // 2 :]
    return _settled_after(seg, float(np.sqrt(np.mean(tail * tail))), band_db)


def amplitude_spectrum(x: np.ndarray, samples_per_mesh: float) -> tuple[np.ndarray, np.ndarray]:
    """``(orders, amplitude)`` of ``x`` (mean removed, Hann window, amplitude-corrected).

    ``samples_per_mesh``: the samples per mesh period of ``x``'s sampling, the tachometer-synchronous
    count or, at a fixed sample rate, ``sample_rate / f_mesh`` (fractional;
    ``gear_bench.core.episodes.EpisodeSpec.samples_per_mesh_period`` gives either). The axis is in
    mesh orders (cycles per mesh period); for a window of whole mesh periods, order ``h`` sits on bin
    ``h * periods``.
    """
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[0]
    w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)  # periodic Hann: exact on the bins
    spec = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    orders = np.fft.rfftfreq(n, d=1.0 / samples_per_mesh)  # cycles per mesh period = mesh order
    return orders, spec


def mesh_spectrum_stats(x: np.ndarray, samples_per_mesh: float, n_harmonics: int) -> dict[str, float]:
    """Amplitudes at mesh orders ``1..n_harmonics``, the largest peak, and the off-harmonic RMS.

    Off-harmonic content is the spectrum without the DC and mesh-harmonic bins (each with
    :data:`SIDE_BINS` bins either side, the Hann main lobe): the sidebands of quasi-periodic
    and chaotic motion.
    """
    orders, a = amplitude_spectrum(x, samples_per_mesh)
    periods = x.shape[0] / samples_per_mesh
    out: dict[str, float] = {}
    masked = np.zeros(a.shape[0], dtype=bool)
    masked[: SIDE_BINS + 1] = True
    for h in range(1, n_harmonics + 1):
        k = int(round(h * periods))
        if k < a.shape[0]:
            out[f"harmonic{h}_amplitude"] = float(a[k])
            masked[max(0, k - SIDE_BINS) : k + SIDE_BINS + 1] = True
        else:
            out[f"harmonic{h}_amplitude"] = math.nan
    rest = a[1:]
    out["peak_amplitude"] = float(rest.max()) if rest.size else math.nan
    out["peak_order"] = float(orders[1 + int(np.argmax(rest))]) if rest.size else math.nan
    off = a[~masked]
    out["off_harmonic_rms"] = float(np.sqrt(np.sum(off * off) / 2.0)) if off.size else math.nan
    return out
