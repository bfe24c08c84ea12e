"""The speed a controller measures, and the velocity-feedback base of a residual policy.

:func:`tachometer` gives the env's start speed when its observation does not hold it;
:func:`speed_changes` says whether the speed is scheduled (a run-up), in which case the deployed
controller reads the tachometer (:func:`controllers.scheduled.current_speed`) every sample and
:meth:`VelocityBase.set_speed` sets the base's gain and sample time to the live ones.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .features import FeatureConfig

__all__ = ["VelocityBase", "feedback_index", "tachometer", "speed_changes"]


class VelocityBase:
    """The base action of a residual policy: collocated velocity feedback (:mod:`controllers.rl.features`).

    ``b_j = -velocity_gain * b_c * (e_k(n) - e_k(n-1)) / T / force_limit`` with ``e_k`` the
    feedback sensor of actuator ``j`` (unit ``b_c``), ``T`` the env's sample time and the gain
    ``config.gain_at(Omega)`` at the env's speed: the action of
    :class:`controllers.adaptive.VelocityFeedback` with that gain (``velocity_filter = 0``).
    The feedback sensors are ``config.feedback_sensors``, one per actuator in the actuators' order,
    by default the sensors named as the actuators (the shaft probes at the actuators: on the realistic
    rig ``y1, y2`` behind the housing accelerometers, never the accelerometers). They must be
    displacement probes, since their difference over a sample is the velocity.
    """

    def __init__(self, env, config: FeatureConfig) -> None:
        base = env.unwrapped
        sensors, actuators = list(base.sensors), list(base.actuators)
        self.index = np.array(feedback_index(config, sensors, actuators), dtype=np.int64)
        self.config = config
        self._bc, self._force_limit = base.params.displacement_scale, base.force_limit
        self.gain = config.gain_at(base.excitation_frequency)
        self.coefficient = self.coefficient_at(self.gain, base.sample_time)

    def coefficient_at(self, gain, sample_time):
        """``gain * b_c / T / force_limit``: the action per unit of sensor difference (scalars or row arrays)."""
        return gain * self._bc / sample_time / self._force_limit

    def set_speed(self, speed: float, sample_time: float) -> None:
        """The gain at the tachometer's ``speed`` and the last sample's ``sample_time`` (s): a changing speed."""
        self.gain = self.config.gain_at(speed)
        self.coefficient = self.coefficient_at(self.gain, sample_time)

    def __call__(self, sensors: np.ndarray) -> np.ndarray:
        """The base action from ``FeatureBuilder.sensors`` (raw values at ``n`` and ``n - 1``)."""
        return -self.coefficient * (sensors[0, self.index] - sensors[1, self.index])


def feedback_index(config: FeatureConfig, sensors, actuators) -> list[int]:
    """The index among ``sensors`` of each actuator's feedback sensor (:class:`VelocityBase`).

    A ``ValueError`` names the feedback sensors missing from ``sensors``, and a count that is not
    one per actuator.
    """
    sensors, actuators = list(sensors), list(actuators)
    names = list(actuators if config.feedback_sensors is None else config.feedback_sensors)
    if len(names) != len(actuators):
        raise ValueError(
            f"feedback_sensors {names} must name one sensor per actuator {actuators} (in the actuators' order)"
        )
    missing = [n for n in names if n not in sensors]
    if missing:
        which = "feedback_sensors" if config.feedback_sensors is not None else "the collocated sensors"
        raise ValueError(
            f"velocity_gain > 0 needs {which} {names} among the env's sensors {sensors}; missing {missing}"
        )
    return [sensors.index(n) for n in names]


def tachometer(env) -> float | None:
    """The env's speed Omega when its observation does not hold it (``observe_speed`` off), else None.

    The speed at the schedule's time 0; :func:`speed_changes` says whether it changes in the episode.
    """
    base = env.unwrapped
    if getattr(base.config, "observe_speed", False):
        return None
    return float(base.excitation_frequency)


def speed_changes(env) -> bool:
    """Whether ``env``'s speed is scheduled (``schedule`` holds ``excitation_frequency``): then a
    controller reads the tachometer (:func:`controllers.scheduled.current_speed`) every sample."""
    return any(name == "excitation_frequency" for name, _ in getattr(env.unwrapped.config, "schedule", None) or ())
