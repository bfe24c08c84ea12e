"""The numbers of one scenario run against its uncontrolled reference (``scenarios.csv``).

The signal metrics are :mod:`gear_env.metrics`' (``group_rms``, ``window_rms``,
``db_per_window``, ``reconvergence_windows``); this module applies them to a scenario run's
stored signals and names the columns (:data:`SCENARIO_METRICS`).

**The scored signal** is the rig's (:data:`SCORES`, :func:`score_signal`): on the paper rig ``e``, the
first error sensor ``y1`` as the controller saw it (the paper's score); on the realistic rig the true
housing acceleration at the bearings (``housing_acc``: x1, y1, x2, y2 pooled, each direction's own mean
removed, no sensor noise), the signal :mod:`gear_bench.core.metrics` scores that rig on
(``housing_acc_rms_change_db``), not the noisy accelerometer the filters adapt on. The dynamic transmission
error (``dte_um``) is scored on both.

**Windows.** The episode is cut into ``n_groups`` (40) equal consecutive groups, the paper's
40-group RMS; in each the AC RMS (the group's own mean removed) of the controlled run is
compared with the uncontrolled run's group at the same time (same scenario, case and seed):
``error_group_db`` / ``te_group_db``. A run-up then reads as the change at each speed.

**Re-convergence.** After each step change (load, bearing, crack), windows of the
scenario's ``window_periods`` mesh periods (5; 27 = one pinion revolution for the cracked
tooth) of the controlled error; the re-convergence time is the mesh periods from the
change until every window up to the next change (or the end) is within 1 dB of the new
steady value (the RMS over the last half of those windows):
:func:`gear_env.metrics.reconvergence_windows` times the window length. At a fixed sample rate (the
realistic rig; the step changes are at constant speed) a window is the whole number of samples nearest
to its mesh periods.

**Mesh orders.** On each group also the mesh-order lines 1-3 of the scored signal (:data:`ORDERS`):
their amplitudes fitted by least squares against the recorded mesh phase of the group's samples (order
tracking: :func:`gear_env.demand.mesh_order_amplitudes` on the unwrapped phase, the fit
:mod:`gear_bench.core.metrics` scores the standard episodes' whine with, ``housing_acc_orders``), the lines'
RMS pooled over the channels and summed over the orders, and its change against the uncontrolled group:
``orders_group_db``. The fit needs no resampling, so a line near the Nyquist frequency (order 3 at 2.6 on the
100 kHz rig is at 47 kHz) keeps its amplitude. ``group_speed`` is the group's mean speed ``Omega`` (the speed
schedule at each sample's elapsed mesh periods, averaged over the group's samples).

**Actuator authority.** On the realistic rig ``orders_authority_*`` are the same over the groups whose mean
speed lies below :data:`AUTHORITY_OMEGA`, the speeds at which the rig's piezo amplifier can move the housing.

**Samples.** The episode's sample count, groups and final window are those of its
:class:`~gear_bench.core.episodes.EpisodeSpec` (at a fixed rate under a speed ramp the groups are equal
in time, not in mesh periods).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gear_bench.core.episodes import EpisodeSpec
from gear_env.demand import mesh_order_amplitudes
from gear_env.metrics import (
    CONVERGENCE_BAND_DB,
    db,
    db_per_window,
    final_window,
    group_rms,
    reconvergence_windows,
    rms,
    window_rms,
)

__all__ = [
    "SCENARIO_METRICS",
    "SCORES",
    "scenario_numbers",
    "mesh_periods",
    "reconvergence_periods",
    "group_changes",
    "score_signal",
    "ORDERS",
    "AUTHORITY_OMEGA",
    "order_group_rms",
    "speed_profile",
    "group_speeds",
    "authority_summary",
]

# rig -> (the scored signal's array in the stored signals, what it is, its unit)
SCORES: dict[str, tuple[str, str, str]] = {
    "paper": ("e", "y1 (first sensor)", "b_c"),
    "realistic": ("housing_acc", "housing acceleration", "m/s^2"),
}

ORDERS = (1, 2, 3)  # the mesh orders of the whine (gear_bench.core.metrics.N_HARMONICS on the standard episodes)
# Omega below which the realistic rig's piezo stack on its PD200 amplifier (1.2e7 N/s) has authority over the
# housing: benchmarks/results/sizing/sizing.md, where that actuator takes 12-16 dB off the housing at 0.52 and
# -10 dB at 1.05 takes 3-10 times its slew rate (at 1.05 no harmonic force within 1.2e7 N/s moves the housing
# by more than 0.6 dB); the sizing grid has no speed between 0.52 and 1.05, so the limit is put at 1.0
AUTHORITY_OMEGA = 1.0

# column -> (unit, definition)
SCENARIO_METRICS: dict[str, tuple[str, str]] = {
    "error_change_db": (
        "dB",
        "mean over the 40 groups of the group RMS change of the rig's scored signal (AC) vs uncontrolled: "
        "y1 (the first sensor) on the paper rig, the housing acceleration (4 directions) on the realistic rig",
    ),
    "error_worst_group_db": ("dB", "the largest (worst) group error-RMS change vs uncontrolled"),
    "error_change_total_db": ("dB", "error-RMS change over the whole episode vs uncontrolled"),
    "orders_change_db": (
        "dB",
        "mean over the 40 groups of the change of the scored signal's mesh-order lines 1-3 (fitted against the "
        "recorded mesh phase, lines' RMS summed) vs uncontrolled: the housing acceleration's whine on the "
        "realistic rig, y1's on the paper rig",
    ),
    "orders_worst_group_db": ("dB", "the largest (worst) group change of the mesh-order lines 1-3"),
    "orders_authority_change_db": (
        "dB",
        f"realistic rig: the mean of the groups' mesh-order change over the groups whose mean speed is below "
        f"Omega {AUTHORITY_OMEGA:g}, where the rig's actuator has authority (benchmarks/results/sizing)",
    ),
    "orders_authority_worst_db": ("dB", "realistic rig: the largest of those groups' mesh-order changes"),
    "group_speed": ("-", "mean speed Omega of each group (scenarios.json)"),
    "te_change_db": ("dB", "mean over the 40 groups of the transmission-error RMS change vs uncontrolled"),
    "te_worst_group_db": ("dB", "the largest group transmission-error RMS change vs uncontrolled"),
    "reconvergence_periods_<i>": (
        "mesh periods",
        f"after change i: until every window is within {CONVERGENCE_BAND_DB:g} dB of its new steady value",
    ),
    "final_error_rms": ("b_c or m/s^2", "scored signal's RMS (AC) over the final window (last 25 %)"),
    "saturation_fraction": ("-", "share of (sample, actuator) pairs at the force limit"),
    "control_rms_episode": ("N", "RMS actuator force over the episode"),
    "diverged": ("-", "the plant diverged (the episode ended early)"),
    "controller_diverged": ("-", "the controller's divergence guard stopped its filter"),
}


def group_changes(ctl: np.ndarray, ref: np.ndarray, n_groups: int, n_requested: int) -> np.ndarray:
    """dB change of each group's AC RMS of ``ctl`` against ``ref`` (NaN where a run ended early)."""
    return db_per_window(group_rms(ctl, n_groups, n_requested), group_rms(ref, n_groups, n_requested))


