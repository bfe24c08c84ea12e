"""Building the kernel's configuration record from controller settings and a secondary-path model (Python).

A part that does not act (``None`` in the settings) still has its fields in the record (the
kernel's types never change), with the values of its settings dataclass's defaults: the one
source of defaults is :mod:`controllers.settings`. Records are built by field name.
"""

from __future__ import annotations

import math

import numpy as np

from ..settings import BroadbandSettings, ModellingSettings, NotchSettings, StepRuleSettings
from . import records as kr
from .records import BroadbandConfig, FeedbackConfig, KernelConfig, ModellingConfig, NotchConfig, StepRule

__all__ = ["order_denominator", "order_multiples", "notch_config", "modelling_config", "kernel_config"]

_I64 = np.int64


def order_denominator(orders: np.ndarray) -> int | None:
    """The smallest ``M <= 64`` with every order a whole multiple of ``1 / M``, else None."""
    orders = np.asarray(orders, dtype=np.float64)
    for M in range(1, 65):
        if np.all(np.abs(orders * M - np.round(orders * M)) < 1e-9):
            return M
    return None


def order_multiples(orders: np.ndarray) -> tuple[bool, float, np.ndarray]:
    """``(True, b, m)`` when ``orders = m b`` for integers ``m <= 256`` (``b = 1 / M``), else ``(False, 1, 0)``."""
    orders = np.asarray(orders, dtype=np.float64)
    M = order_denominator(orders) if orders.size else None
    if M is not None:
        m = np.round(orders * M)
        if m.max() <= 256 and m.min() >= 1:
            return True, 1.0 / M, m.astype(_I64)
    return False, 1.0, np.zeros(orders.size, dtype=_I64)


def _rule(step, notch: bool) -> StepRule:
    mu = step.notch_step_size if notch else step.step_size
    beta = step.notch_beta if notch else step.beta
    return StepRule(versiera=step.rule == "versiera", mu=float(mu), beta=float(beta), alpha=float(step.alpha))


def harmonic_table(harm: np.ndarray, K: int, J: int) -> np.ndarray:
    """The notch table ``[m, ab, ((k J + j) No + o) 2 + c] = harm[m, k, j, o, c, ab]`` (``NotchConfig.harmonic``)."""
    No = harm.shape[3]
    table = harm.transpose(0, 5, 1, 2, 3, 4).reshape(harm.shape[0], 2, K * J * No * 2)
    return np.ascontiguousarray(table, dtype=np.float64)


def notch_config(settings, orders: np.ndarray, harm: np.ndarray, K: int, J: int) -> NotchConfig:
    """The notch record: harmonic table (dense; below the tolerance 0), per-order power, Newton matrix of ``harm``.

    ``harm[m, k, j, o, c, ab]``: response of sensor ``k`` at order ``m`` (sin, cos) to a unit
    sine / cosine (``c``) force at order ``o`` on actuator ``j``.
    """
    on = settings.notch is not None
    ns, step = settings.notch or NotchSettings(), settings.step or StepRuleSettings()
    No = len(orders)
    tol = ns.harmonic_tolerance
    # notch table: rn[((k J + j) No + o) 2 + c] += C[m, k, j, o, c, ab] trig[m, ab], entries below tolerance dropped;
    # laid out (m, ab, rn index) so that the kernel adds each (m, ab) to all of rn in one contiguous pass
    Cabs = np.abs(harm)
    keep = Cabs > tol * (Cabs.max() if Cabs.size else 0.0)
    table = harmonic_table(np.where(keep, harm, 0.0), K, J)
    order_power = np.ascontiguousarray(0.5 * (harm**2).sum(axis=(0, 1, 2, 4, 5)))
    nn = step.normalised if ns.normalisation is None else ns.normalisation
    mode = kr.NORM_MATRIX if nn == "matrix" else kr.NORM_ORDER if nn in (True, "order") else kr.NORM_NONE
    effort = ns.effort
    nW = J * No * 2
    if mode == kr.NORM_MATRIX:  # C as a real matrix, rows (k, m, ab), columns (j, o, c) = the weight layout
        Cm = harm.transpose(1, 0, 5, 2, 3, 4).reshape(K * No * 2, nW)
        hess = 0.5 * Cm.T @ Cm + (effort + step.regularisation) * np.eye(nW)
        newton = np.ascontiguousarray(np.linalg.inv(hess))
    else:
        newton = np.zeros((1, 1))
    rec, base, mult = order_multiples(orders)
    return NotchConfig(
        on=on,
        n_orders=int(No),
        recursion=bool(rec),
        base_order=float(base),
        multiples=mult,
        harmonic=table,
        order_power=order_power,
        newton=newton,
        rule=_rule(step, True),
        normalisation=int(mode),
        momentum=float(step.notch_momentum),
        leakage=float(step.leakage),
        effort=float(effort),
    )


