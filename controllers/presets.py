"""Tuned controller settings per operating point: ``controllers.make(name, env=env, preset="standard")``.

The one place where the tuned keyword arguments of the classical controllers live. A preset
maps a controller name and an excitation frequency ``Omega`` to keyword arguments; ``make``
merges them under any keyword given explicitly. The ``"standard"`` preset holds the
settings tuned on the standard episode of ``gear_bench`` (env defaults: 5 kN per actuator,
``y1, y2`` sensors and actuators, 20 samples per mesh period, 8000 samples) by
``benchmarks/tune_controllers.py`` (small grids, seed 0; rerun it after a model change and
paste its output here). The numbers it reached are in ``benchmarks/controllers_on_gear.py``'s
output and the notes; a target missed is reported there.

Step sizes are in the paper's scales (error in ``b_c``, force in ``F_u = m_1 b_c omega_n^2``).

>>> from controllers.presets import preset_kwargs
>>> preset_kwargs("velocity-feedback", 0.52)["gain"] > 0
True
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["PRESETS", "preset_kwargs", "preset_frequencies"]

_NOTCH = {
    0.52: {"harmonics": 4, "subharmonic_denominator": 1},
    1.05: {"harmonics": 3, "subharmonic_denominator": 2},
    2.49: {"harmonics": 2, "subharmonic_denominator": 4},
}

# preset name -> controller name -> Omega -> kwargs
PRESETS: dict[str, dict[str, dict[float, dict[str, Any]]]] = {
    "standard": {
        "velocity-feedback": {0.52: {"gain": 1e5}, 1.05: {"gain": 1e5}, 2.49: {"gain": 3e5}},
        "fxlms": {f: {"step_size": 1e-6} for f in (0.52, 1.05, 2.49)},
        "notch-fxlms": {f: dict(_NOTCH[f], step_size=3e-3, normalised=True) for f in _NOTCH},
        "fxlms+notch": {f: dict(_NOTCH[f], step_size=3e-4) for f in _NOTCH},
        "vsmfxlms": {f: dict(_NOTCH[f], beta=3e-3, normalised=True, momentum=0.5) for f in _NOTCH},
        "vsmfxlms+vfb": {f: dict(_NOTCH[f], beta=3e-3, normalised=True, momentum=0.5) for f in _NOTCH},
    },
}


def preset_frequencies(name: str, preset: str = "standard") -> tuple[float, ...]:
    """Frequencies at which ``name`` has tuned settings in ``preset`` (empty if none)."""
    return tuple(sorted(PRESETS.get(preset, {}).get(name, {})))


def preset_kwargs(name: str, frequency: float, preset: str = "standard") -> dict[str, Any]:
    """The tuned keyword arguments of controller ``name`` at ``frequency`` (a copy).

    Raises ``ValueError`` for an unknown preset, or a controller / frequency it does not cover
    (the settings of one operating point are not guessed for another).
    """
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; available: {sorted(PRESETS)}")
    table = PRESETS[preset]
    if name not in table:
        raise ValueError(f"preset {preset!r} has no settings for controller {name!r}; it covers {sorted(table)}")
    for f, kw in table[name].items():
        if math.isclose(f, float(frequency), rel_tol=0.0, abs_tol=1e-6):
            return {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in kw.items()}
    raise ValueError(f"preset {preset!r} has no settings for {name!r} at Omega = {frequency:g}; "
                     f"tuned at {sorted(table[name])}")
