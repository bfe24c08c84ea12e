r"""The compiled filter kernel shared by every filter controller, made of small parts.

One per-sample function, :func:`~controllers.kernel.loop.controller_sample`, runs a control
sample of every controller built on :class:`controllers.adaptive.KernelController` (FxLMS,
notch FxLMS, the combined structure, VSMFxLMS, velocity feedback, no control): which parts
act is configuration. It is assembled from small functions, one equation each, inlined
(numba IR: ``controllers.kernel.references.PART``) into its three stages, references,
adaptation and output, each compiled once and inlined by LLVM into the loop (``loop.STAGE``). Configuration
and state are typed records (:mod:`~controllers.kernel.records`); the Python-side settings
are :mod:`controllers.settings`, turned into records by :mod:`~controllers.kernel.build`:

=================================  =====================================================
:mod:`~controllers.kernel.records`     typed configuration and state records (named tuples)
:mod:`~controllers.kernel.references`  mesh phase and notch references (Eqs. 9, 13),
                                       broadband and filtered references (Eqs. 10-12), IMC
:mod:`~controllers.kernel.rules`       fixed and versiera steps (Eqs. 14-15), NLMS,
                                       per-order and matrix normalisation, effort weight,
                                       leakage and momentum (Eq. 22) updates
:mod:`~controllers.kernel.parts`       outputs and the divergence guard, inner feedback,
                                       online secondary-path modelling
:mod:`~controllers.kernel.harmonic_model`  the notch's harmonic matrix from the online FIR
:mod:`~controllers.kernel.loop`        the sample (Fig. 3); one compiled loop for the closed
                                       loop with the plant step (``gear_env.plant.plant_sample``)
                                       and for the replay of recorded observations
=================================  =====================================================

:func:`~controllers.kernel.loop.closed_loop` calls it and the environment's compiled plant
step inside one loop, so a benchmark episode runs no Python per sample.

Signals and sign convention. ``K`` error sensors, ``J`` actuators::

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
saturated, clipped actuator hands the model a wrong ``v``). The notch's harmonic transfer matrix is
modelled online too (``modelling_harmonic``, on by default; :mod:`~controllers.kernel.harmonic_model`):
its LTI blocks change by ``dG``, estimated directly at the mesh orders jointly with the disturbance's
phasors from the notch's own weights (``modelling_harmonic_source="phasor"``, Pigg & Bodson 2010; no
noise needed; ``|dG|`` projected onto a bound), or recomputed from the FIR's response there
(``"fir"``: ``C = C_identified + B(G(Sh)) - B(G(Sh_0))``); every ``modelling_harmonic_interval``
samples the table, the per-order power and the Newton matrix are rebuilt. ``reset`` restores the initial model;
``set_adaptation(False)`` freezes the model too. A non-finite model stops the modelling
(``info["modelling_diverged"]``).

Collocated feedback (velocity feedback baseline and hybrids): ``u_fb,j = -(g_j v_k + kp_j e_k)``
with ``v_k`` the backward difference of sensor ``k`` optionally smoothed by a first-order
filter; gains are pre-scaled to force units per error unit.
"""

import gear_env.jit  # noqa: F401  (first: the kernels' numba cache directory)

from . import records
from .loop import ReplayEntry, closed_loop, controller_sample, replay, run_updates
from .records import *  # noqa: F403  (the typed records, constants and new_state)
from .rules import versiera_step

__all__ = [
    "closed_loop",
    "controller_sample",
    "replay",
    "ReplayEntry",
    "run_updates",
    "versiera_step",
    *records.__all__,
]
