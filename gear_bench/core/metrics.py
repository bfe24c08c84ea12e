"""The benchmark's per-episode numbers and the columns of ``results.csv`` (README, section "The benchmark").

The signal metrics themselves (RMS, dB change, final window, group RMS, convergence, the
spectrum) are defined once in :mod:`gear_env.metrics`; this module applies them to the
signals of an episode and names the results.

Signals of an episode (``EpisodeRecord`` of :func:`controllers.run_episode`):

- ``e``: the error signal, the first sensor (``y1`` by default: the paper's dimensionless
  ``q2 = y1 / b_c``, the pinion-bearing displacement about its loaded rest position), as
  the controller saw it (observation units ``b_c``; equal to the true signal without
  sensor noise). ``e_all``: all ``K`` sensors pooled.
- ``dte``: the dynamic transmission error ``Y`` (m), from the recorded states with
  :func:`gear_env.system.transmission_error`.
- ``mesh_force``: the total dynamic mesh force ``F_m1 + F_m2`` (N), from
  :func:`gear_env.system.mesh_force`.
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

Spectra: :func:`gear_env.metrics.amplitude_spectrum` of the final window, in mesh orders
(the paper's FFT panels); "off-harmonic" content = the spectrum without the DC and
mesh-harmonic bins: the sidebands of quasi-periodic and chaotic motion.

Per-episode numbers come in two kinds: :func:`episode_stats` gives absolute values of
one episode; :func:`compare` turns a controlled episode's stats and those of its
uncontrolled reference (same episode, controller ``"none"``) into the dB changes of the
results table. :data:`METRICS` documents every column.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gear_env.demand import actuator_demand, mesh_order_amplitudes, mesh_order_rms
from gear_env.metrics import (
    CONVERGENCE_BAND_DB,
    amplitude_spectrum,
    convergence_index,
    db,
    final_window,
    group_rms,
    mesh_spectrum_stats,
    rms,
)

__all__ = [
    "METRICS",
    "episode_stats",
    "episode_arrays",
    "support_signals",
    "compare",
    "group_rms",
    "convergence_index",
    "amplitude_spectrum",
    "db",
    "UNSTABLE_GROWTH_DB",
    "CONVERGENCE_BAND_DB",
    "N_HARMONICS",
]

UNSTABLE_GROWTH_DB = 6.0  # instability: the last group's RMS this far above the episode's lowest group
N_HARMONICS = 3  # mesh orders whose spectrum amplitude is a column

# column | variant | unit | definition (an indented line continues the definition); the report renders it.
_METRIC_TABLE = """
rms_reduction_db              | AC   | dB           | 20 log10(rms(e) / rms(e_ref)) over the final window, first
                                                      sensor (paper's q2); negative is better
rms_reduction_full_db         | full | dB           | the same with the full signal about the loaded rest
                                                      position
rms_reduction_all_sensors_db  | AC   | dB           | the same over all error sensors pooled
peak_reduction_db             | AC   | dB           | change of the largest final-window spectrum peak (DC
                                                      excluded)
harmonic{h}_reduction_db      | AC   | dB           | change of the spectrum at mesh order h (h = 1..3)
off_harmonic_change_db        | AC   | dB           | change of the off-harmonic (sideband) spectrum content
dte_rms_change_db             | AC   | dB           | RMS change of the dynamic transmission error, final window
dte_rms_change_full_db        | full | dB           | the same with the full transmission error
mesh_force_rms_change_db      | AC   | dB           | RMS change of the dynamic mesh force, final window
mesh_force_rms_change_full_db | full | dB           | the same with the full mesh force (incl. mean load)
convergence_periods           | AC   | mesh periods | first time after which the 40-group RMS stays within 1 dB
                                                      of its final value
convergence_s                 | AC   | s            | the same in seconds
late_growth_db                | AC   | dB           | last group's RMS over the lowest group's RMS; > 6 dB =
                                                      unstable
unstable                      | -    | -            | diverged, or the controller reports its filter diverged,
                                                      or late_growth_db > 6 dB (the filter helps first, then
                                                      blows up)
controller_diverged           | -    | -            | the controller's own divergence flag (its filter blew up
                                                      and stopped)
control_rms                   | full | N            | RMS actuator force over the final window, all actuators
                                                      pooled
