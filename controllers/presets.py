"""Tuned controller settings per operating point: ``controllers.make(name, env=env, preset="standard")``.

The one place where the tuned keyword arguments of the classical controllers live. A preset
maps a controller name and an excitation frequency ``Omega`` to keyword arguments; ``make``
merges them under any keyword given explicitly. The ``"standard"`` preset holds the
settings tuned on the standard episode of ``gear_bench`` (env defaults: 5 kN per actuator,
``y1, y2`` sensors and actuators, 20 samples per mesh period, 8000 samples) by
``benchmarks/tune_controllers.py`` (small grids over seeds 0, 1, 2; after a model change it is
run again and its choices replace these). What the settings reach is in
``benchmarks/controllers_on_gear.py``'s output; a target missed is reported there.

Step sizes are in the paper's scales (error in ``b_c``, force in ``F_u = m_1 b_c omega_n^2``).

``"paper"`` holds the paper's literal values, the same at every frequency (key ``None``): the
step ``mu = 1e-3`` of the fixed-step filters and the versiera bound ``beta = 1e-3`` of VSMFxLMS
(the settings of the claims' runs, :mod:`gear_bench.claims`). The paper states no ``alpha``,
block length ``L`` or momentum: those stay the class defaults (:mod:`controllers.fxlms`).

``controllers.make(name, env=env)`` uses ``"standard"`` at the tuned frequency nearest to the
env's (:func:`nearest_preset_kwargs`; a ``UserWarning`` when it is farther than
:data:`TUNED_TOLERANCE`); ``preset=None`` gives the bare class defaults.

>>> from controllers.presets import preset_kwargs
>>> preset_kwargs("velocity-feedback", 0.52)["gain"] > 0
True
"""

from __future__ import annotations

import math
from typing import Any

__all__ = [
    "PRESETS",
    "ONLINE_MODELLING",
    "TUNED_TOLERANCE",
    "preset_kwargs",
    "preset_frequencies",
    "nearest_preset_kwargs",
    "tuned_frequency",
    "rig_preset",
]

TUNED_TOLERANCE = 0.02  # |Omega - tuned Omega| beyond which make() warns that the preset is not tuned here

