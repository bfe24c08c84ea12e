r"""References of the filters: mesh phase, notch and broadband references, filtered references.

Each function holds one equation of the paper (Gao et al., VSMFxLMS) and is inlined into
the per-sample kernel (:mod:`controllers.kernel.loop`). Tap lines are circular and stored
twice (:class:`~controllers.kernel.records.TapLine`): the window of the newest ``L`` values
is the contiguous ``buf[..., h : h + L]``.
"""

from __future__ import annotations

import math

import numba as nb

from gear_env.jit import KERNEL

from .records import REF_IMC

FASTMATH = {"reassoc", "contract", "nsz"}  # reassociation lets LLVM vectorise; no no-NaN/no-inf assumption
TWO_PI = 2.0 * math.pi
# Options of every kernel part: inlined into the per-sample function (numba IR).
PART = {**KERNEL, "inline": "always", "fastmath": FASTMATH, "error_model": "numpy"}


@nb.njit(**PART)
def unwrap_mesh_phase(st, ob, phase_at):
    """Eq. 9's mesh phase, unwrapped: ``Phi(n) = Phi(n-1) + mod(phi(n) - phi(n-1), 2 pi)``.

    ``phi = atan2(sin phi, cos phi)`` from the observation's first reference pair (a
    tachometer count); ``Phi`` only grows, so sub-harmonic orders ``m / M`` stay continuous.
    """
    phi = math.atan2(float(ob[phase_at]), float(ob[phase_at + 1]))
    if phi < 0.0:
        phi += TWO_PI
    if st.n[0] == 0:
        st.phase[0] = phi
    else:
        d = phi - st.phase[1]
        if d < 0.0:
            d += TWO_PI
        st.phase[0] += d
    st.phase[1] = phi
    return st.phase[0]


@nb.njit(**PART)
def notch_references(nc, st, Phi):
    """Eq. 9's references of the notch filter: ``sin(o Phi), cos(o Phi)`` of every order ``o``.

    With orders ``o = m b`` (integer ``m``) one sin/cos pair of ``b Phi`` and the angle-addition
    recursion give them all.
    """
    No = nc.n_orders
    trig = st.trig
    if nc.recursion:
        tbl = st.table
        a = Phi * nc.base_order
        s1 = math.sin(a)
        c1 = math.cos(a)
        tbl[0, 0] = 0.0
        tbl[0, 1] = 1.0
        for q in range(1, tbl.shape[0]):
            tbl[q, 0] = tbl[q - 1, 0] * c1 + tbl[q - 1, 1] * s1
            tbl[q, 1] = tbl[q - 1, 1] * c1 - tbl[q - 1, 0] * s1
        for m in range(No):
            trig[m, 0] = tbl[nc.multiples[m], 0]
            trig[m, 1] = tbl[nc.multiples[m], 1]
    else:
        for m in range(No):
            a = nc.base_order * nc.multiples[m] * Phi if nc.multiples[m] > 0 else 0.0
            trig[m, 0] = math.sin(a)
            trig[m, 1] = math.cos(a)


@nb.njit(**PART)
def notch_filtered_references(nc, st, scheduled):
    """Eq. 13's filtered references through the harmonic transfer matrix ``C``::

        rs_kjo = sum_m C[m,k,j,o,s,0] sin(m Phi) + C[m,k,j,o,s,1] cos(m Phi)    (rc_kjo: input cos)

    ``nc.harmonic[m, ab]`` holds ``C[m, ..., ab]`` for every ``rn`` entry (0 below the tolerance):
    each term is added to all entries in one contiguous pass (vectorised), in the order ``(m, ab)``.
    With the path over speed or the matrix modelled online (``scheduled``) the table is the state's.
    """
    rn = st.rn
    tbl = st.harmonic if scheduled else nc.harmonic
    for q in range(rn.shape[0]):
        rn[q] = 0.0
    for m in range(tbl.shape[0]):
        for ab in range(2):
            t = st.trig[m, ab]
            row = tbl[m, ab]
            for q in range(rn.shape[0]):
                rn[q] += row[q] * t


@nb.njit(**PART)
def broadband_filtered_references(cfg, st):
    """Eq. 11-12's filtered reference ``r_kjr(n) = sum_i Sh_kj[i] x_r(n - 1 - i)``, pushed onto its line."""
    bc = cfg.broadband
    Lw = bc.length
    fr = st.r.buf
    px = st.x.head[0]
    pf = (st.r.head[0] - 1) % Lw
    xbuf = st.x.buf
    sh = st.sh
    Ls = cfg.path_length
    for k in range(cfg.n_err):
        for j in range(cfg.n_act):
            s = sh[k, j]
            for r in range(bc.n_ref):
                xr = xbuf[r, px : px + Ls]  # views: indices known >= 0, so LLVM vectorises the sums
                acc = 0.0
                for i in range(Ls):
                    acc += s[i] * xr[i]
                fr[k, j, r, pf] = acc
                fr[k, j, r, pf + Lw] = acc
    st.r.head[0] = pf


@nb.njit(**PART)
def imc_disturbance(cfg, st, ob):
    """The internal-model reference ``d_hat_k = e_k - sum_j (Sh_kj * u_j) - (notch part via C)``.

    Read before the weights change (they made ``u(n-1)``); ``u`` is the broadband output line.
    """
    J, Ls = cfg.n_act, cfg.path_length
    No = cfg.notch.n_orders
    pu = st.u.head[0]
    ubuf = st.u.buf
    sh = st.sh
    for k in range(cfg.n_err):
        acc = float(ob[cfg.err_idx[k]])
        for j in range(J):
            s = sh[k, j]
            uj = ubuf[j, pu : pu + Ls]
            for i in range(Ls):
                acc -= s[i] * uj[i]
            if cfg.notch.on:
                base = (k * J + j) * No * 2
                for o in range(No):
                    acc -= st.wn[j, o, 0] * st.rn[base + 2 * o] + st.wn[j, o, 1] * st.rn[base + 2 * o + 1]
        st.dhat[k] = acc


@nb.njit(**PART)
def push_reference(bc, st, ob):
    """Eq. 10's reference ``x_r(n)`` onto its line: ``d_hat`` (IMC) or observation channels.

    Returns False when a reference is not finite (it is stored as 0: the filter has diverged).
    """
    Lx = bc.ref_length
    px = (st.x.head[0] - 1) % Lx
    ok = True
    for r in range(bc.n_ref):
        if bc.reference == REF_IMC:
            xr = st.dhat[r]
        else:
            xr = float(ob[bc.ref_idx[r]])
        if not math.isfinite(xr):
            xr = 0.0
            ok = False
        st.x.buf[r, px] = xr
        st.x.buf[r, px + Lx] = xr
    st.x.head[0] = px
    return ok
