r"""The best periodic force on the realistic rig: the housing's mesh-order whine, under the piezo's limits.

An offline yardstick for the realistic rig (:func:`gear_env.rig.realistic_rig`), built like the
paper rig's optimum (:mod:`gear_bench.optimum`): periodic shooting on the phase grid with the
housing in the plant, Gauss-Newton steps solved by SLSQP, then a check in the real env.

**Plant** (:class:`HousingPlant`). The compiled plant with the flexible housing (the 22-entry
state) on a phase grid of ``samples_per_mesh`` samples per mesh period (32 by default: 99.9 kHz
at ``Omega = 0.52``, the rig's 100 kHz within 0.1 %). The unknowns are mesh-order harmonics
``1..H`` of the force that each actuator *applies* (after the amplifier's lag), held over each
sample at its start phase as in :mod:`gear_bench.optimum`.

**Outputs** per sample: the housing acceleration at the bearings ``x1, y1, x2, y2`` at mesh
orders 1-3 only, then the shaft probe ``y1`` (shaft relative to the housing, ``b_c``), then the
TE (m). The order lines of the acceleration are those of the housing displacement ``z`` (a
smooth state) times ``-(2 pi h f_mesh)^2``, exact for the continuous signal:
``a_orders = sum_h -(2 pi h f_mesh)^2 P_h z`` with ``P_h`` the projection of the samples of one
period on harmonic ``h``. Objectives (:meth:`HousingPlant.objective_rows`): ``"housing"`` (the
four channels pooled, ``info["housing_acceleration"]``), ``"housing_y"`` (the error sensors
``ahy1, ahy2``) or ``"y1"`` (the shaft probe, AC: what the paper's optimum cancels).

**Constraints**, linear in the coefficients (:meth:`HousingPlant.constraint_matrix`), at
``8 N`` phases per mesh period: the applied force and the command within the force limit, and
the slew rate ``|dF/dt| <= actuator_slew_rate`` of the continuous waveform, so that every
difference of two samples ``T`` apart stays within ``slew T`` at any sampling (mean value
theorem); and the TE bound ``rms_ac(TE) <= rms_ac(TE_0) 10^(bound/20)``.

**Feed-forward command** (:func:`command_coefficients`). The env applies, over sample ``n``,
``f_n = alpha f_{n-1} + (1 - alpha) c_{n-d}`` (first-order lag, ``alpha = exp(-2 pi f_c T)``,
latency ``d`` samples). For the force ``f_n = F(phi_n)`` the command's harmonic phasor is
``C_h = F_h e^{j theta_h d} (1 - alpha e^{-j theta_h}) / (1 - alpha)``, ``theta_h = 2 pi h f_mesh T``:
a designer's compensation of the known latency and lag, computed from the measured mesh phase
each sample.

**Check** (:func:`realistic_check`): the command on the measured mesh phase in
:class:`gear_env.env.GearVibrationEnv` on the rig (fixed rate, latency, lag and slew limit),
ramped in, against the same episode uncontrolled; the mesh-order lines fitted over whole mesh
periods of the final window (:mod:`gear_env.demand`). The committed numbers are in
``gear_bench/data/optimum/optimum_realistic_<frequency>.csv`` (:func:`realistic_optimum_row`),
written by ``benchmarks/optimum_housing.py``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from gear_env.config import EnvConfig
from gear_env.demand import actuator_demand, mesh_order_amplitudes
from gear_env.dynamics import FORCE_NAMES, P
from gear_env.env import GearVibrationEnv, starting_state
from gear_env.metrics import rms, rms_change_db
from gear_env.rig import RIG_LIMITS
from gear_env.system import GearSystem, transmission_error

from .optimum import Orbit, PeriodicPlant, harmonic_basis

__all__ = [
    "ORDERS",
    "OBJECTIVES",
    "HousingPlant",
    "command_coefficients",
    "orbit_changes",
    "realistic_check",
    "realistic_optimum_row",
    "realistic_optimum_path",
    "write_rows",
]

OPTIMUM_FREQUENCY = 0.52  # the period-1 state the committed optimum is computed at
SHOOTING_SAMPLES = 32  # samples per mesh period of the shooting grid: 99.9 kHz at 0.52's 3.12 kHz mesh frequency

ORDERS = (1, 2, 3)  # the mesh orders of the whine
OBJECTIVES = ("housing", "housing_y", "y1")
_HOUSING_ROWS = {"housing": [0, 1, 2, 3], "housing_y": [1, 3]}  # [x1, y1, x2, y2] at the bearings
_Y1_ROW, _TE_ROW = 4, 5
_DENSE = 8  # constraint phases per sample of the grid
# weight of the mean square action in the objective (1 = the uncontrolled error): 1 kN RMS on
# both actuators (action 0.2) costs 4e-8, -74 dB of the uncontrolled level
FORCE_PENALTY = 1e-6
_DATA = Path(__file__).resolve().parent / "data" / "optimum"


def order_projection(samples_per_mesh: int, order: int) -> np.ndarray:
    """``(N, N)`` projection of the samples of one period on mesh order ``order`` (``order < N / 2``)."""
    b = harmonic_basis(samples_per_mesh, order)[:, [order - 1, 2 * order - 1]]
    return (2.0 / samples_per_mesh) * b @ b.T


def housing_displacement(states: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``(n, 4)`` housing displacement (m) at the bearings ``[x1, y1, x2, y2]`` of states ``(n, 22)``."""
    rx, ry = p[P.hrx], p[P.hry]
    hx, hy, psi = states[:, 16], states[:, 17], states[:, 18]
    return np.column_stack([hx + psi * ry, hy - psi * rx, hx - psi * ry, hy + psi * rx])