# preset name -> controller name -> Omega (None: every frequency) -> kwargs
PRESETS: dict[str, dict[str, dict[float | None, dict[str, Any]]]] = {
    "paper": {
        "fxlms": {None: {"step_size": 1e-3}},
        "notch-fxlms": {None: {"step_size": 1e-3}},
        "fxlms+notch": {None: {"step_size": 1e-3}},
        "vsmfxlms": {None: {"beta": 1e-3}},
    },
    # "standard": the classical filters at 1.05 and 2.49 are the choices of `benchmarks/tune_controllers.py
    # --frequencies 1.05 2.49 --seeds 0 1 2 --controllers fxlms notch-fxlms fxlms+notch vsmfxlms` on model
    # version 3 (friction from the compressive mesh load); the comments give its seed means (y1 RMS, DTE RMS)
    "standard": {
        "velocity-feedback": {
            0.52: {"gain": 30000.0},
            1.05: {"gain": 200000.0},
            2.49: {"gain": 300000.0},
        },
        "fxlms": {
            # retuned with the identification fixed (version 3, 3 seeds): 0.03 normalised is unstable now
            0.52: {"reference": "imc", "step_size": 0.01, "normalised": True},
            1.05: {"reference": "sensor", "step_size": 3e-07},  # -5.9 dB, DTE -4.4 dB
            2.49: {"reference": "sensor", "step_size": 1e-06},  # -19.9 dB, DTE -3.5 dB
        },
        # at 2.49 the notch's harmonic matrix follows the tachometer speed (schedule_path): under
        # tachometer-synchronous sampling the path turns by up to 180 degrees over a ramp, and with the matrix of the
        # start speed alone the filter grows until its guard stops it on the run-down 2.6 -> 0.4 (which starts on this
        # entry). At a constant speed the path over speed is the one identification at that speed: the filter acts
        # exactly as without it. Not at 0.52: on the run-up 0.4 -> 2.6 (which starts on that entry) the notch with the
        # path over speed at step 0.003 drove the plant to divergence (seed 0); without it the run-up ends +1.7 dB
        "notch-fxlms": {
            0.52: {
                "harmonics": 4,
                "subharmonic_denominator": 1,
                "step_size": 0.003,
                "normalised": True,
            },  # no setting kept the DTE RMS: least DTE increase
            # on the torus the notch filter saturates (62 % of the samples): -1.4 dB, DTE -0.6 dB
            1.05: {
                "harmonics": 3,
                "subharmonic_denominator": 2,
                "step_size": 0.001,
                "normalised": True,
            },
            2.49: {
                "harmonics": 4,
                "subharmonic_denominator": 1,
                "step_size": 0.001,
                "normalised": True,
                "schedule_path": True,
            },  # -1.3 dB
        },
        "fxlms+notch": {
            # 0.52: kept at the NLMS setting on the IMC reference (-14.2 dB at DTE +0.6 dB since the
            # identification fix, 0.1 dB over tune_controllers' 0.5 dB tolerance): the raw step 1e-6 the
            # tuner picks gives -5.9 dB at +0.2 dB, and with it notch_effort does nothing (no front)
            0.52: {
                "harmonics": 4,
                "subharmonic_denominator": 1,
                "reference": "imc",
                "step_size": 0.003,
                "normalised": True,
                "identification": {"max_length": 128},
            },
            1.05: {"harmonics": 3, "subharmonic_denominator": 2, "reference": "sensor", "step_size": 3e-07},  # -6.0 dB
            2.49: {"harmonics": 2, "subharmonic_denominator": 4, "reference": "sensor", "step_size": 1e-06},  # -19.2 dB
        },
        "vsmfxlms": {
            # matrix-normalised notch with effort weight: the Tikhonov point of the harmonic
            # steady state (no setting keeps the DTE RMS and reaches 20 dB here, see the notes)
            0.52: {
                "harmonics": 4,
                "subharmonic_denominator": 1,
                "reference": "imc",
                "beta": 0.003,
                "notch_beta": 0.001,
                "momentum": 0.3,
                "normalised": True,
                "notch_normalised": "matrix",
                "notch_effort": 0.014,
                "identification": {"max_length": 128},
            },
            # -33.2 dB (-33.3 / -34.8 / -31.5 on seeds 0 / 1 / 2), DTE -5.8 dB; with notch_beta 3e-4 seed 1
            # grows late (+9.0 dB)
            1.05: {
                "harmonics": 4,
                "subharmonic_denominator": 1,
                "reference": "sensor",
                "beta": 0.003,
                "notch_beta": 0.001,
                "momentum": 0.3,
                "normalised": True,
                "notch_normalised": "matrix",
                "notch_effort": 0.0035,
                "identification": {"max_length": 128},
            },
            # broadband adaptive damper with an NLMS notch: -23.8 dB (-26.1 / -31.2 / -14.1), DTE -3.8 dB
            2.49: {
                "harmonics": 4,
                "subharmonic_denominator": 1,
                "reference": "sensor",
                "beta": 1e-06,
                "notch_beta": 0.0001,
                "momentum": 0.5,
                "notch_normalised": True,
                "filter_length": 16,
            },
        },
        "vsmfxlms+vfb": {
            0.52: {
                "harmonics": 4,
                "subharmonic_denominator": 1,
                "reference": "imc",
                "beta": 0.003,
                "momentum": 0.5,
                "normalised": True,
                "velocity_gain": "auto",  # the rule of controllers.gain_rule (was a hand 1e4 N s/m)
                "identification": {"max_length": 128},  # same result as 256 taps, faster loop
            },
            1.05: {
                "harmonics": 3,
                "subharmonic_denominator": 2,
                "reference": "imc",
                "beta": 0.01,  # 0.003 before the identification fix
                "momentum": 0.5,
                "normalised": True,
                "velocity_gain": "auto",  # (was a hand 6.67e4 N s/m)
                # (the FIR cap 128 costs 1.7 dB here since the identification fix: -43.8 dB instead of -45.5 dB)
            },
            2.49: {
                "harmonics": 2,
                "subharmonic_denominator": 4,
                "reference": "imc",
                "beta": 0.003,
                "momentum": 0.5,
                "normalised": True,
                "velocity_gain": "auto",  # (was a hand 1e5 N s/m)
                # (at the hand gain the FIR cap 128 cost 3.6 dB here: -46.9 dB instead of -50.5 dB)
            },
        },
    },
}

