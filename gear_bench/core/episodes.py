"""The standard episodes every controller is scored on (README, section "The benchmark").

A standard episode is fixed by an :class:`EpisodeSpec`:

- excitation frequency ``Omega`` in :data:`STANDARD_FREQUENCIES` = (0.52, 1.05, 2.49)
  (period-1, quasi-periodic, chaotic motion);
- every other environment setting at its default (:class:`gear_env.config.EnvConfig`:
  samples per mesh period, force limit, sensors ``y1, y2`` and y-force actuators at both
  bearings, no sensor noise, no actuator delay, ...; :meth:`EpisodeSpec.describe` and the
  report state them);
- burn-in without control: ``burn_in_periods`` mesh periods from the static equilibrium
  (the environment's cached starting state, which depends only on ``Omega`` and the
  parameters), then a seed-drawn number of further uncontrolled samples in
  ``[0, STANDARD_JITTER_PERIODS x samples_per_mesh)`` (``burn_in_jitter_periods``: the seed
  picks where on the attractor the episode starts) and a seed-drawn perturbation of the
  bearing displacements;
- 400 mesh periods with the controller on;
- the final window = the last 25 % of the episode, on which the RMS and spectrum
  metrics are taken; 40 equal groups for the group RMS;
- seeds (0, 1, 2); the seed fixes every random draw (start on the attractor, initial
  perturbation, sensor noise) and, with ``seeded_identification`` (on in the standard
  episode), the identification excitation: a controller that identifies its secondary path
  does it with ``identification_seed = 12345 + seed`` (:func:`identification_seed`; 12345 is
  the controllers' own fixed default, so seed 0 identifies as before). Three seeds: the
  smallest number that gives a spread (a t-interval over n seeds needs n >= 2, and with
  n = 3 the 95 % factor t_{0.975,2} = 4.30 is already half of n = 2's 12.7) at a third of
  the cost of five; the report gives mean +- t s / sqrt(n).

``STANDARD_JITTER_PERIODS`` = 20 mesh periods: at 1.05 the torus's slow period is
1 / f_t = 10.8 mesh periods (f_t = 0.092 mesh orders, docs/quasi_periodic.md) and the motion
is period-2 in the mesh, so 20 periods put the start uniformly over the torus's phase (about
two of its cycles) and both parities; at 0.52 (period-1) they set only the mesh phase at which
control starts; the chaotic 2.49 decorrelates within a few periods anyway. It costs at most
5 % of the 400-period episode.

``--quick`` (:data:`QUICK`) keeps everything but shortens the episode to 60 mesh periods
and uses one seed; it is for CI and smoke tests, not for conclusions.

The uncontrolled reference of an episode is the same episode (same frequency, seed and
settings) run with the zero-force controller ``"none"``.

>>> spec = EpisodeSpec(EnvConfig(excitation_frequency=0.52, samples_per_mesh=20))
>>> spec.n_samples, spec.final_window_samples, spec.group_samples
(8000, 2000, 200)
>>> spec.with_(frequency=1.05).frequency
1.05
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from gear_env.config import EnvConfig, check_integer
from gear_env.params import GearParams, reject_unknown

__all__ = [
    "EpisodeSpec",
    "STANDARD_FREQUENCIES",
    "STANDARD_SEEDS",
    "CLASSICAL_CONTROLLERS",
    "STANDARD_CONTROLLERS",
    "HYBRID_CONTROLLERS",
    "QUICK_CONTROLLERS",
    "REFERENCE_CONTROLLER",
    "STANDARD",
    "QUICK",
    "make_env",
    "rig_spec",
    "parse_rigs",
    "parse_frequencies",
    "parse_seeds",
    "STANDARD_JITTER_PERIODS",
    "identification_seed",
]

STANDARD_FREQUENCIES: tuple[float, ...] = (0.52, 1.05, 2.49)
STANDARD_SEEDS: tuple[int, ...] = (0, 1, 2)
STANDARD_JITTER_PERIODS = 20  # burn_in_jitter_periods of the standard episode (module docstring)
REFERENCE_CONTROLLER = "none"
# the controllers of the timing target (no RL training): the reference "none" is run as well
CLASSICAL_CONTROLLERS: tuple[str, ...] = ("velocity-feedback", "fxlms", "notch-fxlms", "fxlms+notch", "vsmfxlms")
# the paper's algorithm's hybrid with collocated feedback is scored beside it, never folded into it
HYBRID_CONTROLLERS: tuple[str, ...] = ("vsmfxlms+vfb",)
STANDARD_CONTROLLERS: tuple[str, ...] = ("none",) + CLASSICAL_CONTROLLERS + HYBRID_CONTROLLERS + ("rl",)
QUICK_CONTROLLERS: tuple[str, ...] = ("none", "velocity-feedback", "fxlms", "vsmfxlms")


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything that defines one episode except the controller and the seed.

    ``env`` holds every environment setting (its defaults are :class:`EnvConfig`'s); the
    episode adds its length and how it is scored. Flat settings work wherever a spec is
    built from user input: :meth:`from_dict`, :meth:`with_` and :meth:`to_dict` take and
    give ``frequency`` (the excitation frequency, the name of the results column) and the
    other ``EnvConfig`` fields by name, beside the episode's own fields.

    >>> EpisodeSpec.from_dict({"frequency": 1.05, "force_limit": 2000.0}).env.force_limit
    2000.0
    """

    env: EnvConfig = field(default_factory=lambda: bench_env_config())
    n_mesh_periods: int = 400  # with the controller on
    final_fraction: float = 0.25  # final window = last 25 % of the episode
    n_groups: int = 40  # the paper's 40-group RMS (Figs. 12-13)
    seeded_identification: bool = False  # identification_seed = 12345 + episode seed (identification_seed)
    rig: str = "paper"  # the rig the episode is scored on (gear_env.rig.RIGS): names its presets and headline

    def __post_init__(self) -> None:
        if isinstance(self.env, dict):
            object.__setattr__(self, "env", EnvConfig.from_dict(self.env))
        elif not isinstance(self.env, EnvConfig):
            raise ValueError(f"env must be an EnvConfig, got {type(self.env).__name__}")
        object.__setattr__(self, "n_mesh_periods", check_integer("n_mesh_periods", self.n_mesh_periods, 1, 10**7))
        object.__setattr__(self, "n_groups", check_integer("n_groups", self.n_groups, 1, 10**7))
        f = self.final_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float, np.integer, np.floating)) or not 0.0 < f <= 1.0:
            raise ValueError(f"final_fraction = {f!r} is invalid: it must be in (0, 1]")
        object.__setattr__(self, "final_fraction", float(f))
        if not isinstance(self.seeded_identification, (bool, np.bool_)):
            raise ValueError(f"seeded_identification = {self.seeded_identification!r} is invalid: give True or False")
        object.__setattr__(self, "seeded_identification", bool(self.seeded_identification))
        from gear_env.rig import RIGS

        if self.rig not in RIGS:
            raise ValueError(f"rig = {self.rig!r} is invalid: choose from {', '.join(RIGS)}")
        if self.n_samples < self.n_groups:
            raise ValueError(f"the episode has {self.n_samples} samples, fewer than n_groups = {self.n_groups}")

    # -- the environment's settings under the names of the results -------------------------------
    @property
    def frequency(self) -> float:
        """The excitation frequency ``Omega`` (``env.excitation_frequency``; ``frequency`` in the results)."""
        return self.env.excitation_frequency

    @property
    def params(self) -> dict[str, Any]:
        """The gear parameters that differ from :class:`GearParams`'s defaults, as a partial nested dict."""
        return _changed(self.env.params.to_dict(), GearParams().to_dict())

    # -- derived sizes -----------------------------------------------------------------------
    @property
    def samples_per_mesh_period(self) -> float:
        """Control samples per mesh period: ``samples_per_mesh`` when synchronous, else ``sample_rate / f_mesh``
        (at the start speed when the speed is scheduled)."""
        e = self.env
        if e.sample_rate is None:
            return float(e.samples_per_mesh)
        return e.sample_rate / e.params.mesh_frequency(e.excitation_frequency)

    def _samples(self, periods: int) -> int:
        if self.env.sample_rate is None:
            return periods * self.env.samples_per_mesh
        if self._speed_table() is not None:  # the speed changes: the time the mesh periods take, at the fixed rate
            return max(1, int(round(self._seconds_for(periods) * self.env.sample_rate)))
        return max(1, int(round(periods * self.samples_per_mesh_period)))

    def _speed_table(self) -> tuple[tuple[float, float], ...] | None:
        """The scheduled speed table (``Omega`` against ``schedule_time``), None at constant speed."""
        return dict(self.env.schedule or ()).get("excitation_frequency")

    def _seconds_for(self, periods: float) -> float:
        """Seconds from the episode start until ``periods`` mesh periods have passed under the speed table.

        Exact for the piecewise-linear table: the mesh periods are the integral of the mesh frequency
        ``f_n Omega`` over time, quadratic in time on a segment linear in seconds; on a segment linear in
        mesh periods the time is the integral of ``1 / (f_n Omega)``, a logarithm.
        """
        table, f_n = self._speed_table(), self.env.params.mesh_frequency(1.0)
        points = list(table)
        if points[0][0] > 0.0:
            points.insert(0, (0.0, points[0][1]))
        points.append((math.inf, points[-1][1]))
        left, elapsed = float(periods), 0.0
        for (t0, w0), (t1, w1) in zip(points, points[1:], strict=False):
            slope = 0.0 if math.isinf(t1) else (w1 - w0) / (t1 - t0)
            if self.env.schedule_time == "seconds":
                # mesh periods on this segment after tau seconds: f_n (w0 tau + slope tau^2 / 2)
                span = math.inf if math.isinf(t1) else f_n * 0.5 * (w0 + w1) * (t1 - t0)
                if left <= span:
                    if slope == 0.0:
                        return elapsed + left / (f_n * w0)
                    tau = (math.sqrt(w0 * w0 + 2.0 * slope * left / f_n) - w0) / slope
                    return elapsed + tau
                elapsed, left = elapsed + (t1 - t0), left - span
            else:  # times in mesh periods: n mesh periods into the segment take the integral of dn / (f_n Omega)
                n = min(left, t1 - t0)
                dt = n / (f_n * w0) if slope == 0.0 else math.log1p(slope * n / w0) / (f_n * slope)
                elapsed, left = elapsed + dt, left - n
                if left <= 0.0:
                    return elapsed
        return elapsed

    @property
    def n_samples(self) -> int:
        """Control samples in the episode (``n_mesh_periods`` mesh periods; rounded at a fixed sample rate)."""
        return self._samples(self.n_mesh_periods)

    @property
    def final_window_samples(self) -> int:
        """Samples in the final window (a whole number of mesh periods, at least one; rounded at a fixed rate;
        under a scheduled speed at a fixed rate the samples those last mesh periods take)."""
        periods = max(1, int(round(self.final_fraction * self.n_mesh_periods)))
        if self.env.sample_rate is not None and self._speed_table() is not None:
            before = int(round(self._seconds_for(self.n_mesh_periods - periods) * self.env.sample_rate))
            return max(1, self.n_samples - before)
        return self._samples(periods)

    @property
    def group_samples(self) -> int:
        """Samples per group of the group RMS (the last group takes any remainder)."""
        return self.n_samples // self.n_groups

    # -- flat settings ------------------------------------------------------------------------
    @classmethod
    def setting_names(cls) -> tuple[str, ...]:
        """The keys of :meth:`to_dict` / :meth:`from_dict`."""
        env = tuple(n for n in EnvConfig.field_names() if n != "excitation_frequency")
        return ("frequency", *env, *_OWN)

    def to_dict(self, complete: bool = False) -> dict[str, Any]:
        """Flat, JSON-ready settings (the key of a cached result is computed from them).

        ``params`` holds only the parameters that differ from the defaults, and the reward
        settings (no benchmark number depends on the reward) and the settings added after the
        first results (:data:`_ONLY_WHEN_SET`) only when they are not the default, so that the
        keys of earlier results stay valid. ``complete``: every setting (the list of names users may set).
        """
        env = self.env.to_dict()
        d: dict[str, Any] = {"frequency": env.pop("excitation_frequency"), **env}
        d["params"] = self.params
        d.update({k: getattr(self, k) for k in _OWN})
        if not complete:
            defaults = {**bench_env_config().to_dict(), "seeded_identification": False, "rig": "paper"}
            for k in _ONLY_WHEN_SET:
                if d[k] == defaults[k]:
                    del d[k]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EpisodeSpec:
        """Build from flat settings (partial is fine: the rest keep their defaults)."""
        if not isinstance(d, dict):
            raise ValueError(f"episode settings must be a mapping, got {type(d).__name__}")
        own, env = _split_settings(d)
        return cls(EnvConfig.from_dict({"reward": BENCH_REWARD, **env}), **own)

    def with_(self, **changes: Any) -> EpisodeSpec:
        """A copy with flat ``changes``, e.g. ``with_(frequency=1.05, force_limit=2000.0)``."""
        own, env = _split_settings(changes)
        return replace(self, env=self.env.replace(**env) if env else self.env, **own)

    def describe(self) -> str:
        e = self.env
        return (
            f"burn-in {e.burn_in_periods} mesh periods + a seeded 0-{e.burn_in_jitter_periods}, "
            f"then {self.n_mesh_periods} mesh periods ({self.n_samples} samples, {self._rate_text()}) with control; "
            f"final window = last {self.final_window_samples} samples "
            f"({int(round(self.final_fraction * self.n_mesh_periods)) or 1} mesh periods); "
            f"{self.n_groups} groups; force limit {e.force_limit:g} N; "
            f"sensors {', '.join(e.sensors)}; actuators {', '.join(e.actuators)}; "
            f"sensor noise {_noise_text(e.sensor_noise)}; actuator "
            + (
                f"bandwidth {e.actuator_bandwidth:g} Hz (order {e.actuator_order}), "
                f"slew rate {e.actuator_slew_rate:g} N/s"
                if e.actuator_bandwidth or e.actuator_slew_rate
                else "ideal"
            )
            + (f"; actuator delay {e.actuator_delay} sample(s)" if e.actuator_delay else "")
            + ("; identification seed 12345 + seed" if self.seeded_identification else "")
            + (
                "; bearings on rigid ground"
                if e.housing is None
                else f"; housing {e.housing.mass:g} kg on mounts of {e.housing.mount_stiffness:.3g} N/m"
            )
        )

    def _rate_text(self) -> str:
        e = self.env
        if e.sample_rate is None:
            return f"{e.samples_per_mesh} per mesh period, locked to the tachometer"
        return f"a fixed {e.sample_rate / 1e3:g} kHz, {self.samples_per_mesh_period:.2f} per mesh period"


