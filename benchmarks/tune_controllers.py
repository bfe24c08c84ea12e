"""Systematic tuning of the classical controllers on the standard episode (rerunnable).

For every frequency of the standard benchmark (gear_bench's standard episode: env defaults,
5 kN per actuator, 8000 samples, seeded burn-in jitter and identification) each controller is run over a small grid; the
setting kept is the one with the largest error-RMS reduction (sensor ``y1``, mean removed,
final 25 %) among those whose filter and plant did not diverge, that are not unstable
(late growth) and that do not raise the dynamic transmission-error RMS by more than
``--te-tolerance`` dB. Where no setting is admissible, among those that reduce the error the
stable one with the least TE increase is kept, else (chaos, every setting unstable on some
seed) the best one within the TE tolerance; either is marked so. With ``--seeds`` every setting runs on each seed as the
benchmark does (seeded start and identification, ``gear_bench.core.runner``); the scores are the
seed means and a setting unstable on any seed is unstable. The result is printed as the
``PRESETS["standard"]`` table of ``controllers/presets.py`` (paste it there) and written as
JSON with every row. ``--controllers`` restricts the run to the named controllers (the velocity-feedback
grid still runs when ``vsmfxlms+vfb`` is named, since its gain candidates come from it).

``--rig realistic`` tunes on the realistic rig's standard episodes (``gear_bench.core.episodes.rig_spec``:
housing, 100 kHz fixed rate, one sample of latency, piezo actuator) with that rig's headline as the
objective: the change of the housing acceleration at mesh orders 1-3 (``housing_acc_orders_change_db``),
under the same TE tolerance. Its grids (:func:`realistic_grids`) adapt the filters on the housing
accelerometers, whose signals are about 30 times smaller than the shaft probes' (dimensionless
acceleration ``b_c omega_n^2``), so they are mostly normalised steps (unit-free) and wide log grids; where no
velocity-feedback gain lowers the housing, the one that raises it least is kept (so the preset has a gain
at every frequency) and marked. The table is printed as ``PRESETS["realistic"]``. The paper rig
(``--rig paper``, the default) keeps its objective, the error sensor ``y1``.

    python benchmarks/tune_controllers.py [--frequencies 0.52 1.05 2.49] [--seeds 0 1 2] [--jobs 2]
        [--controllers fxlms vsmfxlms] [--rig paper|realistic] [--json tune.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time

NOTCH = {
    0.52: {"harmonics": 4, "subharmonic_denominator": 1},
    1.05: {"harmonics": 3, "subharmonic_denominator": 2},
    2.49: {"harmonics": 2, "subharmonic_denominator": 4},
}
VFB_GAINS = (1e4, 3e4, 1e5, 2e5, 3e5, 6e5, 1e6)
RIGS = ("paper", "realistic")  # gear_env.rig.RIGS (not imported: usage errors come before any import of the env)
# the score each rig is tuned on (a column of gear_bench.core.metrics.compare): its headline
OBJECTIVE = {"paper": "rms_reduction_db", "realistic": "housing_acc_orders_change_db"}
# a realistic-rig setting that raises the mount force by more than this is not admissible (the target:
# no controller raises the mount force; gear_bench.core.metrics.MOUNT_FORCE_RAISED_DB flags such a row)
MOUNT_TOLERANCE_DB = 0.5
REALISTIC_ERROR_SENSORS = ("ahy1", "ahy2")  # gear_env.rig.REALISTIC_ERROR_SENSORS: the housing accelerometers
# collocated velocity feedback on the shaft probes pushes the housing: small gains beside the paper's
REALISTIC_VFB_GAINS = (1e2, 1e3, 3e3, 1e4, 3e4, 1e5)
REALISTIC_EFFORTS = (0.0, 1e-4, 1e-3)  # notch_effort rho of the matrix-normalised notch (realistic_grids)
# the identification of the realistic rig: the default injection (10 % of the force limit, 500 N RMS) is far
# beyond the actuator's slew rate (1.2e7 N/s = 120 N per 10 us sample), which then distorts the identified
# path; 10 N RMS of white noise (14 N RMS per sample) and sines of 14 N amplitude (3.9e6 N/s at 44.8 kHz,
# order 3 at 2.49) keep the injection linear
REALISTIC_IDENTIFICATION = {"max_length": 128, "injection_rms": 10.0, "harmonic_rms": 10.0}


def grids(omega: float, vfb_gain: float | None, rig: str = "paper") -> dict[str, list[dict]]:
    """The settings tried at ``omega`` on rig ``rig``; ``vfb_gain``: the best velocity-feedback gain (hybrids)."""
    if rig == "realistic":
        return realistic_grids(omega, vfb_gain)
    notch = NOTCH[omega]
    g: dict[str, list[dict]] = {"velocity-feedback": [{"gain": v} for v in VFB_GAINS]}
    g["fxlms"] = [{"reference": r, "step_size": m} for r in ("imc", "sensor") for m in (3e-7, 1e-6, 1e-5, 1e-4)] + [
        {"reference": r, "step_size": m, "normalised": True} for r in ("imc", "sensor") for m in (3e-3, 1e-2, 3e-2)
    ]
    g["notch-fxlms"] = [
        dict(n, step_size=m, normalised=True)
        for n in (notch, {"harmonics": 4, "subharmonic_denominator": 1})
        for m in (1e-3, 3e-3, 1e-2, 3e-2)
    ]
    g["fxlms+notch"] = [
        dict(notch, reference=r, step_size=m, normalised=True) for r in ("imc", "sensor") for m in (3e-3, 1e-2, 3e-2)
    ] + [dict(notch, reference="sensor", step_size=m) for m in (3e-7, 1e-6)]  # raw steps (2.49)
    g["vsmfxlms"] = [
        dict(notch, reference=r, beta=b, momentum=eta, normalised=True)
        for r, b, eta in itertools.product(("imc", "sensor"), (3e-3, 1e-2, 3e-2), (0.3, 0.5, 0.7))
    ]
    # broadband on the measured vibration with a small raw step (an adaptive damper), notch NLMS
    harm_only = {"harmonics": 4, "subharmonic_denominator": 1}
    g["vsmfxlms"] += [
        dict(n, reference="sensor", beta=b, notch_beta=nb_, momentum=eta, notch_normalised=True, filter_length=fl)
        for n, b, nb_, eta, fl in itertools.product(
            (notch, harm_only), (3e-7, 1e-6, 1e-5, 1e-4), (3e-5, 1e-4, 1e-3, 3e-3), (0.3, 0.5), (16,)
        )
    ]
    # matrix-normalised (Newton) notch with effort weight rho: the steady state is the Tikhonov point
    # min mean(e^2) + rho |w|^2; rho trades error against force and transmission error
    g["vsmfxlms"] += [
        dict(
            harm_only,
            reference=r,
            beta=3e-3,
            notch_beta=nb_,
            momentum=0.3,
            normalised=True,
            notch_normalised="matrix",
            notch_effort=rho,
            identification={"max_length": 128},
        )
        for r, nb_, rho in itertools.product(("imc", "sensor"), (3e-4, 1e-3), (0.0035, 0.01, 0.014, 0.02, 0.035))
    ]
    # the gain rule (controllers.gain_rule), then the hand candidates it replaced
    gains = ["auto", *sorted({vfb_gain, vfb_gain / 3})] if vfb_gain else ["auto", 3e4]
    g["vsmfxlms+vfb"] = [
        dict(notch, reference=r, beta=b, momentum=0.5, normalised=True, velocity_gain=vg)
        for r, b, vg in itertools.product(("imc", "sensor"), (3e-3, 1e-2, 3e-2), gains)
    ]
    return g


def realistic_grids(omega: float, vfb_gain: float | None) -> dict[str, list[dict]]:
    """The realistic rig's settings at ``omega``: the filters adapt on the housing accelerometers.

    The notch filters act on mesh orders 1-3, the scored whine lines (order 3 is below the 50 kHz
    Nyquist frequency of the 100 kHz controller at every standard frequency, order 4 is not at 2.49).
    Steps are normalised (NLMS or matrix, unit-free) over decades; the matrix-normalised notch's effort
    weight ``rho`` is in the units of ``C^T C`` (acceleration per force unit, squared: about 30^2 times
    smaller than on the shaft probes), and trades the housing lines against force and slew rate. Every
    setting identifies its path with :data:`REALISTIC_IDENTIFICATION`.
    """
    base = {"error_sensors": list(REALISTIC_ERROR_SENSORS), "identification": dict(REALISTIC_IDENTIFICATION)}
    lines = dict(harmonics=3, subharmonic_denominator=1, **base)
    steps = (1e-3, 1e-2, 1e-1)
    g: dict[str, list[dict]] = {"velocity-feedback": [{"gain": v} for v in (*REALISTIC_VFB_GAINS, "auto")]}
    g["fxlms"] = [
        dict(base, reference=r, step_size=m, normalised=True)
        for r in ("imc", "sensor")
        for m in (1e-3, 3e-3, 1e-2, 3e-2, 1e-1, 3e-1)
    ]
    g["notch-fxlms"] = [dict(lines, step_size=m, normalised=True) for m in (1e-3, 3e-3, 1e-2, 3e-2, 1e-1)]
    g["notch-fxlms"] += [
        dict(lines, step_size=m, notch_normalised="matrix", notch_effort=rho)
        for m, rho in itertools.product(steps, REALISTIC_EFFORTS)
    ]
    g["fxlms+notch"] = [
        dict(lines, reference=r, step_size=m, normalised=True) for r in ("imc", "sensor") for m in (3e-3, 1e-2, 3e-2)
    ]
    g["vsmfxlms"] = [
        dict(lines, reference=r, beta=b, momentum=0.5, normalised=True) for r in ("imc", "sensor") for b in steps
    ]
    g["vsmfxlms"] += [
        dict(lines, reference=r, beta=1e-3, notch_beta=nb_, momentum=0.3, normalised=True)
        for r, nb_ in itertools.product(("imc", "sensor"), (3e-3, 3e-2))
    ]
    g["vsmfxlms"] += [
        dict(
            lines,
            reference=r,
            beta=b,
            notch_beta=nb_,
            momentum=0.3,
            normalised=True,
            notch_normalised="matrix",
            notch_effort=rho,
        )
        for r, b, nb_, rho in itertools.product(("imc", "sensor"), (1e-3, 1e-1), steps, REALISTIC_EFFORTS)
    ]
    gains = list(dict.fromkeys(["auto", 3e3] + ([vfb_gain] if vfb_gain else [])))
    g["vsmfxlms+vfb"] = [
        dict(lines, reference="imc", beta=b, momentum=0.5, normalised=True, velocity_gain=vg)
        for b, vg in itertools.product((1e-3, 1e-2), gains)
    ]
    g["vsmfxlms+vfb"] += [
        dict(
            lines,
            reference="imc",
            beta=1e-3,
            notch_beta=nb_,
            momentum=0.3,
            normalised=True,
            notch_normalised="matrix",
            notch_effort=rho,
            velocity_gain=vg,
        )
        for nb_, rho, vg in itertools.product((1e-3, 1e-2), (1e-4, 1e-3), gains)
    ]
    return g


def score(name: str, kw: dict, env, spec, refs: dict[int, dict]) -> dict:
    """One setting on every seed of ``refs`` (seed -> uncontrolled stats): seed means, unstable if any."""
    import controllers
    from gear_bench.core import metrics
    from gear_bench.core.episodes import identification_seed
    from gear_bench.core.runner import make_controller

    per = []
    for seed, ref_stats in refs.items():
        c = make_controller(controllers, name, env, dict(kw), identification_seed(spec, seed))
        cost = c.prepare(env, seed) if hasattr(c, "prepare") else {}
        rec = controllers.run_episode(c, env, spec.n_samples, seed)
        st = metrics.episode_stats(rec, env, spec)
        cmp = metrics.compare(st, ref_stats)
        fdiv = bool(getattr(c, "diverged", False))
        per.append((cmp, st, fdiv, bool(rec.diverged), cost))

    def mean(values) -> float:
        return float(sum(values) / len(values))

    objective = OBJECTIVE[spec.rig]
    row = {
        "controller": name,
        "kwargs": kw,
        "error_db": mean([p[0][objective] for p in per]),
        "te_db": mean([p[0]["dte_rms_change_db"] for p in per]),
        "error_db_per_seed": [float(p[0][objective]) for p in per],
        "control_rms_N": mean([p[1]["control_rms"] for p in per]),
        "saturation": mean([p[1]["saturation_fraction"] for p in per]),
        "convergence_periods": mean([p[1]["convergence_periods"] for p in per]),
        "unstable": any(bool(p[1]["unstable"] or p[2]) for p in per),
        "unstable_seeds": sum(bool(p[1]["unstable"] or p[2]) for p in per),
        "filter_diverged": any(p[2] for p in per),
        "plant_diverged": any(p[3] for p in per),
        "identification": per[0][4],
    }
    if spec.rig == "realistic":  # the realistic table's other columns (seed means)
        for col in ("housing_acc_rms_change_db", "mount_force_rms_change_db", "shaft_y1_change_db"):
            row[col] = mean([p[0][col] for p in per])
        for col in ("demand_force_rms_N", "demand_slew_peak_N_per_s"):
            row[col] = mean([p[1][col] for p in per])
    return row


def tune_frequency(
    omega: float,
    te_tol: float,
    seeds: tuple[int, ...] = (0,),
    names: tuple[str, ...] | None = None,
    rig: str = "paper",
) -> list[dict]:
    """Every grid setting of the controllers ``names`` (all if ``None``) at ``omega`` on rig ``rig``, scored
    on ``seeds``."""
    import controllers
    from gear_bench.core import metrics
    from gear_bench.core.episodes import STANDARD, make_env, rig_spec

    # the benchmark's episode (seeded start and identification) on the rig, as gear-bench run builds it
    spec = rig_spec(STANDARD.spec, rig).with_(frequency=omega)
    env = make_env(spec)
    refs = {}
    for seed in seeds:
        rec0 = controllers.run_episode(controllers.make("none", env=env), env, spec.n_samples, seed)
        refs[seed] = metrics.episode_stats(rec0, env, spec)
    rows = []
    t0 = time.perf_counter()
    wanted = set(grids(omega, None, rig)) if names is None else set(names)
    best_vfb = None
    if wanted & {"velocity-feedback", "vsmfxlms+vfb"}:
        vfb_grid = grids(omega, None, rig)["velocity-feedback"]
        vfb_rows = [score("velocity-feedback", kw, env, spec, refs) for kw in vfb_grid]
        for r in vfb_rows:
            progress(omega, r)
        if "velocity-feedback" in wanted:
            rows += vfb_rows
        best_vfb = pick(vfb_rows, te_tol, least_increase=rig == "realistic")
    for name, grid in grids(omega, best_vfb["kwargs"]["gain"] if best_vfb else None, rig).items():
        if name == "velocity-feedback" or name not in wanted:
            continue
        for kw in grid:
            rows.append(score(name, kw, env, spec, refs))
            progress(omega, rows[-1])
    for r in rows:
        r["omega"] = omega
    print(f"Omega={omega}: {len(rows)} settings x {len(seeds)} seeds in {time.perf_counter() - t0:.0f} s", flush=True)
    return rows


def progress(omega: float, row: dict) -> None:
    """One line on stderr per scored setting, so that a long run can be followed (and read if cut short)."""
    seeds = [round(e, 1) for e in row["error_db_per_seed"]]
    print(
        f"[{omega:g}] {row['controller']} err {row['error_db']:.1f} dB TE {row['te_db']:.1f} dB seeds {seeds} "
        f"unstable {row['unstable_seeds']} {row['kwargs']}",
        file=sys.stderr,
        flush=True,
    )


def _keeps_mount(row: dict) -> bool:
    """The row does not raise the mount force beyond :data:`MOUNT_TOLERANCE_DB` (rows without it: the paper rig)."""
    return row.get("mount_force_rms_change_db", -math.inf) <= MOUNT_TOLERANCE_DB


def pick(rows: list[dict], te_tol: float, fallback: bool = False, least_increase: bool = False) -> dict | None:
    """The largest error reduction among the admissible rows (stable on every seed, TE within
    ``te_tol``; on the realistic rig also keeping the mount force, :func:`_keeps_mount`). With
    ``fallback``, among the rows that reduce the error: else the stable one with the least TE increase
    (marked ``"te_fallback"``; one that keeps the mount force if any does), else the largest reduction
    within ``te_tol`` of those unstable on some seed (chaos: late growth; marked ``"unstable_fallback"``).
    With ``least_increase`` (the realistic rig's velocity feedback, which needs a gain at every
    frequency), when no row reduces the error: the stable one within ``te_tol`` that raises it least
    (marked ``"least_increase"``)."""
    finite = [r for r in rows if math.isfinite(r["error_db"]) and math.isfinite(r["te_db"])]
    reducing = [r for r in finite if r["error_db"] < 0]
    stable = [r for r in reducing if not r["unstable"]]
    ok = [r for r in stable if r["te_db"] <= te_tol and _keeps_mount(r)]
    if ok:
        return min(ok, key=lambda r: r["error_db"])
    if least_increase and not reducing:
        within = [r for r in finite if not r["unstable"] and r["te_db"] <= te_tol and _keeps_mount(r)]
        if within:
            return dict(min(within, key=lambda r: r["error_db"]), least_increase=True)
    if not fallback:
        return None
    if stable:
        keeping = [r for r in stable if _keeps_mount(r)] or stable  # the mount force kept where it can be
        return dict(min(keeping, key=lambda r: r["te_db"]), te_fallback=True)
    within = [r for r in reducing if r["te_db"] <= te_tol]
    return dict(min(within, key=lambda r: r["error_db"]), unstable_fallback=True) if within else None


def usage_error(message: str) -> None:
    """One line on stderr and exit status 2 (a usage error), before anything runs or is written."""
    print(f"tune_controllers.py: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frequencies", type=float, nargs="+", default=[0.52, 1.05, 2.49])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--te-tolerance", type=float, default=0.5, help="dB of allowed DTE-RMS increase")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="episode seeds (scores are seed means)")
    ap.add_argument("--controllers", nargs="+", default=None, help="controllers to tune (default: every grid)")
    ap.add_argument("--rig", default="paper", help="rig to tune on: paper (objective y1) or realistic (housing)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    if args.rig not in RIGS:
        usage_error(f"--rig {args.rig!r} is unknown: choose from {', '.join(RIGS)}")
    bad = sorted(set(args.frequencies) - set(NOTCH))
    if bad:
        usage_error(f"no notch grid for --frequencies {bad}; tuned frequencies: {sorted(NOTCH)}")
    known = list(grids(args.frequencies[0], None, args.rig))
    unknown = [n for n in args.controllers or () if n not in known]
    if unknown:
        usage_error(f"unknown --controllers {unknown}; the grids cover {known}")
    names = tuple(args.controllers) if args.controllers else None
    jobs = (args.te_tolerance, tuple(args.seeds), names, args.rig)
    if args.jobs > 1 and len(args.frequencies) > 1:
        from joblib import Parallel, delayed

        out = Parallel(n_jobs=min(args.jobs, 2))(delayed(tune_frequency)(o, *jobs) for o in args.frequencies)
    else:
        out = [tune_frequency(o, *jobs) for o in args.frequencies]
    rows = [r for rr in out for r in rr]
    table: dict[str, dict[float, dict]] = {}
    for omega in args.frequencies:
        for name in dict.fromkeys(r["controller"] for r in rows):
            at = [r for r in rows if r["omega"] == omega and r["controller"] == name]
            least = args.rig == "realistic" and name == "velocity-feedback"
            best = pick(at, args.te_tolerance, True, least_increase=least)
            if best is None:
                print(f"{omega:5.2f} {name:18s} no setting reduces the error")
                continue
            table.setdefault(name, {})[omega] = best["kwargs"]
            kept = "the TE" if args.rig == "paper" else "the TE and the mount force"
            note = f"  (no setting keeps {kept}: least TE increase)" if best.get("te_fallback") else ""
            if best.get("unstable_fallback"):
                note = f"  (none stable on every seed: unstable on {best['unstable_seeds']})"
            if best.get("least_increase"):
                note = "  (no setting reduces the error: least increase)"
            extra = ""
            if "mount_force_rms_change_db" in best:  # the realistic rig: its table's other columns
                extra = (
                    f"  housing {best['housing_acc_rms_change_db']:6.1f} dB"
                    f"  mount {best['mount_force_rms_change_db']:6.1f} dB"
                    f"  slew {best['demand_slew_peak_N_per_s']:.2g} N/s"
                )
            print(
                f"{omega:5.2f} {name:18s} err {best['error_db']:6.1f} dB  TE {best['te_db']:6.1f} dB  "
                f"F {best['control_rms_N']:6.0f} N  sat {best['saturation']:.2f}  "
                f"conv {best['convergence_periods']:5.0f}  seeds {[round(e, 1) for e in best['error_db_per_seed']]}"
                f"{extra}{note}  {best['kwargs']}"
            )
    print(
        f"PRESETS[{'standard' if args.rig == 'paper' else 'realistic'!r}] =",
        json.dumps({n: {str(f): kw for f, kw in t.items()} for n, t in table.items()}, indent=1),
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1, default=str)


if __name__ == "__main__":
    main()