# "realistic": the settings of the realistic rig (gear_env.rig.realistic_rig: housing, accelerometers, 100 kHz,
# piezo actuator), the choices of `benchmarks/tune_controllers.py --rig realistic --seeds 0 1 2`: the largest
# drop of the housing acceleration at mesh orders 1-3 with the DTE RMS within +0.5 dB and the mount force not
# raised by more than 0.5 dB. The filters adapt on the housing accelerometers (``_HOUSING``) and identify their
# path with a 10 N RMS injection, which the 1.2e7 N/s slew limit passes undistorted (the default 500 N does not).
# The comments give the seed means: housing orders 1-3 / housing total / mount force / DTE RMS change (dB).
_HOUSING = {  # gear_env.rig.REALISTIC_ERROR_SENSORS (not imported: no env import here)
    "error_sensors": ["ahy1", "ahy2"],
    "identification": {"max_length": 128, "injection_rms": 10.0, "harmonic_rms": 10.0},
}
_LINES = {"harmonics": 3, "subharmonic_denominator": 1, **_HOUSING}  # the notch on mesh orders 1-3
PRESETS["realistic"] = {
    "velocity-feedback": {
        # on the housing velocity feedback barely helps: at 0.52 gains up to 3000 N s/m change nothing, 1e4 gives
        # -0.9 dB at DTE +0.6 dB (no gain keeps the DTE and lowers the lines: the least DTE increase), 3e4 and the
        # gain rule raise the housing by 3-4 dB; at 1.05 the gain rule damps the torus (DTE -11.4 dB, housing
        # total -3.7 dB, mount -7.8 dB) but takes 1.0 dB off the lines only
        0.52: {"gain": 10000.0},  # -0.9 / -0.9 / -1.4 / +0.6
        1.05: {"gain": 30000.0},  # -1.1 / -1.2 / -3.0 / -6.4
        2.49: {"gain": 3000.0},  # -1.4 / -0.8 / -1.6 / +0.6
    },
    "fxlms": {
        # -13.6 / -12.5 / -11.3 / -0.9
        0.52: {**_HOUSING, "reference": "sensor", "step_size": 0.01, "normalised": True},
        1.05: {**_HOUSING, "reference": "imc", "step_size": 0.001, "normalised": True},  # -0.6 / -0.1 / +0.1 / +0.1
        # every setting that lowers the lines raises the mount force here: the least DTE increase
        2.49: {**_HOUSING, "reference": "imc", "step_size": 0.1, "normalised": True},  # -0.1 / -0.9 / +1.4 / +0.5
    },
    "notch-fxlms": {
        # -16.7 / -16.4 / -17.3 / +0.3
        0.52: {**_LINES, "step_size": 0.001, "notch_normalised": "matrix", "notch_effort": 0.0001},
        # -4.3 / -0.7 / -0.2 / -0.3
        1.05: {**_LINES, "step_size": 0.01, "notch_normalised": "matrix", "notch_effort": 0.001},
        2.49: {**_LINES, "step_size": 0.03, "normalised": True},  # -15.3 / -0.3 / -0.4 / -0.0
    },
    "fxlms+notch": {
        0.52: {**_LINES, "reference": "imc", "step_size": 0.003, "normalised": True},  # -15.8 / -15.3 / -15.9 / +0.1
        # -3.7 / -0.7 / -0.1 / -0.2, 4.5 kN RMS
        1.05: {**_LINES, "reference": "imc", "step_size": 0.03, "normalised": True},
        # -5.4 / -6.2 / -0.1 / +0.8 (least DTE)
        2.49: {**_LINES, "reference": "sensor", "step_size": 0.01, "normalised": True},
    },
    "vsmfxlms": {
        0.52: {  # -16.2 / -16.1 / -17.0 / +0.4
            **_LINES,
            "reference": "sensor",
            "beta": 0.1,
            "notch_beta": 0.1,
            "momentum": 0.3,
            "normalised": True,
            "notch_normalised": "matrix",
            "notch_effort": 0.0001,
        },
        # -3.1 / -0.7 / -0.2 / -0.3, 4.6 kN RMS
        1.05: {**_LINES, "reference": "imc", "beta": 0.001, "notch_beta": 0.03, "momentum": 0.3, "normalised": True},
        2.49: {  # -6.6 / -2.2 / -3.0 / +0.5
            **_LINES,
            "reference": "sensor",
            "beta": 0.001,
            "notch_beta": 0.001,
            "momentum": 0.3,
            "normalised": True,
            "notch_normalised": "matrix",
            "notch_effort": 0.0,
        },
    },
    "vsmfxlms+vfb": {
        # -13.5 / -13.4 / -15.6 / -1.0
        0.52: {
            **_LINES,
            "reference": "imc",
            "beta": 0.01,
            "momentum": 0.5,
            "normalised": True,
            "velocity_gain": 3000.0,
        },
        # -2.3 / -1.6 / -1.7 / -6.7
        1.05: {
            **_LINES,
            "reference": "imc",
            "beta": 0.01,
            "momentum": 0.5,
            "normalised": True,
            "velocity_gain": "auto",
        },
        2.49: {  # -3.3 / -2.3 / -4.2 / +0.9 (no setting keeps the DTE: the least DTE increase)
            **_LINES,
            "reference": "imc",
            "beta": 0.001,
            "notch_beta": 0.001,
            "momentum": 0.3,
            "normalised": True,
            "notch_normalised": "matrix",
            "notch_effort": 0.001,
            "velocity_gain": 3000.0,
        },
    },
}
# The tracking filters (controllers.path_tracking) on the realistic rig: one setting for the whole speed range
# (key None; the hybrid's entries differ only by the inner velocity feedback, the realistic velocity-feedback
# preset's gains), chosen on the realistic run-up and run-down (docs/tracking.md, seeds 0-2). The notch on mesh
# orders 1-3 adapts on the accelerometers:
# - its harmonic matrix at each speed is the frequency response of the one FIR path identified at the start
#   speed (harmonic_model="fir": at the fixed 100 kHz the FIR in samples does not move with the speed, the
#   orders move through its response; the matrix measured at each grid speed is corrupted where the motion is
#   quasi-periodic or chaotic, benchmarks/path_over_speed.py --rig realistic);
# - a fixed Newton step (notch_normalised="matrix", step_rule="fixed"): every direction converges at 2 mu
#   whatever the path gain at the speed; the versiera step is beta alpha E while alpha E << 1, and E (the
#   accelerometers' error energy, ~1e-3 at 0.4) moves with the vibration level, so it does not hold over speed;
# - the effort weight 2e-3 (Tikhonov, in the Newton matrix and the gradient) keeps the filter off the weak
#   directions that take the slew rate and move no housing line: on the run-up it raises the reduction over
#   the groups below Omega 1.0 from -4.8 dB (1e-4) to -7.1 dB and keeps the run-down's groups below
#   uncontrolled (1e-4: up to +2.0 dB); at a constant 0.52 it costs 5 dB (-11.4 dB; 1e-4: -16.4 dB on seed 0);
# - the notch weights within three times the amplifier's slew rate at the tachometer speed
#   (notch_slew_limit = 3 x gear_env.actuators.PIEZO_ACTUATOR's 1.2e7 N/s; sum_o o A_o bounds the line sum's
#   slope from above, and the amplifier's own limit shapes the rest): -0.2 / -1.2 dB more on the run-up /
#   run-down than without it; at the amplifier's rate itself (1x) the run-down loses 3.6 dB and a group rises.
# The broadband set does not adapt (step_size 0): with it (NLMS 1e-3) the run-up's housing total is +10.5 dB.
_TRACKING = {
    **_LINES,
    "reference": "sensor",
    "step_rule": "fixed",
    "step_size": 0.0,
    "notch_step_size": 1e-3,
    "momentum": 0.3,
    "normalised": True,
    "notch_normalised": "matrix",
    "notch_effort": 2e-3,
    "harmonic_model": "fir",
    "notch_slew_limit": 3.6e7,
}
PRESETS["realistic"]["vsmfxlms-tracking"] = {None: _TRACKING}
# the same around velocity feedback on the shaft probes at the realistic velocity-feedback preset's gains
PRESETS["realistic"]["vsmfxlms+vfb-tracking"] = {
    f: {**_TRACKING, "velocity_gain": kw["gain"]} for f, kw in PRESETS["realistic"]["velocity-feedback"].items()
}


