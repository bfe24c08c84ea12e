r"""Online modelling of the notch's harmonic transfer matrix: a direct estimate at the orders, or the online FIR's.

Two sources (``modelling_harmonic_source``). ``"phasor"`` (the default, :func:`phasor_update`): the
path's gains at the mesh orders estimated directly, jointly with the disturbance's phasors, from the
notch's own weights (Pigg & Bodson, "Adaptive algorithms for the rejection of sinusoidal disturbances
acting on unknown plants", IEEE Trans. Control Syst. Technol. 18(4), 2010); it needs no auxiliary
noise. ``"fir"``: the LTI part from the online FIR model, below.

With online secondary-path modelling the FIR model ``Sh`` adapts on auxiliary white noise (Eriksson
& Allie 1989, :func:`~controllers.kernel.parts.modelling_update`). The notch filters do not read the
FIR: they read the harmonic transfer matrix ``C`` (:mod:`controllers.kernel`), identified offline.
Every ``interval`` samples :func:`update_harmonic_model` recomputes ``C`` from the online FIR: the
frequency response of the FIR at each mesh order is the linear time-invariant (LTI) part of the
path there (the diagonal blocks ``C[o, k, j, o]``; a harmonic controller needs the plant's response
at the reference frequencies only, Elliott, *Signal Processing for Active Control*, 2001), and its
change since the start is added to the identified matrix::

    G_kj(o, n) = sum_i Sh_kj[i](n) exp(-1j o w(n) (i + 1))
    C(n)       = C_identified + B(G(o, n)) - B(G_0(o))

``B(G)`` is the 2 x 2 block of an LTI gain (``[[Re G, Im G], [-Im G, Re G]]``, rows input sin / cos,
columns output sin / cos), ``G_0`` the response of the initial FIR at the start speed. So the
matrix starts as identified (with its periodically time-varying parts, a force at order ``o``
answering at ``o +- 1``, which an FIR cannot hold and which are kept), and its LTI part follows
the path as the online FIR learns it: exact for the LTI part of a changed path, the mirror and
cross-order terms stay those identified.

``w(n)`` is the mesh phase advance per sample over the interval, read from the unwrapped
tachometer phase: constant ``2 pi / samples_per_mesh`` on a rig sampled synchronously with the
mesh, the mesh frequency over the sample rate on a fixed-rate rig (where it follows a run-up).
With the notch's normalisations the per-order power ``P_o = sum |C_.o|^2 / 2`` and the Newton
matrix ``(C^T C / 2 + (rho + eps) I)^-1`` are recomputed from the new ``C`` as well
(:func:`~controllers.kernel.build.notch_config` builds them the same way offline).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .records import HARMONIC_PHASOR, NORM_MATRIX
from .references import PART

__all__ = ["update_harmonic_model", "phasor_update", "state_path"]


@nb.njit(**PART)
def state_path(cfg):
    """Whether the notch reads the state's harmonic table (path over speed, or modelled online)."""
    return cfg.path_schedule.on or cfg.modelling.harmonic


@nb.njit(**PART)
def _lti_gain(s, w):
    """``sum_i s[i] exp(-1j w (i + 1))``: the FIR's response at ``w`` rad per sample (taps at delays 1, 2, ...)."""
    z = complex(math.cos(w), -math.sin(w))
    p = z
    acc = 0j
    for i in range(s.shape[0]):
        acc += s[i] * p
        p *= z
    return acc


@nb.njit(**PART)
def update_harmonic_model(cfg, st):
    """Every ``interval`` samples: the state's notch table, per-order power and Newton matrix from ``st.sh``.

    The mesh phase advance per sample is the tachometer's since the last recomputation; the first
    call only records the phase. A non-finite gain (a diverged model) leaves the matrix as it was.
    """
    mc, nc = cfg.modelling, cfg.notch
    n = st.n[0]
    if n % mc.interval != 0:
        return
    Phi, last, n_last = st.phase[0], st.model_phase[0], st.model_phase[1]
    st.model_phase[0] = Phi
    st.model_phase[1] = n
    if math.isnan(last) or not (Phi > last and n > n_last):
        return
    if mc.source == HARMONIC_PHASOR:
        _phasor_table(cfg, st)
    elif not _fir_table(cfg, st, (Phi - last) / (n - n_last)):
        return
    K, J, No = cfg.n_err, cfg.n_act, nc.n_orders
    tbl = st.harmonic
    for o in range(No):
        pw = 0.0
        for m in range(No):
            for ab in range(2):
                for k in range(K):
                    for j in range(J):
                        q = ((k * J + j) * No + o) * 2
                        pw += tbl[m, ab, q] ** 2 + tbl[m, ab, q + 1] ** 2
        st.order_power[o] = 0.5 * pw
    if nc.normalisation == NORM_MATRIX:
        _newton(cfg, st)


