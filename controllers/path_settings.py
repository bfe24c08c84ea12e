"""The settings of the secondary-path parts of a filter controller: online modelling and identification.

:class:`ModellingSettings` (the path adapted online: the FIR with auxiliary noise, the notch's harmonic
matrix) and :class:`IdentificationSettings` (the path given, identified at the operating point or over
speed); :class:`controllers.settings.ControllerSettings` holds one of each.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from os import PathLike
from typing import Any

import numpy as np

from gear_env.config import check_integer

from .checks import _flag, _numbers, check_number

__all__ = ["ModellingSettings", "IdentificationSettings"]


@dataclass(frozen=True)
class ModellingSettings:
    """Online path modelling: auxiliary noise RMS (N; None: 2 % of the force limit), NLMS step, harmonic matrix.

    ``harmonic``: the notch's harmonic matrix is modelled online too (its LTI part,
    :mod:`controllers.kernel.harmonic_model`), recomputed every ``harmonic_interval`` samples, from
    ``harmonic_source``: ``"phasor"``, the path's gains at the mesh orders estimated directly with the
    disturbance's phasors (NLMS step ``harmonic_step``; each gain's change projected onto ``|dG| <=
    harmonic_bound`` times the largest identified gain of its order), or ``"fir"``, the online FIR's response there;
    False keeps the identified matrix and adapts the FIR only.
    """

    noise_rms: float | None = None
    step_size: float = 0.01
    normalised: bool = True
    length: int | None = None
    seed: int = 0
    harmonic: bool = True
    harmonic_interval: int = 20
    harmonic_source: str = "phasor"
    harmonic_step: float = 0.3
    harmonic_bound: float = 2.0

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "normalised", bool(self.normalised))
        s(
            self,
            "step_size",
            check_number(
                "modelling_step_size", self.step_size, 0.0, 2.0 if self.normalised else 1e6, hi_open=self.normalised
            ),
        )
        if self.noise_rms is not None:
            s(self, "noise_rms", check_number("modelling_noise_rms", self.noise_rms, 0.0, 1e9))
        if self.length is not None:
            s(self, "length", check_integer("modelling_length", self.length, 1, 4096))
        s(self, "seed", check_integer("modelling_seed", self.seed, 0, 2**63 - 1))
        s(self, "harmonic", _flag("modelling_harmonic", self.harmonic))
        s(self, "harmonic_interval", check_integer("modelling_harmonic_interval", self.harmonic_interval, 1, 10**6))
        if self.harmonic_source not in ("phasor", "fir"):
            raise ValueError(
                f"modelling_harmonic_source = {self.harmonic_source!r} is invalid: choose 'phasor' (the gains at the "
                "orders estimated directly) or 'fir' (from the online FIR's response)"
            )
        s(self, "harmonic_step", check_number("modelling_harmonic_step", self.harmonic_step, 0.0, 2.0, hi_open=True))
        s(self, "harmonic_bound", check_number("modelling_harmonic_bound", self.harmonic_bound, 0.0, 1e3, lo_open=True))


@dataclass(frozen=True)
class IdentificationSettings:
    """The secondary path: given (``path``: a ``SecondaryPath`` or file) or identified with ``options``.

    ``schedule_path``: the path is identified at a grid of constant speeds (``path_speeds``, or the
    start speed and its multiples of ``path_speed_step`` away covering the env's speed schedule) and
    followed every sample from the tachometer speed (:mod:`controllers.kernel.path_schedule`).
    """

    path: Any = dataclasses.field(default=None, metadata={"flat": "secondary_path"})
    options: dict[str, Any] | None = dataclasses.field(default=None, metadata={"flat": "identification"})
    seed: int = 12345
    cache: str | PathLike | None = None
    schedule_path: bool = dataclasses.field(default=False, metadata={"flat": "schedule_path"})
    speed_step: float = dataclasses.field(default=0.05, metadata={"flat": "path_speed_step"})
    speeds: tuple[float, ...] | None = dataclasses.field(default=None, metadata={"flat": "path_speeds"})

    def __post_init__(self) -> None:
        object.__setattr__(self, "seed", check_integer("identification_seed", self.seed, 0, 2**63 - 1))
        object.__setattr__(self, "schedule_path", _flag("schedule_path", self.schedule_path))
        step = check_number("path_speed_step", self.speed_step, 0.0, 10.0, lo_open=True)
        object.__setattr__(self, "speed_step", step)
        if self.speeds is not None:
            v = np.asarray(self.speeds, dtype=np.float64).reshape(-1) if _numbers(self.speeds) else None
            if v is None or v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0) or np.any(np.diff(v) <= 0):
                raise ValueError(f"path_speeds = {self.speeds!r} is invalid: give increasing positive speeds Omega")
            object.__setattr__(self, "speeds", tuple(float(x) for x in v))
        if self.path is not None and self.schedule_path:
            raise ValueError("schedule_path identifies the path over speed: it cannot follow a given secondary_path")
        if self.cache is not None and not isinstance(self.cache, (str, PathLike)):
            raise ValueError(f"identification_cache must be a directory name or None, got {self.cache!r}")
        if self.options is not None and not isinstance(self.options, dict):
            raise ValueError(f"identification must be a dict of identify_secondary_path options, got {self.options!r}")
