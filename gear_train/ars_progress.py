"""The batched ARS's training curve: ``progress.csv`` in a ``gear-train`` run folder, one row per update."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

__all__ = ["PROGRESS_COLUMNS", "training_progress", "trim_progress"]


PROGRESS_COLUMNS = ("update", "timesteps", "wall_s", "mean_db", "best_db", "ramp_db")


def training_progress(path: Path, model, returns: np.ndarray, ramp_db: np.ndarray | None) -> None:
    """Append one update's row to the training curve ``path`` (CSV, :data:`PROGRESS_COLUMNS`).

    ``mean_db`` / ``best_db``: the candidates' mean and best cost in dB (minus their return: the training
    score, 0 dB = uncontrolled, lower is better), so the curve is the score ARS climbs, on its own
    rollouts; ``ramp_db`` the ramps' mean dB (empty without ramps); ``wall_s`` since this ``learn`` call.
    """
    new = not path.is_file()
    row = (
        model._n_updates + 1,
        int(model.num_timesteps),
        f"{time.perf_counter() - model._clock_start:.1f}",
        f"{float(-np.mean(returns)):.4f}",
        f"{float(-np.max(returns)):.4f}",
        "" if ramp_db is None else f"{float(np.mean(ramp_db)):.4f}",
    )
    with open(path, "a", encoding="utf-8") as f:
        if new:
            f.write(",".join(PROGRESS_COLUMNS) + "\n")
        f.write(",".join(str(v) for v in row) + "\n")


def trim_progress(path: Path, timesteps: int) -> None:
    """Drop the rows of the training curve ``path`` past ``timesteps`` (a run resumed from its checkpoint
    repeats those updates; the curve keeps one row per update)."""
    if not path.is_file():
        return
    lines = path.read_text(encoding="utf-8").splitlines()
    kept = lines[:1] + [ln for ln in lines[1:] if ln and int(ln.split(",")[1]) <= timesteps]
    path.write_text("\n".join(kept) + "\n", encoding="utf-8")
