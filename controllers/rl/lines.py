r"""Tracked mesh-order lines of the error: the memory of the RL policy's ``line_orders`` features.

For each sensor ``k`` and mesh order ``h = 1..O`` the tracker holds a phasor ``p_kh``: the sensor signal
demodulated at the tachometer's mesh phase ``phi`` and low-passed with a time constant of ``tau`` mesh
periods (``line_periods``)::

    p_kh <- p_kh + a (e_k exp(-i h phi) - p_kh),    a = 1 - exp(-d / tau)

``d`` the mesh periods between two samples, read from the phase itself (``(phi_n - phi_{n-1}) / 2 pi``
modulo 1), so the time constant holds in mesh periods at a fixed sample rate whatever the speed (it needs
at least two samples per mesh period). The features are the line re-modulated, ``2 p_kh exp(i h phi)``,
real and imaginary part: for ``e_k = A cos(h phi + theta)`` they settle at ``A cos(h phi + theta)`` and
``A sin(h phi + theta)``, the line and its quadrature. A policy linear in them applies, at each order, a
gain and a phase to the error's own line: a narrowband feedback at the mesh orders. With ``tau`` long
against the path's delay this is the adaptive notch in its equivalent feedback form (Glover, "Adaptive
noise cancelling applied to sinusoidal interferences", IEEE Trans. ASSP 25(6), 1977), with the gain
learned instead of identified.

:class:`LineTracker` works on a batch of rows (shape ``(n, K)`` errors, ``(n,)`` phases): the single-env
feature builder is its ``n = 1`` case, the batched ARS runner its ``n = rows`` one, so both compute the
same numbers.

The first-order low-pass leaves a ripple of the other orders of about ``1 / (2 pi tau)`` per order apart:

>>> t = LineTracker(n_rows=1, n_sensors=1, orders=1, periods=8.0)
>>> phi = 2 * np.pi * np.arange(1600) / 16.0  # 16 samples per mesh period, 100 mesh periods
>>> for p in phi:
...     t.update(np.array([[np.cos(p + 0.5)]]), np.array([p]))
>>> line = [np.cos(phi[-1] + 0.5), np.sin(phi[-1] + 0.5)]  # the line and its quadrature at the last sample
>>> bool(np.allclose(t.features(np.array([phi[-1]]))[0], line, atol=0.02))
True
"""

from __future__ import annotations

import numpy as np

__all__ = ["LineTracker"]

TWO_PI = 2.0 * np.pi


class LineTracker:
    """The phasors ``p`` (rows, sensors, orders) of the module docstring, and their features."""

    def __init__(self, n_rows: int, n_sensors: int, orders: int, periods: float) -> None:
        self.n, self.k, self.orders, self.periods = int(n_rows), int(n_sensors), int(orders), float(periods)
        self.h = np.arange(1, self.orders + 1, dtype=np.float64)
        self.p = np.zeros((self.n, self.k, self.orders), dtype=np.complex128)
        self.phi = np.zeros(self.n)
        self.rotor = np.ones((self.n, 1, self.orders), dtype=np.complex128)  # exp(i h phi) of the last sample
        self.started = False

    @property
    def n_features(self) -> int:
        """``2 K O`` per row: real and imaginary part of each sensor's and order's line (sensor-major)."""
        return 2 * self.k * self.orders

    def reset(self) -> None:
        """Forget the lines (phasors zero; the next sample's phase starts the phase steps)."""
        self.p[:] = 0.0
        self.started = False

    def update(self, errors: np.ndarray, phi: np.ndarray) -> None:
        """One sample: ``errors`` (rows, sensors), already scaled; ``phi`` (rows,) the mesh phase in radians."""
        phi = np.asarray(phi, dtype=np.float64)
        self.rotor = np.exp(1j * phi[:, None, None] * self.h)
        if self.started:
            d = np.mod(phi - self.phi, TWO_PI) / TWO_PI  # mesh periods since the last sample
            a = (1.0 - np.exp(-d / self.periods))[:, None, None]
            z = np.asarray(errors, dtype=np.float64)[:, :, None] * np.conj(self.rotor)
            self.p += a * (z - self.p)
        self.phi = phi.copy()
        self.started = True

    def features(self, phi: np.ndarray) -> np.ndarray:
        """(rows, 2 K O): ``Re, Im`` of ``2 p exp(i h phi)``, per sensor then order, interleaved; ``phi`` is the
        phase of the last :meth:`update` (its ``exp(i h phi)`` is reused), or another one."""
        phi = np.asarray(phi, dtype=np.float64)
        rotor = (
            self.rotor if self.started and np.array_equal(phi, self.phi) else np.exp(1j * phi[:, None, None] * self.h)
        )
        lines = 2.0 * self.p * rotor
        out = np.empty((self.n, self.k, self.orders, 2))
        out[..., 0], out[..., 1] = lines.real, lines.imag
        return out.reshape(self.n, -1)
