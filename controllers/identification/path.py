"""The identified secondary path :class:`SecondaryPath` and its file format (``.npz`` + JSON header)."""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SecondaryPath", "default_force_unit", "json_default"]


def default_force_unit(env) -> float:
    """``m_1 b_c omega_n^2`` (N): the dimensionless force unit of the model (about 831 N)."""
    p = env.unwrapped.params
    return float(p.geometry.mass_pinion * p.displacement_scale * p.natural_frequency**2)


def json_default(o):
    """JSON encoder fallback for numpy scalars and arrays (and objects with ``to_dict``)."""
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if hasattr(o, "to_dict"):
        return o.to_dict()
    return str(o)


@dataclass
class SecondaryPath:
    """Identified secondary path: FIR per (sensor, actuator) pair plus the full estimate.

    ``fir`` (K, J, L): taps at delays 1..L, error units per force unit. ``impulse_response``
    (K, J, max_taps): the untruncated estimate (for the harmonic gains).
    """

    fir: np.ndarray
    impulse_response: np.ndarray
    samples_per_mesh: int
    sample_time: float
    force_unit: float
    decay_length: int  # samples for the response envelope to fall 60 dB (or max_taps)
    truncated_energy: float  # relative energy of the taps dropped by the length choice
    cost: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    harmonic_orders: np.ndarray | None = None  # (O,) orders of a measured harmonic matrix
    harmonic_matrix: np.ndarray | None = None  # (O, K, J, O, 2, 2) measured C[m, k, j, o, c, ab]

    def __post_init__(self) -> None:
        self.fir = np.ascontiguousarray(self.fir, dtype=np.float64)
        self.impulse_response = np.ascontiguousarray(self.impulse_response, dtype=np.float64)
        if self.fir.ndim != 3 or self.fir.shape[2] < 1:
            raise ValueError(f"secondary_path fir must have shape (K, J, L >= 1), got {self.fir.shape}")
        if self.impulse_response.shape[:2] != self.fir.shape[:2]:
            raise ValueError("secondary_path impulse_response and fir disagree on (K, J)")
        if not (np.all(np.isfinite(self.fir)) and np.all(np.isfinite(self.impulse_response))):
            raise ValueError("secondary_path contains non-finite taps")

    @property
    def n_sensors(self) -> int:
        return int(self.fir.shape[0])

    @property
    def n_actuators(self) -> int:
        return int(self.fir.shape[1])

    @property
    def length(self) -> int:
        return int(self.fir.shape[2])

    def harmonic_matrix_for(self, orders: np.ndarray) -> np.ndarray:
        """Harmonic transfer matrix ``C[m, k, j, o, c, ab]`` for ``orders`` (see :mod:`controllers.kernel`).

        The measured matrix when it was identified for exactly these orders, else the LTI
        (diagonal) one from the FIR estimate.
        """
        orders = np.asarray(orders, dtype=np.float64).reshape(-1)
        if (
            self.harmonic_matrix is not None
            and self.harmonic_orders is not None
            and self.harmonic_orders.shape == orders.shape
            and np.allclose(self.harmonic_orders, orders)
        ):
            return self.harmonic_matrix.copy()
        G = self.harmonic_gains(orders)  # (O, K, J)
        O, K, J = G.shape
        C = np.zeros((O, K, J, O, 2, 2))
        for o in range(O):
            C[o, :, :, o, 0, 0] = G[o].real  # sin input -> Re G sin + Im G cos
            C[o, :, :, o, 0, 1] = G[o].imag
            C[o, :, :, o, 1, 0] = -G[o].imag  # cos input -> Re G cos - Im G sin
            C[o, :, :, o, 1, 1] = G[o].real
        return C

    def harmonic_gains(self, orders: np.ndarray | list[float]) -> np.ndarray:
        """Complex gains ``G[o, k, j]`` of the path at mesh orders ``orders``."""
        orders = np.asarray(orders, dtype=np.float64).reshape(-1)
        h = self.impulse_response
        delays = np.arange(1, h.shape[2] + 1)
        w0 = 2.0 * math.pi / self.samples_per_mesh
        ph = np.exp(-1j * w0 * orders[:, None] * delays[None, :])  # (O, L)
        return np.einsum("ol,kjl->okj", ph, h)

    # -- files --------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` file (arrays plus a JSON header with cost and metadata)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        header = {
            "samples_per_mesh": self.samples_per_mesh,
            "sample_time": self.sample_time,
            "force_unit": self.force_unit,
            "decay_length": self.decay_length,
            "truncated_energy": self.truncated_energy,
            "cost": self.cost,
            "meta": self.meta,
        }
        extra = {}
        if self.harmonic_matrix is not None:
            extra = {"harmonic_orders": self.harmonic_orders, "harmonic_matrix": self.harmonic_matrix}
        np.savez(
            path,
            fir=self.fir,
            impulse_response=self.impulse_response,
            header=np.array(json.dumps(header, default=json_default)),
            **extra,
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> SecondaryPath:
        """Read a file written by :meth:`save`; a missing or damaged file raises ``ValueError`` naming it."""
        path = Path(path)
        problem = (
            "does not exist"
            if not path.is_file()
            else None
            if zipfile.is_zipfile(path)
            else "is not an .npz archive (damaged or another format)"
        )
        if problem is not None:
            raise ValueError(f"secondary-path file {str(path)!r} {problem}")
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = {"fir", "impulse_response", "header"} - set(z.files)
                if missing:
                    raise ValueError(f"{path} is not a secondary-path file: missing {sorted(missing)}")
                header = json.loads(str(z["header"]))
                return cls(
                    z["fir"],
                    z["impulse_response"],
                    int(header["samples_per_mesh"]),
                    float(header["sample_time"]),
                    float(header["force_unit"]),
                    int(header["decay_length"]),
                    float(header["truncated_energy"]),
                    header.get("cost", {}),
                    header.get("meta", {}),
                    z["harmonic_orders"] if "harmonic_orders" in z.files else None,
                    z["harmonic_matrix"] if "harmonic_matrix" in z.files else None,
                )
        except (OSError, EOFError, KeyError, TypeError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
            raise ValueError(f"{path} is damaged or not a secondary-path file ({type(exc).__name__}: {exc})") from None
