"""``gear-identify``: secondary-path identification from the command line, written to a file."""

from __future__ import annotations

import argparse
import json


def identify_main(argv: list[str] | None = None) -> int:
    """Identify the secondary path of a ``GearVibration-v0`` configuration and save it (``.npz``)."""
    ap = argparse.ArgumentParser(prog="gear-identify", description=identify_main.__doc__)
    ap.add_argument("output", help="file to write (.npz)")
    ap.add_argument("--excitation-frequency", type=float, default=0.52)
    ap.add_argument("--force-limit", type=float, default=2000.0)
    ap.add_argument("--samples-per-mesh", type=int, default=20)
    ap.add_argument("--actuator-delay", type=int, default=0)
    ap.add_argument("--sensor-noise", type=float, default=0.0)
    ap.add_argument("--samples", type=int, default=16384, help="samples per injection run")
    ap.add_argument("--injection-rms", type=float, default=None, help="N (default 10%% of the force limit)")
    ap.add_argument("--max-length", type=int, default=256, help="cap of the FIR length (taps)")
    ap.add_argument("--harmonics", type=int, default=0,
                    help="also measure the harmonic transfer matrix at orders m/M, m = 1..H*M (0: no)")
    ap.add_argument("--subharmonic-denominator", type=int, default=1)
    ap.add_argument("--seed", type=int, default=12345)
    args = ap.parse_args(argv)
    from controllers.adaptive import mesh_orders
    from controllers.secondary_path import identify_secondary_path
    from gear_env.env import GearVibrationEnv

    env = GearVibrationEnv(excitation_frequency=args.excitation_frequency, force_limit=args.force_limit,
                           samples_per_mesh=args.samples_per_mesh, actuator_delay=args.actuator_delay,
                           sensor_noise=args.sensor_noise)
    orders = mesh_orders(args.harmonics, args.subharmonic_denominator) if args.harmonics > 0 else None
    sp = identify_secondary_path(env, n_samples=args.samples, injection_rms=args.injection_rms,
                                 max_length=args.max_length, seed=args.seed, harmonic_orders=orders)
    path = sp.save(args.output)
    print(json.dumps({"file": str(path), "fir_shape": list(sp.fir.shape), "decay_length": sp.decay_length,
                      "truncated_energy": sp.truncated_energy, "cost": sp.cost}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(identify_main())