@nb.njit(**PART)
def _fir_table(cfg, st, w):
    """The table from the online FIR at ``w`` rad per sample of mesh phase: ``C = C_identified + B(G) - B(G_0)``
    on the diagonal blocks; False (the table as it was) when a gain is not finite."""
    mc = cfg.modelling
    K, J, No = cfg.n_err, cfg.n_act, cfg.notch.n_orders
    tbl, ident, lti0 = st.harmonic, mc.identified, mc.lti0
    for o in range(No):
        wo = mc.orders[o] * w
        for k in range(K):
            for j in range(J):
                g = _lti_gain(st.sh[k, j], wo)
                if not (math.isfinite(g.real) and math.isfinite(g.imag)):
                    return False
                q = ((k * J + j) * No + o) * 2
                block = (g.real, g.imag, -g.imag, g.real)  # [c][ab]: input sin / cos -> output sin / cos
                for c in range(2):
                    for ab in range(2):
                        tbl[o, ab, q + c] = ident[o, ab, q + c] + block[2 * c + ab] - lti0[o, ab, q + c]
    return True


@nb.njit(**PART)
def _phasor_table(cfg, st):
    """The table of the direct estimate: ``C = C_identified + B(dG)`` on the diagonal blocks."""
    K, J, No = cfg.n_err, cfg.n_act, cfg.notch.n_orders
    tbl, ident = st.harmonic, cfg.modelling.identified
    for o in range(No):
        for k in range(K):
            for j in range(J):
                gr, gi = st.phasor[k, o, j, 0], st.phasor[k, o, j, 1]
                q = ((k * J + j) * No + o) * 2
                block = (gr, gi, -gi, gr)
                for c in range(2):
                    for ab in range(2):
                        tbl[o, ab, q + c] = ident[o, ab, q + c] + block[2 * c + ab]