# "vsmfxlms+online" (controllers.online_modelling): each rig's vsmfxlms settings with online modelling of the
# whole path: the notch's harmonic matrix by the direct estimate of the path's gains at the mesh orders (the
# default source "phasor"; each gain's change projected onto a multiple of the largest identified gain of its
# order). No auxiliary noise: the direct estimate needs none, and the noise costs more than the FIR it trains
# gives back (paper rig, bearing change, final quarter against vsmfxlms identified on the changed plant: 100 N of
# noise with the FIR adapting +3.5 dB; the direct estimate alone +0.5 dB, with 30 N / 100 N of noise +1.2 /
# +3.7 dB; the load step -0.5 dB alone, +5.3 / +8.1 dB with them; docs/controllers.md). So the FIR stays as
# identified (its NLMS update has nothing to learn from without noise). Step and bound: the choices of
# `gear-bench scenarios --scenarios bearing-change,load-step,run-up,run-down --seeds 3` over steps 0.03 / 0.1 /
# 0.3 and bounds 0.5 / 1 / 2 (error dB, bearing change / load step / run-up / run-down): on the paper rig step 0.1
# with the default bound 2 (-14.6 / -8.0 / -12.5 / -4.5; step 0.03 -13.2 / -7.6 / -14.6 / -6.4 ends 3.3 dB from
# the bearing change's yardstick, step 0.3 runs the run-up at the force limit, +4.5); on the realistic rig step
# 0.03 with bound 1 (-16.3 / -13.0 / +5.1 / -0.3 on the housing; step 0.3: -15.3 / -12.3 / +5.9 / -0.2).
ONLINE_MODELLING = {
    "standard": {"online_modelling": True, "modelling_noise_rms": 0.0, "modelling_harmonic_step": 0.1},
    "realistic": {
        "online_modelling": True,
        "modelling_noise_rms": 0.0,
        "modelling_harmonic_step": 0.03,
        "modelling_harmonic_bound": 1.0,
    },
}
for _preset, _modelling in ONLINE_MODELLING.items():
    PRESETS[_preset]["vsmfxlms+online"] = {f: {**kw, **_modelling} for f, kw in PRESETS[_preset]["vsmfxlms"].items()}