def _group_bounds(n_groups: int, n_requested: int, n_have: int) -> list[tuple[int, int]]:
    """``(lo, hi)`` of each group (:func:`gear_env.metrics.group_rms`'s: the last takes the remainder), cut to
    the ``n_have`` samples the run has."""
    size = n_requested // n_groups
    out = []
    for g in range(n_groups):
        lo = g * size
        hi = n_requested if g == n_groups - 1 else lo + size
        out.append((min(lo, n_have), min(hi, n_have)))
    return out


def order_group_rms(
    x: np.ndarray, periods: np.ndarray, n_groups: int, n_requested: int, orders: tuple[int, ...] = ORDERS
) -> np.ndarray:
    """RMS of the mesh-order lines ``orders`` in each group of ``x`` (channels pooled, orders summed).

    ``periods``: the mesh periods elapsed at each sample of ``x`` (:func:`mesh_periods`). Each group's lines
    are fitted against its own phase (order tracking), over the whole mesh periods it spans; NaN for a group
    the run never reached or one too short to resolve the orders.
    """
    x2 = np.asarray(x, dtype=np.float64)
    x2 = x2.reshape(x2.shape[0], -1)
    out = np.full(n_groups, np.nan)
    for g, (lo, hi) in enumerate(_group_bounds(n_groups, n_requested, min(x2.shape[0], periods.shape[0]))):
        if hi - lo < 2 or (periods[hi - 1] - periods[lo]) * (hi - lo) / (hi - lo - 1) < 1.0 - 1e-9:
            continue  # less than one whole mesh period
        try:
            amp = mesh_order_amplitudes(x2[lo:hi], periods[lo:hi], orders, unwrapped=True)
        except ValueError:  # too few samples for the orders
            continue
        out[g] = math.sqrt(float(np.sum(np.mean(amp * amp, axis=1) / 2.0)))
    return out


