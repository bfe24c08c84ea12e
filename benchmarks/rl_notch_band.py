"""Put a classical controller's converged harmonic force into one speed band of a banded ARS model.

    python benchmarks/rl_notch_band.py --model controllers/rl/models/ars_realistic --band 2.49 --out DIR

A probe of the policy class: can the linear ARS policy on the banded mesh-phase references
(:mod:`controllers.rl.features`) hold the force a converged filter applies? It runs ``--controller``
(default ``notch-fxlms``, its realistic preset) on the realistic rig (:func:`gear_env.rig.realistic_rig`)
at the band's speed for ``--samples`` samples (``--seed``), fits the controller's commanded actions over
the last ``--window`` samples with ``c_0 + sum_h a_h sin(h phi) + b_h cos(h phi)``, ``h = 1..H`` (the
model's ``harmonics``; ``phi`` from the observation the command was computed from, as the policy sees it)
and writes the model with that band's reference weights replaced by ``a_h, b_h`` (every other weight, and
the velocity-feedback base, as they are). At the band's centre its weight is 1 and the other bands'
are zero to 1e-90, so there the policy commands the fitted lines plus the base's force. ``DIR`` gets
``model.zip`` and ``metadata.json`` (the source's, plus ``notch_band``). Exit 2 on bad input, before
anything is written.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", required=True, type=Path, help="a banded ARS model directory (gear-train --algo ars)")
    p.add_argument("--band", required=True, type=float, help="the band centre Omega to fill (one of the model's)")
    p.add_argument("--controller", default="notch-fxlms", help="the controller whose force is fitted")
    p.add_argument("--samples", type=int, default=8000, help="samples run")
    p.add_argument("--window", type=int, default=2000, help="the last samples fitted")
    p.add_argument("--seed", type=int, default=0, help="the episode seed")
    p.add_argument("--out", required=True, type=Path, help="output model directory (must not exist)")
    args = p.parse_args(argv)

    from controllers.rl.features import band_indices
    from controllers.rl.policy import ModelFileError, ars_model_files

    try:
        zip_path, meta = ars_model_files(args.model)
    except ModelFileError as exc:
        return _usage(str(exc))
    centres = [float(c) for c in meta["features"].get("speed_bands") or []]
    hits = band_indices(centres, args.band)
    if not hits:
        return _usage(f"--band {args.band:g}: not among the model's speed_bands {centres}")
    harmonics = int(meta["features"]["harmonics"])
    if args.samples < 1 or not 2 * harmonics + 1 < args.window <= args.samples:
        return _usage(f"--window {args.window}: give {2 * harmonics + 2}..--samples ({args.samples}) samples")
    if args.out.exists():
        return _usage(f"--out {args.out}: exists (give a new directory)")
    import controllers
    from gear_env.env import GearVibrationEnv
    from gear_env.rig import realistic_rig

    if args.controller not in controllers.available():
        return _usage(f"--controller {args.controller!r}: not a registered controller")

    env = GearVibrationEnv(realistic_rig(args.band))
    policy = controllers.make(args.controller, env=env)
    obs, _ = env.reset(seed=args.seed)
    policy.reset()
    k = len(env.sensors)
    actions, phases = np.empty((args.samples, len(env.actuators))), np.empty(args.samples)
    for i in range(args.samples):
        action, _ = policy.predict(obs, deterministic=True)
        actions[i], phases[i] = action, np.arctan2(obs[k], obs[k + 1])
        obs, *_ = env.step(action)
    coef = fit_lines(actions[-args.window :], phases[-args.window :], harmonics)

    import torch as th
    from torch.nn.utils import parameters_to_vector

    from controllers.rl.policy import load_sb3_model

    model = load_sb3_model("ars", zip_path)
    layer = model.policy.action_net[0]
    start = hits[0] * 2 * harmonics
    with th.no_grad():
        layer.weight[:, start : start + 2 * harmonics : 2] = th.as_tensor(coef[1 : 1 + harmonics].T)
        layer.weight[:, start + 1 : start + 2 * harmonics : 2] = th.as_tensor(coef[1 + harmonics :].T)
    model.weights = parameters_to_vector(model.policy.parameters()).detach()
    meta["notch_band"] = {
        "source": str(args.model),
        "band": args.band,
        "controller": args.controller,
        "episode": {"rig": "realistic", "seed": args.seed, "samples": args.samples, "fitted_last": args.window},
        "line_amplitudes": np.hypot(coef[1 : 1 + harmonics], coef[1 + harmonics :]).T.round(4).tolist(),
        "definition": "per actuator, the commanded action's mesh-order 1..H lines (fraction of force_limit)",
    }
    args.out.mkdir(parents=True)
    model.save(str(args.out / "model.zip"))
    (args.out / "metadata.json").write_text(json.dumps(meta, indent=2) + "\n")
    print(f"{args.out}: band {args.band:g} = {args.controller}'s lines {meta['notch_band']['line_amplitudes']}")
    return 0


def fit_lines(actions: np.ndarray, phases: np.ndarray, harmonics: int) -> np.ndarray:
    """Least squares of ``actions`` (n, J) on ``[1, sin(h phi).., cos(h phi)..]``: (1 + 2H, J)."""
    h = np.arange(1, harmonics + 1)
    basis = np.concatenate([np.ones((len(phases), 1)), np.sin(phases[:, None] * h), np.cos(phases[:, None] * h)], 1)
    return np.linalg.lstsq(basis, actions, rcond=None)[0]


def _usage(message: str) -> int:
    print(f"rl_notch_band: {message}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
