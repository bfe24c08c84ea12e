r"""Update rules: step sizes (fixed, versiera), normalisation, and the weight updates.

One descent step for every weight set, ``w <- (1 - lambda) w - 2 mu(n) g + eta (w - w_prev)``
(Eqs. 12, 13 with leakage ``lambda`` and momentum ``eta``, Eq. 22); the sets differ only
in their gradient ``g`` and in how ``mu(n)`` is normalised. Inlined into the per-sample
kernel (:mod:`controllers.kernel.loop`).
"""

from __future__ import annotations

import numba as nb

from .records import NORM_MATRIX, NORM_ORDER
from .references import KERNEL


@nb.njit(cache=True, _nrt=False)
def versiera_step(beta, alpha, eh, head, L):
    """Eq. 15: ``mu(n) = beta (1 - 1 / (1 + alpha sum_l (l/L) E(n-L+l)))``, ``E`` = error energy.

    ``eh`` is the circular error-energy history, newest at ``head``; ``L = 1`` is Eq. 14,
    ``mu = beta (1 - 1 / (1 + alpha e(n)^2))``. Bounded: ``0 <= mu < beta``.
    """
    s = 0.0
    n = eh.shape[0]
    for l in range(1, L + 1):
        idx = (head - (L - l)) % n
        s += (l / L) * eh[idx]
    return beta * (1.0 - 1.0 / (1.0 + alpha * s))


@nb.njit(**KERNEL)
def step_size(rule, st, head, L):
    """The set's step before normalisation: fixed ``mu`` or versiera (Eqs. 14-15)."""
    if rule.versiera:
        return versiera_step(rule.beta, rule.alpha, st.energy, head, L)
    return rule.mu


@nb.njit(**KERNEL)
def momentum_step(w, g, mu, keep, eta, w_prev):
    """Eq. 22 with leakage: ``(1 - lambda) w - 2 mu g + eta (w - w_prev)``."""
    return keep * w - 2.0 * mu * g + eta * (w - w_prev)


@nb.njit(**KERNEL)
def filtered_reference_power(cfg, st):
    """NLMS normaliser of the broadband set: ``sum_kjrt r_kjr(n - t)^2``."""
    bc = cfg.broadband
    fr = st.r.buf
    pf = st.r.head[0]
    pw = 0.0
    for k in range(cfg.n_err):
        for j in range(cfg.n_act):
            for r in range(bc.n_ref):
                for t in range(bc.length):
                    v = fr[k, j, r, pf + t]
                    pw += v * v
    return pw


@nb.njit(**KERNEL)
def broadband_update(cfg, st, head):
    """Eq. 12: ``w_jrt <- (1 - lambda) w_jrt - 2 mu(n) sum_k e_k(n) r_kjr(n - t) + eta (w - w_prev)``."""
    bc = cfg.broadband
    Lw = bc.length
    mu = step_size(bc.rule, st, head, cfg.block_length)
    if bc.normalised:
        mu = mu / (cfg.eps + filtered_reference_power(cfg, st))
    st.mu[0] = mu
    keep = 1.0 - bc.leakage
    fr = st.r.buf
    pf = st.r.head[0]
    grad = st.grad
    for j in range(cfg.n_act):
        for r in range(bc.n_ref):
            for t in range(Lw):
                grad[t] = 0.0
            for k in range(cfg.n_err):
                ek = st.e[k]
                for t in range(Lw):
                    grad[t] += ek * fr[k, j, r, pf + t]
            for t in range(Lw):
                w = st.wb[j, r, t]
                st.wb[j, r, t] = momentum_step(w, grad[t], mu, keep, bc.momentum, st.wb_prev[j, r, t])
                st.wb_prev[j, r, t] = w


@nb.njit(**KERNEL)
def notch_gradient(cfg, st):
    """Gradient of ``mean(e^2) + rho |w|^2``: ``g_joc = sum_k e_k r'_kjoc + rho w_joc`` (Eq. 13, effort)."""
    nc = cfg.notch
    J, No = cfg.n_act, nc.n_orders
    for j in range(J):
        for o in range(No):
            gs = 0.0
            gc = 0.0
            for k in range(cfg.n_err):
                ek = st.e[k]
                base = ((k * J + j) * No + o) * 2
                gs += ek * st.rn[base]
                gc += ek * st.rn[base + 1]
            q = (j * No + o) * 2
            st.gv[q] = gs + nc.effort * st.wn[j, o, 0]
            st.gv[q + 1] = gc + nc.effort * st.wn[j, o, 1]


@nb.njit(**KERNEL)
def newton_direction(nc, st):
    """Matrix normalisation: ``d = P g``, ``P = (C^T C / 2 + (rho + eps) I)^-1`` (else ``d = g``)."""
    nW = st.gv.shape[0]
    if nc.normalisation == NORM_MATRIX:
        for q in range(nW):
            acc = 0.0
            for q2 in range(nW):
                acc += nc.newton[q, q2] * st.gv[q2]
            st.dv[q] = acc
    else:
        for q in range(nW):
            st.dv[q] = st.gv[q]


@nb.njit(**KERNEL)
def notch_update(cfg, st, head):
    """Eq. 13: ``a_jo <- a_jo - 2 mu(n) d_jo,s``, ``b_jo <- b_jo - 2 mu(n) d_jo,c`` with leakage and momentum.

    Per-order normalisation (NLMS): ``mu / (eps + P_o)``, ``P_o = sum_mkj |C_mkjo|^2 / 2``.
    """
    nc = cfg.notch
    J, No = cfg.n_act, nc.n_orders
    mu_set = step_size(nc.rule, st, head, cfg.block_length)
    st.mu[1] = mu_set
    keep = 1.0 - nc.leakage
    notch_gradient(cfg, st)
    newton_direction(nc, st)
    for j in range(J):
        for o in range(No):
            mu = mu_set
            if nc.normalisation == NORM_ORDER:
                mu = mu_set / (cfg.eps + nc.order_power[o])
            for c in range(2):
                w = st.wn[j, o, c]
                dq = st.dv[(j * No + o) * 2 + c]
                wnew = momentum_step(w, dq, mu, keep, nc.momentum, st.wn_prev[j, o, c])
                st.wn_prev[j, o, c] = w
                st.wn[j, o, c] = wnew