# the benchmark's episodes use the sensor reward: no benchmark number depends on the reward, and the
# normalised one (the env's default, for RL training) runs an uncontrolled reference at every new env
BENCH_REWARD = "sensor"


def bench_env_config(**settings: Any) -> EnvConfig:
    """``EnvConfig(**settings)`` with the benchmark's reward (:data:`BENCH_REWARD`) unless ``settings`` set one."""
    return EnvConfig(**{"reward": BENCH_REWARD, **settings})


_OWN = ("n_mesh_periods", "final_fraction", "n_groups", "seeded_identification", "rig")  # EpisodeSpec's own fields
# settings in the flat settings (the cache key) only when not at their default: the reward (no benchmark
# number depends on it) and the settings added after results were first cached
_ONLY_WHEN_SET = (
    "reward_weights",
    "reward",
    "normalised_reward_weights",
    "schedule",
    "schedule_time",
    "speed_change",
    "sample_rate",
    "cracked_tooth",
    "crack_depth",
    "actuator_bandwidth",
    "actuator_order",
    "actuator_slew_rate",
    "burn_in_jitter_periods",
    "seeded_identification",
    "observe_speed",
    "housing",
    "rig",
)


def _noise_text(noise: float | tuple[float, ...]) -> str:
    """The sensor noise for the episode description: one std, or one per sensor."""
    if isinstance(noise, tuple):
        return "(" + ", ".join(f"{v:g}" for v in noise) + ") per sensor"
    return f"{noise:g}"


