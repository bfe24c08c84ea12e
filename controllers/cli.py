"""``gear-identify``: secondary-path identification from the command line, written to a file."""

from __future__ import annotations

import argparse
import json
import sys

from gear_env.config import EnvConfig

#: the environment settings gear-identify exposes; each option's default is the EnvConfig field's
ENV_OPTIONS = ("excitation_frequency", "force_limit", "samples_per_mesh", "actuator_delay", "sensor_noise")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="gear-identify",
        description=identify_main.__doc__,
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        epilog="Exit status: 0 on success, 2 for an invalid option, 1 when the "
        "identification fails (e.g. the plant diverges).",
    )
    ap.add_argument("output", help="file to write (.npz)")
    defaults = EnvConfig()
    for name in ENV_OPTIONS:
        value = getattr(defaults, name)
        ap.add_argument(
            "--" + name.replace("_", "-"),
            type=type(value),
            default=value,
            help="environment setting (gear_env.config.EnvConfig)",
        )
    ap.add_argument("--samples", type=int, default=16384, help="samples per injection run")
    ap.add_argument("--injection-rms", type=float, default=None, help="N (default 10%% of the force limit)")
    ap.add_argument("--max-length", type=int, default=256, help="cap of the FIR length (taps)")
    ap.add_argument(
        "--harmonics",
        type=int,
        default=0,
        help="also measure the harmonic transfer matrix at orders m/M, m = 1..H*M (0: no)",
    )
    ap.add_argument("--subharmonic-denominator", type=int, default=1)
    ap.add_argument("--seed", type=int, default=12345)
    return ap


def identify_main(argv: list[str] | None = None) -> int:
    """Identify the secondary path of a ``GearVibration-v0`` configuration and save it (``.npz``)."""
    ap = build_parser()
    args = ap.parse_args(argv)
    from controllers.adaptive import mesh_orders
    from controllers.identification import identify_secondary_path
    from gear_env.env import GearVibrationEnv

    try:
        env = GearVibrationEnv(EnvConfig(**{name: getattr(args, name) for name in ENV_OPTIONS}))
        orders = mesh_orders(args.harmonics, args.subharmonic_denominator) if args.harmonics > 0 else None
        sp = identify_secondary_path(
            env,
            n_samples=args.samples,
            injection_rms=args.injection_rms,
            max_length=args.max_length,
            seed=args.seed,
            harmonic_orders=orders,
        )
    except ValueError as exc:
        ap.error(str(exc))  # exit 2
    except RuntimeError as exc:
        print(f"gear-identify: {exc}", file=sys.stderr)
        return 1
    path = sp.save(args.output)
    print(
        json.dumps(
            {
                "file": str(path),
                "fir_shape": list(sp.fir.shape),
                "decay_length": sp.decay_length,
                "truncated_energy": sp.truncated_energy,
                "cost": sp.cost,
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(identify_main())
