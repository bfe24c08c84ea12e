"""The gear pair at one excitation frequency (:class:`GearSystem`), and its recorded states' TE and mesh force.

:class:`GearSystem` holds the kernel vector and the phase grid of one operating point and runs the
compiled rollout (:func:`gear_env.dynamics.rollout`) from Python: static equilibrium, burn-in,
records. :func:`transmission_error` and :func:`mesh_force` evaluate recorded states.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .dynamics import (
    N_HOUSING,
    N_STATE,
    STATUS_OK,
    P,
    mesh_forces,
    mount_forces,
    remove_rigid_rotation,
    rhs,
    rollout,
    state_size,
    transmission_error_at,
)
from .grid import phase_grid
from .jit import COMPILED
from .params import GearParams
from .support import HousingParams, housing_point

__all__ = ["GearSystem", "transmission_error", "mesh_force", "housing_outputs", "bearing_forces"]

_BEARING_DIRECTIONS = ("x1", "y1", "x2", "y2")  # the order of the bearing force and mount outputs
_hM = P.hM


def transmission_error(states: np.ndarray, s: np.ndarray | float, p: np.ndarray) -> np.ndarray:
    """Dynamic transmission error ``Y`` (m) of recorded states (..., 16) at mesh phases ``s``.

    ``s`` (mesh periods) broadcasts against ``states[..., 0]``; the result has that shape.
    Element by element the value is :func:`transmission_error_at`. States with the housing's
    entries (..., 22) are accepted (Y depends on the gear pair's 16).
    """
    states = np.asarray(states, dtype=np.float64)
    if states.shape[-1:] not in ((N_STATE,), (N_STATE + N_HOUSING,)):
        raise ValueError(f"states must have shape (..., {N_STATE}) or (..., {N_STATE + N_HOUSING}), got {states.shape}")
    shape = states.shape[:-1]
    phases = np.broadcast_to(np.asarray(s, dtype=np.float64), shape)
    flat = np.ascontiguousarray(states[..., :N_STATE].reshape(-1, N_STATE))
    out = _transmission_error_many(flat, np.ascontiguousarray(phases.reshape(-1)), p)
    return out.reshape(shape)


@nb.njit(**COMPILED)
def _transmission_error_many(states, s, p):
    out = np.empty(states.shape[0])
    for i in range(states.shape[0]):
        out[i] = transmission_error_at(states[i], s[i], p)
    return out


def bearing_forces(forces: np.ndarray, actuators) -> np.ndarray:
    """Actuator forces (n, J) on ``actuators`` (names ``x1, y1, x2, y2``) as (n, 4) in the order ``x1, y1, x2, y2``."""
    forces = np.atleast_2d(np.asarray(forces, dtype=np.float64))
    actuators = tuple(actuators)
    if forces.shape[1] != len(actuators) or any(a not in _BEARING_DIRECTIONS for a in actuators):
        raise ValueError(f"forces of shape {forces.shape} do not match the actuators {list(actuators)}")
    u4 = np.zeros((forces.shape[0], 4))
    for j, a in enumerate(actuators):
        u4[:, _BEARING_DIRECTIONS.index(a)] = forces[:, j]
    return u4


def housing_outputs(states: np.ndarray, s: np.ndarray, u4: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(mount_force, housing_acceleration)``, each (n, 4) in ``x1, y1, x2, y2``, of recorded states (n, 16 or 22)
    at mesh phases ``s`` (n,) under the bearing forces ``u4`` (n, 4) held over each sample (:func:`bearing_forces`).

    What ``info["mount_force"]`` and ``info["housing_acceleration"]`` give sample by sample: the force
    into the ground (:func:`gear_env.dynamics.mount_forces`) and, with the housing, its acceleration
    at the bearings from the equations of motion (zero on rigid ground). A cracked tooth's
    stiffness factors are not re-evaluated per sample here.
    """
    states = np.ascontiguousarray(np.atleast_2d(states), dtype=np.float64)
    n = states.shape[0]
    s = np.ascontiguousarray(np.broadcast_to(np.asarray(s, dtype=np.float64), (n,)))
    u4 = np.ascontiguousarray(u4, dtype=np.float64)
    if u4.shape != (n, 4):
        raise ValueError(f"u4 must have shape ({n}, 4), got {u4.shape}")
    return _housing_outputs_many(states, s, u4, p)


@nb.njit(**COMPILED)
def _housing_outputs_many(states, s, u4, p):
    n = states.shape[0]
    mount = np.zeros((n, 4))
    acc = np.zeros((n, 4))
    dx = np.zeros(states.shape[1])
    for i in range(n):
        mount_forces(states[i], u4[i], p, mount[i])
        if p[_hM] != 0.0:
            rhs(states[i], s[i], s[i] + 1e-9, u4[i], p, dx)
            a = housing_point(dx, 19, p)
            for c in range(4):
                acc[i, c] = a[c]
    return mount, acc


def mesh_force(states: np.ndarray, s: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Total dynamic mesh force ``F_m1 + F_m2`` (N) of states (n, 16) at phases ``s`` (n,)."""
    states = np.atleast_2d(states)
    s = np.broadcast_to(np.asarray(s, dtype=np.float64), (states.shape[0],))
    return _mesh_force_many(np.ascontiguousarray(states), np.ascontiguousarray(s), p)


@nb.njit(**COMPILED)
def _mesh_force_many(states, s, p):
    out = np.empty(states.shape[0])
    for i in range(states.shape[0]):
        # at a sample instant the phase sits on a step boundary: take the branch of the step ahead
        F1, F2, _, _, _, _, _, _ = mesh_forces(states[i], s[i], s[i] + 1e-9, p)
        out[i] = F1 + F2
    return out


class GearSystem:
    """The gear pair at one excitation frequency, with its phase grid: the Python handle.

    Parameters
    ----------
    params : GearParams
    excitation_frequency : float
        Dimensionless ``Omega = omega_mesh / omega_n``.
    samples_per_mesh, substeps : int
        Control samples per mesh period and RK4 steps per sample.
    housing : HousingParams or None
        The gearbox housing between the bearings and the ground (None: rigid ground). With it the
        state has :data:`N_HOUSING` more entries (:data:`HOUSING_STATE_NAMES`).
    """

    def __init__(
        self,
        params: GearParams | None,
        excitation_frequency: float,
        samples_per_mesh: int,
        substeps: int,
        housing: HousingParams | None = None,
    ) -> None:
        self.params = params if params is not None else GearParams()
        if not isinstance(self.params, GearParams):
            raise ValueError(f"params must be a GearParams, got {type(params).__name__}")
        for name, v, lo in (("samples_per_mesh", samples_per_mesh, 1), ("substeps", substeps, 1)):
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < lo or v > 100000:
                raise ValueError(f"{name} = {v!r} is invalid: it must be an integer in [{lo}, 100000]")
        if housing is not None and not isinstance(housing, HousingParams):
            raise ValueError(f"housing must be a HousingParams or None, got {type(housing).__name__}")
        self.housing = housing
        self.n_state = state_size(housing)
        self.excitation_frequency = float(excitation_frequency)
        self.p = self.params.kernel_vector(self.excitation_frequency, housing)
        self.samples_per_mesh = int(samples_per_mesh)
        self.substeps = int(substeps)
        self.steps_per_mesh = self.samples_per_mesh * self.substeps
        self.grid = phase_grid(self.p, self.samples_per_mesh, self.substeps)
        self.mesh_period = float(self.p[P.T_mesh])
        self.sample_time = self.mesh_period / self.samples_per_mesh

    @property
    def omega(self) -> float:  # the old name of excitation_frequency
        return self.excitation_frequency

    def static_equilibrium(self) -> np.ndarray:
        """State of static equilibrium under the mean load ``F0`` (mean mesh stiffness, s = 0)."""
        pr, p = self.params, self.p
        f0 = pr.load.mean_mesh_force
        x = np.zeros(self.n_state)
        bm = p[P.bm]
        x[2] = -(f0 / p[P.kb1] + bm)
        x[5] = f0 / p[P.kb2] + bm
        if self.housing is not None:
            # the bearings' static forces (-F0 at bearing 1, +F0 at 2, along y) are a couple on the
            # housing, the reaction torque T_m + T_T of a single stage: it rocks on its mounts by
            # psi0 = (r_2 x F0 - r_1 x F0) / (k_h (|r_1|^2 + |r_2|^2)); the shafts move with it
            rx, ry = p[P.hrx], p[P.hry]
            x[18] = 2.0 * rx * f0 / (p[P.hk] * 2.0 * (rx * rx + ry * ry))
            z = housing_point(x, 16, p)
            for c, i in enumerate((1, 2, 4, 5)):
                x[i] += z[c]
        Y0 = p[P.bh] + pr.static_deflection
        x[3] = (Y0 + x[5] - x[2]) / p[P.rb1]  # theta_2 = 0, e(0) = 0
        x[0] = x[3] + p[P.Tm] / p[P.kt1]
        x[7] = x[6] - p[P.TT] / p[P.kt2]
        remove_rigid_rotation(x, p)
        return x

    def bearing_equilibrium(self) -> np.ndarray:
        """Static bearing displacements ``[x1, y1, x2, y2]`` under ``F0`` (m): the sensors' zero."""
        f0, bm = self.params.load.mean_mesh_force, self.p[P.bm]
        return np.array([0.0, -(f0 / self.p[P.kb1] + bm), 0.0, f0 / self.p[P.kb2] + bm])

    def phase_of_step(self, step: int) -> float:
        return float(self.grid[step % self.steps_per_mesh])

    def run(
        self, x: np.ndarray, n_samples: int, step: int = 0, forces: np.ndarray | None = None, record: bool = True
    ) -> tuple[np.ndarray, np.ndarray, int, int]:
        """Roll out ``n_samples``; returns ``(final_state, record, step, status)``.

        ``record`` rows are states at the end of each sample (fewer rows if it diverged).
        """
        x = np.array(x, dtype=np.float64, copy=True)
        if forces is None:
            f = np.zeros((0, 4))
        else:
            f = np.ascontiguousarray(forces, dtype=np.float64)
            if f.shape != (n_samples, 4):
                raise ValueError(f"forces must have shape ({n_samples}, 4), got {f.shape}")
        rec = np.empty((n_samples if record else 0, self.n_state))
        step, n_done, status = rollout(x, int(step), int(n_samples), self.substeps, f, self.p, self.grid, rec)
        return x, rec[:n_done] if record else rec, step, status

    def burn_in(self, burn_in_periods: int, x0: np.ndarray | None = None) -> tuple[np.ndarray, int]:
        """Uncontrolled motion from static equilibrium (or ``x0``) for ``burn_in_periods`` mesh periods.

        Returns ``(state, step)``; raises ``RuntimeError`` if the motion diverges.
        """
        x = self.static_equilibrium() if x0 is None else x0
        xf, _, step, status = self.run(x, burn_in_periods * self.samples_per_mesh, record=False)
        if status != STATUS_OK:
            raise RuntimeError(f"uncontrolled motion diverged during burn-in at Omega={self.excitation_frequency}")
        return xf, step