class HousingPlant(PeriodicPlant):
    """The realistic rig's plant over one mesh period on the phase grid (module docstring).

    ``config``: a rig with ``housing`` and the actuators' limits (:func:`gear_env.rig.realistic_rig`);
    ``slew_rate`` (N/s): the bound on ``|dF/dt|`` (default the config's ``actuator_slew_rate``;
    0: none).
    """

    def __init__(
        self,
        config: EnvConfig,
        force_harmonics: int = 8,
        samples_per_mesh: int = SHOOTING_SAMPLES,
        slew_rate: float | None = None,
    ) -> None:
        if config.housing is None:
            raise ValueError("the housing optimum needs a rig with a housing (housing='flexible')")
        if not 2 * max(force_harmonics, max(ORDERS)) < samples_per_mesh:
            raise ValueError(
                f"samples_per_mesh = {samples_per_mesh} is invalid: it must exceed twice the highest "
                f"harmonic ({max(force_harmonics, max(ORDERS))})"
            )
        self.config = config
        self.system = GearSystem(
            config.params, config.excitation_frequency, samples_per_mesh, config.substeps, housing=config.housing
        )
        self.N, self.H = int(samples_per_mesh), int(force_harmonics)
        self.act_cols = [FORCE_NAMES.index("u_" + a) for a in config.actuators]
        self.J = len(self.act_cols)
        self.sensor_idx = list(range(_TE_ROW))  # the output rows before the TE
        self.basis = harmonic_basis(self.N, self.H)
        self.phases = (np.arange(1, self.N + 1) % self.N) / self.N
        x, step = starting_state(self.system, config.burn_in_periods)
        self.start, self.step0 = x, step - step % self.system.steps_per_mesh
        self.n_state = self.system.n_state
        self.scale = np.ones(self.n_state)
        self.mesh_frequency = 1.0 / self.system.mesh_period
        self.slew_rate = float(config.actuator_slew_rate if slew_rate is None else slew_rate)
        w = 2.0 * np.pi * self.mesh_frequency * np.asarray(ORDERS)
        self.acceleration_filter = sum(-(wh**2) * order_projection(self.N, h) for h, wh in zip(ORDERS, w, strict=True))

    subproblem_ftol = 1e-12  # the objectives reach 1e-5 of the uncontrolled whine: resolve them

    def force_penalty(self) -> np.ndarray:
        """``R`` with ``|R c|^2 = FORCE_PENALTY x`` the mean square action (mean over actuators, Parseval).

        It only picks, among forces of equal whine, the smallest: harmonics that the objective
        does not see (orders above 3) are otherwise free to drift up to the limits.
        """
        return math.sqrt(FORCE_PENALTY / (2.0 * self.J)) * np.eye(self.n_unknowns)

    def objective_rows(self, objective: str) -> list[int]:
        """Rows of :meth:`outputs` of ``objective``: ``"housing"``, ``"housing_y"`` or ``"y1"``."""
        if objective not in OBJECTIVES:
            raise ValueError(f"objective = {objective!r} is invalid: use one of {list(OBJECTIVES)}")
        return [_Y1_ROW] if objective == "y1" else _HOUSING_ROWS[objective]

    def outputs(self, states: np.ndarray) -> np.ndarray:
        """``(6, N)``: housing acceleration at orders 1-3 (m/s^2; x1, y1, x2, y2), probe ``y1`` (b_c), TE (m)."""
        p = self.system.p
        z = housing_displacement(states, p)
        acc = self.acceleration_filter @ z
        probe = (states[:, 2] - z[:, 1]) / self.config.params.displacement_scale
        te = transmission_error(states, self.phases, p)
        return np.vstack([acc.T, probe[None, :], te[None, :]])

    def constraint_matrix(self) -> np.ndarray:
        """Rows ``|A c| <= 1``: applied force and command over the force limit, slew over its limit (dense phases)."""
        dense = harmonic_basis(_DENSE * self.N, self.H)
        h = np.arange(1, self.H + 1)
        w = 2.0 * np.pi * self.mesh_frequency * h
        rate = np.hstack([dense[:, self.H :] * -w, dense[:, : self.H] * w])  # d/dt of cos, sin columns
        command = command_matrix(self.config, self.H, self.mesh_frequency)
        blocks = [dense, dense @ command]
        if self.slew_rate > 0.0:
            blocks.append(rate * (self.config.force_limit / self.slew_rate))
        return np.vstack([np.kron(np.eye(self.J), b) for b in blocks])


