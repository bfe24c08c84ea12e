r"""The secondary path over speed: the FIR model and the notch's harmonic matrix at the tachometer speed.

Under tachometer-synchronous sampling the secondary path *in samples* changes with the speed,
so a path model identified at one speed is wrong at another (at 0.52 the order-1 gain of the
gear's path is ``+3.9`` b_c per force unit, at 0.8 ``-1.6``: 180 degrees off). The path is
identified at a grid of constant speeds ``s_0 < ... < s_{G-1}``
(:func:`controllers.identification.identify_path_over_speed`) and every sample
:func:`follow_speed` sets the model for the tachometer speed ``s`` between ``s_g`` and
``s_{g+1}``, ``t = (s - s_g) / (s_{g+1} - s_g)``:

- FIR taps linearly, ``Sh = (1 - t) Sh_g + t Sh_{g+1}`` (the grid FIRs zero-padded to the longest);
- the harmonic matrix by magnitude and unwrapped phase of its complex gains. A real 2 x 2 block
  ``C[m, k, j, o, c, ab]`` (input sin / cos at order ``o``, output sin / cos at order ``m``) is the
  map ``Y = P U + Q conj(U)`` of complex amplitudes (input ``Re(U e^{i o Phi})``, output
  ``Re(Y e^{i m Phi})``), with::

      P = ((C11 + C00) + i (C01 - C10)) / 2,      Q = ((C11 - C00) - i (C10 + C01)) / 2

  ``P`` is the gain a linear time-invariant path has (``Q = 0`` for the FIR's diagonal blocks:
  ``P = G``); ``Q`` is the mirror part of a periodically time-varying one. ``|P|, |Q|`` are
  interpolated linearly and so are their phases, unwrapped along the grid at build time
  (``numpy.unwrap``: neighbouring grid speeds differ by less than ``pi``), so a phase that crosses
  ``+-pi`` between two grid speeds turns continuously instead of passing through zero gain;
- the per-order power and the Newton matrix of the matrix normalisation linearly between the
  grid's (a convex combination of positive definite matrices is one: the preconditioner stays a
  descent direction; exact at the grid speeds, an approximation of ``(C^T C / 2 + rho I)^-1`` between).

The notch's slew bound (:func:`limit_notch_slew`, ``notch_slew_limit``): the output of actuator ``j``,
``sum_o A_jo sin(o Phi + phi_jo)``, changes at most at ``sum_o A_jo 2 pi o f_mesh`` (N/s), so when that
exceeds the amplifier's slew rate ``S`` at the tachometer speed the actuator's notch weights are scaled
down onto the bound. The force then stays the sum of sinusoids the filter and its model assume instead
of the triangle a slew-limited amplifier makes of a larger command (harmonics the model does not hold,
and weights that wind up against a force that does not come): the rescaling constraint of Qiu & Hansen,
"A study of time-domain FXLMS algorithms with control output constraint", J. Acoust. Soc. Am. 109 (6),
2815-2823 (2001), on the slew rate instead of the amplitude, for the notch's sinusoids
(``F_max = S / (2 pi f)`` for one line).

At a grid speed (and outside the grid: the end entry, held) the grid's own model is copied, so a
filter at the constant speed of a one-speed grid runs exactly as the filter identified there.
The model is recomputed only when the speed changes. The filter weights are kept: one filter
that follows the speed.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .build import notch_config
from .records import PathScheduleConfig
from .references import PART

__all__ = [
    "follow_speed",
    "limit_notch_slew",
    "path_schedule_config",
    "no_path_schedule",
    "harmonic_gains",
    "harmonic_blocks",
    "lti_harmonic_matrix",
]


@nb.njit(**PART)
def _bracket(speeds, s):
    """``(g, t)``: ``s = (1 - t) s_g + t s_{g+1}``; ``t = 0`` at a grid speed and outside the grid (end held)."""
    G = speeds.shape[0]
    if G == 1 or s <= speeds[0]:
        return 0, 0.0
    if s >= speeds[G - 1]:
        return G - 1, 0.0
    lo, hi = 0, G - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if speeds[mid] <= s:
            lo = mid
        else:
            hi = mid
    return lo, (s - speeds[lo]) / (speeds[lo + 1] - speeds[lo])


@nb.njit(**PART)
def _copy_grid(ps, st, g):
    """The model of grid speed ``g``, exactly."""
    st.sh[:] = ps.fir[g]
    st.harmonic[:] = ps.table[g]
    st.order_power[:] = ps.order_power[g]
    st.newton[:] = ps.newton[g]


@nb.njit(**PART)
def _interpolate_harmonic(cfg, st, g, t):
    """The notch table between grid speeds ``g`` and ``g + 1``: ``|P|, |Q|`` and their unwrapped phases.

    An entry dropped (0) in both neighbours' tables stays 0 (the tolerance of ``harmonic_tolerance``).
    """
    ps = cfg.path_schedule
    K, J, No = cfg.n_err, cfg.n_act, cfg.notch.n_orders
    mag, ph, t0, t1 = ps.magnitude, ps.phase, ps.table[g], ps.table[g + 1]
    u = 1.0 - t
    for m in range(No):
        for k in range(K):
            for j in range(J):
                for o in range(No):
                    e = ((m * K + k) * J + j) * No + o
                    pm = u * mag[g, 0, e] + t * mag[g + 1, 0, e]
                    pp = u * ph[g, 0, e] + t * ph[g + 1, 0, e]
                    qm = u * mag[g, 1, e] + t * mag[g + 1, 1, e]
                    qp = u * ph[g, 1, e] + t * ph[g + 1, 1, e]
                    pr, pi = pm * math.cos(pp), pm * math.sin(pp)
                    qr, qi = qm * math.cos(qp), qm * math.sin(qp)
                    q = ((k * J + j) * No + o) * 2
                    # P - Q = C00 + i C01, P + Q = C11 - i C10
                    vals = (pr - qr, pi - qi, -(pi + qi), pr + qr)  # C00, C01, C10, C11
                    for c in range(2):
                        for ab in range(2):
                            v = vals[2 * c + ab]
                            if t0[m, ab, q + c] == 0.0 and t1[m, ab, q + c] == 0.0:
                                v = 0.0
                            st.harmonic[m, ab, q + c] = v


@nb.njit(**PART)
def follow_speed(cfg, st):
    """The path model (``st.sh``, the notch table, per-order power, Newton matrix) at the speed ``st.speed``.

    Recomputed only when the speed changed since the last sample (a non-finite speed holds the model).
    """
    ps = cfg.path_schedule
    s = st.speed[0]
    if s == st.path_speed[0] or not math.isfinite(s):
        return
    st.path_speed[0] = s
    g, t = _bracket(ps.speeds, s)
    if t == 0.0:
        _copy_grid(ps, st, g)
        return
    u = 1.0 - t
    f0, f1 = ps.fir[g], ps.fir[g + 1]
    for k in range(f0.shape[0]):
        for j in range(f0.shape[1]):
            for i in range(f0.shape[2]):
                st.sh[k, j, i] = u * f0[k, j, i] + t * f1[k, j, i]
    if cfg.notch.on:
        _interpolate_harmonic(cfg, st, g, t)
    for o in range(st.order_power.shape[0]):
        st.order_power[o] = u * ps.order_power[g, o] + t * ps.order_power[g + 1, o]
    n0, n1 = ps.newton[g], ps.newton[g + 1]
    for a in range(n0.shape[0]):
        for b in range(n0.shape[1]):
            st.newton[a, b] = u * n0[a, b] + t * n1[a, b]


@nb.njit(**PART)
def limit_notch_slew(cfg, st):
    """Scale actuator ``j``'s notch weights onto ``sum_o o A_jo <= notch_slew / Omega`` (``A_jo`` the amplitude
    of order ``o``): its output's slew bound within the actuator's slew rate at the tachometer speed ``Omega``.

    The previous weights (momentum) are scaled alike, so the step the momentum repeats shrinks with them.
    """
    ps = cfg.path_schedule
    s = st.speed[0]
    if ps.notch_slew <= 0.0 or not (math.isfinite(s) and s > 0.0):
        return
    bound = ps.notch_slew / s
    wn, wp = st.wn, st.wn_prev
    for j in range(wn.shape[0]):
        total = 0.0
        for o in range(wn.shape[1]):
            total += ps.orders[o] * math.sqrt(wn[j, o, 0] * wn[j, o, 0] + wn[j, o, 1] * wn[j, o, 1])
        if total > bound:
            f = bound / total
            for o in range(wn.shape[1]):
                for c in range(2):
                    wn[j, o, c] *= f
                    wp[j, o, c] *= f


# -- building the record (Python) ------------------------------------------------------------------
def harmonic_gains(harm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(P, Q)`` (orders, K, J, orders) complex gains of the 2 x 2 blocks of ``harm[m, k, j, o, c, ab]``."""
    c00, c01 = harm[..., 0, 0], harm[..., 0, 1]
    c10, c11 = harm[..., 1, 0], harm[..., 1, 1]
    return 0.5 * ((c11 + c00) + 1j * (c01 - c10)), 0.5 * ((c11 - c00) - 1j * (c10 + c01))