@nb.njit(**PART)
def phasor_update(cfg, st):
    """One NLMS step of the direct estimate of the path's gains at the mesh orders and of the disturbance there.

    The error of sensor ``k`` at the orders is modelled as the notch's response through the current
    matrix plus a disturbance phasor per order, ``e_k = sum_jo w_jo . r'_kjo + sum_o (D_ko,s sin + D_ko,c cos)
    + (rest)``; the residual ``r_k`` of that prediction drives the gain changes ``dG_kjo`` of the diagonal
    blocks and the disturbance phasors ``D_ko`` jointly (Pigg & Bodson 2010), normalised over the regressor power::

        dRe G_kjo += mu_h r_k (a s + b c) / P,   dIm G_kjo += mu_h r_k (a c - b s) / P,
        D_ko,s    += mu_h r_k s / P,             D_ko,c    += mu_h r_k c / P

    with ``(a, b)`` the weights of actuator ``j`` at order ``o`` and ``(s, c)`` its references. It reads the
    weights that made the last output (before their update) and needs no auxiliary noise: the weights'
    own motion excites it. Each gain change is then projected onto ``|dG_kjo| <= gain_bound[o]`` (a multiple
    of the largest identified gain of the order): where the weights hardly move the estimate is poorly
    excited and would drift, and a matrix that grows without bound ruins the internal-model reference.
    """
    mc, nc = cfg.modelling, cfg.notch
    K, J, No = cfg.n_err, cfg.n_act, nc.n_orders
    pw = 0.0
    for o in range(No):
        sn, cs = st.trig[o, 0], st.trig[o, 1]
        pw += sn * sn + cs * cs
        for j in range(J):
            a, b = st.wn[j, o, 0], st.wn[j, o, 1]
            ur, ui = a * sn + b * cs, a * cs - b * sn
            pw += ur * ur + ui * ui
    g = mc.harmonic_step / (cfg.eps + pw)
    for k in range(K):
        pred = 0.0
        for j in range(J):
            for o in range(No):
                q = ((k * J + j) * No + o) * 2
                pred += st.wn[j, o, 0] * st.rn[q] + st.wn[j, o, 1] * st.rn[q + 1]
        for o in range(No):
            pred += st.phasor[k, o, J, 0] * st.trig[o, 0] + st.phasor[k, o, J, 1] * st.trig[o, 1]
        r = st.e[k] - pred
        if not math.isfinite(r):  # a diverged estimate starts again from the identified matrix
            st.phasor[k] = 0.0
            continue
        gr = g * r
        for o in range(No):
            sn, cs = st.trig[o, 0], st.trig[o, 1]
            for j in range(J):
                a, b = st.wn[j, o, 0], st.wn[j, o, 1]
                st.phasor[k, o, j, 0] += gr * (a * sn + b * cs)
                st.phasor[k, o, j, 1] += gr * (a * cs - b * sn)
            st.phasor[k, o, J, 0] += gr * sn
            st.phasor[k, o, J, 1] += gr * cs
            bound = mc.gain_bound[o]  # projection onto |dG| <= bound (Ioannou & Sun, Robust Adaptive Control, 1996)
            for j in range(J):
                mag = math.hypot(st.phasor[k, o, j, 0], st.phasor[k, o, j, 1])
                if mag > bound:
                    st.phasor[k, o, j, 0] *= bound / mag
                    st.phasor[k, o, j, 1] *= bound / mag


@nb.njit(**PART)
def _newton(cfg, st):
    """``(C^T C / 2 + (rho + eps) I)^-1`` of the state's table; ``C`` rows ``(k, m, ab)``, columns ``(j, o, c)``."""
    K, J, No = cfg.n_err, cfg.n_act, cfg.notch.n_orders
    nW = 2 * J * No
    tbl = st.harmonic
    h = np.zeros((nW, nW))
    for k in range(K):
        for m in range(No):
            for ab in range(2):
                for j in range(J):
                    for o in range(No):
                        for c in range(2):
                            a = tbl[m, ab, ((k * J + j) * No + o) * 2 + c]
                            if a == 0.0:
                                continue
                            col = (j * No + o) * 2 + c
                            for j2 in range(J):
                                for o2 in range(No):
                                    for c2 in range(2):
                                        b = tbl[m, ab, ((k * J + j2) * No + o2) * 2 + c2]
                                        h[col, (j2 * No + o2) * 2 + c2] += 0.5 * a * b
    for q in range(nW):
        h[q, q] += cfg.notch.effort + cfg.eps
    _invert_into(h, st.newton)


@nb.njit(**PART)
def _invert_into(h, out):
    """``out = h^-1`` by Gauss-Jordan elimination with partial pivoting; ``out`` kept when ``h`` is not finite
    or numerically singular (a pivot below ``1e-12`` of the largest diagonal entry)."""
    n = h.shape[0]
    a = np.zeros((n, 2 * n))
    big = 0.0
    for i in range(n):
        for j in range(n):
            if not math.isfinite(h[i, j]):
                return
            a[i, j] = h[i, j]
        a[i, n + i] = 1.0
        big = max(big, abs(h[i, i]))
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(a[r, c]) > abs(a[p, c]):
                p = r
        if not (abs(a[p, c]) > 1e-12 * big):
            return
        if p != c:
            for j in range(2 * n):
                a[c, j], a[p, j] = a[p, j], a[c, j]
        inv = 1.0 / a[c, c]
        for j in range(2 * n):
            a[c, j] *= inv
        for r in range(n):
            if r != c and a[r, c] != 0.0:
                f = a[r, c]
                for j in range(2 * n):
                    a[r, j] -= f * a[c, j]
    for i in range(n):
        for j in range(n):
            out[i, j] = a[i, n + j]
