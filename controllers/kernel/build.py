"""Building the kernel's configuration record from controller settings and a secondary-path model (Python)."""

from __future__ import annotations

import numpy as np

from . import records as kr
from .records import BroadbandConfig, FeedbackConfig, KernelConfig, ModellingConfig, NotchConfig, StepRule

__all__ = ["order_denominator", "order_multiples", "notch_config", "kernel_config"]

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
    if step is None:
        return StepRule(False, 0.0, 0.0, 0.0)
    versiera = step.rule == "versiera"
    mu = step.notch_step_size if notch else step.step_size
    beta = step.notch_beta if notch else step.beta
    return StepRule(bool(versiera), float(mu), float(beta), float(step.alpha))


def notch_config(settings, orders: np.ndarray, harm: np.ndarray, K: int, J: int) -> NotchConfig:
    """The notch record: harmonic table (dense; below the tolerance 0), per-order power, Newton matrix of ``harm``.

    ``harm[m, k, j, o, c, ab]``: response of sensor ``k`` at order ``m`` (sin, cos) to a unit
    sine / cosine (``c``) force at order ``o`` on actuator ``j``.
    """
    ns, step = settings.notch, settings.step
    No = len(orders)
    tol = ns.harmonic_tolerance if ns is not None else 0.0
    # notch table: rn[((k J + j) No + o) 2 + c] += C[m, k, j, o, c, ab] trig[m, ab], entries below tolerance dropped;
    # laid out (m, ab, rn index) so that the kernel adds each (m, ab) to all of rn in one contiguous pass
    Cabs = np.abs(harm)
    keep = Cabs > tol * (Cabs.max() if Cabs.size else 0.0)
    table = np.where(keep, harm, 0.0).transpose(0, 5, 1, 2, 3, 4).reshape(harm.shape[0], 2, K * J * No * 2)
    table = np.ascontiguousarray(table, dtype=np.float64)
    order_power = np.ascontiguousarray(0.5 * (harm**2).sum(axis=(0, 1, 2, 4, 5)))
    nn = None if ns is None else ns.normalisation
    if nn is None:
        nn = bool(step.normalised) if step is not None else False
    mode = kr.NORM_MATRIX if nn == "matrix" else kr.NORM_ORDER if nn in (True, "order") else kr.NORM_NONE
    effort = ns.effort if ns is not None else 0.0
    nW = J * No * 2
    if mode == kr.NORM_MATRIX:  # C as a real matrix, rows (k, m, ab), columns (j, o, c) = the weight layout
        Cm = harm.transpose(1, 0, 5, 2, 3, 4).reshape(K * No * 2, nW)
        hess = 0.5 * Cm.T @ Cm + (effort + step.regularisation) * np.eye(nW)
        newton = np.ascontiguousarray(np.linalg.inv(hess))
    else:
        newton = np.zeros((1, 1))
    rec, base, mult = order_multiples(orders)
    return NotchConfig(
        ns is not None,
        int(No),
        bool(rec),
        float(base),
        mult,
        table,
        order_power,
        newton,
        _rule(step, True),
        int(mode),
        float(step.notch_momentum if step else 0.0),
        float(step.leakage if step else 0.0),
        float(effort),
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
) -> KernelConfig:
    """The whole kernel record (types coerced, so every controller shares one compiled kernel)."""
    bs, step, ms = settings.broadband, settings.step, settings.modelling
    K, J = len(err_idx), len(fb_sensor)
    Lw = bs.filter_length if bs is not None else 16
    reference = bs.reference if bs is not None else "imc"
    broadband = BroadbandConfig(
        bs is not None,
        int(len(ref_idx)),
        int(Lw),
        int(max(path_length, Lw)),
        {"imc": kr.REF_IMC, "sensor": kr.REF_SENSOR, "te": kr.REF_CHANNELS}[reference],
        np.asarray(ref_idx, dtype=_I64),
        _rule(step, False),
        bool(step.normalised) if step else False,
        float(step.momentum if step else 0.0),
        float(step.leakage if step else 0.0),
    )
    use_fb = bool(np.any(fb_gain != 0.0) or np.any(fb_pgain != 0.0))
    feedback = FeedbackConfig(
        use_fb,
        np.asarray(fb_sensor, dtype=_I64),
        np.ascontiguousarray(fb_gain, dtype=float),
        np.ascontiguousarray(fb_pgain, dtype=float),
        float(settings.feedback.velocity_filter),
    )
    modelling = ModellingConfig(
        ms is not None, float(ms.step_size if ms else 0.0), bool(ms.normalised) if ms else False
    )
    return KernelConfig(
        int(K),
        int(J),
        int(path_length),
        np.asarray(err_idx, dtype=_I64),
        int(phase_at),
        int(step.block_length if step else 20),
        float(step.regularisation if step else 1e-6),
        float(step.max_weight if step else 1e9),
        float(umax),
        float(step.anti_windup if step else 0.0),
        broadband,
        notch,
        feedback,
        modelling,
    )
