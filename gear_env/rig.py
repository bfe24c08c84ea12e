r"""Two named rigs: the paper's ideal one and one that can be built from parts one can buy.

:func:`paper_rig` is the environment's defaults (rigid ground, ideal actuator, 20 samples per
mesh period locked to the tachometer, no latency, no noise, the shaft probes as error sensors).
:func:`realistic_rig` is a gearbox housing, bought sensors, a piezo actuator and a real
controller's timing:

- **Housing**: ``housing="flexible"`` (:class:`gear_env.support.HousingParams` defaults: a 20 kg
  housing on mounts, translational mount modes at 1 kHz).
- **Sensors** :data:`REALISTIC_SENSORS`: the housing accelerometers in the actuated direction
  ``ahy1, ahy2`` (the error sensors of the adaptive filters, what radiates whine) and the shaft
  probes ``y1, y2`` (the inner velocity feedback; a probe mounted on the housing reads the shaft
  relative to it). Noise per sensor (:func:`rig_sensor_noise`): the accelerometers' from the PCB
  353B34 ICP accelerometer's broadband resolution (:func:`gear_env.sensors.accelerometer_noise`),
  the probes' from the capacitive probe (:func:`gear_env.sensors.probe_noise`), both white up to
  the Nyquist frequency of the controller.
- **Controller timing**: a fixed sample rate :data:`CONTROLLER_SAMPLE_RATE` = 100 kHz with one
  sample of latency (``actuator_delay = 1``: the force computed from sample ``n`` acts over
  sample ``n + 1``). Target: a dSPACE MicroLabBox (DS1202; dSPACE MicroLabBox product
  information, dspace.com: 16-bit ADC channels at 1 Msps and 14-bit channels at 10 Msps, a
  user-programmable Xilinx Kintex-7 FPGA beside the real-time processor); the filters run on
  its FPGA at 100 kHz, where a sample's conversion, update and output fit in one sample time
  (10 us), so the latency is one sample. The mesh-phase references come from an encoder, exact
  at any rate.
- **Actuator**: :data:`gear_env.actuators.PIEZO_ACTUATOR` (a 5 kN, 150 V multilayer stack on a
  PiezoDrive PD200 amplifier: 18 kHz bandwidth, 1.2e7 N/s slew rate) with the stack's
  :data:`RIG_LIMITS` (force, slew, free stroke, amplifier power) for the demand metrics of
  :mod:`gear_env.demand`; sized for a small gearbox (the 5 kN blocked force is 2.5 times the
  2.0 kN mean mesh force of this gear pair, :class:`gear_env.params.GearParams`).

What the rate means at the standard frequencies (mesh frequency ``6003.7 Hz x Omega``, Nyquist
50 kHz): at 0.52 the mesh frequency is 3.12 kHz and orders 1-3 are 3.1 / 6.2 / 9.4 kHz, 32 / 16 /
11 samples per period: all three lines are well resolved and their phases move by at most
0.59 rad per sample. At 1.05 (6.30 kHz) order 3 is 18.9 kHz, 5.3 samples per period, still
below Nyquist. At 2.49 (14.95 kHz) order 1 has 6.7 samples per period, order 3 (44.8 kHz) is
just below Nyquist (2.2 samples per period) and orders above 3 alias; the one-sample latency is
then 0.94 rad of phase at order 1 and 2.8 rad at order 3, which the identified secondary path
holds. The RK4 step of ``1 / (100 kHz x 10)`` = 1 us is inside the stability limit of the
stiffest mode with the housing (``EnvConfig`` checks it).
"""

from __future__ import annotations

from typing import Any

from .actuators import (
    AMPLIFIER_POWER,
    PIEZO_ACTUATOR,
    STACK_BLOCKED_FORCE,
    STACK_CAPACITANCE,
    STACK_FREE_STROKE,
    STACK_MAX_VOLTAGE,
)
from .config import EnvConfig
from .instruments import HOUSING_SENSORS
from .sensors import accelerometer_noise, probe_noise

