r"""Update rules: step sizes (fixed, versiera), normalisation, and the weight updates.

One descent step for every weight set, ``w <- (1 - lambda) w - 2 mu(n) g + eta (w - w_prev)``
(Eqs. 12, 13 with leakage ``lambda`` and momentum ``eta``, Eq. 22); the sets differ only
in their gradient ``g`` and in how ``mu(n)`` is normalised. Inlined into the per-sample
kernel (:mod:`controllers.kernel.loop`).
"""

from __future__ import annotations

import numba as nb

from gear_env.jit import KERNEL

from .harmonic_model import state_path
from .records import NORM_MATRIX, NORM_ORDER
from .references import PART


@nb.njit(**PART)
def weighted_energy(eh, head, L):
    """Eq. 15's weighted error energy ``sum_l (l/L) E(n-L+l)``, ``l = 1..L``; ``eh`` circular, newest at ``head``.

    One sum per sample, shared by the weight sets that use the versiera rule.
    """
    s = 0.0
    n = eh.shape[0]
    idx = (head - (L - 1)) % n  # E(n-L+1); then one step on, wrapping at the end (no modulo per term)
    for l in range(1, L + 1):
        s += (l / L) * eh[idx]
        idx += 1
        if idx == n:
            idx = 0
    return s


@nb.njit(**PART)
def versiera_mu(beta, alpha, s):
    """Eq. 15's step from the weighted energy ``s``: ``beta (1 - 1 / (1 + alpha s))``, ``0 <= mu < beta``."""
    return beta * (1.0 - 1.0 / (1.0 + alpha * s))


@nb.njit(**KERNEL)
def versiera_step(beta, alpha, eh, head, L):
    """Eq. 15: ``mu(n) = beta (1 - 1 / (1 + alpha sum_l (l/L) E(n-L+l)))``, ``E`` = error energy.

    ``eh`` is the circular error-energy history, newest at ``head``; ``L = 1`` is Eq. 14,
    ``mu = beta (1 - 1 / (1 + alpha e(n)^2))``. Bounded: ``0 <= mu < beta``.
    """
    return versiera_mu(beta, alpha, weighted_energy(eh, head, L))


@nb.njit(**PART)
def step_size(rule, energy):
    """The set's step before normalisation: fixed ``mu`` or versiera (Eqs. 14-15) of the weighted energy."""
    if rule.versiera:
        return versiera_mu(rule.beta, rule.alpha, energy)
    return rule.mu


@nb.njit(**PART)
def momentum_step(w, g, mu, keep, eta, w_prev):
    """Eq. 22 with leakage: ``(1 - lambda) w - 2 mu g + eta (w - w_prev)``."""
    return keep * w - 2.0 * mu * g + eta * (w - w_prev)


@nb.njit(**PART)
def filtered_reference_power(cfg, st):
    """NLMS normaliser of the broadband set: ``sum_kjrt r_kjr(n - t)^2``."""
    bc = cfg.broadband
    fr = st.r.buf
    pf = st.r.head[0]
    pw = 0.0
    Lw = bc.length
    for k in range(cfg.n_err):
        for j in range(cfg.n_act):
            for r in range(bc.n_ref):
                fw = fr[k, j, r, pf : pf + Lw]  # a view: indices known >= 0 (LLVM vectorises)
                for t in range(Lw):
                    pw += fw[t] * fw[t]
    return pw


@nb.njit(**PART)
def broadband_update(cfg, st, energy):
    """Eq. 12: ``w_jrt <- (1 - lambda) w_jrt - 2 mu(n) sum_k e_k(n) r_kjr(n - t) + eta (w - w_prev)``."""
    bc = cfg.broadband
    Lw = bc.length
    mu = step_size(bc.rule, energy)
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
                fw = fr[k, j, r, pf : pf + Lw]
                for t in range(Lw):
                    grad[t] += ek * fw[t]
            for t in range(Lw):
                w = st.wb[j, r, t]
                st.wb[j, r, t] = momentum_step(w, grad[t], mu, keep, bc.momentum, st.wb_prev[j, r, t])
                st.wb_prev[j, r, t] = w


@nb.njit(**PART)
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


@nb.njit(**PART)
def newton_direction(nc, st, scheduled):
    """Matrix normalisation: ``d = P g``, ``P = (C^T C / 2 + (rho + eps) I)^-1`` (else ``d = g``).

    With the path over speed or the matrix modelled online (``scheduled``) ``P`` is the state's.
    """
    nW = st.gv.shape[0]
    if nc.normalisation == NORM_MATRIX:
        newton = st.newton if scheduled else nc.newton
        for q in range(nW):
            acc = 0.0
            for q2 in range(nW):
                acc += newton[q, q2] * st.gv[q2]
            st.dv[q] = acc
    else:
        for q in range(nW):
            st.dv[q] = st.gv[q]


