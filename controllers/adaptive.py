r"""The kernel controller: the one class whose per-sample work is the compiled filter kernel.

:class:`KernelController` holds a controller's settings (:mod:`controllers.settings`), its
secondary-path model, the kernel's configuration and state records (:mod:`controllers.kernel`),
``reset``/``predict`` and the compiled closed loop ``rollout_compiled(env_unwrapped, n_samples,
first_obs) -> EpisodeRecord`` that :func:`controllers.run_episode` uses (identical records to the
predict loop); with ``schedule_path`` the path model follows the speed (:mod:`controllers.path_tracking`).
The adaptive filters of the paper are configurations of it, in :mod:`controllers.fxlms`;
:class:`VelocityFeedback` (``velocity-feedback``) and :class:`NoControl` (``none``) are the same
kernel with adaptation off.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .base import Controller
from .evaluation import EpisodeRecord, compiled_env
from .kernel import ReplayEntry, closed_loop, new_state
from .kernel.build import kernel_config, notch_config
from .online_modelling import AuxiliaryNoise, modelling_record, noise_rms
from .path_tracking import harmonic_at, identify_path, schedule_record, tachometer_speed
from .secondary_path import SecondaryPath, default_force_unit, resolve_cache_dir
from .settings import ControllerSettings, check_integer, mesh_orders

__all__ = ["KernelController", "VelocityFeedback", "NoControl", "mesh_orders"]

_DISPLACEMENT_SENSORS = ("x1", "y1", "x2", "y2")


class KernelController(Controller):
    """A controller whose per-sample work is :func:`controllers.kernel.controller_sample`.

    Built from a :class:`~controllers.settings.ControllerSettings` (or its flat keywords, see
    :meth:`~controllers.settings.ControllerSettings.from_flat`; ``_defaults`` are a subclass's
    defaults). Holds the kernel's configuration and state records, ``reset``/``predict``, the
    compiled closed loop and the divergence report (``diverged``, ``info``).
    """

    name = "kernel"
    _defaults: dict[str, Any] = {}

    def __init__(self, env, settings: ControllerSettings | None = None, **flat: Any) -> None:
        if env is None or not hasattr(env, "unwrapped"):
            raise ValueError("env is required: pass the GearVibrationEnv (or gym.make env) to control")
        base = env.unwrapped
        if not hasattr(base, "plant") or not hasattr(base, "system"):
            raise ValueError(f"env.unwrapped must be a GearVibrationEnv, got {type(base).__name__}")
        if settings is None:
            settings = ControllerSettings.from_flat(self._defaults, **flat)
        elif flat:
            raise ValueError(f"give settings or keywords, not both (got {sorted(flat)})")
        super().__init__(len(base.actuators))
        if base.harmonics < 1:
            raise ValueError(
                "the controllers read the mesh phase from the observation: build the environment with harmonics >= 1"
            )
        if base.system.samples_per_mesh < 3:
            raise ValueError("samples_per_mesh must be >= 3 for the mesh phase to be unwrapped")
        self.env_unwrapped = base
        self.settings = settings
        self.force_unit = default_force_unit(base) if settings.force_unit is None else settings.force_unit
        self._configure_signals(base, settings)
        self._configure_feedback(base, settings)
        self.online_modelling = settings.modelling is not None
        self.modelling_noise_rms = noise_rms(settings, base.force_limit)  # N (controllers.online_modelling)
        ident = settings.identification
        sp = ident.path
        if isinstance(sp, str):
            sp = SecondaryPath.load(sp)
        if sp is not None and not isinstance(sp, SecondaryPath):
            raise ValueError(f"secondary_path must be a SecondaryPath, a file name or None, got {type(sp).__name__}")
        self.identification = dict(ident.options or {})
        self.secondary_path: SecondaryPath | None = None
        # identification happens in prepare() (or lazily before the first sample), never here
        self._needs_path = (self.broadband or self.notch) and sp is None
        self._set_path(sp)
        self.diverged = False

    def _configure_signals(self, base, settings: ControllerSettings) -> None:
        """Error sensors (:meth:`~controllers.settings.ControllerSettings.error_sensor_names`), references, orders."""
        sensors = tuple(base.sensors)
        self.error_sensors = settings.error_sensor_names(sensors)
        if not self.error_sensors:
            raise ValueError("no error sensor: the sensors list holds only 'te'")
        self._err_idx = np.array([sensors.index(s) for s in self.error_sensors], dtype=np.int64)
        self._K, self._J = len(self._err_idx), self.n_actions
        self.broadband = settings.broadband is not None
        self.notch = settings.notch is not None
        self.reference = settings.broadband.reference if self.broadband else "imc"
        if self.reference == "te":
            if "te" not in sensors:
                raise ValueError("reference 'te' needs the transmission-error sensor: add 'te' to sensors")
            self._ref_idx = np.array([sensors.index("te")], dtype=np.int64)
        elif self.reference == "sensor":
            self._ref_idx = self._err_idx.copy()
        else:
            self._ref_idx = np.zeros(self._K, dtype=np.int64)
        ns = settings.notch
        if ns is None:
            self.orders = np.zeros(0)
        elif ns.orders is None:
            self.orders = mesh_orders(ns.harmonics, ns.subharmonic_denominator)
        else:
            self.orders = np.asarray(ns.orders, dtype=np.float64)

    def _configure_feedback(self, base, settings: ControllerSettings) -> None:
        """Collocated feedback: actuator j <- the displacement sensor of its name (observation index ``_fb_sensor``;
        it need not be an error sensor)."""
        fb = settings.feedback
        J = self._J
        vg, pg = fb.gains(J)
        self.displacement_gain, self.velocity_filter = pg, fb.velocity_filter
        fb_sensor = np.full(J, -1, dtype=np.int64)
        self._gain_pending = fb.auto  # velocity_gain="auto": measured in prepare (controllers.gain_rule)
        self._use_fb = bool(fb.auto or np.any(vg != 0.0) or np.any(pg != 0.0))
        if self._use_fb:
            for j, a in enumerate(base.actuators):
                if a in base.sensors and a in _DISPLACEMENT_SENSORS:
                    fb_sensor[j] = list(base.sensors).index(a)
                elif fb.auto or vg[j] != 0.0 or pg[j] != 0.0:
                    raise ValueError(
                        f"feedback on actuator {a!r} needs the collocated displacement sensor "
                        f"{a!r} among the sensors {list(base.sensors)}"
                    )
        self._fb_sensor = fb_sensor
        self._set_gains(vg)

    def _set_gains(self, vg: np.ndarray) -> None:
        """The velocity gains (N s/m per actuator) and the kernel's feedback coefficients."""
        base = self.env_unwrapped
        bc = base.params.displacement_scale
        self.velocity_gain = np.asarray(vg, dtype=np.float64).copy()
        fb_gain = self.velocity_gain * bc / base.sample_time / self.force_unit
        self._fb = (self._fb_sensor, fb_gain, self.displacement_gain * bc / self.force_unit)

    def _resolve_gain(self, env) -> None:
        """``velocity_gain="auto"``: the rule's gains (:func:`controllers.gain_rule.auto_velocity_gain`)."""
        from .gain_rule import auto_velocity_gain

        fb, pairs = self.settings.feedback, [(j, int(k)) for j, k in enumerate(self._fb_sensor)]
        kw = dict(gain_margin=fb.velocity_gain_margin, smoothing=fb.velocity_filter)
        self._set_gains(auto_velocity_gain(env, pairs, seed=self.settings.identification.seed, **kw))
        self._gain_pending = False
        self._set_path(self.secondary_path)  # the kernel's configuration with the gains

    # -- configuration ---------------------------------------------------------------------
    def config_key(self) -> str:
        """The loop an identification's cache key names: gains, filter, force unit and the kernel's coefficients."""
        if self._gain_pending:  # the key names the gains the loop runs with, so the rule's are measured first
            self._resolve_gain(self.env_unwrapped)
        return (
            f"{type(self).__name__}(fb={self.velocity_gain.tolist()},{self.displacement_gain.tolist()},"
            f"{self.velocity_filter},fu={self.force_unit},coef={self._fb[1].tolist()})"
        )

    def _operating_controller(self) -> Controller | None:
        """The fixed loop present while controlling (identified with it): feedback, if any."""
        if not self._use_fb:
            return None
        return VelocityFeedback(
            self.env_unwrapped,
            gain=self.velocity_gain.tolist(),
            displacement_gain=self.displacement_gain.tolist(),
            velocity_filter=self.velocity_filter,
            force_unit=self.force_unit,
        )

    def _prepare(self, env, seed: int | None) -> dict[str, Any]:
        """Identify the secondary path of the operating point (once: cached in-process and on disk).

        The identification belongs to the operating point (the env configuration and
        frequency), not to the episode: it runs on a copy of ``env`` with the controller's
        ``identification_seed``; the episode ``seed`` is not used. A controller built with
        a ``secondary_path`` has nothing to do.
        """
        if self._gain_pending:
            self._resolve_gain(self.env_unwrapped if env is None else env)
        if not (self.broadband or self.notch):
            return {}
        if not self._needs_path and self.secondary_path is not None:
            return dict(self.secondary_path.cost, reused=True)
        if env is None:
            env = self.env_unwrapped
        ident = self.settings.identification
        kw = dict(self.identification)
        kw.setdefault("force_unit", self.force_unit)
        if self.notch and self.settings.notch.harmonic_model == "measured":
            kw.setdefault("harmonic_orders", self.orders)
        kw.setdefault("seed", ident.seed)
        kw.setdefault("error_sensors", self.settings.error_sensors)  # None: every sensor but "te"
        kw.setdefault("cache_dir", resolve_cache_dir(ident.cache))
        sp = identify_path(self, env, kw)  # with schedule_path: over speed (controllers.path_tracking)
        self._set_path(sp)
        self._needs_path = False
        return dict(sp.cost, reused=bool(sp.meta.get("reused", False)))

    def _ensure_path(self) -> None:
        if self._needs_path or self._gain_pending:
            self.prepare(self.env_unwrapped, None)

    def _harmonic_matrix_of(self, sp: SecondaryPath) -> np.ndarray:
        """The notch's harmonic matrix from ``sp``: the measured one for these orders, else the FIR's response at
        the orders' frequencies; at a fixed sample rate those are at ``rate / f_mesh`` samples per mesh period of
        the operating speed (the path's synchronous ``samples_per_mesh`` would be wrong there)."""
        cfg = self.env_unwrapped.config
        if cfg.sample_rate is None:
            return sp.harmonic_matrix_for(self.orders)
        return harmonic_at(self, sp, cfg.excitation_frequency)

    def _set_path(self, sp: SecondaryPath | None) -> None:
        K, J = self._K, self._J
        base = self.env_unwrapped
        No = len(self.orders)
        if sp is not None:
            if sp.fir.shape[:2] != (K, J):
                raise ValueError(f"secondary_path has (K, J) = {sp.fir.shape[:2]}, the controller needs {(K, J)}")
            if sp.samples_per_mesh != base.system.samples_per_mesh:
                raise ValueError("secondary_path was identified at another samples_per_mesh")
            if not math.isclose(sp.force_unit, self.force_unit, rel_tol=1e-12):
                raise ValueError(f"secondary_path force_unit {sp.force_unit} differs from {self.force_unit}")
            sh = sp.fir.copy()
            harm = self._harmonic_matrix_of(sp) if No else np.zeros((0, K, J, 0, 2, 2))
        else:
            sh = np.zeros((K, J, 1))
            harm = np.zeros((No, K, J, No, 2, 2))
        ms = self.settings.modelling
        if ms is not None and ms.length is not None:
            Lm = ms.length  # the online model's length: the offline FIR cut or zero-padded
            sh = np.concatenate([sh, np.zeros((K, J, max(0, Lm - sh.shape[2])))], axis=2)[:, :, :Lm]
        schedule, sh = schedule_record(self, sh)  # the path over speed (None without schedule_path)
        self.secondary_path = sp
        self._sh0 = np.ascontiguousarray(sh)  # the initial model (online modelling adapts the state's copy)
        self._harm = np.ascontiguousarray(harm)
        nc = notch_config(self.settings, self.orders, self._harm, K, J)
        self._cfg = kernel_config(
            self.settings,
            err_idx=self._err_idx,
            ref_idx=self._ref_idx,
            phase_at=len(base.sensors),
            path_length=self._sh0.shape[2],
            notch=nc,
            umax=base.force_limit / self.force_unit,
            fb_sensor=self._fb[0],
            fb_gain=self._fb[1],
            fb_pgain=self._fb[2],
            path_schedule=schedule,
            modelling=modelling_record(self, nc, self._sh0) if self.online_modelling else None,
        )
        self._nnz = int(np.count_nonzero(nc.harmonic))
        self._alloc()

    def _alloc(self) -> None:
        """Fresh kernel state (weights, tap lines, histories) and auxiliary-noise stream."""
        self._state = new_state(self._cfg, self._sh0)
        self._rn = self._state.rn.reshape(self._K, self._J, len(self.orders), 2)  # view: notch filtered references
        ms = self.settings.modelling
        sig = self.modelling_noise_rms / self.force_unit
        self._aux_noise = AuxiliaryNoise(sig, self._J, ms.seed if ms is not None else 0, self.online_modelling)
        # predict's one-sample buffers, allocated here rather than on every sample
        base = self.env_unwrapped
        self._obs_row = np.zeros((1, len(base.sensors) + 2 * base.harmonics), dtype=np.float32)
        self._act_row = np.empty((1, self._J))
        self._vnoise_row = np.zeros((1, self._J))
        self._replay_entry: ReplayEntry | None = None  # predict's C entry on these records, made on first use

    @property
    def _sh(self) -> np.ndarray:
        """The secondary-path model the filters use now (the kernel state's array)."""
        return self._state.sh

    def __getstate__(self):
        state = super().__getstate__()  # without the binding to an env
        state["_replay_entry"] = None  # raw addresses of this object's arrays: a copy makes its own
        return state

    # -- policy protocol ---------------------------------------------------------------------
    def _reset(self) -> None:
        super()._reset()
        self._ensure_path()
        self._alloc()
        self.diverged = False

    def _predict(self, observation: np.ndarray) -> np.ndarray:
        self._ensure_path()
        row = self._obs_row
        if observation.shape[0] != row.shape[1]:
            raise ValueError(f"observation has {observation.shape[0]} entries, the environment gives {row.shape[1]}")
        row[0] = observation  # float32, as the closed loop reads it: both paths are bit-identical
        if self._cfg.path_schedule.on:  # the closed loop reads the tachometer in the kernel
            self._state.speed[0] = tachometer_speed(self.env_unwrapped)
        vnoise = self._aux_noise.rows(1)
        if self.online_modelling:  # the entry's own buffer: a fresh row per sample would need a new table
            self._vnoise_row[:] = vnoise
            vnoise = self._vnoise_row
        entry = self._replay_entry
        if entry is None or not entry.holds(self._cfg, self._state, row, vnoise, self._act_row):
            entry = self._replay_entry = ReplayEntry(self._cfg, self._state, row, vnoise, self._act_row)
        entry()
        act = self._act_row.copy()
        self._aux_noise.consume(1)
        self.diverged = bool(self._state.diverged[0])
        if self.diverged:
            self._warn_diverged()
        return act[0]

    def _warn_diverged(self) -> None:
        """The divergence guard stopped the filter during ``predict`` use: say so, once per controller.

        (The compiled rollout stays silent: its callers, the benchmark and the tuning scripts,
        read ``diverged`` and record it, e.g. the ``controller_diverged`` column.)
        """
        fix = f"the tuned settings (controllers.make({self.name!r}, env=env): preset 'standard')"
        self._warn_once(
            "diverged",
            f"controller {self.name!r}: the divergence guard stopped the adaptive filter after "
            f"{int(self._state.n[0])} samples (non-finite or too large weights or output); its weights "
            "are zeroed and it adds no force for the rest of the episode (no reduction). "
            f"Use {fix} or a smaller step_size / beta.",
        )

    def _lane_shared(self) -> tuple[Any, ...]:
        """The lanes share the env, the settings, the secondary path and what is derived from it."""
        self._ensure_path()  # identify once, for every lane
        return (
            *super()._lane_shared(),
            self.env_unwrapped,
            self.settings,
            self.secondary_path,
            self._sh0,
            self._harm,
            self._cfg,
        )

    @property
    def kernel_records(self) -> tuple:
        """``(config, state)``: the kernel's records (``controllers.kernel.run_updates(obs, *records)``)."""
        self._ensure_path()
        return self._cfg, self._state

    @property
    def weights(self) -> dict[str, np.ndarray]:
        """Current weights: ``broadband`` (J, R, L) and ``notch`` (J, orders, [sin, cos])."""
        return {"broadband": self._state.wb.copy(), "notch": self._state.wn.copy()}

    @property
    def info(self) -> dict[str, Any]:
        st = self._state
        return {
            "diverged": bool(st.diverged[0]),
            "samples": int(st.n[0]),
            "step_size_broadband": float(st.mu[0]),
            "step_size_notch": float(st.mu[1]),
            "secondary_path_length": int(st.sh.shape[2]),
            "notch_table_entries": self._nnz,
            "identification_cost": dict(self.prepared_cost),
            "online_modelling": self.online_modelling,
            "modelling_noise_rms_N": self.modelling_noise_rms,
            "modelling_error_energy": float(st.modelling_error[0]),
            "modelling_diverged": bool(st.model_diverged[0]),
            "modelling_harmonic": bool(self._cfg.modelling.harmonic),
        }

    @property
    def harmonic_matrix_model(self) -> np.ndarray:
        """The notch table (``NotchConfig.harmonic`` layout: orders, [sin, cos], K J orders 2) the notch reads now.

        Modelled online (``modelling_harmonic``) or over speed: the state's; else the identified one.
        """
        self._ensure_path()
        on = self._cfg.modelling.harmonic or self._cfg.path_schedule.on
        return (self._state.harmonic if on else self._cfg.notch.harmonic).copy()

    @property
    def secondary_path_model(self) -> np.ndarray:
        """The FIR model ``Sh`` (K, J, L) the filters use now (adapted online with ``online_modelling``)."""
        return self._state.sh.copy()

    def set_adaptation(self, on: bool) -> None:
        """Freeze (False) or resume (True) the weight updates."""
        self._state.adapt[0] = bool(on)

    # -- compiled closed loop ------------------------------------------------------------------
    def rollout_compiled(
        self,
        env,
        n_samples: int,
        first_obs: np.ndarray,
        *,
        inject: np.ndarray | None = None,
        record_states: bool = True,
    ) -> EpisodeRecord:
        """Whole episode in compiled code from the state ``env`` was just reset to.

        Same record as ``run_episode``'s predict loop (tested); the controller and the env's plant
        record (``GearVibrationEnv.compiled_plant``) advance together, so afterwards ``env``
        holds the final state, counters, observation, delay line and noise. A wrapper that
        changes a step is refused (:func:`controllers.evaluation.compiled_env`). ``inject``
        (n_samples, J), in action units, is added to the controller's actions (identification
        signals). ``record_states=False`` leaves ``states`` empty.
        """
        n = check_integer("n_samples", n_samples, 1, 10**9)
        base = compiled_env(env, n)
        if base is not self.env_unwrapped and (len(base.actuators) != self._J):
            raise ValueError("rollout_compiled: env does not match the controller's environment")
        self._ensure_path()
        t0 = time.perf_counter()
        plant = base.compiled_plant()
        first = np.asarray(first_obs, dtype=np.float32)
        if not np.array_equal(first, plant.obs):
            plant.obs[:] = first
        K = len(base.sensors)
        if inject is None:
            inj = np.zeros((0, self._J))
        else:
            inj = np.ascontiguousarray(inject, dtype=np.float64)
            if inj.shape != (n, self._J) or not np.all(np.isfinite(inj)):
                raise ValueError(f"inject must be finite with shape {(n, self._J)}, got {inj.shape}")
        if base.config.has_sensor_noise:  # one std, or one per sensor (broadcast over the columns)
            noise = base.np_random.normal(0.0, base.config.noise_std(), size=(n, K))
        else:
            noise = np.zeros((0, K))
        states = np.empty((n if record_states else 0, plant.x.shape[0]))
        phases = np.empty(n)
        observations = np.empty((n, K))
        forces = np.empty((n, self._J))
        n_done = closed_loop(
            plant, self._cfg, self._state, n, inj, noise, self._aux_noise.rows(n), states, phases, observations, forces
        )
        self._aux_noise.consume(n_done)
        self.diverged = bool(self._state.diverged[0])
        self._started = True
        return EpisodeRecord(
            states[:n_done],
            phases[:n_done],
            observations[:n_done],
            forces[:n_done],
            base.diverged,
            n,
            time.perf_counter() - t0,
            base.sample_time,
            base.system.samples_per_mesh,
        )


