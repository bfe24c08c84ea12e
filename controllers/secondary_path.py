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

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SecondaryPath", "identify_secondary_path", "env_kwargs", "clear_cache", "resolve_cache_dir"]

_CACHE: dict[str, SecondaryPath] = {}
_FIR_CACHE: dict[str, tuple] = {}
_VERSION = 2  # identification procedure version (part of the cache keys)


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
    """Forget the identifications cached in this process (the disk cache is left alone)."""
    _CACHE.clear()
    _FIR_CACHE.clear()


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


def resolve_cache_dir(cache_dir: str | os.PathLike | None = None) -> str | None:
    """The on-disk identification cache: ``cache_dir``, else ``$GEAR_AVC_CACHE``, else none."""
    if cache_dir is not None:
        return str(cache_dir)
    return os.environ.get("GEAR_AVC_CACHE") or None


def identify_secondary_path(env, *, n_samples: int = 16384, injection_rms: float | None = None,
                            seed: int = 12345, max_taps: int = 1024, max_length: int = 256,
                            tail_tolerance: float = 1e-3, force_unit: float | None = None,
                            operating_controller=None, harmonic_orders: np.ndarray | None = None,
                            harmonic_samples: int = 1600, harmonic_settle: int | None = None,
                            harmonic_design: str = "multisine", harmonic_rms: float | None = None,
                            use_cache: bool = True, cache_dir: str | os.PathLike | None = None) -> SecondaryPath:
    """Identify ``S`` on a separate copy of ``env`` (see the module docstring).

    ``injection_rms`` defaults to 10% of the force limit (N); ``harmonic_rms`` (RMS of each
    sine / multi-sine injection, N) defaults to ``injection_rms``. ``operating_controller``:
    the fixed part of the loop present during control (e.g. collocated feedback of a
    hybrid), a policy with ``reset``/``predict``; its actions are added to the injection.
    ``harmonic_settle`` (samples before the analysis window) defaults to the measured decay
    of the FIR, clipped to [200, 1600]; ``harmonic_samples`` is rounded up to whole common
    periods of the orders. ``cache_dir`` (or ``$GEAR_AVC_CACHE``): also cache on disk.
    The result's ``cost`` holds samples and injected force RMS of every part;
    ``meta['reused']`` is True when it came from a cache.
    """
    from gear_env.env import GearVibrationEnv

    kw = env_kwargs(env)
    base = env.unwrapped
    if injection_rms is None:
        injection_rms = 0.1 * base.force_limit
    for name, v, lo in (("n_samples", n_samples, 256), ("max_taps", max_taps, 4), ("max_length", max_length, 1),
                        ("harmonic_samples", harmonic_samples, 20)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{name} = {v!r} is invalid: it must be an integer >= {lo}")
    if harmonic_settle is not None and (isinstance(harmonic_settle, bool) or not isinstance(
            harmonic_settle, (int, np.integer)) or harmonic_settle < 0):
        raise ValueError(f"harmonic_settle = {harmonic_settle!r} is invalid: it must be an integer >= 0 or None")
    if max_taps >= n_samples // 2:
        raise ValueError(f"max_taps = {max_taps} is too long for n_samples = {n_samples}: use < n_samples / 2")
    if not (isinstance(injection_rms, (int, float)) and 0 < injection_rms <= base.force_limit):
        raise ValueError(f"injection_rms = {injection_rms!r} N is invalid: it must be in (0, force_limit]")
    if harmonic_rms is None:
        harmonic_rms = injection_rms
    if not (isinstance(harmonic_rms, (int, float)) and 0 < harmonic_rms <= base.force_limit):
        raise ValueError(f"harmonic_rms = {harmonic_rms!r} N is invalid: it must be in (0, force_limit]")
    if harmonic_design not in ("multisine", "single"):
        raise ValueError(f"harmonic_design = {harmonic_design!r} is invalid: choose 'multisine' or 'single'")
    if not (0.0 < tail_tolerance < 1.0):
        raise ValueError(f"tail_tolerance = {tail_tolerance!r} is invalid: it must be in (0, 1)")
    ho = None
    if harmonic_orders is not None:
        ho = np.asarray(harmonic_orders, dtype=np.float64).reshape(-1)
        if ho.size == 0 or np.any(ho <= 0) or not np.all(np.isfinite(ho)):
            raise ValueError(f"harmonic_orders = {harmonic_orders!r} is invalid: give positive mesh orders")
    if force_unit is None:
        force_unit = default_force_unit(base)
    op_key = None if operating_controller is None else getattr(operating_controller, "config_key", repr)()
    fir_key = json.dumps({"env": _kwargs_key(kw), "n": n_samples, "rms": injection_rms, "seed": seed,
                          "taps": max_taps, "len": max_length, "tol": tail_tolerance, "fu": force_unit,
                          "op": op_key, "version": _VERSION}, sort_keys=True, default=_json_default)
    key = json.dumps({"fir": fir_key, "ho": None if ho is None else ho.tolist(), "hs": harmonic_samples,
                      "hset": harmonic_settle, "hd": harmonic_design, "hrms": harmonic_rms},
                     sort_keys=True, default=_json_default)
    disk = None
    if use_cache:
        if key in _CACHE:
            return _reused(_CACHE[key], "memory")
        cache_dir = resolve_cache_dir(cache_dir)
        if cache_dir is not None:
            disk = Path(cache_dir) / f"secondary_path_{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"
            if disk.is_file():
                try:
                    sp = SecondaryPath.load(disk)
                except (ValueError, OSError, KeyError):
                    sp = None
                if sp is not None and sp.meta.get("key") == key:
                    _CACHE[key] = sp
                    return _reused(sp, "disk")

    t0 = time.perf_counter()
    copy = GearVibrationEnv(**kw)
    err = [i for i, name in enumerate(copy.sensors) if name != "te"]
    J = len(copy.actuators)
    fl = copy.force_limit
    run = _runner(copy, operating_controller, seed, err)

    fir_part = _FIR_CACHE.get(fir_key) if use_cache else None
    e0 = None
    if fir_part is None:
        rng = np.random.default_rng(seed)
        e0 = run(None, n_samples)
        h = np.empty((len(err), J, max_taps))
        applied = []
        for j in range(J):
            v = np.clip(rng.normal(0.0, injection_rms, size=n_samples), -fl, fl)
            inj = np.zeros((n_samples, J))
            inj[:, j] = v
            ej = run(inj, n_samples)
            applied.append(float(np.sqrt(np.mean(v * v))))
            h[:, j, :] = _ls_fir(v / force_unit, ej - e0, max_taps)
        length, decay, truncated = _choose_length(h, tail_tolerance, max_length)
        fir_cost = {"fir_samples": int(n_samples * (J + 1)), "fir_injected_samples": int(n_samples * J),
                    "fir_injection_rms_N": float(np.mean(applied))}
        fir_part = (h, length, decay, truncated, fir_cost)
        if use_cache:
            _FIR_CACHE[fir_key] = fir_part
        fir_reused = False
    else:
        h, length, decay, truncated, fir_cost = fir_part
        fir_reused = True
    cost: dict[str, Any] = {"samples": 0 if fir_reused else fir_cost["fir_samples"], **fir_cost,
                            "fir_reused": fir_reused}
    inj_energy = 0.0 if fir_reused else fir_cost["fir_injection_rms_N"] ** 2 * fir_cost["fir_injected_samples"]
    inj_count = 0 if fir_reused else fir_cost["fir_injected_samples"]
    hm = None
    if ho is not None:
        settle = harmonic_settle if harmonic_settle is not None else int(np.clip(decay, 200, 1600))
        hm, hcost = _harmonic_matrix(run, copy, ho, harmonic_rms, force_unit, settle, harmonic_samples,
                                     harmonic_design, e0)
        cost.update(hcost)
        cost["samples"] += hcost["harmonic_samples"]
        inj_energy += hcost["harmonic_injection_rms_N"] ** 2 * hcost["harmonic_injected_samples"]
        inj_count += hcost["harmonic_injected_samples"]
    cost["injected_samples"] = int(inj_count)
    cost["injection_rms_N"] = float(math.sqrt(inj_energy / inj_count)) if inj_count else 0.0
    cost["plant_time_s"] = float(cost["samples"] * copy.sample_time)
    cost["wall_s"] = float(time.perf_counter() - t0)
    meta = {"excitation_frequency": copy.excitation_frequency, "sensors": [copy.sensors[i] for i in err],
            "actuators": list(copy.actuators), "seed": seed, "max_taps": max_taps,
            "chosen_length": length, "tail_tolerance": tail_tolerance,
            "operating_controller": op_key, "harmonic_design": harmonic_design, "key": key, "reused": False}
    sp = SecondaryPath(h[:, :, :length].copy(), h, copy.system.samples_per_mesh, copy.sample_time,
                       float(force_unit), decay, truncated, cost, meta, ho, hm)
    copy.close()
    if use_cache:
        _CACHE[key] = sp
        if disk is not None:
            disk.parent.mkdir(parents=True, exist_ok=True)
            tmp = disk.with_name(f".{disk.stem}.{os.getpid()}.tmp.npz")
            sp.save(tmp)
            os.replace(tmp, disk)
    return sp


def _reused(sp: SecondaryPath, where: str) -> SecondaryPath:
    """The cached result, marked as reused (arrays shared, metadata copied)."""
    return replace(sp, meta={**sp.meta, "reused": True, "reused_from": where}, cost=dict(sp.cost))


def _runner(copy, operating_controller, seed: int, err: list[int]):
    """``run(inject_N (n, J) | None, n) -> (n, K)`` error signals on ``copy`` from ``reset(seed)``.

    Compiled closed loop (the operating controller, or zero force, plus the injection) when
    the operating controller is a kernel controller; the Python step loop otherwise.
    """
    from .adaptive import KernelController, NoControl

    fl = copy.force_limit
    ctrl = operating_controller
    if ctrl is None:
        ctrl = NoControl(copy)
    compiled = isinstance(ctrl, KernelController)

    def run(inject: np.ndarray | None, n_run: int) -> np.ndarray:
        obs, _ = copy.reset(seed=seed)
        ctrl.reset()
        if compiled:
            rec = ctrl.rollout_compiled(copy, n_run, obs, inject=None if inject is None else inject / fl,
                                        record_states=False)
            out = rec.observations
            diverged = rec.diverged
        else:
            out = np.empty((n_run, len(copy.sensors)))
            diverged = False
            for i in range(n_run):
                a = np.asarray(ctrl.predict(obs)[0], dtype=np.float64)
                if inject is not None:
                    a = a + inject[i] / fl
                obs, _, diverged, _, _ = copy.step(np.clip(a, -1.0, 1.0))
                if diverged:
                    break
                out[i] = obs[:len(copy.sensors)]
        if diverged:
            raise RuntimeError(f"the plant diverged during identification at Omega={copy.excitation_frequency}: "
                               "lower injection_rms")
        return np.ascontiguousarray(out[:, err], dtype=np.float64)

    return run


def _residue_classes(orders: np.ndarray) -> list[list[int]]:
    """Indices of ``orders`` grouped by their fractional part (orders an integer apart)."""
    groups: dict[int, list[int]] = {}
    for i, o in enumerate(orders):
        r = int(round((o - math.floor(o + 1e-9)) * 1e6)) % 1000000
        groups.setdefault(r, []).append(i)
    return list(groups.values())


def _harmonic_matrix(run, env, orders, rms, force_unit, settle, n_an, design, e0_long):
    """Sine-injection estimate of ``C[m, k, j, o, c, ab]``; returns ``(C, cost)``.

    ``single``: one run per (actuator, order, sin/cos) measures every output order.
    ``multisine``: the plant is linear periodically time-varying with the mesh period, so a
    force at order ``o`` answers only at orders ``o + integer``. Orders with different
    fractional parts (``0.25, 0.5, 0.75, 1`` for ``M = 4``) never share an output order, so
    one order of each residue class is injected at once and the responses are separated by
    correlation over whole common periods: ``2 H`` runs per actuator instead of ``2 H M``.
    Entries between classes are not measured (zero). Every sine of a run has the same
    amplitude; the run's RMS is ``rms`` N.
    """
    N = env.system.samples_per_mesh
    J = len(env.actuators)
    O = orders.shape[0]
    # common period of all orders (samples): orders m / M -> M N
    period = N
    for M in range(1, 65):
        if np.all(np.abs(orders * M - np.round(orders * M)) < 1e-9):
            period = M * N
            break
    n_an = int(math.ceil(n_an / period) * period)
    n_run = settle + n_an
    if e0_long is not None and e0_long.shape[0] >= n_run:
        e0 = e0_long[:n_run]
        used = 0
    else:
        e0 = run(None, n_run)
        used = n_run
    K = e0.shape[1]
    i_in = np.arange(n_run)  # force of sample i acts during i -> i + 1, applied at controller phase Phi_i
    phi0 = 2.0 * math.pi * env.system.phase_of_step(int(_START_STEP(env)))
    Phi_in = phi0 + 2.0 * math.pi * i_in / N
    Phi_out = Phi_in + 2.0 * math.pi / N  # observation i (after step i) is controller sample i + 1
    sl = slice(settle, n_run)
    if design == "single":
        groups = [[i] for i in range(O)]
        rounds = [[(g[0], list(range(O)))] for g in groups]  # (input order, output orders) per run
    else:
        classes = _residue_classes(orders)
        H = max(len(c) for c in classes)
        rounds = [[(c[h], c) for c in classes if h < len(c)] for h in range(H)]
    basis = {m: np.stack([np.sin(orders[m] * Phi_out[sl]), np.cos(orders[m] * Phi_out[sl])], axis=1)
             for m in range(O)}
    C = np.zeros((O, K, J, O, 2, 2))
    inj_samples = 0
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
                used += n_run
                inj_samples += n_run
                runs += 1
                a_u = amp / force_unit
                for o, outs in rnd:
                    for m in outs:
                        # least squares on [sin, cos] (exact projection: the window holds whole periods)
                        coef, *_ = np.linalg.lstsq(basis[m], d[sl], rcond=None)  # (2, K)
                        C[m, :, j, o, c, 0] = coef[0] / a_u
                        C[m, :, j, o, c, 1] = coef[1] / a_u
    cost = {"harmonic_samples": int(used), "harmonic_injected_samples": int(inj_samples),
            "harmonic_injection_rms_N": float(rms), "harmonic_runs": int(runs), "harmonic_settle": int(settle),
            "harmonic_window": int(n_an)}
    return C, cost


def _START_STEP(env) -> int:
    from gear_env.env import starting_state

    return starting_state(env.system, env.burn_in_periods)[1]


def default_force_unit(env) -> float:
    """``m_1 b_c omega_n^2`` (N): the dimensionless force unit of the model (about 831 N)."""
    base = env.unwrapped
    p = base.params
    return float(p.geometry.mass_pinion * p.displacement_scale * p.natural_frequency ** 2)
