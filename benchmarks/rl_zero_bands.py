"""Set speed bands of a trained banded ARS model to zero: there the policy is its velocity-feedback base.

    python benchmarks/rl_zero_bands.py --model /tmp/runs/warm/final --bands 1.05 2.49 --speed --out DIR

A linear ARS policy on banded references (``features.speed_bands``, :mod:`controllers.rl.features`)
holds one harmonic feedforward per band; with ``velocity_gain`` its output is a residual on velocity
feedback, so a band whose weights are zero is velocity feedback at that band's speed (the other bands'
weights are ``exp(-((Omega - c_b) / width)^2 / 2)``, 2e-22 at 0.5 apart with the width 0.05).
``--speed`` also zeroes the weight of the tachometer feature ``(Omega - 1.5) / 1.1``, a constant force
at every speed, so that at those bands the policy is the base exactly. This keeps only what a training
step learned where the benchmark says it helps: the ARS return is the housing acceleration in total over
a short window from switching on, and a band can raise the benchmark's mesh-order score while lowering
that return. ``DIR`` gets ``model.zip`` and ``metadata.json`` (the source's, plus ``band_selection``:
the bands zeroed and the source model). Exit 2 on bad input, before anything is written.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", required=True, type=Path, help="a model directory written by gear-train --algo ars")
    p.add_argument("--bands", required=True, type=float, nargs="+", help="the band centres Omega to zero")
    p.add_argument("--speed", action="store_true", help="also zero the tachometer feature's weight")
    p.add_argument("--out", required=True, type=Path, help="output model directory (must not exist)")
    args = p.parse_args(argv)

    from controllers.rl.features import band_columns, band_indices
    from controllers.rl.policy import ModelFileError, ars_model_files

    try:
        zip_path, meta = ars_model_files(args.model)
    except ModelFileError as exc:
        return _usage(str(exc))
    centres = [float(c) for c in meta["features"].get("speed_bands") or []]
    missing = [b for b in args.bands if not band_indices(centres, b)]
    if missing:
        return _usage(f"--bands {missing}: not among the model's speed_bands {centres}")
    if args.out.exists():
        return _usage(f"--out {args.out}: exists (give a new directory)")

    import torch as th
    from torch.nn.utils import parameters_to_vector

    from controllers.rl.policy import load_sb3_model

    model = load_sb3_model("ars", zip_path)
    layer = model.policy.action_net[0]
    harmonics = int(meta["features"]["harmonics"])
    n_refs = 2 * harmonics * len(centres)
    with th.no_grad():
        for b in args.bands:
            layer.weight[:, band_columns(harmonics, band_indices(centres, b)[0])] = 0.0
        if args.speed:
            layer.weight[:, -1] = 0.0
    model.weights = parameters_to_vector(model.policy.parameters()).detach()
    w = layer.weight.detach().numpy()
    meta["band_selection"] = {
        "source": str(args.model),
        "zeroed_bands": list(args.bands),
        "zeroed_speed_weight": bool(args.speed),
        "kept_bands": [c for c in centres if c not in args.bands],
        "reference_weights_norm": [
            round(float(np.linalg.norm(w[:, band_columns(harmonics, k)])), 4) for k in range(len(centres))
        ],
        "speed_weight": [round(float(x), 5) for x in w[:, n_refs:].reshape(-1)],
    }
    args.out.mkdir(parents=True)
    model.save(str(args.out / "model.zip"))
    (args.out / "metadata.json").write_text(json.dumps(meta, indent=2) + "\n")
    shutil.copystat(zip_path.parent / "metadata.json", args.out / "metadata.json")
    print(f"{args.out}: bands {args.bands} zeroed{' and the speed weight' if args.speed else ''}")
    return 0


def _usage(message: str) -> int:
    print(f"rl_zero_bands: {message}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
