"""The fixed-sample-rate mode: a constant sample time at any speed, steps cut at the switches.

With ``sample_rate`` set, a control sample lasts ``1 / sample_rate`` seconds whatever the speed,
the way most DSP controllers run. The mesh phase is kept as an integer mesh-period count plus
a fraction; a sample advances it by ``sample_time / T_mesh`` (the speed is held over the
sample). The sample is cut into ``substeps`` RK4 steps of equal duration, and a step that would
straddle a switching phase of the right-hand side (a pair entering at the integer phase, pair 2
leaving at ``eps - 1``, the friction reversals at the pitch points) is split there
(:func:`~gear_env.dynamics.rk4_step` per piece), so each piece integrates one smooth branch as
on the phase grid. The phase at the sample instant is exact (no grid to round to), so the
mesh-phase references of the observation stay exact.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .dynamics import P, crack_factors, rk4_step
from .jit import CALLEE

__all__ = ["switch_phases", "advance_fixed", "PHASE_TOL"]

PHASE_TOL = 1e-12  # mesh periods: a switch closer than this to a step end is taken as on it
_eps, _parm, _L0, _pb, _Tmesh, _crack = P.eps, P.pitch_arm, P.L0, P.pb, P.T_mesh, P.crack


def switch_phases(p: np.ndarray) -> np.ndarray:
    """Sorted switching phases of one mesh period in (0, 1), then 1.0 (the next pair's entry)."""
    sw = [float(p[_eps]) - 1.0]
    for offset in (0.0, 1.0):  # pitch-point crossing of pair 1 and of pair 2
        s_p = (p[_parm] - p[_L0]) / p[_pb] - offset
        if 0.0 < s_p < 1.0:
            sw.append(float(s_p))
    return np.array(sorted(s for s in sw if 0.0 < s < 1.0) + [1.0])


@nb.njit(**CALLEE)
def advance_fixed(x, period, frac, dphase, substeps, u, p, switches, work):
    """Advance ``x`` in place by ``dphase`` mesh periods from phase ``period + frac``.

    ``substeps`` steps of equal duration, each split at the ``switches`` inside it (module
    docstring). Returns the new ``(period, frac)``, ``0 <= frac < 1``.
    """
    T = p[_Tmesh]
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    c = frac  # position in mesh periods relative to the start period
    for k in range(1, substeps + 1):
        target = frac + dphase * (k / substeps)
        while c < target:
            m = math.floor(c + PHASE_TOL)  # the period the step lies in (relative)
            e = target
            for b in switches:  # the first switch ahead of c (1.0 always is)
                if m + b > c + PHASE_TOL:
                    if m + b < e:
                        e = m + b
                    break
            if p[_crack] != 0.0:
                crack_factors(p, period + int(m))
            rk4_step(x, c - m, e - m, (e - c) * T, u, p, k1, k2, k3, k4, tmp)
            c = e
    m = math.floor(c + PHASE_TOL)
    f = c - m
    if f < 0.0:  # within PHASE_TOL below the next period: its start
        f = 0.0
    return period + int(m), f