def modelling_config(settings, orders: np.ndarray, notch: NotchConfig, sh0: np.ndarray, w0: float) -> ModellingConfig:
    """The online-modelling record: the FIR's NLMS step and, with a notch, its harmonic matrix from the FIR.

    ``sh0`` (K, J, L) is the initial FIR model and ``w0`` the mesh phase advance per sample at the
    start speed: the table of its LTI harmonic matrix there
    (:func:`~controllers.kernel.path_schedule.lti_harmonic_matrix`) is what the online matrix subtracts, so it
    starts as the identified one.
    """
    from .path_schedule import lti_harmonic_matrix  # path_schedule builds on notch_config

    ms = settings.modelling or ModellingSettings()
    on = settings.modelling is not None
    harmonic = bool(on and notch.on and ms.harmonic and notch.n_orders > 0)
    orders = np.asarray(orders, dtype=np.float64)
    if harmonic:
        identified = np.ascontiguousarray(notch.harmonic, dtype=np.float64)
        K, J = sh0.shape[:2]
        lti0 = harmonic_table(lti_harmonic_matrix(sh0, orders, 2.0 * math.pi / float(w0)), K, J)
        # |G| of each diagonal block (k, j, o) of the identified table: sqrt(C00^2 + C01^2) (the LTI part's gain)
        No = len(orders)
        t = identified.reshape(No, 2, -1, No, 2)  # (m, ab, k J, o, c)
        diag = np.stack([np.hypot(t[o, 0, :, o, 0], t[o, 1, :, o, 0]) for o in range(No)])  # (o, k J)
        gain_bound = np.ascontiguousarray(ms.harmonic_bound * diag.max(axis=1))
    else:
        identified = lti0 = np.zeros((1, 2, 1))
        gain_bound = np.zeros(1)
    return ModellingConfig(
        on=on,
        step_size=float(ms.step_size),
        normalised=bool(ms.normalised),
        harmonic=harmonic,
        interval=int(ms.harmonic_interval),
        source=kr.HARMONIC_PHASOR if ms.harmonic_source == "phasor" else kr.HARMONIC_FIR,
        harmonic_step=float(ms.harmonic_step),
        gain_bound=gain_bound,
        orders=np.ascontiguousarray(orders if harmonic else np.zeros(1)),
        identified=identified,
        lti0=lti0,
    )


def kernel_config(
    settings,
    *,
    err_idx,
    ref_idx,
    phase_at: int,
    path_length: int,
    notch: NotchConfig,
    umax: float,
    fb_sensor,
    fb_gain,
    fb_pgain,
    path_schedule=None,
    modelling=None,
) -> KernelConfig:
    """The whole kernel record (types coerced, so every controller shares one compiled kernel).

    ``path_schedule``: the record of the path over speed (:mod:`controllers.kernel.path_schedule`; None: off).
    ``modelling``: the online-modelling record (:func:`modelling_config`; None: the FIR only, no harmonic matrix).
    """
    if path_schedule is None:
        from .path_schedule import no_path_schedule

        path_schedule = no_path_schedule()
    bs, step, ms = (
        settings.broadband or BroadbandSettings(),
        settings.step or StepRuleSettings(),
        settings.modelling or ModellingSettings(),
    )
    K, J = len(err_idx), len(fb_sensor)
    Lw = bs.filter_length
    broadband = BroadbandConfig(
        on=settings.broadband is not None,
        n_ref=int(len(ref_idx)),
        length=int(Lw),
        ref_length=int(max(path_length, Lw)),
        reference={"imc": kr.REF_IMC, "sensor": kr.REF_SENSOR, "te": kr.REF_CHANNELS}[bs.reference],
        ref_idx=np.asarray(ref_idx, dtype=_I64),
        rule=_rule(step, False),
        normalised=bool(step.normalised),
        momentum=float(step.momentum),
        leakage=float(step.leakage),
    )
    use_fb = bool(np.any(fb_gain != 0.0) or np.any(fb_pgain != 0.0))
    feedback = FeedbackConfig(
        on=use_fb,
        sensor=np.asarray(fb_sensor, dtype=_I64),
        velocity_gain=np.ascontiguousarray(fb_gain, dtype=float),
        displacement_gain=np.ascontiguousarray(fb_pgain, dtype=float),
        smoothing=float(settings.feedback.velocity_filter),
    )
    if modelling is None:
        modelling = ModellingConfig(
            on=settings.modelling is not None,
            step_size=float(ms.step_size),
            normalised=bool(ms.normalised),
            harmonic=False,
            interval=int(ms.harmonic_interval),
            source=kr.HARMONIC_FIR,
            harmonic_step=float(ms.harmonic_step),
            gain_bound=np.zeros(1),
            orders=np.zeros(1),
            identified=np.zeros((1, 2, 1)),
            lti0=np.zeros((1, 2, 1)),
        )
    return KernelConfig(
        n_err=int(K),
        n_act=int(J),
        path_length=int(path_length),
        err_idx=np.asarray(err_idx, dtype=_I64),
        phase_at=int(phase_at),
        block_length=int(step.block_length),
        eps=float(step.regularisation),
        max_weight=float(step.max_weight),
        umax=float(umax),
        anti_windup=float(step.anti_windup),
        broadband=broadband,
        notch=notch,
        feedback=feedback,
        modelling=modelling,
        path_schedule=path_schedule,
    )
