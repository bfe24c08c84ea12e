"""Per-band credit for the batched ARS (``credit: bands``): each speed band learns from its own speeds.

A linear policy on banded references (``features.speed_bands``, :func:`controllers.rl.features.band_weights`)
holds one harmonic feedforward per band. At a training frequency ``f_t`` band ``b``'s references are
weighted by ``w_b(f_t)``, which is about zero for every band but the one at ``f_t``, so the return at
``f_t`` depends on that band's columns (its references and tracked lines, and the shared ones: memory,
speed) only. sb3-contrib's ARS
update steps every weight along the return averaged over all frequencies; a band's columns then take
the finite differences of every other frequency as noise, which grows with the number of bands (a
random walk of about ``learning_rate`` per update per weight, independent of the band's own signal).

Here the update is ARS's (Mania, Guy & Recht, "Simple random search of static linear policies is
competitive for reinforcement learning", NeurIPS 2018: ``W += lr / (b sigma_R) sum_k (R_k+ - R_k-) d_k``
over the ``b`` best directions, ``sigma_R`` the standard deviation of their returns) applied to each
group of columns separately, with the group's own return::

    R_g = sum_t m_gt r_t / sum_t m_gt

``r_t`` the candidate's return on task ``t`` (a training frequency: ``-10 log10`` of its cost; a ramp:
minus its dB change), ``m_gt`` the group's weight on that task: ``w_b(f_t)`` for band ``b``'s
reference columns, the band's mean weight over a ramp's speeds for a ramp, and 1 for every task for
the shared columns (which therefore take ARS's joint return, as before). The directions, the
candidates and the rollouts are ARS's; only the credit per column differs. This is the block-separable
case of random search with per-coordinate returns (a separable objective has a separable gradient).
A group whose tasks' weights sum to under :data:`MIN_TASK_WEIGHT` (a band no training task reaches) is
not stepped.
"""

from __future__ import annotations

import numpy as np
import torch as th

from controllers.rl.features import FeatureConfig, band_columns, band_weights, line_columns

__all__ = ["CREDITS", "MIN_TASK_WEIGHT", "column_groups", "task_weights", "band_credit_step"]

CREDITS = ("joint", "bands")  # ARS's own update; per-band credit (module docstring)
MIN_TASK_WEIGHT = 1e-3
RAMP_SPEEDS = 201  # speeds a ramp's mean band weight is averaged over (linear in speed, as ramp_schedule)


def column_groups(config: FeatureConfig, n_features: int, n_sensors: int = 0, n_actions: int = 0) -> np.ndarray:
    """Per feature column, its group: band ``b`` (``0..B-1``) for band ``b``'s references and tracked lines
    (``features.line_orders``; their columns need the sensors ``n_sensors`` and actions ``n_actions``), ``B``
    for the rest."""
    n_bands = len(config.speed_bands)
    groups = np.full(n_features, n_bands, dtype=np.int64)
    if config.line_orders and n_bands and n_sensors < 1:
        raise ValueError("column_groups: the tracked lines' columns need n_sensors (and n_actions)")
    for b in range(n_bands):
        groups[band_columns(config.harmonics, b)] = b
        if config.line_orders:
            groups[line_columns(config, n_sensors, n_actions, b)] = b
    return groups


def task_weights(config: FeatureConfig, frequencies, ramps) -> np.ndarray:
    """``m`` of shape (B + 1, tasks): each band's weight on every task (module docstring), then the shared row.

    ``frequencies``: the training frequencies; ``ramps``: the ``(from, to)`` speeds of the ramps run, in
    the order their returns follow the frequencies'."""
    n_bands = len(config.speed_bands)
    columns = [band_weights(config, float(f)) for f in frequencies]
    columns += [band_weights(config, np.linspace(float(a), float(b), RAMP_SPEEDS)).mean(axis=0) for a, b in ramps]
    m = np.ones((n_bands + 1, len(columns)))
    if n_bands and columns:
        m[:n_bands] = np.stack(columns, axis=1)
    return m


def band_credit_step(
    weights: th.Tensor,
    deltas: th.Tensor,
    task_returns: np.ndarray,
    m: np.ndarray,
    groups: np.ndarray,
    n_actions: int,
    n_top: int,
    learning_rate: float,
) -> tuple[th.Tensor, float]:
    """ARS's step with per-group returns; returns the new weights and the mean step size over the groups.

    ``weights`` (P,) the flat policy (``W`` row-major: ``n_actions`` rows of the features); ``deltas``
    (n_delta, P) the unit directions; ``task_returns`` (2 n_delta, tasks), the candidates ``+d`` first;
    ``m`` (B + 1, tasks) :func:`task_weights`; ``groups`` (features,) :func:`column_groups`."""
    n_delta = deltas.shape[0]
    r = np.asarray(task_returns, dtype=np.float64)
    if r.shape != (2 * n_delta, m.shape[1]):
        raise ValueError(f"task returns of shape {r.shape}, expected {(2 * n_delta, m.shape[1])}")
    d = deltas.cpu().numpy().astype(np.float64)
    column_group = np.tile(groups, n_actions)  # per flat weight
    step = np.zeros(d.shape[1])
    sizes = []
    for g in range(m.shape[0]):
        total = m[g].sum()
        cols = np.flatnonzero(column_group == g)
        if total < MIN_TASK_WEIGHT or cols.size == 0:
            continue
        returns = r @ m[g] / total
        plus, minus = returns[:n_delta], returns[n_delta:]
        top = np.argsort(-np.maximum(plus, minus), kind="stable")[:n_top]
        spread = np.concatenate([plus[top], minus[top]]).std(ddof=1) if n_top > 1 else 0.0
        size = learning_rate / (n_top * spread + 1e-6)
        step[cols] = size * ((plus[top] - minus[top]) @ d[top][:, cols])
        sizes.append(size)
    new = weights + th.as_tensor(step, dtype=weights.dtype, device=weights.device)
    return new, float(np.mean(sizes)) if sizes else 0.0