def _table(schedule: Any, name: str) -> list[tuple[float, float]] | None:
    """The table of ``name`` in a stored schedule (a mapping, or pairs ``(name, table)``)."""
    if not schedule:
        return None
    items = schedule.items() if isinstance(schedule, dict) else schedule
    for key, table in items:
        if key == name:
            return [(float(t), float(v)) for t, v in table]
    return None


def speed_profile(episode: dict[str, Any], mesh_periods: np.ndarray) -> np.ndarray:
    """``Omega`` at the given mesh periods of an episode (its flat settings; constant without a schedule).

    A table in seconds is read against the mesh periods elapsed (``gear_env.schedule.speed_against_mesh_periods``).
    """
    from gear_env.config import EnvConfig
    from gear_env.params import GearParams
    from gear_env.schedule import speed_against_mesh_periods

    table = _table(episode.get("schedule"), "excitation_frequency")
    if table is None:
        return np.full(np.shape(mesh_periods), float(episode["frequency"]))
    if episode.get("schedule_time", EnvConfig().schedule_time) == "mesh_periods":
        t, v = zip(*table, strict=True)
    else:
        t, v = speed_against_mesh_periods(table, GearParams.from_dict(episode.get("params") or {}).natural_frequency)
    return np.interp(mesh_periods, t, v)  # piecewise linear, constant outside: the schedule's rule


def group_speeds(episode: dict[str, Any], periods: np.ndarray, n_groups: int, n_requested: int) -> np.ndarray:
    """The mean speed ``Omega`` of each group of an episode (its flat settings): the schedule's speed at each
    sample's elapsed mesh periods (``periods``), averaged over the group's samples (constant without a speed
    schedule; NaN for a group not reached)."""
    omega = speed_profile(episode, periods)
    out = np.full(n_groups, np.nan)
    for g, (lo, hi) in enumerate(_group_bounds(n_groups, n_requested, periods.shape[0])):
        if hi > lo:
            out[g] = float(np.mean(omega[lo:hi]))
    return out


def authority_summary(changes: np.ndarray, speeds: np.ndarray, limit: float = AUTHORITY_OMEGA) -> dict[str, float]:
    """``orders_authority_change_db`` / ``orders_authority_worst_db``: the mean and the largest of the group
    ``changes`` over the groups whose mean speed is below ``limit`` (NaN without such a group, and the mean NaN
    when one of them is not finite)."""
    inside = np.asarray(changes, dtype=float)[np.asarray(speeds, dtype=float) < limit]
    if inside.size == 0:
        return {"orders_authority_change_db": math.nan, "orders_authority_worst_db": math.nan}
    s = _summary(inside, "orders")
    return {
        "orders_authority_change_db": s["orders_change_db"],
        "orders_authority_worst_db": s["orders_worst_group_db"],
    }


def reconvergence_periods(
    e: np.ndarray, changes: list[float], window_periods: int, samples_per_mesh: float, n_periods: int
) -> list[float]:
    """Mesh periods to re-converge after each change (NaN: not measurable, e.g. diverged).

    ``samples_per_mesh`` may be fractional (a fixed sample rate at constant speed): the windows are then
    ``round(window_periods * samples_per_mesh)`` samples long.
    """
    window = max(1, int(round(window_periods * samples_per_mesh)))
    windows = window_rms(e, window)
    n_windows = int(round(n_periods * samples_per_mesh)) // window
    per_window = window / samples_per_mesh  # mesh periods per window
    starts = [int(math.floor(t / per_window + 1e-9)) for t in changes]
    out = []
    for i, w0 in enumerate(starts):
        stop = starts[i + 1] if i + 1 < len(starts) else n_windows
        k = reconvergence_windows(windows[:n_windows], w0, stop)
        # from the change itself to the end of the last window outside the band
        out.append(math.nan if k is None else max(0.0, (w0 + k) * per_window - changes[i]))
    return out


def _summary(changes: np.ndarray, prefix: str) -> dict[str, float]:
    finite = changes[np.isfinite(changes)]
    mean = float(np.mean(finite)) if finite.size == changes.size and finite.size else math.nan
    worst = float(np.max(finite)) if finite.size else math.nan
    return {f"{prefix}_change_db": mean, f"{prefix}_worst_group_db": worst}