__all__ = [
    "RIGS",
    "CONTROLLER_SAMPLE_RATE",
    "CONTROLLER_LATENCY",
    "REALISTIC_SENSORS",
    "REALISTIC_ERROR_SENSORS",
    "REALISTIC_FEEDBACK_SENSORS",
    "RIG_LIMITS",
    "paper_rig",
    "realistic_rig",
    "rig_of",
    "rig_sensor_noise",
]

RIGS: tuple[str, ...] = ("paper", "realistic")  # the benchmark's two rigs, in the order the reports list them

CONTROLLER_SAMPLE_RATE = 100e3  # Hz: the filters on a dSPACE MicroLabBox's FPGA (module docstring)
CONTROLLER_LATENCY = 1  # samples from a measurement to the force it produces
REALISTIC_ERROR_SENSORS = ("ahy1", "ahy2")  # housing accelerometers in the actuated direction
REALISTIC_FEEDBACK_SENSORS = ("y1", "y2")  # shaft probes, collocated with the actuators
REALISTIC_SENSORS = REALISTIC_ERROR_SENSORS + REALISTIC_FEEDBACK_SENSORS
_DISPLACEMENT_PROBES = ("x1", "y1", "x2", "y2")

# The realistic actuator's limits (per actuator), for the demand metrics: gear_env.actuators
RIG_LIMITS: dict[str, float] = {
    "force": STACK_BLOCKED_FORCE,  # N, blocked force at full voltage (= force_limit)
    "slew_rate": float(PIEZO_ACTUATOR["actuator_slew_rate"]),  # N/s, amplifier current over the capacitance
    "free_stroke": STACK_FREE_STROKE,  # m, at full voltage and no load
    "blocked_force": STACK_BLOCKED_FORCE,  # N
    "max_voltage": STACK_MAX_VOLTAGE,  # V
    "capacitance": STACK_CAPACITANCE,  # F
    "amplifier_power": AMPLIFIER_POWER,  # W, per amplifier channel
}


def paper_rig(excitation_frequency: float, **overrides: Any) -> EnvConfig:
    """The paper's ideal rig: the environment's defaults at ``excitation_frequency`` (``overrides`` on top)."""
    return EnvConfig.from_kwargs(excitation_frequency=excitation_frequency, **overrides)


def rig_sensor_noise(config: EnvConfig) -> tuple[float, ...]:
    """One noise std per sensor of ``config`` (dimensionless): accelerometer for the housing
    accelerometers, capacitive probe for the shaft displacement probes, 0 for any other signal."""
    acc, probe = accelerometer_noise(config), probe_noise(config)
    return tuple(acc if n in HOUSING_SENSORS else probe if n in _DISPLACEMENT_PROBES else 0.0 for n in config.sensors)


def realistic_rig(excitation_frequency: float, **overrides: Any) -> EnvConfig:
    """The realistic rig at ``excitation_frequency`` (module docstring); ``overrides`` change single settings.

    The sensor noise follows the final sensors and sample rate (:func:`rig_sensor_noise`) unless
    ``sensor_noise`` is among the overrides.
    """
    settings: dict[str, Any] = dict(
        excitation_frequency=excitation_frequency,
        housing="flexible",
        actuators=("y1", "y2"),
        sensors=REALISTIC_SENSORS,
        sample_rate=CONTROLLER_SAMPLE_RATE,
        actuator_delay=CONTROLLER_LATENCY,
        force_limit=STACK_BLOCKED_FORCE,
        **PIEZO_ACTUATOR,
    )
    settings.update(overrides)
    config = EnvConfig.from_kwargs(**settings)
    if "sensor_noise" not in overrides:
        config = config.replace(sensor_noise=rig_sensor_noise(config))
    return config


def rig_of(config: EnvConfig) -> str:
    """``"realistic"`` for settings with a housing whose accelerometers are among the sensors, else ``"paper"``.

    The rule that picks a controller's defaults: on a housing with accelerometers the adaptive
    filters adapt on them with the ``"realistic"`` presets; anything else is scored as the paper's
    rig is, on the shaft probes.
    """
    if config.housing is not None and any(n in REALISTIC_ERROR_SENSORS for n in config.sensors):
        return "realistic"
    return "paper"
