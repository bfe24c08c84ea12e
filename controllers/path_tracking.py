"""The path over speed of a kernel controller (``schedule_path=True``): its identification and kernel record.

A filter with ``schedule_path=True`` identifies its secondary path at a grid of constant speeds
(:func:`controllers.identification.identify_path_over_speed`, the grid of
:func:`~controllers.identification.speed_grid`: ``path_speeds`` or the start speed's multiples of
``path_speed_step``) with the options of its plain identification, and its kernel follows the
tachometer speed every sample (:mod:`controllers.kernel.path_schedule`). The weights are those of
one filter; only the path model moves with the speed.

The notch's harmonic matrix at each grid speed is the measured one (``harmonic_model="measured"``,
identified at that speed), or with ``harmonic_model="fir"`` the frequency response of the FIR path at
the grid speed's order frequencies (:func:`lti_harmonic_matrix`). At
a fixed sample rate (``sample_rate``: the realistic rig) the FIR path in samples is the same at every
speed while the mesh orders move through its frequency response, so with ``harmonic_model="fir"`` the
path is identified once, at the start speed, and its response is read at each grid speed's orders
(``f_o = o f_mesh(Omega)``, ``rate / f_mesh(Omega)`` samples per mesh period): one identification
instead of one per grid speed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gear_env.schedule import SPEED

from .identification import (
    PathOverSpeed,
    SecondaryPath,
    identify_path_over_speed,
    identify_secondary_path,
    speed_grid,
)
from .kernel.path_schedule import lti_harmonic_matrix, path_schedule_config

__all__ = [
    "identify_path",
    "schedule_record",
    "tachometer_speed",
    "samples_per_mesh_at",
    "one_fir_over_speed",
    "lti_harmonic_matrix",
    "notch_slew",
]


def samples_per_mesh_at(env, speed: float) -> float:
    """Control samples per mesh period at speed ``Omega = speed``: ``rate / f_mesh`` at a fixed sample rate,
    else the synchronous ``samples_per_mesh`` (the same at every speed)."""
    cfg = env.unwrapped.config
    if cfg.sample_rate is None:
        return float(cfg.samples_per_mesh)
    return float(cfg.sample_rate / cfg.params.mesh_frequency(float(speed)))


def one_fir_over_speed(ctrl) -> bool:
    """Whether ``ctrl`` identifies one FIR path for the whole speed range: a fixed sample rate (the FIR in
    samples does not move with the speed) and no measured harmonic matrix wanted (``harmonic_model="fir"``
    or no notch)."""
    cfg = ctrl.env_unwrapped.config
    ns = ctrl.settings.notch
    return cfg.sample_rate is not None and (ns is None or ns.harmonic_model == "fir")


def identify_path(ctrl, env, options: dict[str, Any]) -> SecondaryPath:
    """The path ``ctrl`` starts with: identified at the operating point, or over speed with ``schedule_path``.

    With ``schedule_path`` the whole :class:`~controllers.identification.PathOverSpeed` is kept as
    ``ctrl.path_over_speed`` and the path of the grid speed nearest the start speed is returned.
    """
    ident = ctrl.settings.identification
    op = ctrl._operating_controller()
    if not ident.schedule_path:
        return identify_secondary_path(env, operating_controller=op, **options)
    if one_fir_over_speed(ctrl):  # one identification at the start speed, its response read at every grid speed
        sp = identify_secondary_path(env, operating_controller=op, **options)
        grid = speed_grid(env, ident.speed_step, ident.speeds)
        ctrl.path_over_speed = PathOverSpeed(grid, [sp] * grid.size, {"one_fir": True, "reused": sp.meta.get("reused")})
        return sp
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
    firs = [p.fir for p in over.paths]
    harms = [harmonic_at(ctrl, p, s) for p, s in zip(over.paths, over.speeds, strict=True)]
    record = path_schedule_config(ctrl.settings, ctrl.orders, over.speeds, firs, harms, K, J, notch_slew(ctrl))
    L = record.fir.shape[3]
    padded = np.zeros((K, J, L))
    padded[:, :, : sh.shape[2]] = sh[:, :, :L]
    return record, padded


def harmonic_at(ctrl, path: SecondaryPath, speed: float) -> np.ndarray:
    """The notch's harmonic matrix at grid speed ``speed``: the path's measured one for the controller's orders,
    else the FIR's frequency response at the orders' frequencies there (:func:`samples_per_mesh_at`)."""
    orders = ctrl.orders
    K, J, No = ctrl._K, ctrl._J, len(orders)
    if not No:
        return np.zeros((0, K, J, 0, 2, 2))
    measured = path.harmonic_matrix is not None and path.harmonic_orders is not None
    if measured and path.harmonic_orders.shape == orders.shape and np.allclose(path.harmonic_orders, orders):
        return path.harmonic_matrix.copy()
    return lti_harmonic_matrix(path.impulse_response, orders, samples_per_mesh_at(ctrl.env_unwrapped, speed))


def notch_slew(ctrl) -> float:
    """The notch's slew bound ``S / (2 pi f_mesh(Omega = 1) F_u)`` of ``ctrl`` (0: no ``notch_slew_limit``).

    ``S`` is ``notch_slew_limit`` (N/s) or, for ``"actuator"``, the env's ``actuator_slew_rate``
    (``ValueError`` when the env's actuator has none). At speed ``Omega`` the kernel keeps
    ``sum_o o A_jo <= bound / Omega`` (:func:`controllers.kernel.path_schedule.limit_notch_slew`).
    """
    ns = ctrl.settings.notch
    if ns is None or ns.slew_limit is None:
        return 0.0
    cfg = ctrl.env_unwrapped.config
    S = ns.slew_limit
    if S == "actuator":
        S = float(cfg.actuator_slew_rate)
        if S <= 0.0:
            raise ValueError(
                "notch_slew_limit='actuator' needs an env whose actuator has a slew rate (actuator_slew_rate > 0)"
            )
    return float(S) / (2.0 * math.pi * cfg.params.mesh_frequency(1.0) * ctrl.force_unit)


def tachometer_speed(env) -> float:
    """The speed ``Omega`` the tachometer reads now (the plant's current scheduled speed, else the constant)."""
    return float(env.unwrapped.plant.sched_now[SPEED])
