"""Online secondary-path modelling on the gear: a deliberately poor offline model, with vs without.

The controller runs at ``--omega`` (0.52) with the secondary path identified at another
operating point (``--model-omega``, 0.60): the "plant changed since identification" case.
Printed per controller: error RMS change (y1, y2, mean removed, final quarter of the
episode) against no control, transmission-error RMS change, applied force RMS, the injected
auxiliary noise RMS, and the relative distance of the final model from the path identified
at the operating point itself (the reference row uses that path).

    python benchmarks/online_modelling.py [--name fxlms] [--samples 16000] [--noise 100]

``--noise-cost``: the cost of the auxiliary noise alone, on both rigs at ``--omega``: an episode with no
control and only the modelling noise of each RMS level of ``--levels`` (N, white, per actuator, the stream
:class:`controllers.online_modelling.AuxiliaryNoise` draws) against the same episode without it. Printed
per rig and level: the change (dB, final half) of the true housing acceleration (the bearings' four
directions pooled; rigid ground has none) in total and at mesh orders 1-3, and of the shaft probe ``y1``.

    python benchmarks/online_modelling.py --noise-cost [--levels 3,10,30,100] [--seeds 2]

``--changes``: the noise's cost in the loop, on the paper rig's bearing change (pinion bearing stiffness
-20 % at mesh period 200 of 600) and load step (+50 % at 200, back at 400) at 0.52 (the scenarios'
schedules, without their burn-in jitter): the final-quarter error RMS (``y1, y2``) of ``vsmfxlms+online``
with each ``--variants`` setting (JSON list of keyword dicts) against ``vsmfxlms`` identified on the changed
plant (bearing change) or plain ``vsmfxlms`` (load step), dB, seeds 0-2.

    python benchmarks/online_modelling.py --changes
"""

from __future__ import annotations

import argparse

import numpy as np


def _noise_stats(env, ctrl, n: int, rms_n: float, seed: int) -> dict[str, float]:
    """True housing acceleration (total, orders 1-3) and ``y1`` RMS over the final half of a no-control
    episode of ``n`` samples with auxiliary noise of ``rms_n`` N RMS per actuator (0: none)."""
    from controllers.online_modelling import AuxiliaryNoise
    from gear_bench.core.metrics import support_signals
    from gear_env.demand import mesh_order_rms

    inj = AuxiliaryNoise(rms_n / env.force_limit, len(env.actuators), seed, True).rows(n) if rms_n > 0 else None
    obs, _ = env.reset(seed=seed)
    ctrl.reset()
    rec = ctrl.rollout_compiled(env, n, obs, inject=inj)
    sig = support_signals(rec, env)
    h = n // 2
    acc, probes, ph = sig["housing_acc"][h:], sig["probes"][h:], rec.phases[h:]
    y1 = probes[:, 0] - probes[:, 0].mean()
    out = {"y1": float(np.sqrt(np.mean(y1**2)))}
    if np.any(acc != 0.0):
        a = acc - acc.mean(0)
        out["acc"] = float(np.sqrt(np.mean(a**2)))
        out["acc_orders"] = float(np.sqrt(np.sum(mesh_order_rms(acc, ph, (1, 2, 3)) ** 2)))
    return out


def noise_cost(omega: float, levels: list[float], seeds: int, periods: int) -> None:
    """Print the auxiliary noise's cost alone on both rigs (module docstring)."""
    import controllers
    from gear_bench.core.episodes import bench_env_config
    from gear_env.env import GearVibrationEnv
    from gear_env.rig import realistic_rig

    for rig, cfg in (("paper", bench_env_config(excitation_frequency=omega)), ("realistic", realistic_rig(omega))):
        env = GearVibrationEnv(config=cfg)
        n = int(round(periods * env.system.mesh_period / env.sample_time))
        ctrl = controllers.make("none", env=env)
        base = [_noise_stats(env, ctrl, n, 0.0, s) for s in range(seeds)]
        print(f"{rig} rig, Omega {omega}, {n} samples ({periods} mesh periods), seeds 0-{seeds - 1}, final half:")
        for lv in levels:
            rows = [_noise_stats(env, ctrl, n, lv, s) for s in range(seeds)]
            parts = []
            for key, name in (("acc", "housing acc"), ("acc_orders", "housing acc orders 1-3"), ("y1", "y1")):
                if key in base[0]:
                    d = np.mean([20.0 * np.log10(r[key] / b[key]) for r, b in zip(rows, base, strict=True)])
                    parts.append(f"{name} {d:+6.2f} dB")
            print(f"  noise {lv:6.1f} N RMS: " + ", ".join(parts))