control_peak                  | full | N            | largest |force| in the episode
saturation_fraction           | -    | -            | share of (sample, actuator) pairs at the force limit
diverged                      | -    | -            | the episode ended early: the response left the physical
                                                      range
rms                           | AC   | b_c          | absolute RMS of e over the final window
rms_full                      | full | b_c          | absolute RMS of e about the rest position over the final
                                                      window
group_rms                     | AC   | b_c          | RMS of e in each of the 40 groups (results.json)
wall_s                        | -    | s            | wall time of the episode (reset + control loop)
samples_per_s                 | -    | 1/s          | control samples per second of wall time
prepare_wall_s                | -    | s            | wall time of building the controller and its prepare
                                                      (identification)
prepare_cost_*                | -    | -            | the cost the controller's prepare(env, seed) reported
                                                      (samples, injected force RMS N, ...)
housing_acc_rms_change_db     | AC   | dB           | RMS change of the housing acceleration at the bearings
                                                      (x1, y1, x2, y2 pooled; true signal, no sensor noise),
                                                      final window; NaN on rigid ground
housing_acc_orders_change_db  | AC   | dB           | the same for the mesh-order lines 1-3 together (fitted
                                                      over whole mesh periods): the whine; realistic headline
housing_acc_order{h}_change_db| AC   | dB           | the same for mesh order h (h = 1..3)
mount_force_rms_change_db     | AC   | dB           | RMS change of the force into the ground (4 directions
                                                      pooled): the mounts with the housing, bearing + actuator
                                                      on rigid ground
mount_force_orders_change_db  | AC   | dB           | the same for the mesh-order lines 1-3 together
mount_force_raised            | -    | -            | mount_force_rms_change_db above +0.5 dB: the controller
                                                      pushes more force into the ground
shaft_y1_change_db            | AC   | dB           | RMS change of the shaft probe y1 (the shaft relative to
                                                      its bearing seat; true signal), final window
shaft_probes_change_db        | AC   | dB           | the same with both probes y1, y2 pooled
dte_orders_change_db          | AC   | dB           | change of the transmission error's mesh-order lines 1-3
dte_off_orders_change_db      | AC   | dB           | change of the transmission error off those lines (its RMS
                                                      with the fitted lines removed)