def harmonic_blocks(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The inverse of :func:`harmonic_gains`: the real blocks ``C[m, k, j, o, c, ab]`` of ``(P, Q)``."""
    d, s = P - Q, P + Q
    C = np.empty((*P.shape, 2, 2))
    C[..., 0, 0], C[..., 0, 1], C[..., 1, 0], C[..., 1, 1] = d.real, d.imag, -s.imag, s.real
    return C


def lti_harmonic_matrix(impulse_response: np.ndarray, orders, samples_per_mesh: float) -> np.ndarray:
    """The harmonic matrix ``C[m, k, j, o, c, ab]`` of a linear time-invariant path at mesh orders ``orders``.

    ``impulse_response`` (K, J, L) holds the taps at delays 1..L samples; a sample lasts
    ``1 / samples_per_mesh`` mesh periods (fractional at a fixed sample rate: ``rate / f_mesh``), so
    order ``o`` is the normalised frequency ``w_o = 2 pi o / samples_per_mesh`` and its gain
    ``G_o = sum_i h[i] exp(-1j w_o (i + 1))``. The blocks are diagonal in the order (``P = G``, ``Q = 0``):
    an LTI path answers a force at order ``o`` at order ``o`` only.
    """
    orders = np.asarray(orders, dtype=np.float64).reshape(-1)
    h = np.asarray(impulse_response, dtype=np.float64)
    if not (math.isfinite(samples_per_mesh) and samples_per_mesh > 0):
        raise ValueError(f"samples_per_mesh = {samples_per_mesh!r} is invalid: give a positive number")
    delays = np.arange(1, h.shape[2] + 1)
    w = 2.0 * math.pi * orders / float(samples_per_mesh)
    G = np.einsum("ol,kjl->okj", np.exp(-1j * w[:, None] * delays[None, :]), h)  # (O, K, J)
    P = np.zeros((orders.size, h.shape[0], h.shape[1], orders.size), dtype=complex)
    for o in range(orders.size):
        P[o, :, :, o] = G[o]
    return harmonic_blocks(P, np.zeros_like(P))


def no_path_schedule() -> PathScheduleConfig:
    """The record of a filter without the path over speed (placeholders of the kernel's types)."""
    return PathScheduleConfig(
        on=False,
        speeds=np.zeros(1),
        fir=np.zeros((1, 1, 1, 1)),
        table=np.zeros((1, 1, 2, 1)),
        magnitude=np.zeros((1, 2, 1)),
        phase=np.zeros((1, 2, 1)),
        order_power=np.zeros((1, 1)),
        newton=np.zeros((1, 1, 1)),
        orders=np.zeros(1),
        notch_slew=0.0,
    )


def path_schedule_config(
    settings, orders: np.ndarray, speeds, firs, harms, K: int, J: int, notch_slew: float = 0.0
) -> PathScheduleConfig:
    """The record of the path over speed: ``firs[g]`` (K, J, L_g) and ``harms[g]`` (the notch's ``C``) at ``speeds[g]``.

    The FIRs are zero-padded to the longest; the notch table, per-order power and Newton matrix of
    each grid speed are those :func:`~controllers.kernel.build.notch_config` builds there.
    ``notch_slew``: the notch's slew bound ``S / (2 pi f_mesh(1) F_u)`` (:func:`limit_notch_slew`; 0: off).
    """
    if not (math.isfinite(notch_slew) and notch_slew >= 0.0):
        raise ValueError(f"notch_slew = {notch_slew!r} is invalid: give a slew bound >= 0 (0: off)")
    speeds = np.asarray(speeds, dtype=np.float64)
    if speeds.ndim != 1 or speeds.size < 1 or np.any(np.diff(speeds) <= 0):
        raise ValueError(f"the path's grid speeds must increase, got {speeds.tolist()}")
    L = max(f.shape[2] for f in firs)
    fir = np.zeros((len(firs), K, J, L))
    for g, f in enumerate(firs):
        fir[g, :, :, : f.shape[2]] = f
    notches = [notch_config(settings, orders, np.ascontiguousarray(h), K, J) for h in harms]
    gains = [harmonic_gains(h) for h in harms]
    mag = np.stack([np.stack([np.abs(p).ravel(), np.abs(q).ravel()]) for p, q in gains])
    phase = np.unwrap(np.stack([np.stack([np.angle(p).ravel(), np.angle(q).ravel()]) for p, q in gains]), axis=0)
    return PathScheduleConfig(
        on=True,
        speeds=np.ascontiguousarray(speeds),
        fir=fir,
        table=np.ascontiguousarray(np.stack([n.harmonic for n in notches])),
        magnitude=np.ascontiguousarray(mag, dtype=np.float64),
        phase=np.ascontiguousarray(phase, dtype=np.float64),
        order_power=np.ascontiguousarray(np.stack([n.order_power for n in notches])),
        newton=np.ascontiguousarray(np.stack([n.newton for n in notches])),
        orders=np.ascontiguousarray(np.asarray(orders, dtype=np.float64).reshape(-1)) if len(orders) else np.zeros(1),
        notch_slew=float(notch_slew),
    )