CHANGE_VARIANTS = (
    '[{"modelling_harmonic": false, "modelling_noise_rms": 100.0, "modelling_step_size": 0.005},'
    ' {"modelling_noise_rms": 0.0, "modelling_harmonic_step": 0.3},'
    ' {"modelling_noise_rms": 30.0, "modelling_step_size": 0.0005, "modelling_harmonic_step": 0.3},'
    ' {"modelling_noise_rms": 100.0, "modelling_step_size": 0.005, "modelling_harmonic_step": 0.3}]'
)


def changes(variants: list[dict], seeds: int) -> None:
    """Print the in-loop cost of each online-modelling variant on the bearing change and the load step."""
    import controllers
    from gear_bench.core.episodes import bench_env_config
    from gear_env.env import GearVibrationEnv

    def final_rms(schedule, name, kw, seed):
        env = GearVibrationEnv(
            config=bench_env_config(excitation_frequency=0.52, schedule=schedule, schedule_time="mesh_periods")
        )
        n = 600 * env.system.samples_per_mesh
        c = controllers.make(name, env=env, **kw)
        rec = controllers.run_episode(c, env, n, seed=seed)
        e = rec.observations[3 * n // 4 :, :2]
        return float(np.sqrt(np.mean((e - e.mean(0)) ** 2)))

    bearing = {"bearing1_stiffness_factor": [(0.0, 1.0), (200.0, 1.0), (201.0, 0.8)]}
    load = {"load_factor": [(0.0, 1.0), (200.0, 1.0), (201.0, 1.5), (400.0, 1.5), (401.0, 1.0)]}
    yard = {"bearing change": {"bearing1_stiffness_factor": [(0.0, 0.8)]}, "load step": load}
    for label, schedule in (("bearing change", bearing), ("load step", load)):
        ref = [final_rms(yard[label], "vsmfxlms", {}, s) for s in range(seeds)]
        print(f"{label}: vsmfxlms yardstick final-quarter RMS {np.mean(ref):.4g} b_c")
        for kw in variants:
            got = [final_rms(schedule, "vsmfxlms+online", kw, s) for s in range(seeds)]
            d = np.mean([20.0 * np.log10(g / r) for g, r in zip(got, ref, strict=True)])
            print(f"  vsmfxlms+online {kw}: {d:+.1f} dB from the yardstick")


def main() -> None:
    import controllers
    from controllers.presets import preset_kwargs
    from gear_env.env import GearVibrationEnv

    ap = argparse.ArgumentParser()
    ap.add_argument("--name", default="fxlms")
    ap.add_argument("--omega", type=float, default=0.52)
    ap.add_argument("--model-omega", type=float, default=0.60)
    ap.add_argument("--samples", type=int, default=16000)
    ap.add_argument("--noise", type=float, default=100.0, help="auxiliary noise RMS per actuator, N")
    ap.add_argument("--modelling-step", type=float, default=0.005)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--noise-cost", action="store_true", help="the noise alone on both rigs (module docstring)")
    ap.add_argument("--levels", default="3,10,30,100", help="--noise-cost: noise RMS levels, N")
    ap.add_argument("--seeds", type=int, default=None, help="seeds 0..N-1 (--noise-cost: 2, --changes: 3)")
    ap.add_argument("--periods", type=int, default=400, help="--noise-cost: mesh periods per episode")
    ap.add_argument("--changes", action="store_true", help="the noise's cost in the loop (module docstring)")
    ap.add_argument("--variants", default=CHANGE_VARIANTS, help="--changes: JSON list of keyword dicts")
    a = ap.parse_args()
    if a.changes:
        import json

        try:
            variants = json.loads(a.variants)
        except json.JSONDecodeError as exc:
            ap.error(f"--variants is not JSON: {exc}")
        if not isinstance(variants, list) or not all(isinstance(v, dict) for v in variants):
            ap.error("--variants must be a JSON list of keyword dicts")
        if a.seeds is not None and a.seeds < 1:
            ap.error("--seeds must be >= 1")
        changes(variants, 3 if a.seeds is None else a.seeds)
        return
    if a.noise_cost:
        try:
            levels = [float(x) for x in a.levels.split(",")]
        except ValueError:
            ap.error(f"--levels {a.levels!r}: give comma-separated numbers of N")
        seeds = 2 if a.seeds is None else a.seeds
        if not levels or any(not np.isfinite(x) or x <= 0 for x in levels) or seeds < 1 or a.periods < 2:
            ap.error("--levels must be positive numbers, --seeds >= 1, --periods >= 2")
        noise_cost(a.omega, levels, seeds, a.periods)
        return

    env = GearVibrationEnv(excitation_frequency=a.omega)
    kw = preset_kwargs(a.name, a.omega)
    ident = kw.pop("identification", {})
    # the offline models: at the operating point (reference) and at another one (the poor model)
    true_c = controllers.make(a.name, env=env, preset=None, identification=ident, **kw)
    true_c.prepare(env, a.seed)
    other = GearVibrationEnv(excitation_frequency=a.model_omega)
    poor_c = controllers.make(a.name, env=other, preset=None, identification=ident, **kw)
    poor_c.prepare(other, a.seed)
    s_true, s_poor = true_c.secondary_path, poor_c.secondary_path
    L = s_true.fir.shape[2]

    def dist(sh):
        n = min(L, sh.shape[2])
        d = np.linalg.norm(sh[:, :, :n] - s_true.fir[:, :, :n]) ** 2 + np.linalg.norm(s_true.fir[:, :, n:]) ** 2
        return float(np.sqrt(d + np.linalg.norm(sh[:, :, n:]) ** 2) / np.linalg.norm(s_true.fir))

    q = slice(3 * a.samples // 4, None)
    base = controllers.run_episode(controllers.make("none", env=env), env, a.samples, seed=a.seed)

    def rms(rec):
        y = rec.observations[q, :2]
        return float(np.sqrt(np.mean((y - y.mean(0)) ** 2)))

    from gear_env.system import transmission_error

    def te_rms(rec):
        te = transmission_error(rec.states[q], rec.phases[q], env.system.p)
        return float(np.std(te))

    r0, te0 = rms(base), te_rms(base)
    print(
        f"{a.name} at Omega {a.omega}, offline model identified at Omega {a.model_omega} "
        f"(relative FIR distance from the model at {a.omega}: {dist(s_poor.fir):.2f}); {a.samples} samples, "
        f"seed {a.seed}, final quarter; no control: error RMS {r0:.4f} b_c"
    )
    rows = [
        ("model at operating point, no online modelling", s_true, {}),
        ("poor model, no online modelling", s_poor, {}),
        (
            "poor model + online modelling",
            s_poor,
            {"online_modelling": True, "modelling_noise_rms": a.noise, "modelling_step_size": a.modelling_step},
        ),
        (
            "model at operating point + online modelling",
            s_true,
            {"online_modelling": True, "modelling_noise_rms": a.noise, "modelling_step_size": a.modelling_step},
        ),
    ]
    for label, sp, extra in rows:
        c = controllers.make(a.name, env=env, preset=None, secondary_path=sp, **kw, **extra)
        rec = controllers.run_episode(c, env, a.samples, seed=a.seed)
        f = rec.forces[q]
        de, dte = 20 * np.log10(rms(rec) / r0), 20 * np.log10(te_rms(rec) / te0)
        print(
            f"  {label:48s} error {de:+6.1f} dB  TE {dte:+6.1f} dB"
            f"  force RMS {np.sqrt(np.mean(f**2)):6.0f} N  noise RMS {c.info['modelling_noise_rms_N']:5.0f} N"
            f"  model dist {dist(c.secondary_path_model):.2f}  diverged {c.diverged}"
        )


if __name__ == "__main__":
    main()
