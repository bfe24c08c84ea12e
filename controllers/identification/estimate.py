"""The estimators of the identification: least-squares FIR, its length, the harmonic matrix.

They work on recorded signals only; :mod:`controllers.identification.identify` runs the plant.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..kernel.build import order_denominator

__all__ = ["least_squares_fir", "choose_length", "harmonic_matrix"]


def least_squares_fir(u: np.ndarray, y: np.ndarray, n_taps: int) -> np.ndarray:
    """Least-squares FIR ``y[i] = sum_m h[m] u[i - m]`` via the Wiener-Hopf equations (step 3).

    ``y[i]`` is the observation recorded after the step that applied ``u[i]``, i.e. the error
    ``e(i + 1)`` the controller reads at sample ``i + 1``; so ``h[m]`` is the response ``m + 1``
    samples after a force, the kernel's ``e(n) = sum_m Sh[m] u(n - 1 - m)``.
    """
    from scipy.linalg import solve_toeplitz

    n = u.shape[0]
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    U = np.fft.rfft(u, nfft)
    ruu = np.fft.irfft(U * np.conj(U), nfft)[:n_taps] / n
    out = np.empty((y.shape[1], n_taps))
    for k in range(y.shape[1]):
        Y = np.fft.rfft(y[:, k], nfft)
        ryu = np.fft.irfft(Y * np.conj(U), nfft)[:n_taps] / n  # lag m: y[i] pairs with u[i - m]
        out[k] = solve_toeplitz(ruu, ryu)
    return out


def choose_length(h: np.ndarray, tail_tolerance: float, max_length: int) -> tuple[int, int, float]:
    """(chosen length, 60 dB decay length, truncated relative energy) from taps h (K, J, M) (step 4)."""
    e = (h * h).sum(axis=(0, 1))
    m = e.shape[0]
    floor = float(np.mean(e[3 * m // 4 :]))
    sig = np.clip(e - floor, 0.0, None)
    total = float(sig.sum())
    if total <= 0.0:
        return 1, m, 0.0
    tail = np.cumsum(sig[::-1])[::-1] / total  # tail[L] = energy at taps >= L
    below = np.nonzero(tail <= tail_tolerance)[0]
    length = int(below[0]) if below.size else m
    # envelope: running max of tap energy from the end; -60 dB relative to the peak
    env = np.maximum.accumulate(sig[::-1])[::-1]
    dec = np.nonzero(env <= 1e-6 * env.max())[0]
    decay = int(dec[0]) if dec.size else m
    length = max(1, min(length, int(max_length)))
    truncated = float(tail[length]) if length < m else 0.0
    return length, decay, truncated


def _residue_classes(orders: np.ndarray) -> list[list[int]]:
    """Indices of ``orders`` grouped by their fractional part (orders an integer apart)."""
    groups: dict[int, list[int]] = {}
    for i, o in enumerate(orders):
        r = int(round((o - math.floor(o + 1e-9)) * 1e6)) % 1000000
        groups.setdefault(r, []).append(i)
    return list(groups.values())


def _common_period(orders: np.ndarray, samples_per_mesh: float) -> float:
    """Samples of the common period of all orders: orders ``m / M`` -> ``M N`` (not whole at a fixed rate)."""
    return (order_denominator(orders) or 1) * samples_per_mesh


def _rounds(orders: np.ndarray, design: str) -> list[list[tuple[int, list[int]]]]:
    """Per run: the (input order, output orders) pairs injected together."""
    O = orders.shape[0]
    if design == "single":
        return [[(i, list(range(O)))] for i in range(O)]
    classes = _residue_classes(orders)
    H = max(len(c) for c in classes)
    return [[(c[h], c) for c in classes if h < len(c)] for h in range(H)]


def harmonic_matrix(
    run: Callable,
    samples_per_mesh: float,
    n_actuators: int,
    start_phase: float,
    orders: np.ndarray,
    rms: float,
    force_unit: float,
    settle: int,
    n_an: int,
    design: str,
    e0_long: np.ndarray | None,
) -> tuple[np.ndarray, dict]:
    """Sine-injection estimate of ``C[m, k, j, o, c, ab]`` (step 5); returns ``(C, cost)``.

    ``run(inject_N (n, J) | None, n) -> (n, K)`` gives the error signals of one run from the
    same reset; ``start_phase`` is the mesh phase of sample 0 (mesh periods) and ``samples_per_mesh``
    the samples of one mesh period: the phase of sample ``i`` is ``start_phase + i / samples_per_mesh``.
    Tachometer-synchronous sampling has a whole number of them, so the analysis window holds whole
    common periods and the projection is exact; at a fixed sample rate (a fraction) the window is
    the whole number of samples just above them, where the least-squares fit of each output order
    leaves a leakage of the other orders of order ``1 / (window in mesh periods)``.
    ``single``: one run per (actuator, order, sin/cos) measures every output order.
    ``multisine``: the plant is linear periodically time-varying with the mesh period, so a
    force at order ``o`` answers only at orders ``o + integer``. Orders with different
    fractional parts (``0.25, 0.5, 0.75, 1`` for ``M = 4``) never share an output order, so
    one order of each residue class is injected at once and the responses are separated by
    correlation over whole common periods: ``2 H`` runs per actuator instead of ``2 H M``.
    Entries between classes are not measured (zero). Every sine of a run has the same
    amplitude; the run's RMS is ``rms`` N.
    """
    N = samples_per_mesh
    J, O = n_actuators, orders.shape[0]
    period = _common_period(orders, N)
    n_an = int(math.ceil(math.ceil(n_an / period) * period - 1e-9))
    n_run = settle + n_an
    if e0_long is not None and e0_long.shape[0] >= n_run:
        e0, used = e0_long[:n_run], 0
    else:
        e0, used = run(None, n_run), n_run
    K = e0.shape[1]
    i_in = np.arange(n_run)  # force of sample i acts during i -> i + 1, applied at controller phase Phi_i
    Phi_in = 2.0 * math.pi * start_phase + 2.0 * math.pi * i_in / N
    Phi_out = Phi_in + 2.0 * math.pi / N  # observation i (after step i) is controller sample i + 1
    sl = slice(settle, n_run)
    rounds = _rounds(orders, design)
    basis = {m: np.stack([np.sin(orders[m] * Phi_out[sl]), np.cos(orders[m] * Phi_out[sl])], axis=1) for m in range(O)}
    C = np.zeros((O, K, J, O, 2, 2))
    runs = 0
    for j in range(J):
        for rnd in rounds:
            amp = rms * math.sqrt(2.0 / len(rnd))  # per-sine amplitude (N)
            for c in range(2):
                f = np.sin if c == 0 else np.cos
                inj = np.zeros((n_run, J))
                for o, _ in rnd:
                    inj[:, j] += amp * f(orders[o] * Phi_in)
                d = run(inj, n_run) - e0
                runs += 1
                for o, outs in rnd:
                    for m in outs:
                        # least squares on [sin, cos] (exact projection when the window holds whole periods)
                        coef, *_ = np.linalg.lstsq(basis[m], d[sl], rcond=None)  # (2, K)
                        C[m, :, j, o, c, :] = coef.T / (amp / force_unit)
    used += runs * n_run
    cost = {
        "harmonic_samples": int(used),
        "harmonic_injected_samples": int(runs * n_run),
        "harmonic_injection_rms_N": float(rms),
        "harmonic_runs": int(runs),
        "harmonic_settle": int(settle),
        "harmonic_window": int(n_an),
    }
    return C, cost
