r"""Filter controllers as policies: FxLMS, notch FxLMS, the combined structure, VSMFxLMS.

All of them are one class, :class:`AdaptiveFilterController`, configured differently (the
equations, sign convention and stability bounds are in :mod:`controllers.kernels`):

=================  ==========================================================================
``fxlms``          broadband FxLMS (Eq. 10, 12), fixed step, reference ``"imc"``
``notch-fxlms``    multi-band notch FxLMS on mesh orders (Eqs. 9, 13), fixed step
``fxlms+notch``    the paper's parallel structure (Fig. 3), fixed steps
``vsmfxlms``       the combined structure with the block-weighted versiera step (Eq. 15)
                   and momentum (Eq. 22) on both weight sets: the paper's algorithm
``vsmfxlms+vfb``   VSMFxLMS around an inner collocated velocity feedback (a hybrid, not the
                   paper's algorithm; its secondary path is identified with the feedback on)
=================  ==========================================================================

:class:`VelocityFeedback` (``velocity-feedback``) and :class:`NoControl` (``none``) use the
same compiled kernel with adaptation off. Every controller has ``reset()``,
``predict(observation, state=None, episode_start=None, deterministic=True)`` and the
compiled closed loop ``rollout_compiled(env_unwrapped, n_samples, first_obs) ->
EpisodeRecord`` which :func:`controllers.run_episode` uses (identical records).

Example::

    import controllers, gear_env
    from gear_env.env import GearVibrationEnv
    env = GearVibrationEnv(excitation_frequency=0.52)
    ctrl = controllers.make("vsmfxlms", env=env)    # identifies S on a copy of env (cached)
    rec = controllers.run_episode(ctrl, env, 8000, seed=0)
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from os import PathLike
from typing import Any

import numpy as np

from .base import Controller
from .evaluation import EpisodeRecord
from .kernels import (
    F_ALPHA,
    F_BETA_B,
    F_BETA_N,
    F_EPS,
    F_ETA_B,
    F_ETA_N,
    F_FB_A,
    F_LEAK_B,
    F_LEAK_N,
    F_MU_B,
    F_MU_N,
    F_MU_S,
    F_OBASE,
    F_RHO_N,
    F_UMAX,
    F_WMAX,
    I_J,
    I_K,
    I_LB,
    I_LS,
    I_LW,
    I_LX,
    I_NO,
    I_NORM_B,
    I_NORM_N,
    I_NORM_S,
    I_OSM,
    I_PHASE_AT,
    I_R,
    I_REF,
    I_RULE_B,
    I_RULE_N,
    I_TRIG_REC,
    I_USE_B,
    I_USE_FB,
    I_USE_N,
    N_FCFG,
    N_ICFG,
    N_ST,
    NORM_MATRIX,
    NORM_NONE,
    NORM_ORDER,
    REF_CHANNELS,
    REF_IMC,
    REF_SENSOR,
    RULE_FIXED,
    RULE_VERSIERA,
    S_ADAPT,
    S_DIV,
    S_FE,
    S_MDIV,
    S_MU_B,
    S_MU_N,
    S_N,
    controller_loop,
    run_updates,
)
from .secondary_path import SecondaryPath, default_force_unit, identify_secondary_path, resolve_cache_dir

__all__ = [
    "KernelController", "AdaptiveFilterController", "FxLMS", "NotchFxLMS", "FxLMSNotch", "VSMFxLMS",
    "VSMFxLMSVelocityFeedback", "VelocityFeedback", "NoControl", "mesh_orders",
]

_DISPLACEMENT_SENSORS = ("x1", "y1", "x2", "y2")
_NO_OBS = np.zeros((1, 1), dtype=np.float32)  # replay arguments of a closed-loop call (unused)
_NO_ACTIONS = np.zeros((1, 1))


def mesh_orders(harmonics: int, subharmonic_denominator: int = 1) -> np.ndarray:
    """Mesh orders ``m / M`` for ``m = 1 .. H M``: harmonics 1..H and their ``1/M`` fractions."""
    for name, v in (("harmonics", harmonics), ("subharmonic_denominator", subharmonic_denominator)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1 or v > 64:
            raise ValueError(f"{name} = {v!r} is invalid: it must be an integer in [1, 64]")
    M = int(subharmonic_denominator)
    return np.arange(1, harmonics * M + 1, dtype=np.float64) / M


def _num(name: str, v: Any, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False) -> float:
    ok = not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating)) and math.isfinite(v)
    if ok:
        ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        lb, rb = "(" if lo_open else "[", ")" if hi_open else "]"
        raise ValueError(f"{name} = {v!r} is invalid: it must be a finite number in {lb}{lo:g}, {hi:g}{rb}")
    return float(v)


def _int(name: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
        raise ValueError(f"{name} = {v!r} is invalid: it must be an integer in [{lo}, {hi}]")
    return int(v)


class KernelController(Controller):
    """A controller whose per-sample work is :func:`controllers.kernels.controller_update`.

    Holds the configuration and state arrays, ``reset``/``predict``, the compiled closed loop
    and the divergence report (``diverged``, ``info``). Subclasses only configure.
    """

    name = "kernel"

    def __init__(self, env, *, broadband: bool = False, notch: bool = False,
                 filter_length: int = 16, reference: str = "imc",
                 harmonics: int = 5, subharmonic_denominator: int = 4, orders: Sequence[float] | None = None,
                 step_size: float = 0.0, notch_step_size: float | None = None,
                 step_rule: str = "fixed", alpha: float = 1.0, beta: float = 0.0,
                 notch_beta: float | None = None, block_length: int = 20,
                 momentum: float = 0.0, notch_momentum: float | None = None,
                 normalised: bool = False, notch_normalised: bool | str | None = None, leakage: float = 0.0,
                 notch_effort: float = 0.0,
                 regularisation: float = 1e-6,
                 max_weight: float = 1e9,
                 velocity_gain: float | Sequence[float] = 0.0, displacement_gain: float | Sequence[float] = 0.0,
                 velocity_filter: float = 0.0,
                 secondary_path: SecondaryPath | str | None = None,
                 identification: dict[str, Any] | None = None,
                 harmonic_model: str = "measured", harmonic_tolerance: float = 0.0,
                 identification_seed: int = 12345, identification_cache: str | None = None,
                 force_unit: float | None = None,
                 online_modelling: bool = False, modelling_noise_rms: float | None = None,
                 modelling_step_size: float = 0.01, modelling_normalised: bool = True,
                 modelling_length: int | None = None, modelling_seed: int = 0) -> None:
        if env is None or not hasattr(env, "unwrapped"):
            raise ValueError("env is required: pass the GearVibrationEnv (or gym.make env) to control")
        base = env.unwrapped
        if not hasattr(base, "_env_step") and not hasattr(base, "system"):
            raise ValueError(f"env.unwrapped must be a GearVibrationEnv, got {type(base).__name__}")
        super().__init__(len(base.actuators))
        if base.harmonics < 1:
            raise ValueError("the controllers read the mesh phase from the observation: "
                             "build the environment with harmonics >= 1")
        if base.system.samples_per_mesh < 3:
            raise ValueError("samples_per_mesh must be >= 3 for the mesh phase to be unwrapped")
        self.env_unwrapped = base
        self.force_unit = default_force_unit(base) if force_unit is None else _num(
            "force_unit", force_unit, 0.0, 1e9, lo_open=True)
        sensors = tuple(base.sensors)
        self.error_sensors = tuple(s for s in sensors if s != "te")
        if not self.error_sensors:
            raise ValueError("no error sensor: the sensors list holds only 'te'")
        err_idx = np.array([sensors.index(s) for s in self.error_sensors], dtype=np.int64)
        K, J = len(err_idx), self.n_actions
        if reference not in ("imc", "sensor", "te"):
            raise ValueError(f"reference = {reference!r} is invalid: choose 'imc', 'sensor' or 'te'")
        if reference == "te":
            if "te" not in sensors:
                raise ValueError("reference 'te' needs the transmission-error sensor: add 'te' to sensors")
            ref_idx = np.array([sensors.index("te")], dtype=np.int64)
        elif reference == "sensor":
            ref_idx = err_idx.copy()
        else:
            ref_idx = np.zeros(K, dtype=np.int64)
        R = len(ref_idx)
        self.reference = reference
        self.broadband = bool(broadband)
        self.notch = bool(notch)
        Lw = _int("filter_length", filter_length, 1, 4096)
        if orders is None:
            orders_arr = mesh_orders(harmonics, subharmonic_denominator)
        else:
            orders_arr = np.asarray(orders, dtype=np.float64).reshape(-1)
            if orders_arr.size == 0 or not np.all(np.isfinite(orders_arr)) or np.any(orders_arr <= 0):
                raise ValueError(f"orders = {orders!r} is invalid: give positive mesh orders")
        self.orders = orders_arr
        if step_rule not in ("fixed", "versiera"):
            raise ValueError(f"step_rule = {step_rule!r} is invalid: choose 'fixed' or 'versiera' (Eq. 14/15)")
        self.step_rule = step_rule
        self.step_size = _num("step_size", step_size, 0.0, 1e6)
        self.notch_step_size = self.step_size if notch_step_size is None else _num(
            "notch_step_size", notch_step_size, 0.0, 1e6)
        self.alpha = _num("alpha", alpha, 0.0, 1e12)
        self.beta = _num("beta", beta, 0.0, 1e6)
        self.notch_beta = self.beta if notch_beta is None else _num("notch_beta", notch_beta, 0.0, 1e6)
        self.block_length = _int("block_length", block_length, 1, 100000)
        self.momentum = _num("momentum", momentum, 0.0, 1.0, hi_open=True)
        self.notch_momentum = self.momentum if notch_momentum is None else _num(
            "notch_momentum", notch_momentum, 0.0, 1.0, hi_open=True)
        self.normalised = bool(normalised)
        nn = self.normalised if notch_normalised is None else notch_normalised
        if nn not in (True, False, "order", "matrix"):
            raise ValueError(f"notch_normalised = {notch_normalised!r} is invalid: choose False, True / 'order' "
                             "(per-order NLMS) or 'matrix' (Newton-like, P = (C^T C / 2 + eps I)^-1)")
        self.notch_normalised = nn
        self.notch_effort = _num("notch_effort", notch_effort, 0.0, 1e12)
        self.leakage = _num("leakage", leakage, 0.0, 1.0, hi_open=True)
        self.regularisation = _num("regularisation", regularisation, 0.0, 1e12, lo_open=True)
        self.max_weight = _num("max_weight", max_weight, 0.0, 1e300, lo_open=True)
        self.velocity_filter = _num("velocity_filter", velocity_filter, 0.0, 1.0)

        # online secondary-path modelling with auxiliary white noise (kernels module docstring)
        if not isinstance(online_modelling, (bool, np.bool_)):
            raise ValueError(f"online_modelling = {online_modelling!r} is invalid: it must be True or False")
        self.online_modelling = bool(online_modelling)
        if self.online_modelling and not (self.broadband or self.notch):
            raise ValueError("online_modelling needs an adaptive filter (broadband and/or notch)")
        fl = base.force_limit
        self.modelling_noise_rms = 0.02 * fl if modelling_noise_rms is None else _num(
            "modelling_noise_rms", modelling_noise_rms, 0.0, fl)
        self.modelling_step_size = _num("modelling_step_size", modelling_step_size, 0.0,
                                        2.0 if modelling_normalised else 1e6, hi_open=bool(modelling_normalised))
        self.modelling_normalised = bool(modelling_normalised)
        self.modelling_length = None if modelling_length is None else _int(
            "modelling_length", modelling_length, 1, 4096)
        self.modelling_seed = _int("modelling_seed", modelling_seed, 0, 2**63 - 1)

        # collocated feedback: actuator j <- displacement sensor of the same name
        vg = np.broadcast_to(np.asarray(velocity_gain, dtype=np.float64), (J,)).copy()
        pg = np.broadcast_to(np.asarray(displacement_gain, dtype=np.float64), (J,)).copy()
        if not (np.all(np.isfinite(vg)) and np.all(np.isfinite(pg))):
            raise ValueError("velocity_gain and displacement_gain must be finite (N s/m, N/m)")
        self.velocity_gain, self.displacement_gain = vg, pg
        fb_sensor = np.full(J, -1, dtype=np.int64)
        use_fb = bool(np.any(vg != 0.0) or np.any(pg != 0.0))
        if use_fb:
            for j, a in enumerate(base.actuators):
                if a in self.error_sensors and a in _DISPLACEMENT_SENSORS:
                    fb_sensor[j] = self.error_sensors.index(a)
                elif vg[j] != 0.0 or pg[j] != 0.0:
                    raise ValueError(f"feedback on actuator {a!r} needs the collocated displacement sensor "
                                     f"{a!r} among the sensors {list(sensors)}")
        bc = base.params.displacement_scale
        T = base.sample_time
        self._fb_sensor = fb_sensor
        self._fb_gain = vg * bc / T / self.force_unit
        self._fb_pgain = pg * bc / self.force_unit
        self._use_fb = use_fb

        # secondary path (only adaptive parts need it)
        if harmonic_model not in ("measured", "fir"):
            raise ValueError(f"harmonic_model = {harmonic_model!r} is invalid: choose 'measured' or 'fir'")
        self.harmonic_model = harmonic_model
        self.identification = dict(identification or {})
        self.secondary_path: SecondaryPath | None = None
        if isinstance(secondary_path, str):
            secondary_path = SecondaryPath.load(secondary_path)
        if secondary_path is not None and not isinstance(secondary_path, SecondaryPath):
            raise ValueError(f"secondary_path must be a SecondaryPath, a file name or None, "
                             f"got {type(secondary_path).__name__}")
        self.harmonic_tolerance = _num("harmonic_tolerance", harmonic_tolerance, 0.0, 1.0, hi_open=True)
        self.identification_seed = _int("identification_seed", identification_seed, 0, 2**63 - 1)
        if identification_cache is not None and not isinstance(identification_cache, (str, PathLike)):
            raise ValueError(f"identification_cache must be a directory name or None, got {identification_cache!r}")
        self.identification_cache = identification_cache
        self._K, self._J, self._R, self._Lw = K, J, R, Lw
        self._err_idx, self._ref_idx = err_idx, ref_idx
        # identification happens in prepare() (or lazily before the first sample), never here
        self._needs_path = (self.broadband or self.notch) and secondary_path is None
        self._set_path(secondary_path)
        self.diverged = False

    # -- configuration ---------------------------------------------------------------------
    def config_key(self) -> str:
        return (f"{type(self).__name__}(fb={self.velocity_gain.tolist()},{self.displacement_gain.tolist()},"
                f"{self.velocity_filter},fu={self.force_unit})")

    def _operating_controller(self) -> Controller | None:
        """The fixed loop present while controlling (identified with it): feedback, if any."""
        if not self._use_fb:
            return None
        return VelocityFeedback(self.env_unwrapped, gain=self.velocity_gain.tolist(),
                                displacement_gain=self.displacement_gain.tolist(),
                                velocity_filter=self.velocity_filter, force_unit=self.force_unit)

    def _prepare(self, env, seed: int | None) -> dict[str, Any]:
        """Identify the secondary path of the operating point (once: cached in-process and on disk).

        The identification belongs to the operating point (the env configuration and
        frequency), not to the episode: it runs on a copy of ``env`` with the controller's
        ``identification_seed``; the episode ``seed`` is not used. A controller built with
        a ``secondary_path`` has nothing to do.
        """
        if not (self.broadband or self.notch):
            return {}
        if not self._needs_path and self.secondary_path is not None:
            return dict(self.secondary_path.cost, reused=True)
        if env is None:
            env = self.env_unwrapped
        kw = dict(self.identification)
        kw.setdefault("force_unit", self.force_unit)
        if self.notch and self.harmonic_model == "measured":
            kw.setdefault("harmonic_orders", self.orders)
        kw.setdefault("seed", self.identification_seed)
        kw.setdefault("cache_dir", resolve_cache_dir(self.identification_cache))
        sp = identify_secondary_path(env, operating_controller=self._operating_controller(), **kw)
        self._set_path(sp)
        self._needs_path = False
        return dict(sp.cost, reused=bool(sp.meta.get("reused", False)))

    def _ensure_path(self) -> None:
        if self._needs_path:
            self.prepare(self.env_unwrapped, None)

    def _set_path(self, sp: SecondaryPath | None) -> None:
        K, J, R, Lw = self._K, self._J, self._R, self._Lw
        base = self.env_unwrapped
        if sp is not None:
            if sp.fir.shape[:2] != (K, J):
                raise ValueError(f"secondary_path has (K, J) = {sp.fir.shape[:2]}, the controller needs {(K, J)}")
            if sp.samples_per_mesh != base.system.samples_per_mesh:
                raise ValueError("secondary_path was identified at another samples_per_mesh")
            if not math.isclose(sp.force_unit, self.force_unit, rel_tol=1e-12):
                raise ValueError(f"secondary_path force_unit {sp.force_unit} differs from {self.force_unit}")
            sh = sp.fir.copy()
            harm = sp.harmonic_matrix_for(self.orders)
        else:
            sh = np.zeros((K, J, 1))
            harm = np.zeros((len(self.orders), K, J, len(self.orders), 2, 2))
        if self.online_modelling and self.modelling_length is not None:
            Lm = self.modelling_length  # the online model's length: the offline FIR cut or zero-padded
            sh = np.concatenate([sh, np.zeros((K, J, max(0, Lm - sh.shape[2])))], axis=2)[:, :, :Lm]
        self.secondary_path = sp
        self._sh = np.ascontiguousarray(sh)
        self._sh0 = self._sh.copy()  # the initial model (online modelling adapts _sh in place)
        self._harm = np.ascontiguousarray(harm)
        Ls = self._sh.shape[2]
        No = len(self.orders)
        # sparse notch table: rn[((k J + j) No + o) 2 + c] += C[m, k, j, o, c, ab] trig[m, ab]
        Cabs = np.abs(harm)
        keep = Cabs > self.harmonic_tolerance * (Cabs.max() if Cabs.size else 0.0)
        m_i, k_i, j_i, o_i, c_i, ab_i = np.nonzero(keep)
        self._hdst = (((k_i * J + j_i) * No + o_i) * 2 + c_i).astype(np.int64)
        self._hsrc = (m_i * 2 + ab_i).astype(np.int64)
        self._hval = np.ascontiguousarray(harm[keep], dtype=np.float64)
        self._npow = 0.5 * (harm ** 2).sum(axis=(0, 1, 2, 4, 5))  # per order o (NLMS notch)
        # matrix normalisation: C as a real matrix, rows (k, m, ab), columns (j, o, c) = the weight layout
        nW = J * No * 2
        if self.notch_normalised == "matrix":
            Cm = harm.transpose(1, 0, 5, 2, 3, 4).reshape(K * No * 2, nW)
            hess = 0.5 * Cm.T @ Cm + (self.notch_effort + self.regularisation) * np.eye(nW)
            self._pmat = np.ascontiguousarray(np.linalg.inv(hess))
        else:
            self._pmat = np.zeros((1, 1))
        rec, obase, omult = _order_multiples(self.orders)
        self._omult = omult
        self._nnz = int(self._hval.shape[0])
        icfg = np.zeros(N_ICFG, dtype=np.int64)
        icfg[I_K], icfg[I_J], icfg[I_R], icfg[I_LW], icfg[I_LS], icfg[I_NO] = K, J, R, Lw, Ls, No
        icfg[I_LX] = max(Ls, Lw)
        icfg[I_LB] = self.block_length
        icfg[I_TRIG_REC] = int(rec)
        versiera = RULE_VERSIERA if self.step_rule == "versiera" else RULE_FIXED
        icfg[I_RULE_B] = icfg[I_RULE_N] = versiera
        icfg[I_NORM_B] = int(self.normalised)
        icfg[I_NORM_N] = (NORM_MATRIX if self.notch_normalised == "matrix" else
                          NORM_ORDER if self.notch_normalised in (True, "order") else NORM_NONE)
        icfg[I_REF] = {"imc": REF_IMC, "sensor": REF_SENSOR, "te": REF_CHANNELS}[self.reference]
        icfg[I_USE_B], icfg[I_USE_N], icfg[I_USE_FB] = int(self.broadband), int(self.notch), int(self._use_fb)
        icfg[I_PHASE_AT] = len(base.sensors)
        icfg[I_OSM], icfg[I_NORM_S] = int(self.online_modelling), int(self.modelling_normalised)
        fcfg = np.zeros(N_FCFG)
        fcfg[F_MU_B], fcfg[F_MU_N] = self.step_size, self.notch_step_size
        fcfg[F_ALPHA], fcfg[F_BETA_B], fcfg[F_BETA_N] = self.alpha, self.beta, self.notch_beta
        fcfg[F_ETA_B], fcfg[F_ETA_N] = self.momentum, self.notch_momentum
        fcfg[F_LEAK_B] = fcfg[F_LEAK_N] = self.leakage
        fcfg[F_EPS], fcfg[F_WMAX] = self.regularisation, self.max_weight
        fcfg[F_UMAX] = base.force_limit / self.force_unit
        fcfg[F_FB_A] = self.velocity_filter
        fcfg[F_OBASE] = obase
        fcfg[F_RHO_N] = self.notch_effort
        fcfg[F_MU_S] = self.modelling_step_size
        self._icfg, self._fcfg = icfg, fcfg
        self._alloc()

    def _alloc(self) -> None:
        """Fresh state: circular tap lines (stored twice), weights, histories, scratch."""
        K, J, R, Lw = self._K, self._J, self._R, self._Lw
        Ls, No = self._sh.shape[2], len(self.orders)
        Lx = int(self._icfg[I_LX])
        self._xbuf = np.zeros((R, 2 * Lx))
        self._ubuf = np.zeros((J, 2 * Ls))
        self._fr = np.zeros((K, J, R, 2 * Lw))
        self._wb = np.zeros((J, R, Lw))
        self._wb_prev = np.zeros((J, R, Lw))
        self._wn = np.zeros((J, No, 2))
        self._wn_prev = np.zeros((J, No, 2))
        self._eh = np.zeros(max(1, self.block_length))
        self._st = np.zeros(N_ST)
        self._st[S_ADAPT] = 1.0
        self._vel = np.zeros(2 * J)
        self._e_prev = np.zeros(K)
        self._rn_flat = np.zeros(K * J * No * 2)
        self._rn = self._rn_flat.reshape(K, J, No, 2)  # view: notch filtered references of the last sample
        self._trig = np.zeros((No, 2))
        self._tbl = np.zeros((int(self._omult.max()) + 1 if No else 1, 2))
        self._dhat = np.zeros(K)
        self._vbuf = np.zeros((J, 2 * Ls))
        if self.online_modelling:
            self._sh[:] = self._sh0
        # auxiliary noise stream: fixed blocks from a seeded generator, so the sequence does not
        # depend on how it is consumed (one row per predict, n rows per compiled rollout)
        self._vrng = np.random.default_rng(self.modelling_seed)
        self._vblock = np.zeros((0, J))
        self._vpos = 0

    _NOISE_BLOCK = 4096

    def _noise_rows(self, n: int) -> np.ndarray:
        """The next ``n`` auxiliary-noise rows (force units), without consuming them."""
        if not self.online_modelling:
            return np.zeros((0, self._J))
        while self._vblock.shape[0] - self._vpos < n:
            sig = self.modelling_noise_rms / self.force_unit
            new = sig * self._vrng.standard_normal((self._NOISE_BLOCK, self._J))
            self._vblock = np.concatenate([self._vblock[self._vpos:], new])
            self._vpos = 0
        return self._vblock[self._vpos:self._vpos + n]

    def _kernel_args(self, vnoise: np.ndarray | None = None) -> tuple:
        """The controller's arrays, in the order of ``controllers.kernels.controller_loop``.

        ``vnoise``: the auxiliary-noise rows of the samples to run (online modelling); none by
        default (a replay by ``run_updates`` then injects nothing).
        """
        if vnoise is None:
            vnoise = np.zeros((0, self._J))
        return (self._err_idx, self._ref_idx, self._icfg, self._fcfg, self.orders, self._omult, self._sh,
                self._hdst, self._hsrc, self._hval, self._npow, self._pmat, self._fb_sensor, self._fb_gain,
                self._fb_pgain,
                self._xbuf, self._ubuf, self._fr, self._wb, self._wb_prev, self._wn, self._wn_prev, self._eh,
                self._st, self._vel, self._e_prev, self._rn_flat, self._trig, self._tbl, self._dhat,
                self._vbuf, np.ascontiguousarray(vnoise))

    # -- policy protocol ---------------------------------------------------------------------
    def _reset(self) -> None:
        super()._reset()
        self._ensure_path()
        self._alloc()
        self.diverged = False

    def _predict(self, observation: np.ndarray) -> np.ndarray:
        if observation.shape[0] != len(self.env_unwrapped.sensors) + 2 * self.env_unwrapped.harmonics:
            raise ValueError(f"observation has {observation.shape[0]} entries, the environment gives "
                             f"{len(self.env_unwrapped.sensors) + 2 * self.env_unwrapped.harmonics}")
        self._ensure_path()
        # the env's observations are float32: use the float32 specialisation, the one the compiled
        # closed loop runs, so both paths give bit-identical results
        act = run_updates(observation.astype(np.float32)[None, :], *self._kernel_args(self._noise_rows(1)))
        self._vpos += int(self.online_modelling)
        self.diverged = bool(self._st[S_DIV])
        return act[0]

    @property
    def weights(self) -> dict[str, np.ndarray]:
        """Current weights: ``broadband`` (J, R, L) and ``notch`` (J, orders, [sin, cos])."""
        return {"broadband": self._wb.copy(), "notch": self._wn.copy()}

    @property
    def info(self) -> dict[str, Any]:
        return {"diverged": bool(self._st[S_DIV]), "samples": int(self._st[S_N]),
                "step_size_broadband": float(self._st[S_MU_B]), "step_size_notch": float(self._st[S_MU_N]),
                "secondary_path_length": int(self._sh.shape[2]),
                "notch_table_entries": self._nnz,
                "identification_cost": dict(self.prepared_cost),
                "online_modelling": self.online_modelling,
                "modelling_noise_rms_N": self.modelling_noise_rms if self.online_modelling else 0.0,
                "modelling_error_energy": float(self._st[S_FE]),
                "modelling_diverged": bool(self._st[S_MDIV])}

    @property
    def secondary_path_model(self) -> np.ndarray:
        """The FIR model ``Sh`` (K, J, L) the filters use now (adapted online with ``online_modelling``)."""
        return self._sh.copy()

    def set_adaptation(self, on: bool) -> None:
        """Freeze (False) or resume (True) the weight updates."""
        self._st[S_ADAPT] = 1.0 if on else 0.0

    # -- compiled closed loop ------------------------------------------------------------------
    def rollout_compiled(self, env, n_samples: int, first_obs: np.ndarray, *,
                         inject: np.ndarray | None = None, record_states: bool = True) -> EpisodeRecord:
        """Whole episode in compiled code from the state ``env`` was just reset to.

        Same record as ``run_episode``'s predict loop (tested); afterwards ``env`` holds the
        final state, ``step_count``, ``sample_index``, observation, delay line and noise.
        ``inject`` (n_samples, J), in action units, is added to the controller's actions
        (identification signals). ``record_states=False`` leaves ``states`` empty.
        """
        base = env.unwrapped
        if base is not self.env_unwrapped and (len(base.actuators) != self._J):
            raise ValueError("rollout_compiled: env does not match the controller's environment")
        n = _int("n_samples", n_samples, 1, 10**9)
        self._ensure_path()
        t0 = time.perf_counter()
        obs = base._obs  # float32, equal to first_obs
        if not np.array_equal(np.asarray(first_obs, dtype=np.float32), obs):
            obs[:] = np.asarray(first_obs, dtype=np.float32)
        K = len(base.sensors)
        if inject is None:
            inj = np.zeros((0, self._J))
        else:
            inj = np.ascontiguousarray(inject, dtype=np.float64)
            if inj.shape != (n, self._J) or not np.all(np.isfinite(inj)):
                raise ValueError(f"inject must be finite with shape {(n, self._J)}, got {inj.shape}")
        if base.sensor_noise > 0.0:
            noise = base.np_random.normal(0.0, base.sensor_noise, size=(n, K))
        else:
            noise = np.zeros((0, K))
        states = np.empty((n if record_states else 0, 16))
        phases = np.empty(n)
        observations = np.empty((n, K))
        forces = np.empty((n, self._J))
        te_last = np.zeros(1)
        sysm = base.system
        n_done, step, div = controller_loop(
            n, True, _NO_OBS, base.state, base.step_count, sysm.substeps, base._act_idx, base.force_limit, sysm.p,
            sysm.grid, base._codes, base._zero, base._scale, noise, base.harmonics, base._work, base._sensors,
            base._u4, obs, base._delay_buf, inj, states, phases, observations, forces, te_last, _NO_ACTIONS,
            *self._kernel_args(self._noise_rows(n)))
        if self.online_modelling:
            self._vpos += int(n_done)
        base.step_count = int(step)
        base.sample_index += int(n_done)
        base._diverged = bool(div)
        if hasattr(base, "_te"):
            base._te = float(te_last[0])
        if noise.shape[0]:
            base._noise[:] = noise[n_done - 1]
        self.diverged = bool(self._st[S_DIV])
        self._started = True
        return EpisodeRecord(states[:n_done], phases[:n_done], observations[:n_done], forces[:n_done],
                             bool(div), n, time.perf_counter() - t0, base.sample_time, sysm.samples_per_mesh)


def _order_multiples(orders: np.ndarray) -> tuple[bool, float, np.ndarray]:
    """``(True, b, m)`` when ``orders = m b`` for integers ``m <= 256`` (``b = 1 / M``), else ``(False, 1, 0)``."""
    orders = np.asarray(orders, dtype=np.float64)
    if orders.size == 0:
        return False, 1.0, np.zeros(0, dtype=np.int64)
    for M in range(1, 65):
        m = np.round(orders * M)
        if np.all(np.abs(orders * M - m) < 1e-9) and m.max() <= 256 and m.min() >= 1:
            return True, 1.0 / M, m.astype(np.int64)
    return False, 1.0, np.zeros(orders.size, dtype=np.int64)


class AdaptiveFilterController(KernelController):
    """The one adaptive filter: broadband and/or notch FxLMS, step-size rule, momentum.

    Subclasses differ only by ``_defaults`` (keyword defaults); any keyword of
    :class:`KernelController` can be passed.
    """

    name = "adaptive"
    _defaults: dict[str, Any] = {}

    def __init__(self, env=None, **kwargs: Any) -> None:
        merged = dict(self._defaults)
        merged.update(kwargs)
        super().__init__(env, **merged)


class FxLMS(AdaptiveFilterController):
    """Broadband FxLMS (Eq. 12) on the internal-model reference, fixed step."""

    name = "fxlms"
    _defaults = {"broadband": True, "notch": False, "step_rule": "fixed", "step_size": 1e-3,
                 "filter_length": 16}


class NotchFxLMS(AdaptiveFilterController):
    """Multi-band notch FxLMS (Eq. 13) on mesh orders (harmonics and sub-harmonics), fixed step."""

    name = "notch-fxlms"
    _defaults = {"broadband": False, "notch": True, "step_rule": "fixed", "step_size": 1e-3}


class FxLMSNotch(AdaptiveFilterController):
    """The paper's parallel structure (Fig. 3): notch + broadband FxLMS, fixed steps."""

    name = "fxlms+notch"
    _defaults = {"broadband": True, "notch": True, "step_rule": "fixed", "step_size": 1e-3}


