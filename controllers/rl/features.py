"""Observation and action design of the RL baseline (pure numpy, no torch).

The raw ``GearVibration-v0`` observation is ``[e_1..e_K, sin(phi), cos(phi), ...]``: the
current sensor signals (unit ``b_c``) and the mesh-phase references. A policy that cancels a
periodic vibration needs the mesh phase (a period-1 steady state is cancelled by a force
that is a fixed function of ``phi``, i.e. linear in ``sin/cos(h phi)``) and a short error
history (the sensor signal alone does not say where the bearing is going). The feature
vector built by :class:`FeatureBuilder` is therefore::

    [sin(h phi), cos(h phi) for h = 1..H,                        (2H)
     e_k(n - l) / error_scale for l = 0..L-1, k = 1..K,           (K L, clipped to +-error_clip)
     a_j(n - m) for m = 1..M, j = 1..J,                           (J M, the policy's own actions)
     Re, Im of e_k's tracked line at order o = 1..O, k tracked     (2 K' O, with ``line_orders`` O)
     (Omega - 1.5) / 1.1]                                          (1, with ``speed``: the tachometer)

The tracked lines (:mod:`controllers.rl.lines`) are each sensor's mesh-order lines, demodulated at the
mesh phase and low-passed over ``line_periods`` mesh periods, then re-modulated: a memory that holds the
error's phasors, so that a linear policy on them is a narrowband feedback at the mesh orders. They are of
the ``line_sensors`` (default: every sensor; the builder then needs the env's sensor names), divided by
``line_scale`` (default ``error_scale``) and clipped to ``error_clip``, and banded like the references when
there are bands (``2 K' O B`` values, band-major).

With ``speed_bands = (c_1..c_B)`` (needs ``speed``) the references are banded instead: the 2H of
each band ``b`` times ``w_b = exp(-((Omega - c_b) / speed_band_width)^2 / 2)`` (2HB values), so a
policy LINEAR in the features holds a harmonic feedforward of its own at each band's speed.

With ``speed`` the env must observe the speed (``observe_speed``: the raw observation's last
entry is the current ``Omega``); the feature maps the benchmark's range 0.4-2.6 to about +-1.

``phi`` is recovered from the first reference pair of the raw observation
(``atan2(sin phi, cos phi)``), so ``H`` may exceed the env's ``harmonics``.

:class:`FeatureBuilder` is the one implementation: the training wrapper
(:class:`gear_train.envs.GearFeatureWrapper`) and the deployed policy
(:class:`controllers.rl.policy.RLController`, which is called with RAW env observations) both use
it, with the configuration stored beside the model, so the observation pipeline at evaluation is
the one the policy was trained on.

Actions: the policy's action ``a`` in ``[-1, 1]^J`` is sent to the env as
``clip(action_scale * a + b, -1, 1)`` (``action_scale <= 1``: a smaller force range makes the
exploration noise match the forces that cancellation needs; at ``Omega = 0.52`` an amplitude of
about 0.2 ``force_limit`` cancels the first mesh harmonic). ``b`` is zero unless
``velocity_gain > 0``: then the policy is a residual on top of collocated velocity feedback,
``b_j = -velocity_gain (y_j(n) - y_j(n-1)) / T / force_limit`` (:class:`VelocityBase`, the
force of :class:`controllers.adaptive.VelocityFeedback` with that gain), so a policy whose
output is zero is velocity feedback exactly. ``y_j`` is actuator ``j``'s feedback sensor:
``feedback_sensors`` (one per actuator), by default the sensor named as the actuator (the shaft
probe at it; on the realistic rig ``y1, y2``, behind the housing accelerometers ``ahy1, ahy2``).

``reward_sensors`` (training only, :class:`gear_train.envs.SensorSubsetReward`): the sensors whose
vibration the training reward averages, by default every sensor (the env's own reward); on the
realistic rig the housing accelerometers.

The training reward and the training envs (one frequency drawn per episode, the evaluation
episodes) are in :mod:`gear_train.envs`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
from gymnasium import spaces

from gear_env.config import check_integer, check_number
from gear_env.params import reject_unknown

from .lines import LineTracker
from .speed import VelocityBase, speed_changes, tachometer

__all__ = [
    "FeatureConfig",
    "FeatureBuilder",
    "VelocityBase",
    "SPEED_CENTRE",
    "SPEED_HALF_RANGE",
    "band_weights",
    "band_indices",
    "band_columns",
    "line_columns",
    "line_scale",
    "line_sensor_index",
    "env_action",
    "speed_changes",
    "tachometer",
]

SPEED_CENTRE, SPEED_HALF_RANGE = 1.5, 1.1  # the speed feature (Omega - 1.5) / 1.1: about +-1 over 0.4-2.6


@dataclass(frozen=True)
class FeatureConfig:
    """How raw env observations become policy features, and how actions / rewards are scaled."""

    harmonics: int = 3  # H, phase references sin/cos(h phi), h = 1..H
    error_history: int = 4  # L, past sensor samples including the current one
    action_history: int = 1  # M, previous policy actions in the features
    error_scale: float = 2.0  # sensor signals are divided by this (b_c units)
    error_clip: float = 10.0  # scaled sensor features are clipped to +-error_clip
    action_scale: float = 0.5  # env action = action_scale * policy action
    reward_scale: float = 1.0
    effort_weight: float = 0.0  # penalty on mean(policy action^2), before reward_scale
    reward_clip: float = 100.0  # training reward clipped below at -reward_clip
    speed: bool = False  # the tachometer's Omega as a feature (the env must have observe_speed)
    velocity_gain: Any = 0.0  # N s/m, or [[Omega, gain], ...] (interpolated): > 0 = a residual on velocity feedback
    speed_bands: Any = ()  # Omega centres c_b: the references times each band's weight (module docstring)
    speed_band_width: float = 0.05  # the bands' standard deviation in Omega
    feedback_sensors: Any = None  # the base's sensor per actuator (None: the sensors named as the actuators)
    reward_sensors: Any = None  # the sensors the training reward's vibration term averages (None: every sensor)
    line_orders: int = 0  # O, tracked lines at mesh orders 1..O (0: none; module docstring)
    line_periods: float = 4.0  # the tracked lines' low-pass time constant, mesh periods
    line_sensors: Any = None  # the sensors whose lines are tracked (None: every sensor)
    line_scale: Any = None  # the tracked lines are divided by this (None: error_scale)

    def __post_init__(self) -> None:
        for name in ("harmonics", "error_history", "action_history"):
            check_integer(name, getattr(self, name), 0, 1000)
        check_integer("line_orders", self.line_orders, 0, 20)
        for name in ("feedback_sensors", "reward_sensors", "line_sensors"):
            object.__setattr__(self, name, _sensor_names(name, getattr(self, name)))
        if self.line_scale is not None:
            object.__setattr__(self, "line_scale", float(check_number("line_scale", self.line_scale, 1e-12, 1e12)))
        if not isinstance(self.speed, bool):
            raise ValueError(f"speed = {self.speed!r} is invalid: use true or false")
        object.__setattr__(self, "velocity_gain", _gain_table(self.velocity_gain))
        bands = self.speed_bands
        if not isinstance(bands, (list, tuple)) or any(isinstance(c, bool) for c in bands):
            raise ValueError(f"speed_bands = {bands!r} is invalid: give a list of speeds Omega")
        object.__setattr__(self, "speed_bands", tuple(check_number("speed_bands", c, 0.0, 1e3) for c in bands))
        if self.speed_bands and not (self.speed and self.harmonics):
            raise ValueError("speed_bands needs speed = true (the tachometer) and harmonics >= 1")

        for name, lo, hi in (
            ("error_scale", 1e-9, 1e9),
            ("error_clip", 1e-9, 1e9),
            ("action_scale", 1e-6, 1.0),
            ("reward_scale", 1e-9, 1e9),
            ("effort_weight", 0.0, 1e9),
            ("reward_clip", 1e-9, 1e12),
            ("speed_band_width", 1e-6, 1e3),
            ("line_periods", 0.5, 1e4),
        ):
            check_number(name, getattr(self, name), lo, hi)
        if self.harmonics + self.error_history + self.line_orders == 0:
            raise ValueError("harmonics, error_history and line_orders are all 0: the policy would see nothing")

    def gain_at(self, speed):
        """The velocity-feedback gain (N s/m) at ``speed`` (``velocity_gain`` interpolated, constant outside).

        A float for a scalar ``speed``; an array of the same shape for an array (the batched rows).
        """
        g = self.velocity_gain
        if isinstance(g, float):
            return np.full(np.shape(speed), g) if np.ndim(speed) else g
        gain = np.interp(speed, [p[0] for p in g], [p[1] for p in g])
        return gain if np.ndim(speed) else float(gain)

    @property
    def residual(self) -> bool:
        """True when the policy acts on top of velocity feedback."""
        g = self.velocity_gain
        return (g if isinstance(g, float) else max(p[1] for p in g)) > 0.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["speed_bands"] = list(self.speed_bands)
        for name in ("feedback_sensors", "reward_sensors", "line_sensors"):
            if d[name] is not None:
                d[name] = list(d[name])
        if not isinstance(self.velocity_gain, float):
            d["velocity_gain"] = [list(p) for p in self.velocity_gain]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FeatureConfig:
        if not isinstance(d, dict):
            raise ValueError(f"the feature options must be a mapping, got {type(d).__name__} {d!r}")
        reject_unknown(d, {f.name for f in fields(cls)}, "feature option(s)")
        return cls(**d)


def _sensor_names(name: str, v) -> tuple[str, ...] | None:
    """A list of distinct sensor names checked (None stays None: the option's default)."""
    if v is None:
        return None
    if not isinstance(v, (list, tuple)) or not v or not all(isinstance(n, str) and n for n in v):
        raise ValueError(f"{name} = {v!r} is invalid: give a non-empty list of sensor names, or null")
    if len(set(v)) != len(v):
        raise ValueError(f"{name} = {v!r} is invalid: a sensor is named twice")
    return tuple(v)


def _gain_table(v) -> float | tuple[tuple[float, float], ...]:
    """``velocity_gain`` checked: a gain >= 0, or ``[[Omega, gain], ...]`` with increasing Omega."""
    if isinstance(v, (list, tuple)):
        if not v or not all(isinstance(p, (list, tuple)) and len(p) == 2 for p in v):
            raise ValueError(f"velocity_gain = {v!r} is invalid: give a gain or [[Omega, gain], ...]")
        table = tuple((check_number("Omega", p[0], 0.0, 1e3), check_number("velocity_gain", p[1], 0.0, 1e9)) for p in v)
        if any(b[0] <= a[0] for a, b in zip(table, table[1:], strict=False)):
            raise ValueError(f"velocity_gain = {v!r}: the speeds must increase")
        return table
    return float(check_number("velocity_gain", v, 0.0, 1e9))


class FeatureBuilder:
    """Stateful map from raw env observations (and own past actions) to policy features.

    >>> fb = FeatureBuilder(FeatureConfig(harmonics=2, error_history=2, action_history=1),
    ...                     n_sensors=1, n_actions=1)
    >>> fb.n_features
    7
    >>> raw = np.array([2.0, 0.0, 1.0], dtype=np.float32)  # e = 2 b_c, phi = 0
    >>> fb.reset(raw).tolist()
    [0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0]
    """

    def __init__(self, config: FeatureConfig, n_sensors: int, n_actions: int, sensor_names=None) -> None:
        if not isinstance(config, FeatureConfig):
            raise ValueError(f"config must be a FeatureConfig, got {type(config).__name__}")
        if n_sensors < 1 or n_actions < 1:
            raise ValueError(f"n_sensors = {n_sensors}, n_actions = {n_actions}: both must be >= 1")
        self.config = config
        self.n_sensors = int(n_sensors)
        self.n_actions = int(n_actions)
        c = config
        self.line_index = line_sensor_index(c, self.n_sensors, sensor_names)
        self.n_references = 2 * c.harmonics * max(1, len(c.speed_bands))
        self.n_lines = 2 * self.line_index.size * c.line_orders * max(1, len(c.speed_bands))
        self.n_features = (
            self.n_references
            + self.n_sensors * c.error_history
            + self.n_actions * c.action_history
            + self.n_lines
            + int(c.speed)
        )
        self.lines = LineTracker(1, self.line_index.size, c.line_orders, c.line_periods)
        self._h = np.arange(1, c.harmonics + 1, dtype=np.float64)
        self._errors = np.zeros((c.error_history, self.n_sensors))
        self._actions = np.zeros((c.action_history, self.n_actions))
        self.sensors = np.zeros((2, self.n_sensors))  # raw sensor values at n and n - 1
        self.speed: float | None = None  # the tachometer's reading given to reset (None: the raw's last entry)

    @property
    def raw_size(self) -> int:
        """Smallest raw observation: K sensor values, the first reference pair (and the speed)."""
        return self.n_sensors + 2 + int(self.config.speed and self.speed is None)

    def _check(self, raw: np.ndarray) -> np.ndarray:
        raw = np.asarray(raw, dtype=np.float64)
        if raw.ndim != 1 or raw.shape[0] < self.raw_size:
            speed = ", ..., the speed" if self.config.speed and self.speed is None else ""
            raise ValueError(
                f"raw observation must be 1-D with >= {self.raw_size} values "
                f"(K = {self.n_sensors} sensors, then sin(phi), cos(phi){speed}); got shape {raw.shape}"
            )
        return raw

    def reset(self, raw_obs: np.ndarray, speed: float | None = None) -> np.ndarray:
        """Clear the histories (filled with the first observation's errors, zero actions).

        ``speed``: the tachometer's Omega when the env does not observe it (else the raw
        observation's last entry is read).
        """
        self.speed = speed
        raw = self._check(raw_obs)
        self._errors[:] = self._scaled_errors(raw)
        self._actions[:] = 0.0
        self.sensors[:] = raw[: self.n_sensors]
        self.lines.reset()
        self._track(raw)
        return self._features(raw)

    def step(self, raw_obs: np.ndarray, last_action: np.ndarray, speed: float | None = None) -> np.ndarray:
        """Features after the policy's action ``last_action`` led to ``raw_obs``.

        ``speed``: the tachometer's Omega now, when it changes (None: the one given to ``reset``).
        """
        if speed is not None:
            self.speed = float(speed)
        raw = self._check(raw_obs)
        self.sensors[1] = self.sensors[0]
        self.sensors[0] = raw[: self.n_sensors]
        if self._errors.shape[0]:
            self._errors[1:] = self._errors[:-1]
            self._errors[0] = self._scaled_errors(raw)
        if self._actions.shape[0]:
            a = np.asarray(last_action, dtype=np.float64).reshape(-1)
            if a.shape[0] != self.n_actions:
                raise ValueError(f"last_action must have {self.n_actions} values, got {a.shape[0]}")
            self._actions[1:] = self._actions[:-1]
            self._actions[0] = np.clip(a, -1.0, 1.0)
        self._track(raw)
        return self._features(raw)

    def _scaled_errors(self, raw: np.ndarray) -> np.ndarray:
        c = self.config
        return np.clip(raw[: self.n_sensors] / c.error_scale, -c.error_clip, c.error_clip)

    def _phase(self, raw: np.ndarray) -> float:
        return math.atan2(raw[self.n_sensors], raw[self.n_sensors + 1])

    def _track(self, raw: np.ndarray) -> None:
        if self.config.line_orders:
            e = raw[None, self.line_index] / line_scale(self.config)
            self.lines.update(e, np.array([self._phase(raw)]))

    def _features(self, raw: np.ndarray) -> np.ndarray:
        phi = self._phase(raw)
        out = np.empty(self.n_features, dtype=np.float32)
        nh, c = self.n_references, self.config
        omega = raw[-1] if self.speed is None else self.speed
        refs = np.empty(2 * c.harmonics)
        refs[0::2], refs[1::2] = np.sin(self._h * phi), np.cos(self._h * phi)
        out[0:nh] = np.outer(band_weights(c, omega), refs).reshape(-1) if c.speed_bands else refs
        ne = self._errors.size
        out[nh : nh + ne] = self._errors.reshape(-1)
        na = self._actions.size
        out[nh + ne : nh + ne + na] = self._actions.reshape(-1)
        if c.line_orders:
            lines = np.clip(self.lines.features(np.array([phi]))[0], -c.error_clip, c.error_clip)
            if c.speed_bands:
                lines = np.outer(band_weights(c, omega), lines).reshape(-1)
            out[nh + ne + na : nh + ne + na + self.n_lines] = lines
        if c.speed:
            out[-1] = (omega - SPEED_CENTRE) / SPEED_HALF_RANGE
        return out

    def observation_space(self) -> spaces.Box:
        c = self.config
        high = np.concatenate(
            [
                np.ones(self.n_references),
                np.full(self.n_sensors * c.error_history, c.error_clip),
                np.ones(self.n_actions * c.action_history),
                np.full(self.n_lines, c.error_clip),
                np.full(int(c.speed), 10.0),
            ]
        ).astype(np.float32)
        return spaces.Box(-high, high, dtype=np.float32)


def band_weights(config: FeatureConfig, omega):
    """The speed bands' weights ``exp(-((Omega - c_b) / width)^2 / 2)`` (shape ``(..., B)`` of ``omega``'s)."""
    x = (np.asarray(omega, dtype=np.float64)[..., None] - np.array(config.speed_bands)) / config.speed_band_width
    return np.exp(-0.5 * x * x)


def band_indices(centres, omega: float) -> list[int]:
    """The indices of the bands among ``centres`` whose centre is ``omega`` (to 1e-9): a model's band at a speed."""
    return [i for i, c in enumerate(centres) if abs(float(c) - float(omega)) <= 1e-9]


def band_columns(harmonics: int, band: int) -> slice:
    """The feature columns of band ``band``'s references: its ``2 H`` values, the bands first in the features."""
    per_band = 2 * int(harmonics)
    return slice(band * per_band, (band + 1) * per_band)


def line_sensor_index(config: FeatureConfig, n_sensors: int, sensor_names=None) -> np.ndarray:
    """The indices of the sensors whose lines are tracked (``line_sensors`` among ``sensor_names``; all without)."""
    if config.line_sensors is None or not config.line_orders:
        return np.arange(int(n_sensors) if config.line_orders else 0)
    if sensor_names is None:
        raise ValueError("line_sensors needs the env's sensor names")
    names = list(sensor_names)
    missing = [n for n in config.line_sensors if n not in names]
    if missing:
        raise ValueError(f"line_sensors {missing} are not among the env's sensors {names}")
    return np.array([names.index(n) for n in config.line_sensors])


def line_scale(config: FeatureConfig) -> float:
    """What the tracked lines are divided by: ``line_scale``, or ``error_scale`` when it is None."""
    return config.error_scale if config.line_scale is None else config.line_scale


def line_columns(config: FeatureConfig, n_sensors: int, n_actions: int, band: int = 0) -> slice:
    """The feature columns of band ``band``'s tracked lines (``2 K' O``, ``K'`` the tracked sensors: the
    ``line_sensors``, else all ``n_sensors``; the band 0 when there are no bands)."""
    tracked = int(n_sensors) if config.line_sensors is None else len(config.line_sensors)
    per_band = 2 * tracked * config.line_orders
    start = (
        2 * config.harmonics * max(1, len(config.speed_bands))
        + int(n_sensors) * config.error_history
        + int(n_actions) * config.action_history
        + band * per_band
    )
    return slice(start, start + per_band)


def env_action(config: FeatureConfig, policy_action: np.ndarray, base_action: np.ndarray | None) -> np.ndarray:
    """The env's action: ``clip(action_scale * a + b, -1, 1)`` (float32; ``b`` None = 0)."""
    a = config.action_scale * np.asarray(policy_action, dtype=np.float64)
    if base_action is not None:
        a = np.clip(a + base_action, -1.0, 1.0)
    return a.astype(np.float32)