def episode_of(spec: dict[str, Any]) -> EpisodeSpec:
    """The :class:`~gear_bench.core.episodes.EpisodeSpec` of a run's stored flat settings (partial is fine)."""
    d = dict(spec)
    for k in ("sensors", "actuators"):
        if k in d:
            d[k] = tuple(d[k])
    return EpisodeSpec.from_dict(d)


def mesh_periods(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """Mesh periods elapsed at the end of every sample, from the stored mesh phases (0..1 at the end of each
    sample; a sample advances the phase by less than one mesh period): the unwrapped phase, counted from the
    episode start (the first sample's advance taken as the second's)."""
    ph = np.asarray(arrays["phases"], dtype=np.float64)
    if ph.size < 2:
        return np.zeros(ph.size)
    step = np.mod(np.diff(ph), 1.0)
    return np.concatenate([[step[0]], step[0] + np.cumsum(step)])


def score_signal(arrays: dict[str, np.ndarray], rig: str) -> np.ndarray:
    """The stored signal rig ``rig`` is scored on (:data:`SCORES`); ``ValueError`` naming it when it is missing."""
    name = SCORES[rig][0]
    if name not in arrays:
        raise ValueError(
            f"the run's stored signals have no {name!r} ({SCORES[rig][1]}, the {rig} rig's score): "
            "it was cached before they were stored; delete its cache entry and run it again"
        )
    return np.asarray(arrays[name], dtype=np.float64)


def scenario_numbers(
    arrays: dict[str, np.ndarray],
    ref_arrays: dict[str, np.ndarray],
    stats: dict[str, Any],
    scenario: dict[str, Any],
    spec: dict[str, Any],
) -> dict[str, Any]:
    """The columns of one run: ``arrays``/``stats`` of the run, ``ref_arrays`` of its reference.

    ``scenario`` is the manifest's entry of the scenario (changes, steps, window length),
    ``spec`` the episode's flat settings (its ``rig`` names the scored signal, :data:`SCORES`).
    """
    episode = episode_of(spec)
    rig, periods, n_groups = episode.rig, episode.n_mesh_periods, episode.n_groups
    n_req, spm = episode.n_samples, episode.samples_per_mesh_period
    e, er = score_signal(arrays, rig), score_signal(ref_arrays, rig)
    eg = group_changes(e, er, n_groups, n_req)
    tg = group_changes(arrays["dte_um"], ref_arrays["dte_um"], n_groups, n_req)
    out: dict[str, Any] = {**_summary(eg, "error"), **_summary(tg, "te")}
    complete = e.shape[0] == n_req and er.shape[0] == n_req
    out["error_change_total_db"] = db(rms(e), rms(er)) if complete else math.nan
    out["error_group_db"] = [float(v) for v in eg]
    out["te_group_db"] = [float(v) for v in tg]
    if episode.env.sample_rate is not None and "phases" in arrays:  # groups equal in time: where they lie
        centres = (np.arange(n_groups) + 0.5) * (n_req // n_groups)
        out["group_periods"] = [float(v) for v in np.interp(centres, np.arange(e.shape[0]), mesh_periods(arrays))]
    if "phases" in arrays and "phases" in ref_arrays:  # the mesh-order lines, tracked at the recorded phase
        p, pr = mesh_periods(arrays), mesh_periods(ref_arrays)
        og = db_per_window(order_group_rms(e, p, n_groups, n_req), order_group_rms(er, pr, n_groups, n_req))
        # at the reference's phases: the same schedule, and every group reached
        speeds = group_speeds(episode.to_dict(), pr, n_groups, n_req)
        out.update(_summary(og, "orders"))
        out["orders_group_db"] = [float(v) for v in og]
        out["group_speed"] = [float(v) for v in speeds]
        if rig == "realistic":
            out.update(authority_summary(og, speeds))
    if scenario.get("steps") and scenario.get("changes"):
        times = [float(t) for t in scenario["changes"]]
        rc = reconvergence_periods(e, times, int(scenario["window_periods"]), spm, periods)
        out.update({f"reconvergence_periods_{i + 1}": v for i, v in enumerate(rc)})
    if rig == "paper":
        out["final_error_rms"] = stats.get("rms", math.nan)
    else:  # the scored signal over the final window (stats["rms"] is the first sensor's, noise included)
        out["final_error_rms"] = rms(final_window(e, episode.final_window_samples, n_req)) if complete else math.nan
    for k in ("saturation_fraction", "control_rms_episode", "diverged", "controller_diverged"):
        out[k] = stats.get(k, False if "diverged" in k else math.nan)
    out["controller_diverged"] = bool(out["controller_diverged"])
    return out