class VSMFxLMS(AdaptiveFilterController):
    """The paper's VSMFxLMS: combined structure, block-weighted versiera step (Eq. 15), momentum (Eq. 22)."""

    name = "vsmfxlms"
    _defaults = {"broadband": True, "notch": True, "step_rule": "versiera", "alpha": 1.0, "beta": 2e-3,
                 "block_length": 20, "momentum": 0.5}


class VSMFxLMSVelocityFeedback(AdaptiveFilterController):
    """Hybrid: VSMFxLMS around an inner collocated velocity feedback (not the paper's algorithm)."""

    name = "vsmfxlms+vfb"
    _defaults = dict(VSMFxLMS._defaults, velocity_gain=3e4)


class VelocityFeedback(KernelController):
    r"""Collocated velocity (and displacement) feedback: the classical baseline.

    ``F_j = -(gain v_k + displacement_gain y_k)`` N, clipped to the force limit, with ``y_k`` the
    displacement sensor of the same name as actuator ``j`` and ``v_k = (y_k(n) - y_k(n-1)) / T``
    (backward difference, optionally through ``v <- a v + (1 - a) v_raw``, ``a =
    velocity_filter``). ``gain`` in N s/m (an active damper; the bearing's own damping is
    about 700 N s/m), ``displacement_gain`` in N/m.
    """

    name = "velocity-feedback"

    def __init__(self, env=None, gain: float | Sequence[float] = 3e4,
                 displacement_gain: float | Sequence[float] = 0.0, velocity_filter: float = 0.0,
                 force_unit: float | None = None) -> None:
        if isinstance(gain, (int, float)) and not isinstance(gain, bool) and gain == 0.0 and not np.any(
                np.asarray(displacement_gain) != 0.0):
            raise ValueError("gain and displacement_gain are both 0: use the 'none' controller")
        super().__init__(env, velocity_gain=gain, displacement_gain=displacement_gain,
                         velocity_filter=velocity_filter, force_unit=force_unit)


class NoControl(KernelController):
    """Zero force (the uncontrolled reference)."""

    name = "none"

    def __init__(self, env=None, **kwargs: Any) -> None:
        if kwargs:
            raise ValueError(f"'none' takes no options besides env, got {sorted(kwargs)}")
        super().__init__(env)
