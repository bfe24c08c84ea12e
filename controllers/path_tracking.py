"""The path over speed of a kernel controller (``schedule_path=True``): its identification and kernel record.

A filter with ``schedule_path=True`` identifies its secondary path at a grid of constant speeds
(:func:`controllers.identification.identify_path_over_speed`, the grid of
:func:`~controllers.identification.speed_grid`: ``path_speeds`` or the start speed's multiples of
``path_speed_step``) with the options of its plain identification, and its kernel follows the
tachometer speed every sample (:mod:`controllers.kernel.path_schedule`). The weights are those of
one filter; only the path model moves with the speed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gear_env.schedule import SPEED

from .identification import SecondaryPath, identify_path_over_speed, identify_secondary_path
from .kernel.path_schedule import path_schedule_config

__all__ = ["identify_path", "schedule_record", "tachometer_speed"]


def identify_path(ctrl, env, options: dict[str, Any]) -> SecondaryPath:
    """The path ``ctrl`` starts with: identified at the operating point, or over speed with ``schedule_path``.

    With ``schedule_path`` the whole :class:`~controllers.identification.PathOverSpeed` is kept as
    ``ctrl.path_over_speed`` and the path of the grid speed nearest the start speed is returned.
    """
    ident = ctrl.settings.identification
    op = ctrl._operating_controller()
    if not ident.schedule_path:
        return identify_secondary_path(env, operating_controller=op, **options)
    over = identify_path_over_speed(env, ident.speeds, speed_step=ident.speed_step, operating_controller=op, **options)
    ctrl.path_over_speed = over
    return over.path_at(env.unwrapped.config.excitation_frequency)


def schedule_record(ctrl, sh: np.ndarray):
    """``(record, sh)``: the kernel record of ``ctrl``'s path over speed and the start model padded to its
    length; ``(None, sh)`` without one (``schedule_path`` off, or not yet identified)."""
    over = getattr(ctrl, "path_over_speed", None)
    if over is None or not ctrl.settings.identification.schedule_path:
        return None, sh
    K, J = ctrl._K, ctrl._J
    for p in over.paths:
        if p.fir.shape[:2] != (K, J) or p.samples_per_mesh != over.paths[0].samples_per_mesh:
            raise ValueError("the path over speed does not match the controller's sensors, actuators or sampling")
    No = len(ctrl.orders)
    firs = [p.fir for p in over.paths]
    harms = [p.harmonic_matrix_for(ctrl.orders) if No else np.zeros((0, K, J, 0, 2, 2)) for p in over.paths]
    record = path_schedule_config(ctrl.settings, ctrl.orders, over.speeds, firs, harms, K, J)
    L = record.fir.shape[3]
    padded = np.zeros((K, J, L))
    padded[:, :, : sh.shape[2]] = sh[:, :, :L]
    return record, padded


def tachometer_speed(env) -> float:
    """The speed ``Omega`` the tachometer reads now (the plant's current scheduled speed, else the constant)."""
    return float(env.unwrapped.plant.sched_now[SPEED])
