r"""Online modelling of the whole secondary path: the auxiliary noise, the kernel record, ``vsmfxlms+online``.

A filter with ``online_modelling=True`` adds zero-mean white noise to its actuator commands and
adapts its FIR path model on it (Eriksson & Allie 1989, "Use of random noise for on-line
transducer modeling in an adaptive active attenuation system", J. Acoust. Soc. Am. 85(2),
797-802); with a notch (``modelling_harmonic``, on by default) the notch's harmonic transfer
matrix is modelled online as well (:mod:`controllers.kernel.harmonic_model`): by a direct estimate of
the path's gains at the mesh orders with the disturbance's phasors (Pigg & Bodson 2010), which needs
no noise, or from the FIR's frequency response there. The equations are in :mod:`controllers.kernel`; the
controller ``vsmfxlms+online`` is :class:`controllers.fxlms.VSMFxLMSOnline`.

:class:`AuxiliaryNoise` is the noise stream: fixed blocks from a generator seeded by
``modelling_seed``, so the sequence does not depend on how it is consumed (one row per
``predict``, ``n`` rows per compiled rollout). The noise goes into the actuators, so its cost is in
every score of the filter that injects it (``benchmarks/online_modelling.py --noise-cost`` measures
it alone).
"""

from __future__ import annotations

import math

import numpy as np

from .kernel.build import modelling_config

__all__ = ["AuxiliaryNoise", "noise_rms", "modelling_record", "NOISE_FRACTION"]

NOISE_FRACTION = 0.02  # the default auxiliary noise RMS, as a fraction of the actuator's force limit


def noise_rms(settings, force_limit: float) -> float:
    """The auxiliary noise RMS in N of ``settings.modelling`` (0 without modelling); ``ValueError`` above the limit."""
    ms = settings.modelling
    if ms is None:
        return 0.0
    rms = NOISE_FRACTION * force_limit if ms.noise_rms is None else ms.noise_rms
    if rms > force_limit:
        raise ValueError(f"modelling_noise_rms = {ms.noise_rms!r} is invalid: it must be in [0, {force_limit:g}] N")
    return float(rms)


class AuxiliaryNoise:
    """The auxiliary noise rows (force units) of ``J`` actuators, drawn in fixed blocks from a seeded generator."""

    BLOCK = 4096

    def __init__(self, rms_force_units: float, n_act: int, seed: int, on: bool) -> None:
        self.sigma = float(rms_force_units)
        self.on = bool(on)
        self._rng = np.random.default_rng(seed if on else 0)
        self._block = np.zeros((0, n_act))
        self._pos = 0
        self._none = np.zeros((0, n_act))

    def rows(self, n: int) -> np.ndarray:
        """The next ``n`` rows, without consuming them (no rows without modelling: the kernel injects nothing)."""
        if not self.on:
            return self._none
        while self._block.shape[0] - self._pos < n:
            new = self.sigma * self._rng.standard_normal((self.BLOCK, self._block.shape[1]))
            self._block = np.concatenate([self._block[self._pos :], new])
            self._pos = 0
        return np.ascontiguousarray(self._block[self._pos : self._pos + n])

    def consume(self, n: int) -> None:
        """Mark ``n`` rows used."""
        if self.on:
            self._pos += int(n)


def modelling_record(ctrl, notch, sh0: np.ndarray):
    """The kernel's online-modelling record of ``ctrl`` (a :class:`~controllers.adaptive.KernelController`).

    The start speed's mesh phase advance per sample is ``2 pi T / T_mesh`` of the env (its sample time
    over the mesh period at the configured frequency), the advance the tachometer shows at that speed.
    """
    base = ctrl.env_unwrapped
    w0 = 2.0 * math.pi * base.sample_time / base.system.mesh_period
    return modelling_config(ctrl.settings, ctrl.orders, notch, sh0, w0)
