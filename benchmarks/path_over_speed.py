"""The secondary path over speed on a rig's run-up: magnitude and phase of the order-1 path.

Run: ``python benchmarks/path_over_speed.py [--rig paper|realistic] [--step 0.05] [--out docs/figures]``.

Identifies the path at the grid of ``vsmfxlms-tracking`` (the run-up scenario's env of ``--rig``, 0.4 -> 2.6,
grid ``--step`` apart from the start speed; :func:`controllers.identification.identify_path_over_speed`,
cached with ``$GEAR_AVC_CACHE``) and draws, for each (sensor, actuator) pair, the magnitude and the
phase of the order-1 gain ``P`` of the measured harmonic matrix against the speed, with the change of
phase between neighbouring grid speeds (the grid is fine enough where it stays well below 90 degrees).
The phase is unwrapped along the grid (as the kernel interpolates it); on the realistic rig along the
FIR's response, which turns smoothly, and the measured phase is drawn within 180 degrees of it.

On the realistic rig (a fixed 100 kHz) it draws beside the measured matrix the order-1 gain that the
realistic preset of ``vsmfxlms-tracking`` uses: the frequency response of the one FIR path identified
at the start speed, read at each grid speed's mesh frequency
(:func:`controllers.path_tracking.lti_harmonic_matrix`), and prints the largest difference between the
two at the period-1 speeds below 1.0 and above.

Writes ``path_over_speed.png`` (paper) or ``path_over_speed_realistic.png`` into ``--out`` and prints the
largest phase step.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np


def _order1(paths, orders, speeds, harmonic_at) -> np.ndarray:
    """``P[g, k, j]``: the order-1 complex gain of each grid speed's harmonic matrix."""
    from controllers.kernel.path_schedule import harmonic_gains

    return np.stack([harmonic_gains(harmonic_at(p, s))[0][0, :, :, 0] for p, s in zip(paths, speeds, strict=True)])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rig", default="paper", help="paper (default) or realistic")
    ap.add_argument("--step", type=float, default=0.05, help="grid spacing in Omega")
    ap.add_argument("--out", default="docs/figures", help="output folder")
    args = ap.parse_args(argv)
    if args.rig not in ("paper", "realistic"):
        print(f"path_over_speed.py: --rig {args.rig!r} is unknown: choose paper or realistic", file=sys.stderr)
        return 2
    if not (0.0 < args.step <= 1.0):
        print(f"path_over_speed.py: --step {args.step!r} is invalid: give a grid spacing in (0, 1]", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import controllers
    from controllers.path_tracking import harmonic_at
    from gear_bench.scenarios.catalog import get_scenario
    from gear_env.env import GearVibrationEnv

    _, spec = get_scenario("run-up", args.rig).cases(1.0, args.rig)[0]
    env = GearVibrationEnv(spec.env)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        # the measured harmonic matrix at every grid speed (on the paper rig the preset's own model)
        ctrl = controllers.make("vsmfxlms-tracking", env=env, path_speed_step=args.step, harmonic_model="measured")
        ctrl.prepare(env, 0)
        fir_ctrl = None
        if args.rig == "realistic":  # the preset's model: one FIR, read at each grid speed's orders
            fir_ctrl = controllers.make("vsmfxlms-tracking", env=env, path_speed_step=args.step, harmonic_model="fir")
            fir_ctrl.prepare(env, 0)
    over = ctrl.path_over_speed
    P = _order1(over.paths, ctrl.orders, over.speeds, lambda p, s: harmonic_at(ctrl, p, s))
    curves = [("measured", P, ".-")]
    if fir_ctrl is not None:
        fo = fir_ctrl.path_over_speed
        Pf = _order1(fo.paths, fir_ctrl.orders, fo.speeds, lambda p, s: harmonic_at(fir_ctrl, p, s))
        curves.append(("FIR at the start speed", Pf, "-"))
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ref_phase = np.unwrap(np.angle(curves[-1][1]), axis=0)  # the FIR's phase turns smoothly: unwrap along it
    for c, (what, G, style) in enumerate(curves):
        # each curve's phase about the reference's, wrapped to +-180 degrees there (no unwrapping through noise)
        phase = np.degrees(ref_phase + np.angle(G * np.exp(-1j * ref_phase)))
        for k, sensor in enumerate(ctrl.error_sensors):
            for j, actuator in enumerate(env.actuators):
                colour = colours[(k * len(env.actuators) + j) % len(colours)]
                label = f"{sensor} <- {actuator} ({what})"
                lw = 1.0 if c == 0 else 2.0
                ax[0].semilogy(over.speeds, np.abs(G[:, k, j]), style, color=colour, lw=lw, label=label, alpha=0.8)
                ax[1].plot(over.speeds, phase[:, k, j], style, color=colour, lw=lw, alpha=0.8)
                if c == 0:
                    step = np.degrees(np.abs(np.angle(G[1:, k, j] / G[:-1, k, j])))
                    ax[2].plot(over.speeds[1:], step, ".-", color=colour)
    unit = "accelerometer units per F_u" if args.rig == "realistic" else "b_c per F_u"
    ax[0].set_ylabel(f"|P| order 1 ({unit})")
    ax[1].set_ylabel("phase (deg)")
    ax[2].set_ylabel("phase step (deg, measured)")
    ax[2].axhline(90.0, color="k", lw=0.5)
    ax[2].set_xlabel("Omega")
    ax[0].legend(fontsize=6)
    grid = f"grid {args.step:g}, {over.speeds.size} speeds"
    ax[0].set_title(f"order-1 secondary path over speed, {args.rig} rig ({grid})")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    name = "path_over_speed.png" if args.rig == "paper" else f"path_over_speed_{args.rig}.png"
    fig.savefig(out / name, dpi=90)
    steps = np.degrees(np.abs(np.angle(P[1:] / P[:-1])))
    g = np.unravel_index(int(np.argmax(steps)), steps.shape)
    print(f"largest phase step {steps.max():.0f} deg between Omega {over.speeds[g[0]]:g} and {over.speeds[g[0] + 1]:g}")
    if fir_ctrl is not None:
        diff = np.abs(20 * np.log10(np.abs(Pf) / np.abs(P)))
        dph = np.abs(np.degrees(np.angle(Pf / P)))
        for lo, hi in ((0.0, 1.0), (1.0, 9.0)):
            m = (over.speeds >= lo) & (over.speeds < hi)
            print(
                f"FIR vs measured, Omega {lo:g}-{hi:g}: median |dB| {np.median(diff[m]):.1f} "
                f"(max {diff[m].max():.1f}), "
                f"median |phase| {np.median(dph[m]):.0f} deg (max {dph[m].max():.0f})"
            )
    print(f"written: {out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
