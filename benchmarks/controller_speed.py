"""Performance ratios of the adaptive controllers (issue 4), measured side by side in one run.

1. closed loop (plant + VSMFxLMS in one compiled loop, ``rollout_compiled``) vs the plant
   alone (``GearSystem.run`` with no forces), samples per second: target >= 0.6x;
2. the filter update alone (``controller_update``, broadband FxLMS of length L, J = K = 1
   equivalent work) vs a plain Python/NumPy LMS loop and padasip's ``FilterLMS.adapt`` of the
   same length, updates per second: target >= 10x.

    python benchmarks/controller_speed.py [--repeats 5]
"""

# ruff: noqa: B023  (the timed closures run inside their loop iteration)
from __future__ import annotations

import argparse
import time

import numpy as np


def median_rate(fn, n, repeats):
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        rates.append(n / (time.perf_counter() - t0))
    return float(np.median(rates))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    import controllers
    from controllers.kernels import run_updates
    from controllers.secondary_path import SecondaryPath, default_force_unit
    from gear_env.env import GearVibrationEnv

    n = 8000
    env = GearVibrationEnv(excitation_frequency=0.52)
    ctrl = controllers.make("vsmfxlms", env=env, harmonics=5, subharmonic_denominator=1)
    controllers.run_episode(ctrl, env, 200, seed=0)  # compile
    env.reset(seed=0)
    step0 = env.step_count
    xs = env.state.copy()

    def plant():
        env.system.run(xs, n, step=step0, record=True)

    def loop():
        controllers.run_episode(ctrl, env, n, seed=0)

    plant()
    r_plant = median_rate(plant, n, args.repeats)
    r_loop = median_rate(loop, n, args.repeats)
    print(f"plant alone {r_plant:,.0f} samples/s; plant + vsmfxlms (L_S={ctrl.info['secondary_path_length']}, "
          f"orders={len(ctrl.orders)}, L_W={ctrl._Lw}) {r_loop:,.0f} samples/s; ratio {r_loop / r_plant:.2f} "
          "(target >= 0.6)")

    # update alone: single channel broadband FxLMS, filter length L, identity path of 1 tap
    for L in (16, 64):
        s = np.zeros((2, 2, 1))
        s[0, 0, 0] = s[1, 1, 0] = 1.0
        sp = SecondaryPath(s, s, 20, env.sample_time, default_force_unit(env), 1, 0.0)
        f = controllers.make("fxlms", env=env, secondary_path=sp, filter_length=L, step_size=1e-4,
                             reference="sensor")
        m = 20000
        obs = np.zeros((m, 8), dtype=np.float32)
        obs[:, :2] = np.random.default_rng(0).normal(size=(m, 2)) * 0.1
        obs[:, 3] = 1.0
        acts = np.zeros((m, 2))
        args_k = f._kernel_args()

        def kern():
            run_updates(obs, *args_k, acts)

        kern()
        # the kernel does a 2x2 multichannel update (4 filtered-reference lines, 4 weight sets):
        r_kern = median_rate(kern, m, args.repeats)

        def numpy_lms():
            w = np.zeros(L)
            xb = np.zeros(L)
            for i in range(m):
                xb[1:] = xb[:-1]
                xb[0] = obs[i, 0]
                y = w @ xb
                e = obs[i, 1] - y
                w += 1e-4 * e * xb

        r_np = median_rate(numpy_lms, m, args.repeats)
        line = (f"L={L}: compiled 2x2 FxLMS update {r_kern:,.0f}/s vs NumPy LMS "
                f"{r_np:,.0f}/s: {r_kern / r_np:.1f}x")
        try:
            import padasip as pa

            filt = pa.filters.FilterLMS(L, mu=1e-4, w="zeros")
            xb = np.zeros(L)

            def pada():
                for i in range(m):
                    xb[1:] = xb[:-1]
                    xb[0] = obs[i, 0]
                    filt.adapt(obs[i, 1], xb)

            r_pa = median_rate(pada, m, args.repeats)
            line += f"; padasip adapt {r_pa:,.0f}/s: {r_kern / r_pa:.1f}x"
            # inside the compiled closed loop the update costs (1/r_loop - 1/r_plant) per sample
            line += f"; in-loop update {1.0 / max(1e-12, 1.0 / r_loop - 1.0 / r_plant):,.0f}/s"
        except ImportError:
            line += "; padasip not installed (pip install gear-avc[bench])"
        print(line + " (target >= 10x)")


if __name__ == "__main__":
    main()