def command_matrix(config: EnvConfig, harmonics: int, mesh_frequency: float) -> np.ndarray:
    """``(2H, 2H)``: command coefficients (cos then sin) of one actuator from its force coefficients.

    The compensation of the latency and the first-order lag of the module docstring, at the
    config's sample time (fixed rate, or ``T_mesh / samples_per_mesh``).
    """
    if config.actuator_bandwidth > 0.0 and config.actuator_order != 1:
        raise ValueError(
            f"actuator_order = {config.actuator_order} is invalid here: the feed-forward inverts a first-order lag"
        )
    ts = 1.0 / config.sample_rate if config.sample_rate else 1.0 / (mesh_frequency * config.samples_per_mesh)
    alpha = math.exp(-2.0 * math.pi * config.actuator_bandwidth * ts) if config.actuator_bandwidth > 0.0 else 0.0
    theta = 2.0 * np.pi * np.arange(1, harmonics + 1) * mesh_frequency * ts
    k = np.exp(1j * theta * config.actuator_delay) * (1.0 - alpha * np.exp(-1j * theta)) / (1.0 - alpha)
    kr, ki = np.diag(k.real), np.diag(k.imag)
    # force phasor A - jB times k: command cos = A kr + B ki, command sin = B kr - A ki
    return np.block([[kr, ki], [-ki, kr]])


def command_coefficients(config: EnvConfig, coef: np.ndarray, harmonics: int, mesh_frequency: float) -> np.ndarray:
    """The command's coefficients (actuator-major, cos then sin) that make the env apply the force ``coef``."""
    J = len(config.actuators)
    m = command_matrix(config, harmonics, mesh_frequency)
    return (np.asarray(coef, dtype=np.float64).reshape(J, 2 * harmonics) @ m.T).ravel()


def _ms(y: np.ndarray) -> float:
    return float(np.mean((y - y.mean(axis=-1, keepdims=True)) ** 2))


def orbit_changes(plant: HousingPlant, orbit: Orbit, ref: Orbit) -> dict[str, float]:
    """Shooting values (dB against ``ref``): housing orders 1-3 pooled and per order, ``y1``, TE."""
    out = {}
    for name, rows in _HOUSING_ROWS.items():
        out[f"{name}_orders_change_db"] = 10 * math.log10(_ms(orbit.outputs[rows]) / _ms(ref.outputs[rows]))
    p = plant.system.p
    z, z0 = housing_displacement(orbit.states, p), housing_displacement(ref.states, p)
    for h in ORDERS:
        proj = order_projection(plant.N, h)
        out[f"housing_order{h}_change_db"] = 10 * math.log10(_ms((proj @ z).T) / _ms((proj @ z0).T))
    out["y1_change_db"] = 10 * math.log10(_ms(orbit.outputs[_Y1_ROW]) / _ms(ref.outputs[_Y1_ROW]))
    out["te_change_db"] = 10 * math.log10(_ms(orbit.outputs[_TE_ROW]) / _ms(ref.outputs[_TE_ROW]))
    return out


