"""Why the pure adaptive filters fail at Omega = 1.05: the measurements behind docs/quasi_periodic.md.

1. The uncontrolled motion: spectrum of y1 (a line near mesh order 0.09 that is not locked to
   the mesh: it moves with Omega and sits on no simple ratio), and the Floquet multipliers of
   the period-1 and period-2 orbits found by Newton shooting (the torus is born from the
   period-2 orbit: the angle of its complex multiplier pair is the torus line).
2. The secondary path the filters rely on: its phase at order 0.5 (y1 sensor, y1 actuator),
   measured by sine injection (controllers.identification, harmonic matrix) at three injection
   amplitudes, with and without the inner velocity feedback of ``vsmfxlms+vfb``.
3. The notch weights of ``notch-fxlms`` and ``vsmfxlms`` (standard preset) over the standard
   episode, with the share of clipped samples: the weights grow while the output is clipped.

Writes ``benchmarks/results/optimum/quasi_periodic_1.05.json`` and
``docs/figures/quasi_periodic_1.05.png``. Run: ``python benchmarks/quasi_periodic_analysis.py``
(about 1-2 minutes).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

import controllers
from controllers.adaptive import VelocityFeedback
from controllers.identification import identify_secondary_path
from gear_bench.optimum import PeriodicPlant, uncontrolled_orbit
from gear_env.config import EnvConfig
from gear_env.dynamics import N_STATE
from gear_env.env import GearVibrationEnv, starting_state
from gear_env.metrics import amplitude_spectrum

OMEGA = 1.05
AMPLITUDES_N = (100.0, 500.0, 2000.0)  # RMS of the identification sine injection
VFB_GAIN = 66666.66666666667  # N s/m: the former hand gain of vsmfxlms+vfb at 1.05, the gain the docs' numbers used


def _record(omega: float, n_periods: int) -> np.ndarray:
    """y1 (b_c) of the uncontrolled motion from the standard starting state, ``n_periods`` mesh periods."""
    cfg = EnvConfig(excitation_frequency=omega)
    env = GearVibrationEnv(cfg)
    x, step = starting_state(env.system, cfg.burn_in_periods)
    _, rec, _, _ = env.system.run(x, n_periods * cfg.samples_per_mesh, step)
    return (rec[:, 2] - env.plant.zero[1]) / cfg.params.displacement_scale


def _torus_line(y: np.ndarray, spm: int, band=(0.8, 0.97)) -> tuple[float, float]:
    """Order and amplitude of the largest line in ``band`` (parabolic interpolation of the log amplitude).

    The default band holds the strongest torus line of y1, the sideband ``1 - f_t`` of the mesh order.
    """
    orders, a = amplitude_spectrum(y, spm)
    sel = np.nonzero((orders > band[0]) & (orders < band[1]))[0]
    k = sel[np.argmax(a[sel])]
    l0, l1, l2 = np.log(a[k - 1 : k + 2])
    delta = 0.5 * (l0 - l2) / (l0 - 2 * l1 + l2)
    return float(orders[k] + delta * (orders[1] - orders[0])), float(a[k])


def _period2_multipliers(plant: PeriodicPlant, x0: np.ndarray) -> np.ndarray:
    """Floquet multipliers of the period-2 orbit (Newton on the two-period map from ``x0``)."""
    sys, f = plant.system, np.zeros((2 * plant.N, 4))

    def P(x):
        return sys.run(x, 2 * plant.N, plant.step0, f)[0]

    x = x0.copy()
    for _ in range(30):
        r = P(x) - x
        D = np.empty((N_STATE, N_STATE))
        for i in range(N_STATE):
            d = np.zeros(N_STATE)
            d[i] = 1e-6 * plant.scale[i]
            D[:, i] = (P(x + d) - P(x - d)) / (2 * d[i])
        if np.max(np.abs(r) / plant.scale) < 1e-10:
            return np.linalg.eigvals(D)
        x = x + np.linalg.solve(np.eye(N_STATE) - D, r)
    raise RuntimeError("the period-2 orbit was not found")


def motion() -> dict:
    """Part 1: the spectrum line at two record lengths and three frequencies; the multipliers."""
    out: dict = {"line": []}
    for omega, periods in ((OMEGA, 400), (OMEGA, 1600), (1.04, 1600), (1.06, 1600)):
        y = _record(omega, periods)
        order, amp = _torus_line(y, 20)
        rec = {"omega": omega, "periods": periods, "sideband_order": order, "torus_order": 1.0 - order}
        rec.update(amplitude_bc=amp, bins_from_grid=abs((1.0 - order) * periods - round((1.0 - order) * periods)))
        out["line"].append(rec)
    y = _record(OMEGA, 1600)
    orders, a = amplitude_spectrum(y, 20)
    out["spectrum"] = {"orders": orders[: len(orders) // 4].tolist(), "amplitude": a[: len(orders) // 4].tolist()}
    plant = PeriodicPlant(EnvConfig(excitation_frequency=OMEGA), force_harmonics=1)
    p1 = uncontrolled_orbit(plant)
    mu2 = _period2_multipliers(plant, plant.start)
    out["period1_multipliers"] = _top(p1.multipliers)
    out["period2_multipliers"] = _top(mu2)
    z = mu2[np.argmax(np.where(np.abs(mu2.imag) > 1e-9, np.abs(mu2), 0))]
    out["period2_torus_order"] = abs(np.angle(z)) / (2 * math.pi) / 2  # per mesh period
    return out


def _top(mu: np.ndarray, n: int = 4) -> list[list[float]]:
    mu = mu[np.argsort(-np.abs(mu))][:n]
    return [[float(m.real), float(m.imag), float(abs(m)), float(np.angle(m) / (2 * math.pi))] for m in mu]


def _path_phase(sp, order: float = 0.5) -> tuple[float, float]:
    """Gain (b_c per force unit) and phase (deg) of y1 <- actuator y1 at ``order`` from the harmonic matrix."""
    m = int(np.argmin(np.abs(sp.harmonic_orders - order)))
    C = sp.harmonic_matrix[m, 0, 0, m, 0]  # sin input at order -> [sin, cos] output at order
    g = complex(C[0], C[1])
    return abs(g), math.degrees(math.atan2(g.imag, g.real))


def path() -> list[dict]:
    """Part 2: the identified path at order 0.5 for each injection amplitude, feedback off / on."""
    env = GearVibrationEnv(EnvConfig(excitation_frequency=OMEGA))
    rows = []
    for fb in (False, True):
        op = VelocityFeedback(env, gain=VFB_GAIN) if fb else None
        for amp in AMPLITUDES_N:
            sp = identify_secondary_path(
                env,
                injection_rms=amp,
                harmonic_orders=np.array([0.5, 1.0]),
                operating_controller=op,
                use_cache=False,
            )
            gain, phase = _path_phase(sp)
            rows.append({"feedback": fb, "injection_rms_N": amp, "gain": gain, "phase_deg": phase})
    return rows


def windup(name: str, chunk_periods: int = 10, n_periods: int = 400, seed: int = 0) -> dict:
    """Part 3: |notch weights|, clipped share and y1 RMS per chunk of the standard episode."""
    env = GearVibrationEnv(EnvConfig(excitation_frequency=OMEGA))
    ctrl = controllers.make(name, env=env, preset="standard")
    ctrl.prepare(env, seed)
    obs, _ = env.reset(seed=seed)
    ctrl.reset()
    n = chunk_periods * env.system.samples_per_mesh
    out = {"controller": name, "periods": [], "weight_norm": [], "clipped_fraction": [], "y1_rms": []}
    for c in range(n_periods // chunk_periods):
        rec = ctrl.rollout_compiled(env, n, obs, record_states=False)
        obs = env.observation
        w = ctrl.weights["notch"]
        out["periods"].append((c + 1) * chunk_periods)
        out["weight_norm"].append(float(np.linalg.norm(w)))
        out["clipped_fraction"].append(float(np.mean(np.abs(rec.forces) >= env.force_limit * (1 - 1e-9))))
        out["y1_rms"].append(float(np.std(rec.observations[:, 0])))
        if rec.diverged or ctrl.diverged:
            break
    return out


def figure(res: dict, path: Path) -> None:
    """Four panels: spectrum, multipliers, path phase at order 0.5, notch weights and clipping."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
    sp = res["motion"]["spectrum"]
    ax[0, 0].semilogy(sp["orders"], np.maximum(sp["amplitude"], 1e-6), lw=0.8)
    ft = res["motion"]["line"][1]["torus_order"]
    for base in (0.0, 0.5, 1.0):
        for s in (-1, 1):
            if 0 < base + s * ft < 1.6:
                ax[0, 0].axvline(base + s * ft, color="r", lw=0.5, ls=":")
    ax[0, 0].set(
        xlabel="mesh order", ylabel="y1 amplitude (b_c)", title=f"uncontrolled y1 at 1.05 (torus f_t = {ft:.4f}, red)"
    )
    t = np.linspace(0, 2 * np.pi, 200)
    ax[0, 1].plot(np.cos(t), np.sin(t), "k", lw=0.5)
    for key, mk in (("period1_multipliers", "o"), ("period2_multipliers", "x")):
        m = np.array(res["motion"][key])
        ax[0, 1].plot(m[:, 0], m[:, 1], mk, label=key.replace("_", " "))
    ax[0, 1].set(aspect="equal", title="Floquet multipliers (Newton shooting)", xlabel="Re", ylabel="Im")
    ax[0, 1].legend(fontsize=8)
    for fb, mk in ((False, "o-"), (True, "s--")):
        rows = [r for r in res["path"] if r["feedback"] == fb]
        ax[1, 0].semilogx(
            [r["injection_rms_N"] for r in rows],
            [r["phase_deg"] for r in rows],
            mk,
            label=f"velocity feedback {'on' if fb else 'off'}",
        )
    ax[1, 0].set(xlabel="injection RMS (N)", ylabel="phase (deg)", title="identified path y1<-y1 at order 0.5")
    ax[1, 0].legend(fontsize=8)
    ax2 = ax[1, 1].twinx()
    for w in res["windup"]:
        (ln,) = ax[1, 1].semilogy(w["periods"], w["weight_norm"], label=f"{w['controller']} |w|")
        ax2.plot(w["periods"], w["clipped_fraction"], ":", color=ln.get_color())
    ax2.set(ylabel="share of clipped samples (dotted)", ylim=(0, 1.05))
    ax[1, 1].set(xlabel="mesh periods", ylabel="notch weight norm", title="notch weights while the output is clipped")
    ax[1, 1].legend(fontsize=8, loc="center right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def _print(res: dict) -> None:
    for r in res["motion"]["line"]:
        print(
            f"Omega {r['omega']}, {r['periods']} periods: torus line f_t = {r['torus_order']:.5f} "
            f"(sideband {r['sideband_order']:.5f}), {r['bins_from_grid']:.2f} bin from the record's nearest bin"
        )
    for key in ("period1_multipliers", "period2_multipliers"):
        print(key, "|mu|, angle/2pi:", [(round(m[2], 3), round(m[3], 4)) for m in res["motion"][key]])
    for r in res["path"]:
        fb = "on " if r["feedback"] else "off"
        amp, g, ph = r["injection_rms_N"], r["gain"], r["phase_deg"]
        print(f"path y1<-y1 at order 0.5, feedback {fb}, {amp:6.0f} N: gain {g:.3f}, phase {ph:+7.1f} deg")
    for w in res["windup"]:
        n, c, p = w["weight_norm"], w["clipped_fraction"], w["periods"]
        print(
            f"{w['controller']}: |w| {n[0]:.1f} -> {n[-1]:.1f} over {p[-1]} periods; clipped {c[0]:.2f} -> {c[-1]:.2f}"
        )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="benchmarks/results/optimum/quasi_periodic_1.05.json")
    ap.add_argument("--figure", default="docs/figures/quasi_periodic_1.05.png")
    a = ap.parse_args(argv)
    res = {"motion": motion(), "path": path(), "windup": [windup("notch-fxlms"), windup("vsmfxlms")]}
    _print(res)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1))
    figure(res, Path(a.figure))
    print(f"wrote {a.out} and {a.figure}")


if __name__ == "__main__":
    main()
