"""The ``GearVibration-v0`` Gymnasium environment; its sample step is :func:`gear_env.plant.plant_step`."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .actuators import actuator_model
from .checks import _real_array, action_array
from .config import ACTUATOR_NAMES, SENSOR_NAMES, EnvConfig, check_number, constructor_signature
from .dynamics import FORCE_NAMES, STATUS_OK, P
from .entries import PlantStepEntry
from .fixed_rate import switch_phases
from .instruments import SENSOR_CODES, SENSOR_TIME_POWER
from .plant import (
    CLOCK_DIVERGED,
    CLOCK_SAMPLE,
    CLOCK_STEP,
    OBS_BOUND,
    TIME_PERIODS,
    TIME_PHASE,
    TIME_S,
    TIME_SAMPLE,
    PlantState,
    plant_restart,
    starting_state,
    step_reward,
)
from .reward import REFERENCE_PERIODS, new_te_window, normalised_reward, uncontrolled_levels
from .schedule import SCHEDULE_NAMES, schedule_tables, set_operating_point
from .system import GearSystem

_step_reward = step_reward.py_func  # the one reward formula, as plain Python here (no dispatch per step)
_normalised_reward = normalised_reward  # reward "normalised": compiled (its loops cost more in Python than a dispatch)

__all__ = ["GearVibrationEnv", "EnvConfig", "ACTUATOR_NAMES", "SENSOR_NAMES", "starting_state", "PlantState"]


class GearVibrationEnv(gym.Env):
    r"""Active vibration control of a nonlinear spur gear pair with forces on the shaft bearings.

    ## Description

    The 8-degree-of-freedom bending-torsional model of a spur gear pair (motor, pinion,
    gear, load; pinion and gear translate in ``x`` and ``y`` on their bearings) of Gao et
    al., *New Multi-Channel VSMFxLMS Algorithm for Vibration Reduction of Gear Systems*,
    with time-varying mesh stiffness (two pairs / one pair, contact ratio 1.7002), backlash,
    tooth friction reversing at the pitch point, static transmission error excitation and
    shaft torsion (see :mod:`gear_env.dynamics`). The agent pushes on the bearings with actuators
    and must quiet the vibration its sensors measure. With the default parameters the uncontrolled
    gear is in period-1 motion at ``Omega = 0.52``, quasi-periodic at 1.05 and chaotic at 2.49.

    Sampling is tachometer-synchronous by default: ``samples_per_mesh`` control samples per
    mesh period, each of ``substeps`` RK4 steps. This is the choice of order-tracking vibration
    controllers: the plant is periodically forced, so the sampled system is exactly
    periodic, harmonic references are exact, and the stiffness switches sit on the step
    grid. The sample time is therefore ``1 / (samples_per_mesh * mesh_frequency)``: it follows
    the speed (``info["sample_time"]``). With ``sample_rate`` (Hz) the sample time is fixed at
    ``1 / sample_rate`` at any speed, as in most DSP controllers: ``substeps`` RK4 steps per
    sample, each split where a stiffness or friction switch falls inside it
    (:mod:`gear_env.fixed_rate`); the mesh-phase references stay exact.

    ## Non-stationary operation

    ``schedule = {name: [(time, value), ...]}``: piecewise-linear tables, in ``schedule_time``
    units (``"seconds"``, default, or ``"mesh_periods"``), of the speed (``excitation_frequency``),
    the load, the mesh and bearing stiffness factors and ``crack_depth`` (names, ranges and the
    refusals: :mod:`gear_env.schedule`), evaluated at the start of every sample and held over it;
    the mesh phase is the integral of the speed. A scheduled speed sets ``excitation_frequency`` to
    its time-0 value (the burn-in runs there) and is imposed by a drive (``speed_change="driven"``:
    its inertia torque enters the equations; a schedule beyond
    ``gear_env.schedule.MAX_INERTIA_TORQUE_RATIO`` rated drive torques is refused) or is a frequency
    ``"sweep"`` (no inertia torque). ``schedule_values()`` returns the current scheduled values.

    Tooth damage: ``crack_depth`` (0..0.9, constant or scheduled), a root crack in pinion tooth
    ``cracked_tooth`` as a fraction of the root half thickness (:mod:`gear_env.tooth_crack`): the
    mesh excitation repeats once per pinion revolution, with shaft-order sidebands.

    ## Action Space

    ``Box(-1, 1, (J,), float32)``: actuator force / ``force_limit``. Values outside
    ``[-1, 1]`` act exactly like the bound. The default limit, 5 kN per actuator, is a
    standard multilayer piezo-stack size for active bearing supports: 2.5 times the mean
    mesh force, and enough for collocated velocity feedback's 1-4 kN RMS. Default ``J = 2``:

    | Num | Meaning                                     | Unit            | Min | Max |
    |-----|---------------------------------------------|-----------------|-----|-----|
    | 0   | y-force on the driving-gear (pinion) bearing | ``force_limit`` N | -1  | 1   |
    | 1   | y-force on the driven-gear bearing           | ``force_limit`` N | -1  | 1   |

    ``actuators`` may list any of ``"x1", "y1", "x2", "y2"``. An action is any array or
    (nested) sequence of real numbers of this shape; None, strings, bools, complex and object
    values raise ``TypeError``, a wrong shape or a NaN/inf ``ValueError``. A refused action, like
    refused ``reset`` options, leaves the environment (and ``np_random``) exactly as it was.

    ## Observation Space

    ``Box(float32)`` of ``K + 2H`` values (``+ 1`` with ``observe_speed``): ``K`` sensor signals in
    the paper's dimensionless units, then the mesh-phase references. Default ``K = 2, H = 3``:

    | Num        | Meaning                                          | Unit        | Min   | Max  |
    |------------|--------------------------------------------------|-------------|-------|------|
    | 0          | ``y1``: pinion bearing displacement about its loaded rest position | ``b_c`` | -1000 | 1000 |
    | 1          | ``y2``: gear bearing displacement                | ``b_c``     | -1000 | 1000 |
    | K + 2(h-1) | ``sin(h phi)``, ``phi`` = mesh phase, h = 1..H   | -           | -1    | 1    |
    | K + 2h - 1 | ``cos(h phi)``                                   | -           | -1    | 1    |
    | K + 2H     | ``Omega`` now (only with ``observe_speed``: a tachometer) | -  | -10   | 10   |

    Sensors: ``"x1", "y1", "x2", "y2"`` (displacement, unit ``b_c``), ``"vx1"``...
    (velocity, ``b_c omega_n``), ``"ax1"``... (acceleration, ``b_c omega_n^2``), ``"te"``
    (dynamic transmission error minus its static value, ``b_c``), and with a housing
    ``"ahx1", "ahy1", "ahx2", "ahy2"`` (housing acceleration at bearing 1 / 2 in x / y, ``b_c
    omega_n^2``). ``b_c`` = ``params.displacement_scale`` (1 um by default). Sensor values are
    clipped to +-1000. The shaft sensors are probes mounted on the housing: they read the shaft
    relative to its bearing seat (on rigid ground, its own motion).

    ## Housing

    ``housing=None`` (default): the bearings stand on rigid ground, the paper's rig. ``"flexible"``
    (or a mapping of :class:`~gear_env.support.HousingParams` fields): a rigid gearbox housing on a
    mount under each bearing, each actuator pushing between its shaft and the housing; the state
    gets the housing's 6 entries (``docs/housing.md``).

    ## Rewards

    ``reward="normalised"`` (default): the benchmark's objective, the bearing vibration over its
    uncontrolled level, a penalty on transmission error above its uncontrolled level and a
    force cost, weighted by ``normalised_reward_weights``; the uncontrolled gear scores about
    -1 per step at every frequency, a controller that halves the vibration about -0.25, and
    forces that raise the transmission error far above its uncontrolled level (random actions)
    much less (:mod:`gear_env.reward`; the uncontrolled reference runs once per env, at its
    first reset). ``reward="sensor"``: ``r = -w_e * mean_k(e_k^2) - w_u * mean_j(a_j^2)`` with
    ``e_k`` the (noisy) sensor signals in dimensionless units and ``a_j`` the clipped actions;
    ``(w_e, w_u) = reward_weights`` (its uncontrolled level differs from frequency to frequency).

    ## Starting State

    The uncontrolled motion after ``burn_in_periods`` (default 1500) mesh periods from the
    static equilibrium under the mean load, so the gear sits on its attractor; it is
    computed once per parameter set and frequency and cached. ``reset(seed=...)`` then adds
    a displacement perturbation of standard deviation ``initial_perturbation`` x static
    deflection to ``y1, y2`` drawn from ``np_random``: deterministic given frequency,
    parameters and seed. With ``burn_in_jitter_periods = P > 0`` it first runs a seeded number
    of further uncontrolled samples, drawn uniformly from ``[0, P * samples_per_mesh)`` with
    ``np_random``, so that the seed picks where on the attractor the episode starts (not with
    the ``initial_state`` option). ``P = 0`` (the default) draws nothing.

    ## Episode End

    ``terminated`` when the response leaves the physical range (any bearing displacement
    or the transmission error above 0.5 mm, or a non-finite state); then
    ``info["diverged"] = True`` and the observation's sensor part is 0. ``truncated`` by
    the ``TimeLimit`` of ``gym.make`` (``max_episode_steps`` = 1000 = 50 mesh periods by default, the
    episode length RL libraries log at; the benchmark's episodes are 400 mesh periods, set by
    their own spec, ``gear_bench.episodes``).

    ## Info

    ``mesh_phase`` (mesh periods, 0..1), ``transmission_error`` (m, dynamic ``Y``),
    ``forces`` (applied, N: the clipped, delayed command through the actuator model; zero
    after ``reset``), ``sensors`` (SI, of this sample,
    also on the sample that diverges), ``diverged``, ``sample_time`` (s, of the last sample; after
    ``reset`` of the first), ``time`` (s since the episode start), ``mesh_periods`` (cumulative
    mesh phase since the episode start), ``excitation_frequency`` (the current ``Omega``),
    ``mount_force`` (N, ``[x1, y1, x2, y2]``: the force into the ground at each bearing: through its
    bearing and actuator on rigid ground, ``k_b f_bm(y) + c_b y' - u``, through the mount under it
    with the housing) and ``housing_acceleration`` (m/s^2, the housing at the bearings, same order;
    0 on rigid ground).

    ## State

    The environment's state is one record, ``env.plant`` (:class:`gear_env.plant.PlantState`:
    the SI state, counters, delay line, noise, forces, sensors, observation), advanced by the
    compiled :func:`gear_env.plant.plant_step`. ``step`` calls it (through its C entry,
    :class:`gear_env.entries.PlantStepEntry`: no per-call type dispatch), and the controllers' compiled
    closed loop, which borrows the record, runs the same step (``plant_sample``); ``state``, ``step_count``,
    ``sample_index`` and ``diverged`` read it.

    ## Arguments

    Keyword settings (the fields of :class:`gear_env.config.EnvConfig`, which holds the one list of
    defaults and validations; its docstring lists them), or ``GearVibrationEnv(config)`` with an
    ``EnvConfig`` (or its ``to_dict()`` form), plus ``render_mode`` (None or ``"rgb_array"``).

    ## Example

    >>> import gymnasium as gym
    >>> import gear_env
    >>> env = gym.make("GearVibration-v0", excitation_frequency=0.52)
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, obs.dtype
    ((8,), dtype('float32'))
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    >>> sorted(info)  # doctest: +NORMALIZE_WHITESPACE
    ['diverged', 'excitation_frequency', 'forces', 'housing_acceleration', 'mesh_periods',
     'mesh_phase', 'mount_force', 'sample_time', 'sensors', 'time', 'transmission_error']

    ## Rendering

    ``render_mode="rgb_array"``: the gear pair with its bearing displacements drawn enlarged
    (``gear_env.render.DISPLACEMENT_MAGNIFICATION`` times) and the actuator forces as red
    arrows, with scale bars for both, beside the last 400 samples of the sensor signals.

    ## Actuator dynamics

    By default the force acts in full in the same sample (any bandwidth). ``actuator_bandwidth``
    (Hz) puts a first-order lag (``actuator_order = 1``) or a critically damped second-order
    lag (2) between the delayed, clipped command and the force, ``actuator_slew_rate`` (N/s)
    limits its rate; both are exact per sample (:mod:`gear_env.actuators`, whose
    ``PIEZO_ACTUATOR`` holds the settings of a 5 kN piezo stack on a linear amplifier, with
    their source). The reward's effort term is then the mean square of the applied force /
    ``force_limit``.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, config: EnvConfig | None = None, *, render_mode: str | None = None, **settings: Any) -> None:
        if config is None:
            config = EnvConfig.from_kwargs(**settings)
        elif isinstance(config, dict):  # EnvConfig.to_dict()'s form, as EnvSpec.to_json() writes it
            config = EnvConfig.from_dict(config)
            config = config.replace(**settings) if settings else config
        elif not isinstance(config, EnvConfig):
            raise ValueError(f"config must be an EnvConfig (or its to_dict() form), got {type(config).__name__}")
        elif settings:
            config = config.replace(**settings)
        self.config = config
        params = config.params
        self.system = GearSystem(
            params, config.excitation_frequency, config.samples_per_mesh, config.substeps, housing=config.housing
        )
        self.params = params
        self.excitation_frequency = config.excitation_frequency
        self.actuators = config.actuators
        self.sensors = config.sensors
        self.force_limit = config.force_limit
        self.sensor_noise = config.sensor_noise
        self._noisy, self._noise_std = config.has_sensor_noise, config.noise_std()  # one std, or one per sensor
        self.initial_perturbation = config.initial_perturbation
        self.actuator_delay = config.actuator_delay
        self.harmonics = config.harmonics
        self.burn_in_periods = config.burn_in_periods
        self.reward_weights = config.reward_weights
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r} is invalid: use None or 'rgb_array'")
        self.render_mode = render_mode

        n_act, n_sens = len(self.actuators), len(self.sensors)
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), dtype=np.float32)
        speed = [10.0] if config.observe_speed else []  # Omega <= 10 (EnvConfig)
        high = np.concatenate([np.full(n_sens, OBS_BOUND), np.ones(2 * self.harmonics), speed]).astype(np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)

        act_idx = [FORCE_NAMES.index("u_" + a) for a in self.actuators]
        codes = np.array([SENSOR_CODES[s] for s in self.sensors], dtype=np.int64)
        wn, bc = params.natural_frequency, params.displacement_scale
        scale = np.array([bc * wn ** int(SENSOR_TIME_POWER[c]) for c in codes])
        # the plant state record: lent to the controllers' compiled closed loop as ``env.plant``
        p0, zero = self._operating_point()
        self.plant = PlantState.build(
            p0, self.system.grid, self.system.substeps, act_idx, self.force_limit, codes, zero, scale,
            self.harmonics, self.actuator_delay, actuator_model(config), **self._timing(),
        )  # fmt: skip
        self._step_entry: PlantStepEntry | None = None  # the step's C entry on self.plant, made on the first step
        self._history: list[np.ndarray] = []
        self._renderer = None
        self.reset_count = 0  # resets so far: a controller bound to this env resets with it (controllers.base)
        self._reward_levels: np.ndarray | None = None  # reward "normalised": uncontrolled levels
        self._te_window: np.ndarray | None = None  # ... and the moving mean of the TE (None: reward "sensor")
        self._normalised_weights = np.array(config.normalised_reward_weights, dtype=np.float64)  # fast dispatch

    def _operating_point(self) -> tuple[np.ndarray, np.ndarray]:
        """The nominal kernel vector (with the crack) and the sensors' zero; ``system.p`` gets the time-0 values."""
        cfg, system = self.config, self.system
        p0 = system.p.copy()
        p0[P.crack] = cfg.crack_depth
        p0[P.cracked_tooth] = float(cfg.cracked_tooth)
        p0[P.driven_speed] = 1.0 if cfg.speed_change == "driven" else 0.0
        system.p[:] = p0
        zero = np.concatenate(
            [system.bearing_equilibrium(), [cfg.params.mesh.half_backlash + cfg.params.static_deflection]]
        )
        tables = schedule_tables(cfg.schedule)
        set_operating_point(p0, self._values0(), tables[2], system.p, zero)  # the burn-in runs at time 0
        return p0, zero

    def _values0(self) -> np.ndarray:
        return np.array(list(self.config.schedule_values(0.0).values()))

    def _timing(self) -> dict[str, Any]:
        cfg = self.config
        return {
            "rate": cfg.sample_rate,
            "switches": switch_phases(self.system.p),
            "tables": schedule_tables(cfg.schedule),
            "seconds": cfg.schedule_time == "seconds",
            "values": self._values0(),
            "speed": cfg.observe_speed,
        }

    # -- read-only facts ---------------------------------------------------------------------
    @property
    def sample_time(self) -> float:
        """Control sample time (s) at the schedule's time 0 (``info["sample_time"]``: of the last sample)."""
        rate = self.config.sample_rate
        return self.system.sample_time if rate is None else 1.0 / rate

    @property
    def mesh_frequency(self) -> float:
        """Mesh frequency (Hz) at the schedule's time 0."""
        return 1.0 / self.system.mesh_period

    @property
    def natural_frequency(self) -> float:
        """``omega_n`` (rad/s), the unit of dimensionless time."""
        return self.params.natural_frequency

    @property
    def mesh_phase(self) -> float:
        """Current mesh phase in mesh periods (0..1)."""
        return float(self.plant.timing[TIME_PHASE])

    def schedule_values(self) -> dict[str, float]:
        """The current value of every scheduled name (empty without a schedule)."""
        scheduled = {name for name, _ in self.config.schedule or ()}
        return {n: float(v) for n, v in zip(SCHEDULE_NAMES, self.plant.sched_now, strict=True) if n in scheduled}

    # -- the state, held by the plant record ``self.plant`` (see :mod:`gear_env.plant`) ------------
    @property
    def state(self) -> np.ndarray:
        """The SI plant state (16 values, 22 with the housing; the plant record's array: writes change the plant)."""
        return self.plant.x

    @property
    def step_count(self) -> int:
        """Global RK4 step counter (on the phase grid it gives the mesh phase; fixed rate: ``substeps`` per sample)."""
        return int(self.plant.clock[CLOCK_STEP])

    @property
    def sample_index(self) -> int:
        """Control samples since ``reset``."""
        return int(self.plant.clock[CLOCK_SAMPLE])

    @property
    def diverged(self) -> bool:
        """True once the response left the physical range (the episode has ended)."""
        return bool(self.plant.clock[CLOCK_DIVERGED])

    @property
    def observation(self) -> np.ndarray:
        """A copy of the current observation."""
        return self.plant.obs.copy()

    @property
    def reward_levels(self) -> np.ndarray | None:
        """A copy of the normalised reward's uncontrolled levels (:func:`gear_env.reward.reference_levels`) or None."""
        return None if self._reward_levels is None else self._reward_levels.copy()

    # -- Gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        x, step, pert = self._start(options)  # checks the options before anything changes
        super().reset(seed=seed)
        self.reset_count += 1
        jitter = self.config.burn_in_jitter_periods * self.system.samples_per_mesh
        if jitter and not (options and "initial_state" in options):
            x, step = self._jitter(x, step, int(self.np_random.integers(jitter)))
        if pert > 0.0:
            x[[2, 5]] += self.np_random.normal(0.0, pert * self.params.static_deflection, size=2)
        plant = self.plant
        if self.config.reward == "normalised":
            self._start_reward()
        plant.x[:] = x
        self._history = []
        # first observation: measure without advancing (a fresh noise draw, like every step)
        if self._noisy:
            plant.noise[:] = self.np_random.normal(0.0, self._noise_std, size=plant.noise.shape[0])
        plant_restart(plant, step)
        return plant.obs.copy(), self._info()

    def _start_reward(self) -> None:
        """The normalised reward's levels (once per env, from the standard start) and a fresh TE window."""
        if self._reward_levels is None:
            x, step = starting_state(self.system, self.burn_in_periods)
            self._reward_levels = uncontrolled_levels(self.plant, x, step, REFERENCE_PERIODS)
        self._te_window = new_te_window(self.config.samples_per_mesh)

    def _start(self, options: dict | None) -> tuple[np.ndarray, int, float]:
        """The reset's ``(state, step counter, perturbation)`` from checked ``options``."""
        options = {} if options is None else options
        if not isinstance(options, dict):
            raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
        unknown = set(options) - {"initial_state", "initial_perturbation"}
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {sorted(unknown)}: "
                "allowed are 'initial_state' (16 SI values) and 'initial_perturbation'"
            )
        pert = self.initial_perturbation
        if "initial_perturbation" in options:
            pert = check_number("initial_perturbation", options["initial_perturbation"], 0.0, 10.0)
        if "initial_state" in options:
            return _real_array("initial_state", options["initial_state"], (self.system.n_state,)), 0, pert
        return *starting_state(self.system, self.burn_in_periods), pert

    def _jitter(self, x: np.ndarray, step: int, n: int) -> tuple[np.ndarray, int]:
        """``n`` more uncontrolled samples after the burn-in (``burn_in_jitter_periods``)."""
        if n == 0:
            return x, step
        x, _, step, status = self.system.run(x, n, step, record=False)
        if status != STATUS_OK:
            raise RuntimeError(f"uncontrolled motion diverged during the burn-in jitter at Omega={self.system.omega}")
        return x, step

    def step(self, action):
        plant = self.plant
        a = action_array("action", action, self.action_space.shape)  # float64, contiguous: one compiled specialisation
        if plant.clock[CLOCK_DIVERGED]:
            raise RuntimeError("the episode has ended (the response diverged): call reset()")
        if self._noisy:
            plant.noise[:] = self.np_random.normal(0.0, self._noise_std, size=plant.noise.shape[0])
        entry = self._step_entry
        if entry is None or entry.plant is not plant:  # a new record (the batched env lends rows): a new table
            entry = self._step_entry = PlantStepEntry(plant, a.shape[0])
        div, mse, effort = entry(a)
        if self._te_window is None:
            reward = _step_reward(div, mse, effort, *self.reward_weights)
        else:
            w = self._normalised_weights
            reward = _normalised_reward(plant.obs, plant.te[0], self._reward_levels, self._te_window, w, effort, div)
        if self.render_mode is not None:
            self._history.append(plant.obs[: len(self.sensors)].copy())
            del self._history[:-400]
        return plant.obs.copy(), float(reward), bool(div), False, self._info()

    def _info(self) -> dict[str, Any]:
        plant = self.plant
        t = plant.timing.tolist()  # one conversion for four floats
        return {
            "mesh_phase": t[TIME_PHASE],
            "transmission_error": float(plant.te[0]),
            "forces": plant.u4[plant.act_idx],  # fancy indexing: a copy
            "sensors": plant.sensors.copy(),
            "diverged": bool(plant.clock[CLOCK_DIVERGED]),
            "sample_time": t[TIME_SAMPLE],
            "time": t[TIME_S],
            "mesh_periods": t[TIME_PERIODS],
            "excitation_frequency": float(plant.sched_now[0]),
            "mount_force": plant.mount.copy(),
            "housing_acceleration": plant.housing_acc.copy(),
        }

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from .render import render_frame

        if self._renderer is None:
            from .render import Renderer

            self._renderer = Renderer(self)
        return render_frame(self._renderer, self)

    def compiled_plant(self) -> PlantState:
        """The plant record that a compiled loop advances in place, one :meth:`step` at a time.

        :func:`gear_env.plant.plant_sample` on it is the step :meth:`step` runs, without the Python
        around it (the action check, the sensor noise draw, the reward, the info): the record is
        the env's state itself, not a copy, so after the loop the env holds the final state,
        counters, observation, delay line and noise. A loop that adds sensor noise draws it from
        ``np_random`` as :meth:`step` does. Raises ``RuntimeError`` once the response has diverged,
        as :meth:`step` does.
        """
        if self.plant.clock[CLOCK_DIVERGED]:
            raise RuntimeError("the episode has ended (the response diverged): call reset()")
        return self.plant

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_renderer"] = None
        d["_step_entry"] = None  # raw addresses of this process's arrays
        return d


# the keyword settings are the fields of EnvConfig (one list of defaults): show them to help()/inspect
GearVibrationEnv.__init__.__signature__ = constructor_signature()