del _preset, _modelling


def rig_preset(rig: str) -> str:
    """The preset tuned for rig ``rig`` (:data:`gear_env.rig.RIGS`): ``"standard"`` on the paper's, ``"realistic"``."""
    if rig == "paper":
        return "standard"
    if rig == "realistic":
        return "realistic"
    raise ValueError(f"rig {rig!r} is unknown: choose from paper, realistic")


def preset_frequencies(name: str, preset: str = "standard") -> tuple[float, ...]:
    """Frequencies at which ``name`` has tuned settings in ``preset`` (empty if none or frequency-independent)."""
    return tuple(sorted(f for f in PRESETS.get(preset, {}).get(name, {}) if f is not None))


def _table(name: str, preset: str) -> dict[float | None, dict[str, Any]]:
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; available: {sorted(PRESETS)} (or preset=None: class defaults)")
    table = PRESETS[preset]
    if name not in table:
        raise ValueError(f"preset {preset!r} has no settings for controller {name!r}; it covers {sorted(table)}")
    return table[name]


def _copy(kw: dict[str, Any]) -> dict[str, Any]:
    return {
        k: (list(v) if isinstance(v, (list, tuple)) else dict(v) if isinstance(v, dict) else v) for k, v in kw.items()
    }


def preset_kwargs(name: str, frequency: float, preset: str = "standard") -> dict[str, Any]:
    """The tuned keyword arguments of controller ``name`` at ``frequency`` (a copy).

    Raises ``ValueError`` for an unknown preset, or a controller / frequency it does not cover
    (the settings of one operating point are not guessed for another).
    """
    table = _table(name, preset)
    if None in table:
        return _copy(table[None])
    for f, kw in table.items():
        if math.isclose(f, float(frequency), rel_tol=0.0, abs_tol=1e-6):
            return _copy(kw)
    raise ValueError(
        f"preset {preset!r} has no settings for {name!r} at Omega = {frequency:g}; tuned at {sorted(table)}"
    )


def nearest_preset_kwargs(name: str, frequency: float, preset: str = "standard") -> tuple[dict[str, Any], float | None]:
    """``(kwargs, tuned_frequency)``: the settings of ``name`` tuned nearest to ``frequency`` (a copy).

    ``tuned_frequency`` is ``None`` for a frequency-independent entry (``"paper"``). Raises
    ``ValueError`` for an unknown preset or a controller it does not cover.

    >>> nearest_preset_kwargs("velocity-feedback", 0.5)
    ({'gain': 30000.0}, 0.52)
    """
    table = _table(name, preset)
    if None in table:
        return _copy(table[None]), None
    f = min(table, key=lambda t: (abs(t - float(frequency)), t))
    return _copy(table[f]), f


def tuned_frequency(name: str, frequency: float, preset: str = "standard") -> float | None:
    """The tuned frequency whose ``preset`` settings ``name`` runs at ``frequency``: the nearest one.

    The rule of ``make(name, env=env)``. ``None`` when ``preset`` has no frequency-dependent settings
    for ``name`` (``none``, ``rl``, plug-ins, the ``"paper"`` preset) or ``frequency`` is itself a tuned one.
    """
    if preset not in PRESETS or not preset_frequencies(name, preset):
        return None
    _, at = nearest_preset_kwargs(name, frequency, preset)
    return None if at is None or abs(at - frequency) <= 1e-6 else float(at)