@nb.njit(**PART)
def notch_update(cfg, st, energy):
    """Eq. 13: ``a_jo <- a_jo - 2 mu(n) d_jo,s``, ``b_jo <- b_jo - 2 mu(n) d_jo,c`` with leakage and momentum.

    Per-order normalisation (NLMS): ``mu / (eps + P_o)``, ``P_o = sum_mkj |C_mkjo|^2 / 2``.
    """
    nc = cfg.notch
    J, No = cfg.n_act, nc.n_orders
    mu_set = step_size(nc.rule, energy)
    st.mu[1] = mu_set
    keep = 1.0 - nc.leakage
    scheduled = state_path(cfg)  # the state's matrices: path over speed or modelled online
    notch_gradient(cfg, st)
    newton_direction(nc, st, scheduled)
    order_power = st.order_power if scheduled else nc.order_power
    for j in range(J):
        for o in range(No):
            mu = mu_set
            if nc.normalisation == NORM_ORDER:
                mu = mu_set / (cfg.eps + order_power[o])
            for c in range(2):
                w = st.wn[j, o, c]
                dq = st.dv[(j * No + o) * 2 + c]
                wnew = momentum_step(w, dq, mu, keep, nc.momentum, st.wn_prev[j, o, c])
                st.wn_prev[j, o, c] = w
                st.wn[j, o, c] = wnew


@nb.njit(**PART)
def clipped_shares(st, j, total, umax):
    """The weight sets' shares of the excess of the unclipped command ``total`` (anti-windup).

    ``d = sign(s) min(|s| - umax, p_n + p_b)`` with ``p_s = max(0, sign(s) y_s)`` how far set
    ``s`` (notch ``y_n``, broadband ``y_b``) pushes into the limit; set ``s`` gets
    ``d_s = d p_s / (p_n + p_b)``. Zero while ``|s| <= umax``.
    """
    st.excess[j, 0] = 0.0
    st.excess[j, 1] = 0.0
    over = abs(total) - umax
    if over <= 0.0:
        return
    sgn = 1.0 if total > 0.0 else -1.0
    pn = max(0.0, sgn * st.notch_out[j])
    pb = max(0.0, sgn * st.out[j])
    if pn + pb <= 0.0:
        return
    d = sgn * min(over, pn + pb)
    st.excess[j, 0] = d * pn / (pn + pb)
    st.excess[j, 1] = d * pb / (pn + pb)


@nb.njit(**PART)
def anti_windup_update(cfg, st):
    """Back-calculation anti-windup: the filters' clipped share is taken out of their weights.

    With ``s_j`` the unclipped total command and ``y_fj = y_bj + y_nj`` the filters' output, the
    filters' share of the excess is ``d_j = sign(s_j) min(|s_j| - umax, p_nj + p_bj)`` with
    ``p_sj = max(0, sign(s_j) y_sj)`` (0 while ``|s_j| <= umax``; never more than the filters'
    own push, so feedback or noise that saturates alone leaves the filters untouched). It is
    shared between the weight sets that push into the limit, ``d_sj = d_j p_sj / (p_nj + p_bj)``
    (:func:`clipped_shares`; a set pushing the other way is left alone, so the two sets cannot
    wind up against each other), and each set ``s`` with regressor ``phi_sj`` (notch:
    ``[sin(o Phi), cos(o Phi)]_o``, broadband: ``[x_r(n - t)]_rt``) takes it out by a projection::

        w_sj <- w_sj - kappa d_sj phi_sj / (eps + |phi_sj|^2)      (w_prev too: momentum does not carry it)

    which lowers the set's output at this regressor by ``kappa d_sj`` (``0 < kappa <= 1``;
    ``kappa = 1``: back to the limit): the clipped part of the output stops integrating, as
    back-calculation in a saturated PI controller. Acts only on samples that clip.
    """
    bc, nc = cfg.broadband, cfg.notch
    px = st.x.head[0]
    for j in range(cfg.n_act):
        dn = st.excess[j, 0]
        if nc.on and dn != 0.0:
            pw = 0.0
            for o in range(nc.n_orders):
                pw += st.trig[o, 0] ** 2 + st.trig[o, 1] ** 2
            g = cfg.anti_windup * dn / (cfg.eps + pw)
            for o in range(nc.n_orders):
                for c in range(2):
                    dw = g * st.trig[o, c]
                    st.wn[j, o, c] -= dw
                    st.wn_prev[j, o, c] -= dw
        db = st.excess[j, 1]
        if bc.on and db != 0.0:
            pw = 0.0
            Lw = bc.length
            for r in range(bc.n_ref):
                xr = st.x.buf[r, px : px + Lw]
                for t in range(Lw):
                    pw += xr[t] ** 2
            g = cfg.anti_windup * db / (cfg.eps + pw)
            for r in range(bc.n_ref):
                xr = st.x.buf[r, px : px + Lw]
                for t in range(Lw):
                    dw = g * xr[t]
                    st.wb[j, r, t] -= dw
                    st.wb_prev[j, r, t] -= dw
