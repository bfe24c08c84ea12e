r"""Secondary-path identification against the gear environment, and its file format.

The secondary path ``S_kj`` maps actuator ``j``'s force (in force units ``F_u`` N) to error
sensor ``k`` (unit ``b_c``) around the operating point. It is identified on a *separate copy*
of the environment (same constructor arguments), never on the episode's own env:

1. run ``n_samples`` with the operating-point controller only (zero force, or the fixed
   feedback of a hybrid) from ``reset(seed)``: ``e0 = d``;
2. for each actuator ``j`` run the same episode (same seed: same start, same sensor noise)
   with zero-mean Gaussian white noise ``v_j`` of RMS ``injection_rms`` N added to actuator
   ``j``: ``e_j``. The difference ``e_j - e0 = S_.j * v_j`` (+ the nonlinear part and, once a
   chaotic trajectory separates from the reference one, an uncorrelated residue);
3. least-squares FIR (Wiener-Hopf, Toeplitz solve of the input autocorrelation) of
   ``max_taps`` taps per pair; tap ``i`` is the delay ``i + 1`` samples (the force of a
   sample acts on the next observation);
4. the length is chosen from the measured decay: the shortest ``L`` whose tail energy (above
   the noise floor estimated from the last quarter of taps) is below ``tail_tolerance`` of the
   total, capped by ``max_length`` (the cost of every filtered reference is ``O(L)``); the
   truncated energy is recorded;
5. the harmonic gain/phase matrix for any mesh order ``o``,
   ``G_kjo = sum_i h_kj[i] exp(-1j o omega_0 (i + 1))``, ``omega_0 = 2 pi / samples_per_mesh``,
   is evaluated on the *untruncated* estimate (exact for tones whatever ``L``).

The cost (samples run on the copy, injected RMS force, plant time) is stored with the result.
Results are cached in-process by configuration. Files: ``.npz`` (arrays plus a JSON header).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SecondaryPath", "identify_secondary_path", "env_kwargs", "clear_cache"]

_CACHE: dict[str, SecondaryPath] = {}


def env_kwargs(env) -> dict[str, Any]:
    """Constructor arguments that rebuild an identical ``GearVibrationEnv`` (a separate copy)."""
    base = env.unwrapped
    return {
        "excitation_frequency": base.excitation_frequency,
        "params": base.params,
        "actuators": tuple(base.actuators),
        "sensors": tuple(base.sensors),
        "samples_per_mesh": base.system.samples_per_mesh,
        "substeps": base.system.substeps,
        "force_limit": base.force_limit,
        "sensor_noise": base.sensor_noise,
        "actuator_delay": base.actuator_delay,
        "harmonics": max(1, base.harmonics),
        "burn_in_periods": base.burn_in_periods,
        "initial_perturbation": base.initial_perturbation,
    }


def _kwargs_key(kw: dict[str, Any]) -> dict[str, Any]:
    d = dict(kw)
    d["params"] = d["params"].to_dict()
    return d


def clear_cache() -> None:
    """Forget the identifications cached in this process."""
    _CACHE.clear()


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
        """Harmonic transfer matrix ``C[m, k, j, o, c, ab]`` for ``orders`` (see kernels).

        The measured matrix when it was identified for exactly these orders, else the LTI
        (diagonal) one from the FIR estimate.
        """
        orders = np.asarray(orders, dtype=np.float64).reshape(-1)
        if (self.harmonic_matrix is not None and self.harmonic_orders is not None
                and self.harmonic_orders.shape == orders.shape and np.allclose(self.harmonic_orders, orders)):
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
            "samples_per_mesh": self.samples_per_mesh, "sample_time": self.sample_time,
            "force_unit": self.force_unit, "decay_length": self.decay_length,
            "truncated_energy": self.truncated_energy, "cost": self.cost, "meta": self.meta,
        }
        extra = {}
        if self.harmonic_matrix is not None:
            extra = {"harmonic_orders": self.harmonic_orders, "harmonic_matrix": self.harmonic_matrix}
        np.savez(path, fir=self.fir, impulse_response=self.impulse_response,
                 header=np.array(json.dumps(header, default=_json_default)), **extra)
        return path

    @classmethod
    def load(cls, path: str | Path) -> SecondaryPath:
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"secondary-path file {str(path)!r} does not exist")
        with np.load(path, allow_pickle=False) as z:
            missing = {"fir", "impulse_response", "header"} - set(z.files)
            if missing:
                raise ValueError(f"{path} is not a secondary-path file: missing {sorted(missing)}")
            header = json.loads(str(z["header"]))
            return cls(z["fir"], z["impulse_response"], int(header["samples_per_mesh"]),
                       float(header["sample_time"]), float(header["force_unit"]),
                       int(header["decay_length"]), float(header["truncated_energy"]),
                       header.get("cost", {}), header.get("meta", {}),
                       z["harmonic_orders"] if "harmonic_orders" in z.files else None,
                       z["harmonic_matrix"] if "harmonic_matrix" in z.files else None)


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if hasattr(o, "to_dict"):
        return o.to_dict()
    return str(o)


def _ls_fir(u: np.ndarray, y: np.ndarray, n_taps: int) -> np.ndarray:
    """Least-squares FIR ``y(n) = sum_m h[m] u(n - 1 - m)`` via the Wiener-Hopf equations."""
    from scipy.linalg import solve_toeplitz

    n = u.shape[0]
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    U = np.fft.rfft(u, nfft)
    ruu = np.fft.irfft(U * np.conj(U), nfft)[:n_taps] / n
    out = np.empty((y.shape[1], n_taps))
    for k in range(y.shape[1]):
        Y = np.fft.rfft(y[:, k], nfft)
        ryu = np.fft.irfft(Y * np.conj(U), nfft)[1:n_taps + 1] / n  # lag m + 1
        out[k] = solve_toeplitz(ruu, ryu)
    return out


def _choose_length(h: np.ndarray, tail_tolerance: float, max_length: int) -> tuple[int, int, float]:
    """(chosen length, 60 dB decay length, truncated relative energy) from taps h (K, J, M)."""
    e = (h * h).sum(axis=(0, 1))
    m = e.shape[0]
    floor = float(np.mean(e[3 * m // 4:]))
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


def identify_secondary_path(env, *, n_samples: int = 16384, injection_rms: float | None = None,
                            seed: int = 12345, max_taps: int = 1024, max_length: int = 256,
                            tail_tolerance: float = 1e-3, force_unit: float | None = None,
                            operating_controller=None, harmonic_orders: np.ndarray | None = None,
                            harmonic_samples: int = 3200, harmonic_settle: int = 1600,
                            use_cache: bool = True) -> SecondaryPath:
    """Identify ``S`` on a separate copy of ``env`` (see the module docstring).

    ``injection_rms`` defaults to 10% of the force limit (N). ``operating_controller``: the
    fixed part of the loop present during control (e.g. collocated feedback of a hybrid),
    a policy with ``reset``/``predict``; its actions are added to the injection.
    """
    from gear_env.env import GearVibrationEnv

    kw = env_kwargs(env)
    base = env.unwrapped
    if injection_rms is None:
        injection_rms = 0.1 * base.force_limit
    for name, v, lo in (("n_samples", n_samples, 256), ("max_taps", max_taps, 4), ("max_length", max_length, 1)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{name} = {v!r} is invalid: it must be an integer >= {lo}")
    if max_taps >= n_samples // 2:
        raise ValueError(f"max_taps = {max_taps} is too long for n_samples = {n_samples}: use < n_samples / 2")
    if not (isinstance(injection_rms, (int, float)) and 0 < injection_rms <= base.force_limit):
        raise ValueError(f"injection_rms = {injection_rms!r} N is invalid: it must be in (0, force_limit]")
    if not (0.0 < tail_tolerance < 1.0):
        raise ValueError(f"tail_tolerance = {tail_tolerance!r} is invalid: it must be in (0, 1)")
    if force_unit is None:
        force_unit = default_force_unit(base)
    op_key = None if operating_controller is None else getattr(operating_controller, "config_key", repr)()
    key = json.dumps({"env": _kwargs_key(kw), "n": n_samples, "rms": injection_rms, "seed": seed,
                      "taps": max_taps, "len": max_length, "tol": tail_tolerance, "fu": force_unit,
                      "op": op_key, "ho": None if harmonic_orders is None else list(map(float, harmonic_orders)),
                      "hs": harmonic_samples, "hset": harmonic_settle}, sort_keys=True, default=_json_default)
    if use_cache and key in _CACHE:
        return _CACHE[key]

    t0 = time.perf_counter()
    copy = GearVibrationEnv(**kw)
    K, J = len(copy.sensors), len(copy.actuators)
    fl = copy.force_limit
    rng = np.random.default_rng(seed)

    def run(inject: np.ndarray | None, n_run: int = n_samples) -> np.ndarray:
        obs, _ = copy.reset(seed=seed)
        if operating_controller is not None:
            operating_controller.reset()
        out = np.empty((n_run, K))
        for i in range(n_run):
            a = np.zeros(J)
            if operating_controller is not None:
                a = np.asarray(operating_controller.predict(obs)[0], dtype=np.float64)
            if inject is not None:
                a = a + inject[i] / fl
            obs, _, term, _, _ = copy.step(np.clip(a, -1.0, 1.0))
            if term:
                raise RuntimeError(
                    f"the plant diverged during identification at Omega={copy.excitation_frequency}: "
                    "lower injection_rms")
            out[i] = obs[:K]
        return out

    e0 = run(None)
    h = np.empty((K, J, max_taps))
    applied_rms = []
    for j in range(J):
        v = np.clip(rng.normal(0.0, injection_rms, size=n_samples), -fl, fl)
        inj = np.zeros((n_samples, J))
        inj[:, j] = v
        ej = run(inj)
        applied_rms.append(float(np.sqrt(np.mean(v * v))))
        h[:, j, :] = _ls_fir(v / force_unit, ej - e0, max_taps)
    length, decay, truncated = _choose_length(h, tail_tolerance, max_length)
    total_samples = n_samples * (J + 1)
    hm = None
    ho = None
    if harmonic_orders is not None:
        ho = np.asarray(harmonic_orders, dtype=np.float64).reshape(-1)
        if ho.size == 0 or np.any(ho <= 0) or not np.all(np.isfinite(ho)):
            raise ValueError(f"harmonic_orders = {harmonic_orders!r} is invalid: give positive mesh orders")
        hm, n_h = _harmonic_matrix(run, copy, ho, injection_rms / force_unit, force_unit, harmonic_settle,
                                   harmonic_samples)
        total_samples += n_h
    cost = {"samples": int(total_samples), "injected_samples": int(n_samples * J),
            "injection_rms_N": float(np.mean(applied_rms)),
            "plant_time_s": float(total_samples * copy.sample_time),
            "wall_s": float(time.perf_counter() - t0)}
    meta = {"excitation_frequency": copy.excitation_frequency, "sensors": list(copy.sensors),
            "actuators": list(copy.actuators), "seed": seed, "max_taps": max_taps,
            "chosen_length": length, "tail_tolerance": tail_tolerance,
            "operating_controller": op_key}
    sp = SecondaryPath(h[:, :, :length].copy(), h, copy.system.samples_per_mesh, copy.sample_time,
                       float(force_unit), decay, truncated, cost, meta, ho, hm)
    copy.close()
    if use_cache:
        _CACHE[key] = sp
    return sp


def _harmonic_matrix(run, env, orders, amp, force_unit, settle, n_an):
    """Sine-injection estimate of ``C[m, k, j, o, c, ab]``; returns ``(C, samples used)``."""
    N = env.system.samples_per_mesh
    J = len(env.actuators)
    n_run = settle + n_an
    e0 = run(None, n_run)
    K = e0.shape[1]
    # phase of the controller's unwrapped mesh phase: Phi_n = phi_0 + 2 pi n / N, n = observation index
    i_in = np.arange(n_run)  # force of sample i acts during i -> i + 1, applied at controller phase Phi_i
    phi0 = 2.0 * math.pi * env.system.phase_of_step(int(_START_STEP(env)))
    Phi_in = phi0 + 2.0 * math.pi * i_in / N
    Phi_out = Phi_in + 2.0 * math.pi / N  # observation i (after step i) is controller sample i + 1
    sl = slice(settle, n_run)
    O = orders.shape[0]
    C = np.zeros((O, K, J, O, 2, 2))
    used = n_run
    for j in range(J):
        for o in range(O):
            for c in range(2):
                f = np.sin if c == 0 else np.cos
                inj = np.zeros((n_run, J))
                inj[:, j] = amp * force_unit * f(orders[o] * Phi_in)
                d = run(inj, n_run) - e0
                used += n_run
                for m in range(O):
                    s_m = np.sin(orders[m] * Phi_out[sl])
                    c_m = np.cos(orders[m] * Phi_out[sl])
                    # least squares on [sin, cos] (exact projection when the window holds whole periods)
                    A = np.stack([s_m, c_m], axis=1)
                    coef, *_ = np.linalg.lstsq(A, d[sl], rcond=None)  # (2, K)
                    C[m, :, j, o, c, 0] = coef[0] / amp
                    C[m, :, j, o, c, 1] = coef[1] / amp
    return C, used


def _START_STEP(env) -> int:
    from gear_env.env import starting_state

    return starting_state(env.system, env.burn_in_periods)[1]


def default_force_unit(env) -> float:
    """``m_1 b_c omega_n^2`` (N): the dimensionless force unit of the model (about 831 N)."""
    base = env.unwrapped
    p = base.params
    return float(p.geometry.mass_pinion * p.displacement_scale * p.natural_frequency ** 2)