class VelocityFeedback(KernelController):
    r"""Collocated velocity (and displacement) feedback: the classical baseline.

    ``F_j = -(gain v_k + displacement_gain y_k)`` N, clipped to the force limit, with ``y_k`` the
    displacement sensor of the same name as actuator ``j`` and ``v_k = (y_k(n) - y_k(n-1)) / T``
    (backward difference, optionally through ``v <- a v + (1 - a) v_raw``, ``a =
    velocity_filter``). ``gain`` in N s/m (an active damper; the bearing's own damping is
    about 700 N s/m), ``displacement_gain`` in N/m. ``gain="auto"``: the stated rule of
    :mod:`controllers.gain_rule` (the measured sampled mass-line limit over ``gain_margin``).
    """

    name = "velocity-feedback"

    def __init__(
        self,
        env=None,
        gain: float | Sequence[float] | str = 3e4,
        displacement_gain: float | Sequence[float] = 0.0,
        velocity_filter: float = 0.0,
        force_unit: float | None = None,
        gain_margin: float | None = None,
    ) -> None:
        margin = {} if gain_margin is None else {"velocity_gain_margin": gain_margin}
        if (
            isinstance(gain, (int, float))
            and not isinstance(gain, bool)
            and gain == 0.0
            and not np.any(np.asarray(displacement_gain) != 0.0)
        ):
            raise ValueError("gain and displacement_gain are both 0: use the 'none' controller")
        super().__init__(
            env,
            velocity_gain=gain,
            displacement_gain=displacement_gain,
            velocity_filter=velocity_filter,
            force_unit=force_unit,
            **margin,
        )


class NoControl(KernelController):
    """Zero force (the uncontrolled reference)."""

    name = "none"

    def __init__(self, env=None, **kwargs: Any) -> None:
        if kwargs:
            raise ValueError(f"'none' takes no options besides env, got {sorted(kwargs)}")
        super().__init__(env)
