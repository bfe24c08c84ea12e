"""The secondary path over speed on the paper rig's run-up: magnitude and phase of the order-1 path.

Run: ``python benchmarks/path_over_speed.py [--step 0.05] [--out docs/figures]``.

Identifies the path at the grid of ``vsmfxlms-tracking`` (the run-up scenario's env, 0.4 -> 2.6, grid
``--step`` apart from the start speed; :func:`controllers.identification.identify_path_over_speed`,
cached with ``$GEAR_AVC_CACHE``) and draws, for each (sensor, actuator) pair, the magnitude and the
phase (unwrapped along the grid, as the kernel interpolates it) of the order-1 gain ``P`` of the
measured harmonic matrix against the speed, with the change of phase between neighbouring grid
speeds (the grid is fine enough where it stays well below 90 degrees). Writes
``path_over_speed.png`` into ``--out`` and prints the largest phase step.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--step", type=float, default=0.05, help="grid spacing in Omega")
    ap.add_argument("--out", default="docs/figures", help="output folder")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import controllers
    from controllers.kernel.path_schedule import harmonic_gains
    from gear_bench.scenarios.catalog import SCENARIOS
    from gear_env.env import GearVibrationEnv

    _, spec = SCENARIOS["run-up"].cases(1.0)[0]
    env = GearVibrationEnv(spec.env)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        ctrl = controllers.make("vsmfxlms-tracking", env=env, path_speed_step=args.step)
    ctrl.prepare(env, 0)
    over = ctrl.path_over_speed
    P = np.stack([harmonic_gains(p.harmonic_matrix_for(ctrl.orders))[0][0, :, :, 0] for p in over.paths])  # (G, K, J)
    phase = np.degrees(np.unwrap(np.angle(P), axis=0))
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for k, sensor in enumerate(ctrl.error_sensors):
        for j, actuator in enumerate(env.actuators):
            label = f"{sensor} <- {actuator}"
            ax[0].semilogy(over.speeds, np.abs(P[:, k, j]), ".-", label=label)
            ax[1].plot(over.speeds, phase[:, k, j], ".-", label=label)
            ax[2].plot(over.speeds[1:], np.abs(np.diff(phase[:, k, j])), ".-", label=label)
    ax[0].set_ylabel("|P| order 1 (b_c per F_u)")
    ax[1].set_ylabel("phase (deg, unwrapped)")
    ax[2].set_ylabel("phase step (deg)")
    ax[2].axhline(90.0, color="k", lw=0.5)
    ax[2].set_xlabel("Omega")
    ax[0].legend(fontsize=7)
    ax[0].set_title(f"order-1 secondary path over speed (grid {args.step:g}, {over.speeds.size} speeds)")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out / "path_over_speed.png", dpi=110)
    steps = np.abs(np.diff(phase, axis=0))
    g = np.unravel_index(int(np.argmax(steps)), steps.shape)
    print(f"largest phase step {steps.max():.0f} deg between Omega {over.speeds[g[0]]:g} and {over.speeds[g[0] + 1]:g}")
    print(f"written: {out / 'path_over_speed.png'}")


if __name__ == "__main__":
    main()
