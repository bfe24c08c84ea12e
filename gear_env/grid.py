"""The phase grid: RK4 step boundaries of one mesh period, with every switch on a boundary.

Every mesh period is cut into ``samples_per_mesh`` control samples of ``substeps`` RK4 steps;
inside a sample the step boundaries are uniform except that the nearest one is moved onto each
switching phase (``s = eps - 1`` where a pair leaves, and the pitch points where friction
reverses), so the discontinuities of the right-hand side never fall inside a step. Control
samples stay equally spaced in time (a whole number per mesh period: tachometer-synchronous
sampling). :mod:`gear_env.dynamics` walks the grid with an integer step counter.
"""

from __future__ import annotations

import numpy as np

from .params import KERNEL_LAYOUT

__all__ = ["phase_grid"]

_eps, _parm, _L0, _pb = (KERNEL_LAYOUT.index(k) for k in ("eps", "pitch_arm", "L0", "pb"))


def phase_grid(p: np.ndarray, samples_per_mesh: int, substeps: int) -> np.ndarray:
    """RK4 step boundaries of one mesh period, with every switching phase on a boundary.

    Uniform steps of ``1 / (samples_per_mesh * substeps)``; inside each control sample the
    boundary nearest to a switch (pair 2 leaving at ``eps - 1``, friction reversal of either
    pair) is moved onto it, so sample instants stay exactly uniform in time. With
    ``substeps == 1`` every boundary is a sample instant, and the one nearest to each switch
    moves (by less than half a step).
    """
    n = samples_per_mesh * substeps
    grid = np.arange(n + 1, dtype=np.float64) / n
    switches = [p[_eps] - 1.0]
    for offset in (0.0, 1.0):  # pitch-point crossing of pair 1 and of pair 2
        s_p = (p[_parm] - p[_L0]) / p[_pb] - offset
        if 0.0 < s_p < 1.0:
            switches.append(s_p)
    for sw in switches:
        j = int(round(sw * n))
        if j % substeps == 0 and substeps > 1:  # keep sample boundaries: use the neighbour boundary
            j = j + 1 if sw * n > j else j - 1
        j = min(max(j, 1), n - 1)
        grid[j] = sw
    if np.any(np.diff(grid) <= 0):
        raise ValueError(
            f"samples_per_mesh * substeps = {n} is too small to resolve the mesh switches; use more substeps"
        )
    return grid