def _feedforward_episode(config: EnvConfig, command: np.ndarray, harmonics: int, n: int, ramp: int, seed: int):
    """Run ``n`` samples commanding the harmonic waveform ``command`` of the measured mesh phase.

    ``ramp``: samples over which its amplitude rises from 0. Returns the arrays of each sample:
    phase (after the sample), housing acceleration (4), housing displacement (4), mount force (4),
    probe ``y1`` (m), TE (m), applied forces (J) and commands (J).
    """
    env = GearVibrationEnv(config)
    _, info = env.reset(seed=seed)
    J = len(config.actuators)
    coef = np.asarray(command, dtype=np.float64).reshape(J, 2 * harmonics)
    h = np.arange(1, harmonics + 1)
    iy1 = config.sensors.index("y1")
    keys = ("phase", "acc", "disp", "mount", "y1", "te", "forces", "command")
    rec = {k: [] for k in keys}
    phase = info["mesh_phase"]
    for i in range(n):
        arg = 2.0 * np.pi * h * phase
        a = (min(1.0, i / ramp) if ramp else 1.0) * (coef @ np.concatenate([np.cos(arg), np.sin(arg)]))
        _, _, term, _, info = env.step(a)
        if term:
            raise RuntimeError(f"the response diverged at sample {i}")
        phase = info["mesh_phase"]
        values = (
            phase,
            info["housing_acceleration"],
            housing_displacement(env.state[None], env.system.p)[0],
            info["mount_force"],
            info["sensors"][iy1],
            info["transmission_error"],
            info["forces"],
            a,
        )
        for k, v in zip(keys, values, strict=True):
            rec[k].append(v)
    return {k: np.asarray(v) for k, v in rec.items()}, env.sample_time


def _orders_db(x, phases, x0, phases0, weights=None) -> list[float]:
    """dB change of orders 1-3 pooled, then of each order (channels pooled); ``weights``: of each order's power."""
    w = np.ones(len(ORDERS)) if weights is None else np.asarray(weights)
    a, a0 = (w * np.mean(mesh_order_amplitudes(v, ph, ORDERS) ** 2, axis=1) for v, ph in ((x, phases), (x0, phases0)))
    return [10 * math.log10(a.sum() / a0.sum())] + [10 * math.log10(u / v) for u, v in zip(a, a0, strict=True)]


def _check_metrics(rec: dict, ref: dict, window: int, sample_time: float) -> dict[str, float]:
    """The env's numbers of ``rec`` against ``ref`` over the last ``window`` samples."""
    c, r = ({k: v[-window:] for k, v in d.items()} for d in (rec, ref))
    out: dict[str, float] = {}
    for name, cols in (("housing", [0, 1, 2, 3]), ("housing_y", [1, 3])):
        orders = _orders_db(c["acc"][:, cols], c["phase"], r["acc"][:, cols], r["phase"])
        out[f"{name}_orders_change_db"] = orders[0]
        for h, v in zip(ORDERS, orders[1:], strict=True):
            out[f"{name}_order{h}_change_db"] = v
        out[f"{name}_acc_rms_change_db"] = rms_change_db(c["acc"][:, cols], r["acc"][:, cols])
        # the lines of the continuous acceleration, -(2 pi h f_mesh)^2 times the displacement's (no sampling)
        orders = _orders_db(c["disp"][:, cols], c["phase"], r["disp"][:, cols], r["phase"], np.asarray(ORDERS) ** 4.0)
        out[f"{name}_orders_continuous_change_db"] = orders[0]
    out["mount_force_rms_change_db"] = rms_change_db(c["mount"], r["mount"])
    out["mount_force_orders_change_db"] = _orders_db(c["mount"], c["phase"], r["mount"], r["phase"])[0]
    out["y1_change_db"] = rms_change_db(c["y1"], r["y1"])
    out["te_change_db"] = rms_change_db(c["te"], r["te"])
    demand = actuator_demand(c["forces"], sample_time, RIG_LIMITS)
    out["force_rms_N"] = demand["rms_force"]
    out["force_peak_N"] = demand["peak_force"]
    out["slew_peak_N_per_s"] = demand["peak_slew_rate"]
    out["amplifier_power_W"] = demand["amplifier_power"]
    out["command_peak"] = float(np.abs(c["command"]).max())
    out["uncontrolled_housing_acc_rms"] = rms(r["acc"])
    out["uncontrolled_te_rms"] = rms(r["te"])
    return out


def realistic_check(
    config: EnvConfig,
    coef: np.ndarray,
    harmonics: int,
    periods: int = 400,
    ramp_periods: int = 50,
    seed: int = 0,
    reference: dict | None = None,
):
    """The env's numbers of the applied-force coefficients ``coef`` (action units) on the rig ``config``.

    ``periods`` mesh periods from ``reset(seed)``, the force ramped in over ``ramp_periods``,
    scored over the last quarter against the same episode without force (``reference``, as
    returned before; computed when None). Returns ``(metrics, reference)``.
    """
    fm = config.params.mesh_frequency(config.excitation_frequency)
    rate = config.sample_rate or fm * config.samples_per_mesh
    n, ramp = int(math.ceil(periods * rate / fm)), int(round(ramp_periods * rate / fm))
    command = command_coefficients(config, coef, harmonics, fm)
    if reference is None:
        reference, _ = _feedforward_episode(config, np.zeros_like(command), harmonics, n, 0, seed)
    rec, ts = _feedforward_episode(config, command, harmonics, n, ramp, seed)
    return _check_metrics(rec, reference, n // 4, ts), reference


def realistic_optimum_path(frequency: float = OPTIMUM_FREQUENCY, folder: Path | str | None = None) -> Path:
    """The committed CSV of the realistic rig's optimum at ``frequency``."""
    return Path(_DATA if folder is None else folder) / f"optimum_realistic_{frequency:g}.csv"


def write_rows(path: Path | str, rows: list[dict]) -> None:
    """Write the result rows (dicts of the same keys) as a CSV."""
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def realistic_optimum_row(
    frequency: float = OPTIMUM_FREQUENCY,
    objective: str = "housing",
    actuator: str = "piezo",
    te_bound_db: float = 0.0,
    folder: Path | str | None = None,
) -> dict:
    """The committed optimum of ``objective`` with ``actuator`` (``"piezo"``: the rig's limits; ``"ideal"``).

    ``te_bound_db``: the TE bound of the row (0: the TE RMS not raised; ``math.inf``: none).
    The env's numbers, dB against the same episode without force: ``housing_orders_change_db``
    (the power of the mesh-order 1-3 lines of ``info["housing_acceleration"]``, four channels
    pooled; ``housing_order<h>_change_db`` each order), ``housing_acc_rms_change_db`` (its
    total AC RMS), ``housing_y_*`` (``ahy1, ahy2`` only), ``*_continuous_change_db`` (the lines of
    the continuous acceleration, from the housing displacement), ``mount_force_rms_change_db``,
    ``y1_change_db``, ``te_change_db``; the demand ``force_rms_N``, ``force_peak_N``,
    ``slew_peak_N_per_s``, ``amplifier_power_W``, ``command_peak`` (action units); ``solve_s``
    (wall time of the plant, the uncontrolled orbit and the solve).

    Numbers are floats (the ``objective`` and ``actuator`` entries strings). Raises
    ``FileNotFoundError`` naming the file when it is missing (``benchmarks/optimum_housing.py``
    writes it), ``ValueError`` for an objective or actuator it does not hold.
    """
    path = realistic_optimum_path(frequency, folder)
    if not path.is_file():
        raise FileNotFoundError(
            f"no realistic-rig optimum at Omega = {frequency:g}: {path} is missing "
            "(run benchmarks/optimum_housing.py to write it)"
        )
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    for row in rows:
        if (row["objective"], row["actuator"], float(row["te_bound_db"])) == (objective, actuator, te_bound_db):
            return {k: v if k in ("objective", "actuator") else float(v) for k, v in row.items()}
    held = sorted((r["objective"], r["actuator"], float(r["te_bound_db"])) for r in rows)
    raise ValueError(
        f"objective = {objective!r}, actuator = {actuator!r}, te_bound_db = {te_bound_db!r} is not in {path}: "
        f"it holds {held}"
    )