def identification_seed(spec: EpisodeSpec, seed: int) -> int | None:
    """The identification seed of an episode: ``12345 + seed`` with ``seeded_identification``, else None.

    None: the controller's own (fixed) ``identification_seed``. 12345 is that default
    (:class:`controllers.settings.IdentificationSettings`), so seed 0 identifies as it would.
    """
    if not spec.seeded_identification:
        return None
    from controllers.settings import IdentificationSettings

    return IdentificationSettings().seed + int(seed)


def _split_settings(d: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Flat settings -> (EpisodeSpec's own fields, EnvConfig fields); unknown names raise ``ValueError``."""
    reject_unknown(d, (*EpisodeSpec.setting_names(), "excitation_frequency"), "episode setting(s)")
    env = {k: v for k, v in d.items() if k not in _OWN}
    if "frequency" in env:
        if "excitation_frequency" in env:
            raise ValueError("give the excitation frequency once: frequency or excitation_frequency, not both")
        env["excitation_frequency"] = env.pop("frequency")
    return {k: d[k] for k in _OWN if k in d}, env


def _changed(d: dict[str, Any], base: dict[str, Any]) -> dict[str, Any]:
    """The entries of nested dict ``d`` that differ from ``base`` (same nesting)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            sub = _changed(v, base[k])
            if sub:
                out[k] = sub
        elif v != base[k]:
            out[k] = v
    return out


@dataclass(frozen=True)
class BenchmarkPreset:
    """A named set of episodes: the base spec, frequencies, seeds and default controllers."""

    name: str
    spec: EpisodeSpec
    frequencies: tuple[float, ...]
    seeds: tuple[int, ...]
    controllers: tuple[str, ...]


_STANDARD_SPEC = EpisodeSpec(
    bench_env_config(burn_in_jitter_periods=STANDARD_JITTER_PERIODS), seeded_identification=True
)
STANDARD = BenchmarkPreset("standard", _STANDARD_SPEC, STANDARD_FREQUENCIES, STANDARD_SEEDS, STANDARD_CONTROLLERS)
QUICK = BenchmarkPreset(
    "quick", replace(_STANDARD_SPEC, n_mesh_periods=60), STANDARD_FREQUENCIES, (0,), QUICK_CONTROLLERS
)


def rig_spec(base: EpisodeSpec, rig: str) -> EpisodeSpec:
    """``base`` on rig ``rig`` (:data:`gear_env.rig.RIGS`): the paper's is ``base`` itself; the realistic rig's
    settings (:func:`gear_env.rig.realistic_rig`) keep ``base``'s episode fields, reward and burn-in."""
    from gear_env.rig import RIGS, realistic_rig

    if rig not in RIGS:
        raise ValueError(f"rig {rig!r} is unknown: choose from {', '.join(RIGS)}")
    if rig == base.rig:
        return base
    if rig == "paper":
        raise ValueError("a realistic-rig episode is not moved back to the paper rig: start from the paper's")
    e = base.env
    env = realistic_rig(
        e.excitation_frequency,
        reward=e.reward,
        burn_in_periods=e.burn_in_periods,
        burn_in_jitter_periods=e.burn_in_jitter_periods,
    )
    return replace(base, env=env, rig=rig)


def parse_rigs(value: Any) -> tuple[str, ...]:
    """``"all"`` (both rigs), ``"paper"``, ``"realistic"`` or a comma-separated list of them."""
    from gear_env.rig import RIGS

    items = _split(value)
    if items == ["all"]:
        return RIGS
    bad = [v for v in items if v not in RIGS]
    if not items or bad:
        raise ValueError(f"rig {', '.join(map(str, bad)) or value!r} is invalid: choose all, paper or realistic")
    return tuple(r for r in RIGS if r in items)


def make_env(spec: EpisodeSpec):
    """The (unwrapped) ``GearVibrationEnv`` of an episode spec; no ``TimeLimit`` is applied."""
    from gear_env.env import GearVibrationEnv

    return GearVibrationEnv(spec.env)


def parse_frequencies(values: Any) -> tuple[float, ...]:
    """Frequencies from a list or a comma-separated string; each a finite number in [0.05, 10]."""
    items = _split(values)
    if not items:
        raise ValueError("no excitation frequency given: give e.g. 0.52,1.05,2.49")
    out = []
    for v in items:
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"frequency {v!r} is not a number: give e.g. 0.52,1.05,2.49") from None
        if not (math.isfinite(f) and 0.05 <= f <= 10.0):
            raise ValueError(f"frequency {v!r} is invalid: it must be a finite number in [0.05, 10]")
        if f in out:
            raise ValueError(f"frequency {f:g} is listed twice")
        out.append(f)
    return tuple(out)


def parse_seeds(values: Any) -> tuple[int, ...]:
    """Seeds: an integer N >= 1 means seeds 0..N-1; a list/comma string gives them explicitly."""
    if isinstance(values, (int, np.integer)) and not isinstance(values, bool):
        if values < 1:
            raise ValueError(f"seeds = {values!r} is invalid: give a number of seeds >= 1 or a list like 0,1,2")
        return tuple(range(int(values)))
    items = _split(values)
    if len(items) == 1 and isinstance(values, str):
        return parse_seeds(_int(items[0]))
    if not items:
        raise ValueError("no seeds given: give a number of seeds >= 1 or a list like 0,1,2")
    out = []
    for v in items:
        s = _int(v)
        if s < 0:
            raise ValueError(f"seed {v!r} is invalid: seeds must be integers >= 0")
        if s in out:
            raise ValueError(f"seed {s} is listed twice")
        out.append(s)
    return tuple(out)


def _int(v: Any) -> int:
    if isinstance(v, bool):
        raise ValueError(f"seed {v!r} is not an integer")
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"seed {v!r} is not an integer: give a number of seeds >= 1 or a list like 0,1,2") from None
    if not f.is_integer():
        raise ValueError(f"seed {v!r} is not an integer")
    return int(f)


def _split(values: Any) -> list:
    if values is None:
        return []
    if isinstance(values, str):
        return [v for v in (s.strip() for s in values.replace(";", ",").split(",")) if v]
    if isinstance(values, (int, float, np.integer, np.floating)):
        return [values]
    out: list = []
    for v in values:
        out.extend(_split(v) if isinstance(v, str) else [v])
    return out
