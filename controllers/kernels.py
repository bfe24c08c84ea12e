r"""Compiled per-sample kernels shared by every filter controller.

One loop kernel, :func:`controller_loop`, runs the control samples of every controller
built on :class:`controllers.adaptive.KernelController` (FxLMS, notch FxLMS, the combined
structure, VSMFxLMS, velocity feedback, no control): which parts act is configuration.
:func:`closed_loop` calls it and the environment's compiled sample step
(``gear_env.env._env_step``) inside one loop, so a benchmark episode runs no Python per
sample.

Signals and sign convention (CONTROLLERS.md). ``K`` error sensors, ``J`` actuators::

    e_k(n) = d_k(n) + sum_j (S_kj * u_j)(n),        S_kj has taps at delays 1, 2, ...

The error ``e`` is the sensor part of the observation (dimensionless, unit ``b_c``: the
paper's ``q2 = y1 / b_c``); ``u`` is in *force units* ``F_u`` (N per unit, default
``m_1 b_c omega_n^2``, the dimensionless force of the model), so the step sizes of the paper
are used in the paper's scales. Every update is gradient descent on ``sum_k e_k^2``.

Broadband FxLMS (paper Eqs. 10, 12, multichannel form of Elliott)::

    y_bj(n)   = sum_r sum_t w_jrt x_r(n - t)                               (Eq. 10)
    r_kjr(n)  = sum_i Sh_kj[i] x_r(n - 1 - i)            filtered reference
    w_jrt    <- (1 - lambda) w_jrt - 2 mu(n) sum_k e_k(n) r_kjr(n - t)       (Eq. 12, sign fixed)

The paper writes ``q2' = q2 - y * S`` (Eq. 11) and ``w - 2 mu q2' x'`` (Eq. 12); with
``e = d + S u`` the descent direction is ``-e x'``; the factor 2 of the paper is kept, so
``step_size`` *is* the paper's ``mu``. Reference ``x_r``: the internal-model reconstructed
disturbance ``d_hat = e - Sh * u`` (``"imc"``, default), the measured error (``"sensor"``,
the paper's ``q2``) or other observation channels (``"te"``: transmission-error sensor).

Multi-band notch FxLMS (Eqs. 9, 10, 13) with mesh orders ``o`` (harmonics and, for the
period-doubled and chaotic states, sub-harmonics ``m / M`` of the *unwrapped* mesh phase
``Phi``, which a tachometer count gives)::

    y_nj(n)  = sum_o a_jo sin(o Phi_n) + b_jo cos(o Phi_n)
    rs_kjo   = sum_m C[m,k,j,o,s,0] sin(m Phi) + C[m,k,j,o,s,1] cos(m Phi)    (rc_kjo: input cos)
    a_jo    <- a_jo - 2 mu(n) sum_k e_k rs_kjo,   b_jo <- b_jo - 2 mu(n) sum_k e_k rc_kjo   (Eq. 13)

``C`` is the *harmonic transfer matrix*: the steady response of sensor ``k`` at order ``m``
(sin, cos amplitudes) to a unit sine / cosine force at order ``o`` on actuator ``j``. The
meshing gear is linear *periodically time-varying* about its orbit (the mesh stiffness
switches every period), so a force at order ``o`` also answers at ``o +- 1``: on this plant at
``Omega = 0.52`` a force at order 2 answers as much at order 3 as at order 2. An LTI model
(the diagonal ``C[o, ., ., o]`` from the FIR: ``G = sum_i Sh[i] exp(-1j o omega_0 (i + 1))``,
``omega_0 = 2 pi / samples_per_mesh``) is the fallback.

Step-size rules, per weight set (broadband / notch):
fixed ``mu``; versiera (Eq. 14) ``mu(n) = beta (1 - 1 / (1 + alpha e(n)^2))``; block-weighted
versiera (Eq. 15) ``mu(n) = beta (1 - 1 / (1 + alpha sum_l (l/L) sum_k e_k(n-L+l)^2))``
(``L = 1`` is Eq. 14; ``0 <= mu < beta``). Optionally normalised: ``mu / (eps + P)`` with
``P`` the power of the set's filtered references (NLMS; for the notch set per order,
``P_o = sum_mkj |C_mkjo|^2 / 2``, which equalises the convergence of all orders). The notch
set has two more options. *Matrix normalisation* (``notch_normalised="matrix"``): the
notch gradient ``g`` (all actuators, orders, sin/cos) is premultiplied by
``P = (C^T C / 2 + (rho + eps) I)^-1`` (``C`` the harmonic transfer matrix as a real matrix from the
weights to the sensor harmonics), the Newton step of the (effort-weighted) quadratic cost: every direction of
the weight space converges at the same rate ``2 mu``, also the weak directions of ill-conditioned
orders (on the gear at ``Omega = 0.52`` the 2 x 2 order-2 transfer has singular values
0.70 and 0.08 b_c/kN: with the plain or per-order normalised gradient the weak direction is
~80 times slower). *Effort weighting* ``rho`` (``notch_effort``): the gradient is that of
``mean(sum_k e_k^2) + rho |w|^2``, ``g = sum_k e_k r'_k + rho w``, so the steady state is the
Tikhonov compromise ``(C^T C / 2 + rho I) w = -C^T E / 2`` whatever the (variable) step,
unlike a leakage ``(1 - lambda) w`` whose compromise moves with ``mu(n)``. Momentum (Eq. 22)::

    w(n+1) = w(n) - 2 mu(n) e(n) x'(n) + eta (w(n) - w(n-1)),    0 <= eta < 1

Stability. With fixed steps FxLMS needs ``0 < 2 mu < 2 / (lambda_max)`` of the filtered
reference autocorrelation and a phase error of ``Sh`` below 90 degrees at every frequency
where the filter acts (notch: per order, ``2 mu |G|^2 A^2 < 2``); the normalised step is
stable for ``0 < 2 mu < 2``. Momentum enlarges the bound by ``(1 + eta)`` but slows the
damping of oscillatory modes. A filter whose weights or output become non-finite or
exceed ``w_max`` / ``1e3`` force limits is declared diverged: its weights are zeroed, it stops
adapting and outputs nothing (feedback, if any, continues); never NaN to the plant.

Online secondary-path modelling with auxiliary white noise (Eriksson & Allie 1989; option
``online_modelling`` of every adaptive filter). Zero-mean Gaussian white noise ``v_j(n)`` of RMS
``sigma_v`` (``modelling_noise_rms`` N, pre-drawn from a generator seeded by ``modelling_seed``)
is added to actuator ``j``'s output before the force limit, so ``e = d + S * (y + v)``. The FIR
model ``Sh_kj`` (the same taps the filtered references and the IMC reference read) adapts on the
modelling error, NLMS by default::

    f_k(n)      = e_k(n) - sum_j sum_i Sh_kj[i] v_j(n - 1 - i)
    Sh_kj[i]   <- Sh_kj[i] + mu_s f_k(n) v_j(n - 1 - i) / (eps + sum_j' sum_i' v_j'(n - 1 - i')^2)

(gradient descent on ``f_k^2``: ``f = e - Sh * v``, hence the plus sign; without normalisation
the denominator is 1). The control updates (broadband, notch, the Eq. 15 error energy) use
``f_k(n)``, the error minus the estimated noise contribution, so the injected noise does not
bias them; the IMC reference ``d_hat = e - Sh * u`` subtracts it too (``u`` includes ``v``).
``Sh`` is updated after its last use of the sample (filtered references and ``d_hat`` of sample
``n`` use ``Sh(n)``). Stability: the normalised step needs ``0 < mu_s < 2``; with the
disturbance and the control residual in ``f`` acting as measurement noise of power
``sigma_f^2``, the tap misadjustment is about ``mu_s sigma_f^2 / (2 sigma_v^2)`` per tap and
the model converges in ~``J L_S / mu_s`` samples: the control must converge more slowly than
the model (with a model more than 90 degrees off the control first diverges, and a
saturated, clipped actuator hands the model a wrong ``v``). The notch filters keep their
harmonic transfer matrix (not updated online). ``reset`` restores the initial model;
``set_adaptation(False)`` freezes the model too. A non-finite model stops the modelling
(``info["modelling_diverged"]``).

Collocated feedback (velocity feedback baseline and hybrids): ``u_fb,j = -(g_j v_k + kp_j e_k)``
with ``v_k`` the backward difference of sensor ``k`` optionally smoothed by a first-order
filter; gains are pre-scaled to force units per error unit.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from gear_env.env import _env_step

# Implementation notes (speed). Every tap line is a circular buffer stored twice
# (``buf[p] = buf[p + L] = newest``), so the window ``buf[p : p + L]`` (newest first) is
# always contiguous: no shifting, and the dot products vectorise. No array is allocated per
# call. The notch filtered references use a sparse list of the non-zero entries of the
# harmonic transfer matrix (``hdst, hsrc, hval``: ``rn[hdst] += hval * trig[hsrc]``), the
# sin/cos of all orders come from one sin/cos pair and the angle-addition recursion when the
# orders are integer multiples of a base order, and the per-order notch power of the NLMS
# option is precomputed. Floating-point reassociation (``fastmath`` without the no-NaN /
# no-inf assumptions, so the divergence checks stay valid) lets LLVM vectorise the sums.
FASTMATH = {"reassoc", "contract", "nsz"}

# -- integer configuration (icfg) --------------------------------------------------------
I_K, I_J, I_R, I_LW, I_LS, I_NO, I_LB, I_RULE_B, I_RULE_N, I_NORM_B, I_NORM_N = range(11)
I_REF, I_USE_B, I_USE_N, I_PHASE_AT, I_USE_FB, I_TRIG_REC, I_LX, I_OSM, I_NORM_S = range(11, 20)
N_ICFG = 20
# -- float configuration (fcfg) ----------------------------------------------------------
(F_MU_B, F_MU_N, F_ALPHA, F_BETA_B, F_BETA_N, F_ETA_B, F_ETA_N, F_LEAK_B, F_LEAK_N, F_EPS,
 F_WMAX, F_UMAX, F_FB_A, F_OBASE, F_RHO_N, F_MU_S) = range(16)
N_FCFG = 16
# -- scalar state (st) -------------------------------------------------------------------
(S_PHI, S_PHI_PREV, S_N, S_DIV, S_MU_B, S_MU_N, S_EB, S_UB, S_UN, S_ADAPT, S_PX, S_PU,
 S_PF, S_PV, S_FE, S_MDIV) = range(16)
N_ST = 16

RULE_FIXED = 0
RULE_VERSIERA = 1
NORM_NONE = 0
NORM_ORDER = 1
NORM_MATRIX = 2
REF_IMC = 0
REF_SENSOR = 1
REF_CHANNELS = 2
TWO_PI = 2.0 * math.pi


@nb.njit(cache=True)
def versiera_step(beta, alpha, eh, head, L):
    """Eq. 15 step size from the circular error-energy buffer ``eh`` (newest at ``head``)."""
    s = 0.0
    n = eh.shape[0]
    for l in range(1, L + 1):
        idx = (head - (L - l)) % n
        s += (l / L) * eh[idx]
    return beta * (1.0 - 1.0 / (1.0 + alpha * s))


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def controller_loop(n_samples, plant, obs_seq, x, step, substeps, act_idx, force_limit, p, grid, codes, zero,
                    scale, noise, n_harm, work, sensors, u4, obs, delay_buf, inject, rec_states, rec_phase,
                    rec_obs, rec_forces, te_last, actions,
                    err_idx, ref_idx, icfg, fcfg, orders, omult, sh, hdst, hsrc, hval, npow, pmat, fb_sensor,
                    fb_gain, fb_pgain, xbuf, ubuf, fr, wb, wb_prev, wn, wn_prev, eh, st, vel, e_prev, rn, trig, tbl,
                    dhat, vbuf, vnoise):
    """The one compiled kernel: ``n_samples`` control samples, with or without the plant.

    ``plant=True`` (closed loop): the controller reads the env observation ``obs``, its
    action is rounded to float32 and clipped as ``Controller.predict`` does, ``inject``
    ((n, J) or (0, J), identification signals) is added, delayed as ``GearVibrationEnv.step``
    does, the pre-drawn sensor noise row ``noise[i]`` is added, and the env's compiled
    sample step (``gear_env.env._env_step``) advances the plant; states (if ``rec_states``
    has rows), phases, observations and forces are recorded and ``te_last[0]`` receives the
    transmission error of the last step. ``plant=False`` (replay): the controller reads
    ``obs_seq[i]`` and writes its action (units of the force limit, before float32 rounding
    and clipping) into ``actions[i]``; the plant arguments are not touched.

    Online secondary-path modelling (``icfg[I_OSM]``): ``vnoise[i]`` (force units) is the
    auxiliary noise of sample ``i`` (pre-drawn; rows beyond ``vnoise.shape[0]`` inject
    nothing), ``vbuf`` its tap line, and ``sh`` is adapted in place.

    The per-sample update (module docstring) is written out inside the loop so that the
    arrays are passed once per call, not once per sample. Returns ``(n_done, step, diverged)``.
    """
    J = icfg[I_J]
    Kobs = codes.shape[0]
    dl = delay_buf.shape[0] - 1
    out = np.empty(J)
    act = np.empty(J)
    nz = np.zeros(Kobs)
    n_grid = grid.shape[0] - 1
    has_inj = inject.shape[0] > 0
    rec_x = rec_states.shape[0] > 0
    ecur = np.zeros(icfg[I_K])  # scratch: the errors of the sample
    grad = np.zeros(icfg[I_LW])  # scratch: the broadband gradient of one (j, r)
    nW = J * icfg[I_NO] * 2
    gv = np.zeros(nW)  # scratch: the notch gradient
    dv = np.zeros(nW)  # scratch: the notch update direction
    for it in range(n_samples):
        if plant:
            ob = obs
        else:
            ob = obs_seq[it]
        K = icfg[I_K]
        J = icfg[I_J]
        R = icfg[I_R]
        Lw = icfg[I_LW]
        Ls = icfg[I_LS]
        Lx = icfg[I_LX]
        No = icfg[I_NO]
        LB = icfg[I_LB]
        use_b = icfg[I_USE_B] != 0
        use_n = icfg[I_USE_N] != 0
        use_fb = icfg[I_USE_FB] != 0
        umax = fcfg[F_UMAX]
        n = int(st[S_N])
        diverged = st[S_DIV] != 0.0
        adapt = st[S_ADAPT] != 0.0

        # error and mesh phase (unwrapped: Phi only grows)
        finite = True
        esum = 0.0
        for k in range(K):
            v = float(ob[err_idx[k]])
            if not math.isfinite(v):
                finite = False
            esum += v * v
            ecur[k] = v
        pa = icfg[I_PHASE_AT]
        phi = math.atan2(float(ob[pa]), float(ob[pa + 1]))
        if phi < 0.0:
            phi += TWO_PI
        if n == 0:
            st[S_PHI] = phi
        else:
            d = phi - st[S_PHI_PREV]
            if d < 0.0:
                d += TWO_PI
            st[S_PHI] += d
        st[S_PHI_PREV] = phi
        Phi = st[S_PHI]
        if not finite:
            diverged = True

        # online modelling: f_k(n) = e_k(n) - sum_j (Sh_kj * v_j)(n) replaces e_k in every update
        osm = icfg[I_OSM] != 0
        pv = int(st[S_PV])
        if osm:
            if finite:
                esum = 0.0
                for k in range(K):
                    acc = 0.0
                    for j in range(J):
                        for i in range(Ls):
                            acc += sh[k, j, i] * vbuf[j, pv + i]
                    f = ecur[k] - acc
                    ecur[k] = f
                    esum += f * f
                st[S_FE] = esum

        # notch: sin/cos of every order, then the sparse filtered references
        # rn[k, j, o, c] = sum_m C[m, k, j, o, c, 0] sin(m Phi) + C[m, k, j, o, c, 1] cos(m Phi)
        if use_n:
            if icfg[I_TRIG_REC] != 0:
                a = Phi * fcfg[F_OBASE]
                s1 = math.sin(a)
                c1 = math.cos(a)
                tbl[0, 0] = 0.0
                tbl[0, 1] = 1.0
                for q in range(1, tbl.shape[0]):
                    tbl[q, 0] = tbl[q - 1, 0] * c1 + tbl[q - 1, 1] * s1
                    tbl[q, 1] = tbl[q - 1, 1] * c1 - tbl[q - 1, 0] * s1
                for m in range(No):
                    trig[m, 0] = tbl[omult[m], 0]
                    trig[m, 1] = tbl[omult[m], 1]
            else:
                for m in range(No):
                    a = fcfg[F_OBASE] * omult[m] * Phi if omult[m] > 0 else 0.0
                    trig[m, 0] = math.sin(a)
                    trig[m, 1] = math.cos(a)
            for q in range(rn.shape[0]):
                rn[q] = 0.0
            for q in range(hdst.shape[0]):
                s = hsrc[q]
                rn[hdst[q]] += hval[q] * trig[s >> 1, s & 1]

        px = int(st[S_PX])
        pu = int(st[S_PU])
        pf = int(st[S_PF])
        # broadband filtered references r_kjr(n) = sum_i Sh_kj[i] x_r(n-1-i) (xbuf window, before x(n))
        if use_b:
            pf = (pf - 1) % Lw
            for k in range(K):
                for j in range(J):
                    for r in range(R):
                        acc = 0.0
                        for i in range(Ls):
                            acc += sh[k, j, i] * xbuf[r, px + i]
                        fr[k, j, r, pf] = acc
                        fr[k, j, r, pf + Lw] = acc

        # error energy history for Eq. 15
        head = n % eh.shape[0]
        eh[head] = esum if finite else 0.0

        # internal-model reconstructed disturbance (before the weights change: they made u(n-1))
        ref_mode = icfg[I_REF]
        if use_b and ref_mode == REF_IMC:
            for k in range(K):
                acc = float(ob[err_idx[k]])
                for j in range(J):
                    for i in range(Ls):
                        acc -= sh[k, j, i] * ubuf[j, pu + i]
                    if use_n:
                        base = (k * J + j) * No * 2
                        for o in range(No):
                            acc -= wn[j, o, 0] * rn[base + 2 * o] + wn[j, o, 1] * rn[base + 2 * o + 1]
                dhat[k] = acc

        # -- adaptation ------------------------------------------------------------------------
        if adapt and not diverged and n > 0:
            if use_b:
                if icfg[I_RULE_B] == RULE_VERSIERA:
                    mu = versiera_step(fcfg[F_BETA_B], fcfg[F_ALPHA], eh, head, LB)
                else:
                    mu = fcfg[F_MU_B]
                if icfg[I_NORM_B] != 0:
                    pw = 0.0
                    for k in range(K):
                        for j in range(J):
                            for r in range(R):
                                for t in range(Lw):
                                    v = fr[k, j, r, pf + t]
                                    pw += v * v
                    mu = mu / (fcfg[F_EPS] + pw)
                st[S_MU_B] = mu
                eta = fcfg[F_ETA_B]
                keep = 1.0 - fcfg[F_LEAK_B]
                for j in range(J):
                    for r in range(R):
                        for t in range(Lw):
                            grad[t] = 0.0
                        for k in range(K):
                            ek = ecur[k]
                            for t in range(Lw):
                                grad[t] += ek * fr[k, j, r, pf + t]
                        for t in range(Lw):
                            w = wb[j, r, t]
                            wb[j, r, t] = keep * w - 2.0 * mu * grad[t] + eta * (w - wb_prev[j, r, t])
                            wb_prev[j, r, t] = w
            if use_n:
                if icfg[I_RULE_N] == RULE_VERSIERA:
                    mu = versiera_step(fcfg[F_BETA_N], fcfg[F_ALPHA], eh, head, LB)
                else:
                    mu = fcfg[F_MU_N]
                st[S_MU_N] = mu
                mu_set = mu
                eta = fcfg[F_ETA_N]
                keep = 1.0 - fcfg[F_LEAK_N]
                rho = fcfg[F_RHO_N]
                nmode = icfg[I_NORM_N]
                # gradient of mean(e^2) + rho |w|^2: g = sum_k e_k r'_kjoc + rho w_joc
                for j in range(J):
                    for o in range(No):
                        gs = 0.0
                        gc = 0.0
                        for k in range(K):
                            ek = ecur[k]
                            base = ((k * J + j) * No + o) * 2
                            gs += ek * rn[base]
                            gc += ek * rn[base + 1]
                        q = (j * No + o) * 2
                        gv[q] = gs + rho * wn[j, o, 0]
                        gv[q + 1] = gc + rho * wn[j, o, 1]
                if nmode == NORM_MATRIX:  # d = P g, P = (C^T C / 2 + (rho + eps) I)^-1 (Newton)
                    for q in range(nW):
                        acc = 0.0
                        for q2 in range(nW):
                            acc += pmat[q, q2] * gv[q2]
                        dv[q] = acc
                else:
                    for q in range(nW):
                        dv[q] = gv[q]
                for j in range(J):
                    for o in range(No):
                        mu = mu_set
                        if nmode == NORM_ORDER:  # per order: mu / (eps + sum_kj |G_kjo|^2)
                            mu = mu_set / (fcfg[F_EPS] + npow[o])
                        for c in range(2):
                            w = wn[j, o, c]
                            dq = dv[(j * No + o) * 2 + c]
                            wnew = keep * w - 2.0 * mu * dq + eta * (w - wn_prev[j, o, c])
                            wn_prev[j, o, c] = w
                            wn[j, o, c] = wnew

        # -- online secondary-path model: Sh_kj[i] += mu_s f_k(n) v_j(n-1-i) (after its last use) --
        if osm and adapt and finite and n > 0 and st[S_MDIV] == 0.0:
            mu = fcfg[F_MU_S]
            if icfg[I_NORM_S] != 0:
                pw = 0.0
                for j in range(J):
                    for i in range(Ls):
                        v = vbuf[j, pv + i]
                        pw += v * v
                mu = mu / (fcfg[F_EPS] + pw)
            ok = True
            for k in range(K):
                g = mu * ecur[k]
                for j in range(J):
                    for i in range(Ls):
                        s = sh[k, j, i] + g * vbuf[j, pv + i]
                        sh[k, j, i] = s
                        if not math.isfinite(s):
                            ok = False
            if not ok:  # the model diverged: stop modelling, keep the control filters' guard
                st[S_MDIV] = 1.0
                sh[:] = 0.0

        # -- new reference x(n) and outputs ------------------------------------------------------
        if use_b:
            px = (px - 1) % Lx
            for r in range(R):
                if ref_mode == REF_IMC:
                    xr = dhat[r]
                else:
                    xr = float(ob[ref_idx[r]])
                if not math.isfinite(xr):
                    xr = 0.0
                    diverged = True
                xbuf[r, px] = xr
                xbuf[r, px + Lx] = xr
        wmax = fcfg[F_WMAX]
        ub_tot = 0.0
        un_tot = 0.0
        for j in range(J):
            yb = 0.0
            yn = 0.0
            if use_b:
                big = 0.0
                for r in range(R):
                    for t in range(Lw):
                        w = wb[j, r, t]
                        big = max(big, abs(w))
                        yb += w * xbuf[r, px + t]
                if not (big <= wmax):
                    diverged = True
            if use_n:
                big = 0.0
                for o in range(No):
                    big = max(big, abs(wn[j, o, 0]), abs(wn[j, o, 1]))
                    yn += wn[j, o, 0] * trig[o, 0] + wn[j, o, 1] * trig[o, 1]
                if not (big <= wmax):
                    diverged = True
            if not (abs(yb + yn) <= 1e3 * umax):
                diverged = True
            out[j] = yb
            ub_tot += yb * yb
            un_tot += yn * yn
            vel[j + J] = yn  # vel[J:] holds the notch output of each channel
        if diverged:
            st[S_DIV] = 1.0
            for j in range(J):
                out[j] = 0.0
                vel[j + J] = 0.0
            wb[:] = 0.0
            wb_prev[:] = 0.0
            wn[:] = 0.0
            wn_prev[:] = 0.0
        st[S_UB] = ub_tot
        st[S_UN] = un_tot

        # collocated feedback
        if use_b:
            pu = (pu - 1) % Ls
        if osm:
            pv = (pv - 1) % Ls
        for j in range(J):
            ufb = 0.0
            if use_fb:
                k = fb_sensor[j]
                if k >= 0:
                    ek = float(ob[err_idx[k]])
                    if not math.isfinite(ek):
                        ek = 0.0
                    raw = ek - e_prev[k] if n > 0 else 0.0
                    a = fcfg[F_FB_A]
                    vel[j] = a * vel[j] + (1.0 - a) * raw
                    ufb = -(fb_gain[j] * vel[j] + fb_pgain[j] * ek)
            total = out[j] + vel[j + J] + ufb
            if osm:
                vj = vnoise[it, j] if it < vnoise.shape[0] else 0.0
                vbuf[j, pv] = vj
                vbuf[j, pv + Ls] = vj
                total += vj
            if total > umax:
                total = umax
            elif total < -umax:
                total = -umax
            # what the broadband/internal model sees as "its" output: the clipped total minus the
            # notch part (modelled harmonically) minus the feedback (part of the identified plant)
            if use_b:
                ueff = total - vel[j + J] - ufb
                ubuf[j, pu] = ueff
                ubuf[j, pu + Ls] = ueff
            out[j] = total / umax
        for k in range(K):
            v = float(ob[err_idx[k]])
            e_prev[k] = v if math.isfinite(v) else 0.0
        st[S_PX] = px
        st[S_PU] = pu
        st[S_PF] = pf
        if osm:
            st[S_PV] = pv
        st[S_N] = n + 1.0
        if not plant:
            for j in range(J):
                actions[it, j] = out[j]
            continue
        for j in range(J):
            v = float(np.float32(out[j]))
            if v > 1.0:
                v = 1.0
            elif v < -1.0:
                v = -1.0
            if has_inj:
                v += inject[it, j]
            act[j] = v
        if dl > 0:
            for m in range(dl, 0, -1):
                for j in range(J):
                    delay_buf[m, j] = delay_buf[m - 1, j]
            for j in range(J):
                delay_buf[0, j] = act[j]
                act[j] = delay_buf[dl, j]
        if noise.shape[0] > 0:
            for k in range(Kobs):
                nz[k] = noise[it, k]
        res = _env_step(x, step, substeps, act, act_idx, force_limit, p, grid, codes, zero,
                        scale, nz, n_harm, work, sensors, u4, obs)
        step = res[0]
        te_last[0] = res[3]
        if rec_x:
            for c in range(x.shape[0]):
                rec_states[it, c] = x[c]
        rec_phase[it] = grid[step % n_grid]
        for k in range(Kobs):
            rec_obs[it, k] = obs[k]
        for j in range(J):
            rec_forces[it, j] = u4[act_idx[j]]
        if res[1]:
            return it + 1, step, True
    return n_samples, step, False


def _dummy_plant():
    """Placeholder plant arguments of a replay call (never read)."""
    z1 = np.zeros(1)
    return (z1, 0, 1, np.zeros(1, dtype=np.int64), 1.0, z1, np.zeros(2), np.zeros(1, dtype=np.int64), z1, z1,
            np.zeros((0, 1)), 0, np.zeros((1, 1)), z1, z1, np.zeros(1, dtype=np.float32), np.zeros((1, 1)),
            np.zeros((0, 1)), np.zeros((0, 16)), z1, np.zeros((1, 1)), np.zeros((1, 1)), z1)


_DUMMY = _dummy_plant()


def run_updates(obs_seq, *controller_arrays, actions=None):
    """Run the controller over recorded observations ``obs_seq`` (n, obs) -> actions (n, J) in one call.

    Offline filtering of recorded data, and the update-alone benchmark (no Python per sample).
    ``controller_arrays``: ``KernelController._kernel_args()``.
    """
    obs_seq = np.ascontiguousarray(obs_seq, dtype=np.float32)
    J = int(controller_arrays[2][I_J])
    if actions is None:
        actions = np.empty((obs_seq.shape[0], J))
    (x, step, substeps, act_idx, fl, p, grid, codes, zero, scale, noise, n_harm, work, sensors, u4, obs,
     delay_buf, inject, rec_states, rec_phase, rec_obs, rec_forces, te_last) = _DUMMY
    controller_loop(obs_seq.shape[0], False, obs_seq, x, step, substeps, act_idx, fl, p, grid, codes, zero, scale,
                    noise, n_harm, work, sensors, u4, obs, delay_buf, inject, rec_states, rec_phase, rec_obs,
                    rec_forces, te_last, actions, *controller_arrays)
    return actions
