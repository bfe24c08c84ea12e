"""The standard episodes every controller is scored on.

A standard episode (``../shared/design/BENCHMARK.md``) is fixed by an :class:`EpisodeSpec`:

- excitation frequency ``Omega`` in :data:`STANDARD_FREQUENCIES` = (0.52, 1.05, 2.49)
  (period-1, quasi-periodic, chaotic motion);
- the environment's defaults: 20 control samples per mesh period (10 RK4 steps each),
  force limit 5000 N per actuator, error sensors ``y1, y2`` and y-force actuators at
  both bearings, no sensor noise, no actuator delay, 3 mesh-phase harmonics;
- burn-in without control: 1500 mesh periods from the static equilibrium (the
  environment's cached starting state, which depends only on ``Omega`` and the
  parameters), then a seed-drawn perturbation of the bearing displacements;
- 400 mesh periods = 8000 samples with the controller on;
- the final window = the last 25 % of the episode (100 mesh periods = 2000 samples), on
  which the RMS and spectrum metrics are taken; 40 equal groups for the group RMS;
- seeds (0, 1, 2); the seed fixes every random draw (initial perturbation, sensor
  noise, identification noise in a controller's ``prepare``).

``--quick`` (:data:`QUICK`) keeps everything but shortens the episode to 60 mesh periods
and uses one seed; it is for CI and smoke tests, not for conclusions.

The uncontrolled reference of an episode is the same episode (same frequency, seed and
settings) run with the zero-force controller ``"none"``.

>>> spec = EpisodeSpec(frequency=0.52)
>>> spec.n_samples, spec.final_window_samples, spec.group_samples
(8000, 2000, 200)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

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
    "parse_frequencies",
    "parse_seeds",
]

STANDARD_FREQUENCIES: tuple[float, ...] = (0.52, 1.05, 2.49)
STANDARD_SEEDS: tuple[int, ...] = (0, 1, 2)
REFERENCE_CONTROLLER = "none"
# the controllers of the timing target (no RL training): the reference "none" is run as well
CLASSICAL_CONTROLLERS: tuple[str, ...] = ("velocity-feedback", "fxlms", "notch-fxlms", "fxlms+notch", "vsmfxlms")
# the paper's algorithm's hybrid with collocated feedback is scored beside it, never folded into it
HYBRID_CONTROLLERS: tuple[str, ...] = ("vsmfxlms+vfb",)
STANDARD_CONTROLLERS: tuple[str, ...] = ("none",) + CLASSICAL_CONTROLLERS + HYBRID_CONTROLLERS + ("rl",)
QUICK_CONTROLLERS: tuple[str, ...] = ("none", "velocity-feedback", "fxlms", "vsmfxlms")


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything that defines one episode except the controller and the seed."""

    frequency: float = 0.52  # Omega = omega_mesh / omega_n
    n_mesh_periods: int = 400  # with the controller on
    burn_in_periods: int = 1500  # uncontrolled, before the episode
    samples_per_mesh: int = 20
    substeps: int = 10
    force_limit: float = 5000.0  # N per actuator (the env default: a 5 kN piezo-stack actuator)
    sensors: tuple[str, ...] = ("y1", "y2")
    actuators: tuple[str, ...] = ("y1", "y2")
    sensor_noise: float = 0.0  # dimensionless std
    actuator_delay: int = 0
    harmonics: int = 3
    initial_perturbation: float = 1e-3
    final_fraction: float = 0.25  # final window = last 25 % of the episode
    n_groups: int = 40  # the paper's 40-group RMS (Figs. 12-13)
    params: dict[str, Any] = field(default_factory=dict)  # partial nested GearParams overrides

    def __post_init__(self) -> None:
        f = self.frequency
        if isinstance(f, bool) or not isinstance(f, (int, float, np.integer, np.floating)) or not (
                math.isfinite(f) and 0.05 <= f <= 10.0):
            raise ValueError(f"frequency = {f!r} is invalid: it must be a finite number in [0.05, 10]")
        object.__setattr__(self, "frequency", float(f))
        for name, lo in (("n_mesh_periods", 1), ("burn_in_periods", 0), ("samples_per_mesh", 1),
                         ("substeps", 1), ("actuator_delay", 0), ("harmonics", 0), ("n_groups", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise ValueError(f"{name} = {v!r} is invalid: it must be an integer >= {lo}")
            object.__setattr__(self, name, int(v))
        if not (0.0 < self.final_fraction <= 1.0):
            raise ValueError(f"final_fraction = {self.final_fraction!r} is invalid: it must be in (0, 1]")
        if not (math.isfinite(self.force_limit) and self.force_limit > 0):
            raise ValueError(f"force_limit = {self.force_limit!r} is invalid: it must be a positive number")
        object.__setattr__(self, "sensors", tuple(self.sensors))
        object.__setattr__(self, "actuators", tuple(self.actuators))
        if self.n_samples < self.n_groups:
            raise ValueError(f"the episode has {self.n_samples} samples, fewer than n_groups = {self.n_groups}")
        if not isinstance(self.params, dict):
            raise ValueError(f"params must be a dict of GearParams overrides, got {type(self.params).__name__}")

    # -- derived sizes -----------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Control samples in the episode."""
        return self.n_mesh_periods * self.samples_per_mesh

    @property
    def final_window_samples(self) -> int:
        """Samples in the final window (a whole number of mesh periods, at least one)."""
        periods = max(1, int(round(self.final_fraction * self.n_mesh_periods)))
        return periods * self.samples_per_mesh

    @property
    def group_samples(self) -> int:
        """Samples per group of the group RMS (the last group takes any remainder)."""
        return self.n_samples // self.n_groups

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["sensors"] = list(self.sensors)
        d["actuators"] = list(self.actuators)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EpisodeSpec:
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown episode setting(s) {sorted(unknown)}: allowed are {sorted(names)}")
        return cls(**d)

    def with_(self, **changes: Any) -> EpisodeSpec:
        return replace(self, **changes)

    def describe(self) -> str:
        return (f"burn-in {self.burn_in_periods} mesh periods, then {self.n_mesh_periods} mesh periods "
                f"({self.n_samples} samples, {self.samples_per_mesh} per mesh period) with control; "
                f"final window = last {self.final_window_samples} samples "
                f"({self.final_window_samples // self.samples_per_mesh} mesh periods); "
                f"{self.n_groups} groups; force limit {self.force_limit:g} N; "
                f"sensors {', '.join(self.sensors)}; actuators {', '.join(self.actuators)}; "
                f"sensor noise {self.sensor_noise:g}")


@dataclass(frozen=True)
class BenchmarkPreset:
    """A named set of episodes: the base spec, frequencies, seeds and default controllers."""

    name: str
    spec: EpisodeSpec
    frequencies: tuple[float, ...]
    seeds: tuple[int, ...]
    controllers: tuple[str, ...]


STANDARD = BenchmarkPreset("standard", EpisodeSpec(), STANDARD_FREQUENCIES, STANDARD_SEEDS,
                           STANDARD_CONTROLLERS)
QUICK = BenchmarkPreset("quick", EpisodeSpec(n_mesh_periods=60), STANDARD_FREQUENCIES, (0,), QUICK_CONTROLLERS)


def make_env(spec: EpisodeSpec):
    """The (unwrapped) ``GearVibrationEnv`` of an episode spec; no ``TimeLimit`` is applied."""
    from gear_env.env import GearVibrationEnv

    return GearVibrationEnv(
        excitation_frequency=spec.frequency,
        params=dict(spec.params) if spec.params else None,
        actuators=spec.actuators,
        sensors=spec.sensors,
        samples_per_mesh=spec.samples_per_mesh,
        substeps=spec.substeps,
        force_limit=spec.force_limit,
        sensor_noise=spec.sensor_noise,
        actuator_delay=spec.actuator_delay,
        harmonics=spec.harmonics,
        burn_in_periods=spec.burn_in_periods,
        initial_perturbation=spec.initial_perturbation,
    )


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