demand_force_rms_N            | full | N            | RMS actuator force, worst actuator, final window
demand_force_peak_N           | full | N            | peak actuator force (limit: the stack's blocked force)
demand_slew_peak_N_per_s      | full | N/s          | peak force slew rate (limit: the amplifier's slew rate)
demand_stroke_peak_um         | full | um           | peak displacement across the actuator (shaft relative to
                                                      housing; limit: the stack's free stroke)
demand_power_W                | full | W            | amplifier apparent power V_rms I_rms of the stack's
                                                      capacitance (limit: the amplifier's rating)
demand_*_ratio                | -    | -            | each demand over the realistic actuator's limit
                                                      (gear_env.rig.RIG_LIMITS, on both rigs): above 1, a real
                                                      actuator cannot deliver the result
"""


def _parse_table(text: str) -> dict[str, tuple[str, str, str]]:
    out: dict[str, list[str]] = {}
    last = ""
    for line in text.splitlines():
        if not line.strip():
            continue
        if line[0].isspace():
            out[last][2] += " " + line.strip()
            continue
        last, variant, unit, definition = (s.strip() for s in line.split("|", 3))
        out[last] = [variant, unit, definition]
    return {k: (v[0], v[1], v[2]) for k, v in out.items()}


METRICS: dict[str, tuple[str, str, str]] = _parse_table(_METRIC_TABLE)  # column -> (variant, unit, definition)

# the dB columns of compare(): column -> the episode_stats entry it compares
_CHANGES: dict[str, str] = {
    "rms_reduction_db": "rms",
    "rms_reduction_full_db": "rms_full",
    "rms_reduction_all_sensors_db": "rms_all_sensors",
    "peak_reduction_db": "peak_amplitude",
    "off_harmonic_change_db": "off_harmonic_rms",
    "dte_rms_change_db": "dte_rms",
    "dte_rms_change_full_db": "dte_rms_full",
    "mesh_force_rms_change_db": "mesh_force_rms",
    "mesh_force_rms_change_full_db": "mesh_force_rms_full",
    **{f"harmonic{h}_reduction_db": f"harmonic{h}_amplitude" for h in range(1, N_HARMONICS + 1)},
    "housing_acc_rms_change_db": "housing_acc_rms",
    "housing_acc_orders_change_db": "housing_acc_orders",
    **{f"housing_acc_order{h}_change_db": f"housing_acc_order{h}" for h in range(1, N_HARMONICS + 1)},
    "mount_force_rms_change_db": "mount_force_rms",
    "mount_force_orders_change_db": "mount_force_orders",
    "shaft_y1_change_db": "shaft_y1_rms",
    "shaft_probes_change_db": "shaft_probes_rms",
    "dte_orders_change_db": "dte_orders",
    "dte_off_orders_change_db": "dte_off_orders",
}
MOUNT_FORCE_RAISED_DB = 0.5  # a mount force change above this is flagged (mount_force_raised)

# final-window RMS entries of episode_stats: name -> (signal, AC)
_WINDOW_RMS: dict[str, tuple[str, bool]] = {
    "rms": ("e", True),
    "rms_full": ("e", False),
    "rms_all_sensors": ("e_all", True),  # each sensor's own mean removed, all pooled
    "dte_rms": ("dte", True),
    "dte_rms_full": ("dte", False),
    "mesh_force_rms": ("mesh_force", True),
    "mesh_force_rms_full": ("mesh_force", False),
    "control_rms": ("forces", False),
}


def _signals(rec, env) -> dict[str, np.ndarray]:
    from gear_env.system import mesh_force, transmission_error

    p = env.unwrapped.system.p
    obs = np.asarray(rec.observations, dtype=np.float64)
    n = rec.n_done
    if n:
        dte = transmission_error(rec.states, rec.phases, p)
        mf = mesh_force(rec.states, rec.phases, p)
    else:
        dte = mf = np.zeros(0)
    return {
        "e": obs[:, 0] if n else np.zeros(0),
        "e_all": obs,
        "dte": np.asarray(dte),
        "mesh_force": np.asarray(mf),
        "forces": np.asarray(rec.forces, dtype=np.float64),
        **support_signals(rec, env),
    }


def support_signals(rec, env) -> dict[str, np.ndarray]:
    """The housing and bearing signals of an episode, from its recorded states, phases and applied forces.

    ``rec`` is the episode's record (:func:`controllers.run_episode`, or a compiled rollout) on ``env``.
    Returns the true signals (no sensor noise), one row per sample (``rec.n_done`` rows; none when
    the episode did not start), the bearings' columns in the order ``x1, y1, x2, y2``:

    - ``housing_acc`` (n, 4): the housing acceleration at the bearings (m/s^2; zero on rigid ground),
    - ``mount`` (n, 4): the mount force into the ground (N),
    - ``gap`` (n, 4): the shaft at each bearing relative to its seat, about the loaded rest position (m),
    - ``probes`` (n, 2): the shaft probes ``y1, y2``, the ``y`` columns of ``gap`` (m),
    - ``u4`` (n, 4): the applied actuator forces on the bearings (N, zero where no actuator acts).
    """
    from gear_env.dynamics import N_STATE, P
    from gear_env.system import bearing_forces, housing_outputs

    base = env.unwrapped
    p = base.system.p
    x = np.asarray(rec.states, dtype=np.float64)
    if rec.n_done == 0:
        z4 = np.zeros((0, 4))
        return {"housing_acc": z4, "mount": z4, "probes": np.zeros((0, 2)), "gap": z4, "u4": z4}
    u4 = bearing_forces(rec.forces, base.actuators)
    mount, acc = housing_outputs(x, rec.phases, u4, p)
    gap = x[:, [1, 2, 4, 5]].copy()  # the shaft at the bearings relative to its seat: x1, y1, x2, y2
    if x.shape[1] > N_STATE:  # the housing point of gear_env.support.housing_point
        rx, ry = p[P.hrx], p[P.hry]
        hx, hy, psi = x[:, 16], x[:, 17], x[:, 18]
        gap -= np.column_stack([hx + psi * ry, hy - psi * rx, hx - psi * ry, hy + psi * rx])
    gap -= base.system.bearing_equilibrium()  # about the loaded rest position, where the stack is preloaded
    probes = gap[:, [1, 3]]
    return {"housing_acc": acc, "mount": mount, "probes": probes, "gap": gap, "u4": u4}


def _line_rms(x: np.ndarray, phases: np.ndarray) -> tuple[np.ndarray, float]:
    """RMS of the mesh-order lines 1..N_HARMONICS (pooled over channels) and of their sum."""
    lines = mesh_order_rms(x, phases, tuple(range(1, N_HARMONICS + 1)))
    return lines, float(np.sqrt(np.sum(lines * lines)))


def _support_stats(sig: dict[str, np.ndarray], rec, env, spec, complete: bool) -> dict[str, Any]:
    """The housing, mount, shaft, TE-line and actuator-demand numbers of the final window (NaN if incomplete)."""
    from gear_env.rig import RIG_LIMITS

    names = [
        "housing_acc_rms",
        "housing_acc_orders",
        *[f"housing_acc_order{h}" for h in range(1, N_HARMONICS + 1)],
        "mount_force_rms",
        "mount_force_orders",
        "shaft_y1_rms",
        "shaft_probes_rms",
        "dte_orders",
        "dte_off_orders",
    ]
    demand = ["demand_force_rms_N", "demand_force_peak_N", "demand_slew_peak_N_per_s", "demand_stroke_peak_um"]
    demand += ["demand_power_W", *[f"demand_{k}_ratio" for k in ("force", "slew", "stroke", "power")]]
    if not complete:
        return dict.fromkeys(names + demand, math.nan)
    win, n_req = spec.final_window_samples, spec.n_samples
    ph = final_window(np.asarray(rec.phases, dtype=np.float64), win, n_req)
    out: dict[str, Any] = {}
    if env.unwrapped.config.housing is not None:
        acc = final_window(sig["housing_acc"], win, n_req)
        out["housing_acc_rms"] = _pooled_ac_rms(acc)
        lines, total = _line_rms(acc, ph)
        out["housing_acc_orders"] = total
        out.update({f"housing_acc_order{h}": float(v) for h, v in enumerate(lines, 1)})
    else:
        out.update(dict.fromkeys(names[: 2 + N_HARMONICS], math.nan))
    mount = final_window(sig["mount"], win, n_req)
    out["mount_force_rms"] = _pooled_ac_rms(mount)
    out["mount_force_orders"] = _line_rms(mount, ph)[1]
    probes = final_window(sig["probes"], win, n_req)
    out["shaft_y1_rms"] = rms(probes[:, 0], True)
    out["shaft_probes_rms"] = _pooled_ac_rms(probes)
    dte = final_window(sig["dte"], win, n_req)
    out["dte_orders"] = _line_rms(dte, ph)[1]
    out["dte_off_orders"] = math.sqrt(max(rms(dte, True) ** 2 - out["dte_orders"] ** 2, 0.0))
    u4 = final_window(sig["u4"], win, n_req)
    acting = [("x1", "y1", "x2", "y2").index(a) for a in env.unwrapped.actuators]
    gap = final_window(sig["gap"], win, n_req)[:, acting]  # each actuator spans its shaft's gap to the seat
    d = actuator_demand(u4[:, acting], env.unwrapped.sample_time, RIG_LIMITS, relative_displacement=gap)
    out.update(
        demand_force_rms_N=d["rms_force"],
        demand_force_peak_N=d["peak_force"],
        demand_slew_peak_N_per_s=d["peak_slew_rate"],
        demand_stroke_peak_um=d["peak_stroke"] * 1e6,
        demand_power_W=d["amplifier_power"],
        demand_force_ratio=d["peak_force"] / d["force_limit"],
        demand_slew_ratio=d["peak_slew_rate"] / d["slew_rate_limit"],
        demand_stroke_ratio=d["load_line_use"],
        demand_power_ratio=d["amplifier_power"] / d["amplifier_power_limit"],
    )
    return out


def _pooled_ac_rms(x: np.ndarray) -> float:
    """RMS over all channels of ``x`` (samples, channels), each with its own mean removed."""
    x = np.asarray(x, dtype=np.float64)
    return float(np.sqrt(np.mean((x - x.mean(axis=0)) ** 2)))


def _window_stats(sig: dict[str, np.ndarray], spec, complete: bool, phases) -> dict[str, float]:
    """The final-window RMS values and the spectrum of ``e`` (NaN unless the episode is complete)."""
    win, n_req = spec.final_window_samples, spec.n_samples
    if not complete:
        out = dict.fromkeys(_WINDOW_RMS, math.nan)
        out.update(dict.fromkeys([f"harmonic{h}_amplitude" for h in range(1, N_HARMONICS + 1)], math.nan))
        out.update(peak_amplitude=math.nan, peak_order=math.nan, off_harmonic_rms=math.nan)
        return out
    out = {name: rms(final_window(sig[s], win, n_req), ac) for name, (s, ac) in _WINDOW_RMS.items()}
    e = final_window(sig["e"], win, n_req)
    out.update(mesh_spectrum_stats(e, spec.samples_per_mesh_period, N_HARMONICS))
    if spec.env.sample_rate is not None:  # not locked to the mesh: the lines fitted at the recorded phases
        ph = final_window(np.asarray(phases, dtype=np.float64), win, n_req)
        amp = mesh_order_amplitudes(e, ph, tuple(range(1, N_HARMONICS + 1)))[:, 0]
        out.update({f"harmonic{h}_amplitude": float(a) for h, a in enumerate(amp, 1)})
    return out


def episode_stats(rec, env, spec) -> dict[str, Any]:
    """Absolute numbers of one episode (no reference needed); NaN where the episode is too short."""
    sig = _signals(rec, env)
    n_req, n = spec.n_samples, rec.n_done
    complete = (n == n_req) and not rec.diverged
    out: dict[str, Any] = {"n_done": n, "n_requested": n_req, "diverged": bool(rec.diverged)}
    out.update(_window_stats(sig, spec, complete, rec.phases))
    out.update(_support_stats(sig, rec, env, spec, complete))
    groups = group_rms(sig["e"], spec.n_groups, n_req, ac=True)
    out["group_rms"] = [float(v) for v in groups]
    out["group_rms_full"] = [float(v) for v in group_rms(sig["e"], spec.n_groups, n_req, ac=False)]
    gi = convergence_index(groups) if complete else None
    if gi is None:
        out["convergence_periods"] = out["convergence_s"] = math.nan
    else:
        samples = gi * spec.group_samples
        out["convergence_periods"] = samples / spec.samples_per_mesh_period
        out["convergence_s"] = samples * env.unwrapped.sample_time
    finite = groups[np.isfinite(groups)]
    out["late_growth_db"] = db(groups[-1], finite.min()) if complete and finite.size else math.nan
    out["unstable"] = bool(
        rec.diverged or (np.isfinite(out["late_growth_db"]) and out["late_growth_db"] > UNSTABLE_GROWTH_DB)
    )
    f = sig["forces"]
    limit = spec.env.force_limit
    out["control_peak"] = float(np.abs(f).max()) if f.size else 0.0
    out["control_rms_episode"] = rms(f, ac=False) if f.size else 0.0
    out["saturation_fraction"] = float(np.mean(np.abs(f) >= limit * (1.0 - 1e-9))) if f.size else 0.0
    return out


def episode_arrays(rec, env) -> dict[str, np.ndarray]:
    """The time histories the reports use (float32): e (b_c), dte (um), mesh force (N), forces (N), the mesh
    phases, and with a housing its true acceleration at the bearings (n, 4: x1, y1, x2, y2, m/s^2), the
    realistic rig's scored signal in the scenario metrics (:mod:`gear_bench.scenarios.metrics`)."""
    sig = _signals(rec, env)
    out = {
        "e": sig["e"].astype(np.float32),
        "e_all": sig["e_all"].astype(np.float32),
        "dte_um": (sig["dte"] * 1e6).astype(np.float32),
        "mesh_force": sig["mesh_force"].astype(np.float32),
        "forces": sig["forces"].astype(np.float32),
        "phases": np.asarray(rec.phases, dtype=np.float32),
    }
    if env.unwrapped.config.housing is not None:
        out["housing_acc"] = sig["housing_acc"].astype(np.float32)
    return out


def compare(stats: dict[str, Any], ref: dict[str, Any]) -> dict[str, float]:
    """The dB changes of a controlled episode against its uncontrolled reference (see :data:`METRICS`)."""
    out = {name: db(number(stats.get(k)), number(ref.get(k))) for name, k in _CHANGES.items()}
    mount = out["mount_force_rms_change_db"]
    out["mount_force_raised"] = bool(math.isfinite(mount) and mount > MOUNT_FORCE_RAISED_DB)
    return out


def number(v: Any) -> float:
    """``float(v)``, or NaN when ``v`` is not a number (None, a string, ...)."""
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan
