r"""An offline reference, not a causal controller: the best periodic actuator force.

For a period-1 steady state (``Omega = 0.52`` with the default parameters) the question "how
quiet can the first error sensor get for a given transmission-error (TE) budget and the force
limit" has an answer that no controller can beat with a periodic force. It is found here on
the environment's own compiled nonlinear plant (:func:`gear_env.dynamics.rollout`: the same
RK4 phase grid, ``samples_per_mesh`` samples x ``substeps`` steps per mesh period).

**Unknowns.** Mesh-order harmonics ``1..H`` (cos and sin) of each actuator's force, in units
of the force limit, i.e. the *action*: during sample ``i`` of the mesh period (phase ``i/N``
to ``(i+1)/N``) actuator ``j`` holds ``a_ji = sum_h A_jh cos(2 pi h i/N) + B_jh sin(2 pi h i/N)``,
piecewise constant per sample -- exactly what a controller can output.

**Steady response (shooting).** For a given force the period map ``P(x)`` (the state after
one mesh period) is iterated to its fixed point by Newton, ``(I - DP) dx = P(x) - x``, with a
central finite-difference Jacobian ``DP``. Its eigenvalues are the Floquet multipliers; the
orbit is what the env settles to only when they all lie inside the unit circle (checked and
reported). Newton also finds *unstable* period-1 orbits (used at 1.05 and 2.49, where the
attractor is a torus or chaotic).

**Sensitivities.** One batch of central differences of a one-period rollout in the 16 state
directions and the ``N x J`` sample forces gives the steady sensitivity of every sample of
the outputs: ``dy/du = Y_x (I - DP)^{-1} P_u + Y_u`` (chain rule through the fixed point).

**Outer problem.** ``min rms_ac(e1)^2`` (the benchmark's ``rms_reduction_db``: the first
sensor, mean removed, over the samples of a period) subject to
``rms_ac(TE) <= rms_ac(TE_0) 10^(bound/20)`` and ``|a_ji| <= 1`` (the force limit, linear in
the unknowns), by SLSQP (:func:`scipy.optimize.minimize`) with those gradients, continued
from the previous bound's solution. :func:`time_domain_check` then applies the optimal force
in the real :class:`gear_env.env.GearVibrationEnv` and measures the benchmark's metrics with
:mod:`gear_env.metrics`: that is the number that counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from gear_env.config import EnvConfig
from gear_env.dynamics import FORCE_NAMES, STATUS_OK
from gear_env.env import GearVibrationEnv, starting_state
from gear_env.metrics import final_window, first_sensor_rms_change_db, rms, rms_change_db
from gear_env.system import GearSystem, transmission_error

__all__ = [
    "harmonic_basis",
    "PeriodicPlant",
    "Orbit",
    "OptimumPoint",
    "solve_optimum",
    "optimum_front",
    "time_domain_check",
]

_SENSOR_STATE = {"x1": 1, "y1": 2, "x2": 4, "y2": 5}  # displacement sensors -> state index


def harmonic_basis(samples_per_mesh: int, harmonics: int) -> np.ndarray:
    """``(N, 2H)`` matrix: column ``h-1`` = ``cos(2 pi h i/N)``, column ``H+h-1`` = ``sin(2 pi h i/N)``."""
    i = np.arange(samples_per_mesh)[:, None]
    h = np.arange(1, harmonics + 1)[None, :]
    arg = 2.0 * np.pi * h * i / samples_per_mesh
    return np.hstack([np.cos(arg), np.sin(arg)])


@dataclass
class Orbit:
    """A period-1 orbit under a periodic force: start state, the samples of one period, outputs."""

    x0: np.ndarray  # (16,) state at mesh phase 0
    states: np.ndarray  # (N, 16) state at the end of each sample (the last one equals x0)
    residual: float  # max |P(x0) - x0| / scale of the last Newton iterate
    iterations: int
    outputs: np.ndarray  # (K + 1, N): the K sensors (b_c) and the TE (m) at each sample
    multipliers: np.ndarray | None = None  # Floquet multipliers (eigenvalues of DP)

    @property
    def spectral_radius(self) -> float:
        return math.nan if self.multipliers is None else float(np.abs(self.multipliers).max())


class PeriodicPlant:
    """The env's compiled plant over one mesh period, with a harmonic force on its actuators."""

    def __init__(self, config: EnvConfig, force_harmonics: int = 6) -> None:
        self.config = config
        self.system = GearSystem(config.params, config.excitation_frequency, config.samples_per_mesh, config.substeps)
        self.N = config.samples_per_mesh
        self.H = int(force_harmonics)
        self.act_cols = [FORCE_NAMES.index("u_" + a) for a in config.actuators]
        self.J = len(self.act_cols)
        missing = [s for s in config.sensors if s not in _SENSOR_STATE]
        if missing:
            raise ValueError(f"the optimum needs displacement sensors, got {missing}")
        self.sensor_idx = [_SENSOR_STATE[s] for s in config.sensors]
        self.basis = harmonic_basis(self.N, self.H)
        self.phases = (np.arange(1, self.N + 1) % self.N) / self.N  # phase after each sample
        x, step = starting_state(self.system, config.burn_in_periods)
        self.start, self.step0 = x, step - step % self.system.steps_per_mesh
        self.n_state = self.system.n_state
        self.scale = np.ones(self.n_state)

    @property
    def n_unknowns(self) -> int:
        return 2 * self.H * self.J

    @property
    def te_row(self) -> int:
        """Row of :meth:`outputs` that holds the TE (the rows before it are the error signals)."""
        return len(self.sensor_idx)

    def objective_rows(self, objective: str) -> list[int]:
        """Rows of :meth:`outputs` whose AC mean square ``objective`` sums: ``"first"`` sensor or ``"all"``."""
        if objective not in ("first", "all"):
            raise ValueError(f"objective = {objective!r} is invalid: use 'first' or 'all'")
        return [0] if objective == "first" else list(range(self.te_row))

    def constraint_matrix(self) -> np.ndarray:
        """``A`` of the linear constraints ``|A c| <= 1`` on the coefficients: the actions of the samples."""
        return np.kron(np.eye(self.J), self.basis)

    def force_penalty(self) -> np.ndarray:
        """``R``: the objective adds ``|R c|^2`` (in units of the uncontrolled error; here none, ``(0, n)``)."""
        return np.zeros((0, self.n_unknowns))

    subproblem_ftol = 1e-6  # SLSQP's precision goal on the linearised objective (1 uncontrolled)

    def actions(self, coef: np.ndarray) -> np.ndarray:
        """``(N, J)`` actions (force / force_limit) of one period from the coefficients ``(J * 2H,)``."""
        return self.basis @ np.asarray(coef, dtype=np.float64).reshape(self.J, 2 * self.H).T

    def forces(self, actions: np.ndarray) -> np.ndarray:
        """``(N, 4)`` bearing forces (N) of ``(N, J)`` actions."""
        f = np.zeros((self.N, 4))
        f[:, self.act_cols] = self.config.force_limit * actions
        return f

    def period(self, x: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """The states at the end of each sample of one mesh period from ``x`` at phase 0."""
        _, rec, _, status = self.system.run(x, self.N, self.step0, forces)
        if status != STATUS_OK:
            raise RuntimeError("the response left the physical range within one mesh period")
        return rec

    def outputs(self, states: np.ndarray) -> np.ndarray:
        """``(K + 1, N)``: the sensors in ``b_c`` (about zero: AC metrics remove the mean) and the TE (m)."""
        bc = self.config.params.displacement_scale
        te = transmission_error(states, self.phases, self.system.p)
        return np.vstack([states[:, self.sensor_idx].T / bc, te[None, :]])

    def jacobians(self, x: np.ndarray, forces: np.ndarray):
        """Central differences of a one-period rollout: ``(DP, P_u, Y_x, Y_u)``.

        ``DP`` (n, n) and ``P_u`` (n, N*J) are of the final state (``n`` = 16, 22 with the housing), ``Y_x`` (M, 16) and
        ``Y_u`` (M, N*J) of the flattened outputs (``M = (K + 1) N``); force columns are
        ordered actuator-major, per newton.
        """
        cols = []
        for i in range(self.n_state):
            d = np.zeros(self.n_state)
            d[i] = 1e-6 * self.scale[i]
            rp, rm = self.period(x + d, forces), self.period(x - d, forces)
            cols.append(((rp[-1] - rm[-1]) / (2 * d[i]), (self.outputs(rp) - self.outputs(rm)).ravel() / (2 * d[i])))
        fcols = []
        du = 1.0  # N
        for j in self.act_cols:
            for i in range(self.N):
                fp, fm = forces.copy(), forces.copy()
                fp[i, j] += du
                fm[i, j] -= du
                rp, rm = self.period(x, fp), self.period(x, fm)
                fcols.append(((rp[-1] - rm[-1]) / (2 * du), (self.outputs(rp) - self.outputs(rm)).ravel() / (2 * du)))
        DP, Yx = (np.column_stack(c) for c in zip(*cols, strict=True))
        Pu, Yu = (np.column_stack(c) for c in zip(*fcols, strict=True))
        return DP, Pu, Yx, Yu

    def orbit(self, forces: np.ndarray, x0: np.ndarray | None = None, tol: float = 1e-10, max_iter: int = 30) -> Orbit:
        """The period-1 orbit under ``forces`` by Newton shooting from ``x0`` (default: the start state)."""
        x = (self.start if x0 is None else x0).copy()
        res, it, DP = math.inf, 0, None
        while True:
            it += 1
            rec = self.period(x, forces)
            r = rec[-1] - x
            res = float(np.max(np.abs(r) / self.scale))
            if res < tol:
                break
            if it == max_iter:
                raise RuntimeError(f"shooting did not converge: residual {res:.3g} after {max_iter} iterations")
            if DP is None or res > 1e-3:  # one Jacobian near the orbit is enough (chord Newton)
                DP = self.jacobians(x, forces)[0]
            x = x + np.linalg.solve(np.eye(self.n_state) - DP, r)
        return Orbit(x, rec, res, it, self.outputs(rec))

    def set_scale(self, orbit: Orbit) -> None:
        """Finite-difference and residual scale per state component: its range over ``orbit``."""
        ptp = np.ptp(orbit.states, axis=0)
        self.scale = np.maximum(ptp, 1e-9 * max(ptp.max(), 1e-30))

    def sensitivity(self, orbit: Orbit, forces: np.ndarray) -> np.ndarray:
        """``d outputs / d coefficients`` (M, J*2H) at ``orbit``; also stores its Floquet multipliers."""
        DP, Pu, Yx, Yu = self.jacobians(orbit.x0, forces)
        orbit.multipliers = np.linalg.eigvals(DP)
        dy_du = Yx @ np.linalg.solve(np.eye(self.n_state) - DP, Pu) + Yu
        du_dc = np.kron(np.eye(self.J), self.config.force_limit * self.basis)  # actuator-major samples
        return dy_du @ du_dc


def uncontrolled_orbit(plant: PeriodicPlant) -> Orbit:
    """The period-1 orbit without force (Newton from the env's starting state), with multipliers."""
    zero = np.zeros((plant.N, 4))
    orb = plant.orbit(zero)
    plant.set_scale(orb)
    orb = plant.orbit(zero, orb.x0)
    plant.sensitivity(orb, zero)
    return orb


def _ac_ms(y: np.ndarray) -> float:
    """Mean square about the mean (the square of an AC RMS)."""
    return float(np.mean((y - y.mean()) ** 2))


@dataclass
class OptimumPoint:
    """One point of the optimum's front (shooting values; the time-domain check adds its own)."""

    te_bound_db: float
    coef: np.ndarray  # (J * 2H,) harmonic coefficients of the action, actuator-major, cos then sin
    orbit: Orbit
    error_change_db: float  # first sensor, AC, against the uncontrolled orbit
    error_all_sensors_change_db: float
    te_change_db: float
    action_peak: float  # max |action| over samples and actuators
    iterations: int  # Gauss-Newton iterations
    message: str
    check: dict = field(default_factory=dict)


class _Evaluation:
    """The orbit, its outputs and their sensitivity at coefficients ``c`` (one shooting)."""

    def __init__(self, plant: PeriodicPlant, c: np.ndarray, x0: np.ndarray) -> None:
        f = plant.forces(plant.actions(c))
        self.c = c
        self.orbit = plant.orbit(f, x0)
        self.G = plant.sensitivity(self.orbit, f)


class _Linearised:
    """The Gauss-Newton model at one evaluation: objective and TE margin as quadratics of a step ``d``.

    The error (chosen sensors) and TE samples are linear in ``d``; their AC mean squares are
    normalised by the uncontrolled error and by the TE budget. The plant's force penalty
    (:meth:`PeriodicPlant.force_penalty`, ``R c``) adds its rows to the error's.
    """

    def __init__(self, plant: PeriodicPlant, ev: _Evaluation, rows: list[int], e0: float, te_max: float) -> None:
        N, K = plant.N, plant.te_row
        C = np.eye(N) - 1.0 / N  # removes the mean (AC)
        y, G = ev.orbit.outputs, ev.G
        R, norm = plant.force_penalty(), math.sqrt(N * e0)
        self.e = np.concatenate([C @ y[k] / norm for k in rows] + [R @ ev.c])
        self.Ge = np.vstack([C @ G[k * N : (k + 1) * N] / norm for k in rows] + [R])
        self.t = C @ y[K] / math.sqrt(N * te_max)
        self.Gt = C @ G[K * N : (K + 1) * N] / math.sqrt(N * te_max)

    def objective(self, d):
        r = self.e + self.Ge @ d
        return float(r @ r)

    def te_ratio(self, d):  # TE mean square / budget
        r = self.t + self.Gt @ d
        return float(r @ r)

    def merit(self, d, rho):
        return self.objective(d) + rho * max(0.0, self.te_ratio(d) - 1.0)


def _subproblem(
    lin: _Linearised, A: np.ndarray, c: np.ndarray, radius: float, rho: float, ftol: float = 1e-6
) -> np.ndarray:
    """The step ``d`` minimising the linearised merit within ``|d|_inf <= radius`` and the force limit.

    The TE excess is a slack ``s >= 0`` (always feasible): ``min f(d) + rho s``, ``te(d) - 1 <= s``.
    """
    n = c.shape[0]

    def fun(z):
        return lin.objective(z[:n]) + rho * z[n]

    def jac(z):
        return np.append(2.0 * (lin.e + lin.Ge @ z[:n]) @ lin.Ge, rho)

    def te(z):
        return z[n] + 1.0 - lin.te_ratio(z[:n])

    def te_jac(z):
        return np.append(-2.0 * (lin.t + lin.Gt @ z[:n]) @ lin.Gt, 1.0)

    Az = np.hstack([A, np.zeros((A.shape[0], 1))])
    cons = [
        {"type": "ineq", "fun": te, "jac": te_jac},
        {"type": "ineq", "fun": lambda z: np.concatenate([1 - A @ (c + z[:n]), 1 + A @ (c + z[:n])])},
    ]
    cons[1]["jac"] = lambda z: np.vstack([-Az, Az])
    bounds = [(-radius, radius)] * n + [(0.0, None)]
    z0 = np.zeros(n + 1)
    z0[n] = max(0.0, lin.te_ratio(z0[:n]) - 1.0)
    options = {"maxiter": 200, "ftol": ftol}
    res = minimize(fun, z0, jac=jac, constraints=cons, bounds=bounds, method="SLSQP", options=options)
    return res.x[:n]


def _point(plant: PeriodicPlant, ref: Orbit, bound: float, c: np.ndarray, orb: Orbit, it: int, msg: str):
    K = plant.te_row
    e_all = sum(_ac_ms(orb.outputs[k]) for k in range(K)) / sum(_ac_ms(ref.outputs[k]) for k in range(K))
    return OptimumPoint(
        te_bound_db=bound,
        coef=c.copy(),
        orbit=orb,
        error_change_db=10 * math.log10(_ac_ms(orb.outputs[0]) / _ac_ms(ref.outputs[0])),
        error_all_sensors_change_db=10 * math.log10(e_all),
        te_change_db=10 * math.log10(_ac_ms(orb.outputs[K]) / _ac_ms(ref.outputs[K])),
        action_peak=float(np.abs(plant.actions(c)).max()),
        iterations=it,
        message=msg,
    )


def solve_optimum(
    plant: PeriodicPlant,
    ref: Orbit,
    te_bound_db: float,
    start: OptimumPoint | None = None,
    objective: str = "first",
    max_iter: int = 40,
    tol: float = 1e-6,
    stable_only: bool = True,
) -> OptimumPoint:
    """The best periodic force for one TE bound (dB against ``ref``), continued from ``start``.

    ``start``: a previous point (its force and its orbit, so that Newton stays on the same
    branch: for one force several period-1 orbits can coexist); default zero force on ``ref``.

    Gauss-Newton with a trust region on the shooting solution: each step solves the
    linearised problem (:func:`_subproblem`), is tried on the nonlinear plant and kept only
    when the merit (objective + penalty on TE excess) decreases as predicted and the orbit
    is stable (Floquet spectral radius < 1; ``stable_only=False`` drops that test, for the
    unstable period-1 branch at 1.05 and 2.49). ``objective``: ``"first"`` (the first sensor,
    the benchmark's metric) or ``"all"`` (all sensors pooled); a plant may name others
    (:meth:`PeriodicPlant.objective_rows`), and add linear constraints to the force limit
    (:meth:`PeriodicPlant.constraint_matrix`).
    """
    rows = plant.objective_rows(objective)
    e0 = sum(_ac_ms(ref.outputs[k]) for k in rows)
    te_max = _ac_ms(ref.outputs[plant.te_row]) * 10.0 ** (te_bound_db / 10.0)
    A = plant.constraint_matrix()
    c = np.zeros(plant.n_unknowns) if start is None else start.coef.copy()
    ev = _Evaluation(plant, c, (ref if start is None else start.orbit).x0)
    radius, rho, it, msg = 0.05, 100.0, 0, "iteration limit"
    while it < max_iter:
        it += 1
        lin = _Linearised(plant, ev, rows, e0, te_max)
        d = _subproblem(lin, A, ev.c, radius, rho, plant.subproblem_ftol)
        m0, pred = lin.merit(0 * d, rho), lin.merit(d, rho)
        if m0 - pred < tol * max(m0, 1e-3):
            msg = "converged"
            break
        try:
            trial = _Evaluation(plant, ev.c + d, ev.orbit.x0)
            ok = trial.orbit.spectral_radius < 1.0 or not stable_only
        except RuntimeError:
            ok = False
        actual = _Linearised(plant, trial, rows, e0, te_max).merit(0 * d, rho) if ok else math.inf
        ratio = (m0 - actual) / (m0 - pred)
        if ratio < 0.1:
            radius *= 0.25
            if radius < 1e-7:
                msg = "trust region collapsed"
                break
            continue
        ev = trial
        if ratio > 0.75 and np.abs(d).max() > 0.9 * radius:
            radius *= 2.0
    return _point(plant, ref, te_bound_db, ev.c, ev.orbit, it, msg)


def optimum_front(plant: PeriodicPlant, bounds, objective: str = "first", stable_only: bool = True):
    """``(ref, points)``: the uncontrolled orbit and one :class:`OptimumPoint` per TE bound.

    Each bound continues from the previous bound's solution, in the order of ``bounds``.
    """
    ref = uncontrolled_orbit(plant)
    points, start = [], None
    for b in bounds:
        pt = solve_optimum(plant, ref, float(b), start, objective, stable_only=stable_only)
        points.append(pt)
        start = pt
    return ref, points


def _episode(env: GearVibrationEnv, actions: np.ndarray, n_samples: int, seed: int, ramp: int = 0):
    """Run ``n_samples`` of the periodic ``actions`` (N, J) from ``reset(seed)``: (obs, te, forces).

    ``ramp``: samples over which the amplitude rises linearly from 0 to 1 (0: switched on at once).
    """
    env.reset(seed=seed)
    N = actions.shape[0]
    i0 = (env.step_count // env.system.substeps) % N  # sample index within the mesh period
    obs = np.empty((n_samples, len(env.sensors)))
    te = np.empty(n_samples)
    forces = np.empty((n_samples, actions.shape[1]))
    for i in range(n_samples):
        gain = 1.0 if i >= ramp else i / ramp
        o, _, term, _, info = env.step(gain * actions[(i0 + i) % N])
        if term:
            raise RuntimeError(f"the response diverged at sample {i}")
        obs[i], te[i], forces[i] = o[: obs.shape[1]], info["transmission_error"], info["forces"]
    return obs, te, forces


def time_domain_check(spec, coef, force_harmonics: int, seed: int = 0, reference=None, ramp_periods: int = 0):
    """The benchmark's metrics of the periodic force ``coef`` applied in the real env.

    ``spec`` is a :class:`gear_bench.core.episodes.EpisodeSpec` (the standard episode: 400 mesh
    periods from the standard starting state, final window = last 25 %); the actions are the
    harmonic force sampled per control sample (piecewise constant). ``reference``: the
    uncontrolled ``(obs, te, forces)`` of the same episode (computed when None). ``ramp_periods``:
    mesh periods over which the force amplitude rises from 0 (steady from then on). Returns the
    dB changes (first sensor, all sensors, TE; all AC over the final window), the force RMS
    and peak (N), and ``reference`` for reuse.
    """
    env = GearVibrationEnv(spec.env)
    basis = harmonic_basis(spec.env.samples_per_mesh, force_harmonics)
    J = len(spec.env.actuators)
    actions = basis @ np.asarray(coef, dtype=np.float64).reshape(J, 2 * force_harmonics).T
    n, win = spec.n_samples, spec.final_window_samples
    if reference is None:
        reference = _episode(env, np.zeros_like(actions), n, seed)
    obs, te, forces = _episode(env, actions, n, seed, ramp_periods * spec.env.samples_per_mesh)
    obs0, te0, _ = reference
    fw = final_window(forces, win)
    return {
        "error_change_db": first_sensor_rms_change_db(obs, obs0, win),
        "error_all_sensors_change_db": rms_change_db(final_window(obs, win), final_window(obs0, win)),
        "te_change_db": rms_change_db(final_window(te, win), final_window(te0, win)),
        "force_rms_N": rms(fw, ac=False),
        "force_peak_N": float(np.abs(forces).max()),
        "reference": reference,
    }
