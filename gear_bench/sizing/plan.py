r"""The sizing plan: each controller on the realistic rig with the actuator's limits swept.

The question is "what actuator would this controller need": on the realistic standard episode
(:func:`gear_bench.core.episodes.rig_spec`, ``"realistic"``) each controller runs with its
``"realistic"`` preset (:func:`gear_bench.core.plan.tuned_task`) over a grid of actuators: a
force slew limit (:data:`SLEW_RATES`: the rig's 1.2e7 N/s times 1, 3, 10, 30, 100, and ``0`` =
no slew limit) times a force limit (:data:`FORCE_LIMITS`: 5, 10, 20 kN). Everything else is the
realistic rig's (housing, accelerometers, 100 kHz with one sample of latency, sensor noise).

The actuator behind a grid point (:func:`actuator`)
----------------------------------------------------
The rig's actuator is a multilayer stack on a PiezoDrive PD200 (:mod:`gear_env.actuators`). Its
two limits come from the amplifier against the stack's capacitance ``C``:

- slew rate ``dF/dt = k_F I_peak / C`` (``k_F`` the stack's force per volt, ``I_peak`` the
  amplifier's peak current in a sustained vibration, ``sqrt(2)`` times its 0.9 A RMS rating);
- bandwidth ``f = 63 kHz uF / C``: the PD200's output resistance against ``C`` (one pole).

**A larger force limit** is a stack of larger cross-section (the same 150 V, 10 mm length and
14 um free stroke): its blocked force, ``k_F = F / 150 V`` and ``C = 3.5 uF x F / 5 kN`` all grow
with the area, so the current a slew rate takes, ``I_peak = slew C / k_F = slew x 1.05e-7 A s/N``,
does not depend on the force limit.

**A larger slew rate** is an amplifier with more current: ``n = I_rms / 0.9 A`` PD200 channels
in parallel (or one amplifier of ``n`` times the PD200's current at the same voltage). Channels
in parallel divide the output resistance by ``n``, so the small-signal bandwidth rises with the
current as the slew rate does: ``f = n x 63 kHz uF / C``. The rule, anchored on the rig's own
(rounded) values so that the grid point (1.2e7 N/s, 5 kN) is the realistic rig's actuator::

    bandwidth = 18 kHz x (slew / 1.2e7 N/s) x (5 kN / force limit)

(``n x 63 kHz uF / C`` within the 1 % by which the rig's values are rounded). Slew rate ``0``
is the limit of unlimited current: no slew limit and no lag (an ideal actuator, bandwidth 0 in
:class:`gear_env.config.EnvConfig`), the force limit kept. A bigger stack on the same current is
slower (at 1.2e7 N/s and 20 kN the bandwidth is 4.5 kHz): the grid shows whether force or
speed is what a controller lacks.

The other rule, ``bandwidth_rule="pd200"`` (``--bandwidth-rule pd200``), keeps one PD200's
small-signal bandwidth on the stack (``63 kHz uF / C`` = 18 kHz x 5 kN / force limit) whatever
the current, as an amplifier would whose current stage grows but whose output resistance does
not: only the slew limit grows, and slew rate ``0`` keeps the lag. Beside the default it tells
how much of a result comes from the slew limit and how much from the bandwidth.

The reference
-------------
Each controlled episode is compared with the uncontrolled one of its frequency and seed on the
rig's own actuator. An actuator commanded to zero force gives zero force whatever its limits
(lag and slew limit act on the command), so the uncontrolled episode is the same at every grid
point and runs once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from gear_bench.core.episodes import QUICK, QUICK_CONTROLLERS, REFERENCE_CONTROLLER, STANDARD, STANDARD_CONTROLLERS
from gear_bench.core.plan import episode_grid, manifest_entry, plan_manifest, reference_task, tuned_task
from gear_bench.core.runner import Task, check_controllers
from gear_env.actuators import (
    AMPLIFIER_RMS_CURRENT,
    PIEZO_ACTUATOR,
    STACK_BLOCKED_FORCE,
    STACK_CAPACITANCE,
    STACK_FORCE_PER_VOLT,
)

__all__ = [
    "RIG",
    "RIG_SLEW_RATE",
    "RIG_BANDWIDTH",
    "SLEW_MULTIPLES",
    "SLEW_RATES",
    "FORCE_LIMITS",
    "QUICK_SLEW_RATES",
    "QUICK_FORCE_LIMITS",
    "DEFAULT_TARGET_DB",
    "TARGET_METRIC",
    "ORDERS_METRIC",
    "GRID_SETTINGS",
    "BANDWIDTH_RULES",
    "actuator",
    "parse_limits",
    "check_target",
    "default_controllers",
    "plan_sizing",
]

RIG = "realistic"  # the rig the actuator is sized on (gear_env.rig.realistic_rig)
RIG_SLEW_RATE = float(PIEZO_ACTUATOR["actuator_slew_rate"])  # N/s: PD200 on the 5 kN stack (gear_env.actuators)
RIG_BANDWIDTH = float(PIEZO_ACTUATOR["actuator_bandwidth"])  # Hz: the same pair, 63 kHz uF / 3.5 uF
SLEW_MULTIPLES: tuple[float, ...] = (1.0, 3.0, 10.0, 30.0, 100.0)  # of RIG_SLEW_RATE: a log grid, ~3x apart
SLEW_RATES: tuple[float, ...] = tuple(m * RIG_SLEW_RATE for m in SLEW_MULTIPLES) + (0.0,)  # 0: no slew limit
FORCE_LIMITS: tuple[float, ...] = (STACK_BLOCKED_FORCE, 2.0 * STACK_BLOCKED_FORCE, 4.0 * STACK_BLOCKED_FORCE)
QUICK_SLEW_RATES: tuple[float, ...] = (RIG_SLEW_RATE, 0.0)  # --quick: the rig's actuator and an ideal one
QUICK_FORCE_LIMITS: tuple[float, ...] = (STACK_BLOCKED_FORCE,)
DEFAULT_TARGET_DB = -10.0  # the housing acceleration change the actuator must allow (the sizing question)
TARGET_METRIC = "housing_acc_rms_change_db"  # the target is on the total housing acceleration
ORDERS_METRIC = "housing_acc_orders_change_db"  # reported beside it: the mesh-order lines 1-3 (the whine)
BANDWIDTH_RULES = ("scaled", "pd200")  # how the bandwidth follows the grid point (actuator)
GRID_SETTINGS = ("actuator_slew_rate", "actuator_bandwidth", "force_limit")  # set by the grid, not --episode


def actuator(slew_rate: float, force_limit: float, bandwidth_rule: str = "scaled") -> dict[str, float]:
    """The actuator of a grid point (module docstring): its episode settings and what it is made of.

    ``bandwidth_rule`` (:data:`BANDWIDTH_RULES`): ``"scaled"``, the bandwidth rises with the current
    (PD200 channels in parallel); ``"pd200"``, one PD200's small-signal bandwidth on the stack
    (``63 kHz uF / C``) whatever the current, so that only the slew limit grows (and slew rate 0 keeps
    the lag): the grid then tells the slew limit's share from the bandwidth's.

    ``settings``-like keys ``actuator_slew_rate``, ``actuator_bandwidth``, ``force_limit`` (for
    :meth:`EpisodeSpec.with_`), and ``capacitance_uF`` (the stack), ``peak_current_A`` and
    ``rms_current_A`` (the amplifier), ``pd200_channels`` (``rms_current_A / 0.9 A``); the currents
    and channels are ``inf`` for slew rate 0 (no limit).

    >>> a = actuator(1.2e7, 5000.0)
    >>> a["actuator_bandwidth"], round(a["peak_current_A"], 2), round(a["capacitance_uF"], 2)
    (18000.0, 1.26, 3.5)
    >>> actuator(0.0, 20000.0)["actuator_bandwidth"]
    0.0
    """
    slew, force = float(slew_rate), float(force_limit)
    capacitance = STACK_CAPACITANCE * force / STACK_BLOCKED_FORCE  # F: the area grows with the blocked force
    force_per_volt = STACK_FORCE_PER_VOLT * force / STACK_BLOCKED_FORCE  # N/V at the same 150 V
    if bandwidth_rule not in BANDWIDTH_RULES:
        raise ValueError(f"bandwidth rule {bandwidth_rule!r} is unknown: choose from {', '.join(BANDWIDTH_RULES)}")
    single = RIG_BANDWIDTH * (STACK_BLOCKED_FORCE / force)  # one PD200 on this stack: 63 kHz uF / C
    if slew > 0.0:
        peak = slew * capacitance / force_per_volt
        bandwidth = single * (slew / RIG_SLEW_RATE) if bandwidth_rule == "scaled" else single
    else:
        peak, bandwidth = math.inf, (0.0 if bandwidth_rule == "scaled" else single)
    rms = peak / math.sqrt(2.0)
    return {
        "actuator_slew_rate": slew,
        "actuator_bandwidth": bandwidth,
        "force_limit": force,
        "capacitance_uF": capacitance * 1e6,
        "peak_current_A": peak,
        "rms_current_A": rms,
        "pd200_channels": rms / AMPLIFIER_RMS_CURRENT,
    }


def parse_limits(value: Any, where: str, allow_zero: bool) -> tuple[float, ...]:
    """Grid values from ``"1.2e7,3.6e7,0"`` or a list: finite numbers, ``> 0`` (``>= 0`` with ``allow_zero``),
    none twice; a ``ValueError`` naming ``where`` otherwise."""
    items = [s.strip() for s in value.split(",")] if isinstance(value, str) else list(value)
    items = [s for s in items if not (isinstance(s, str) and not s)]
    if not items:
        raise ValueError(f"{where}: no value given: give a comma-separated list, e.g. 1.2e7,1.2e8")
    bound = ">= 0" if allow_zero else "> 0"
    out: list[float] = []
    for s in items:
        try:
            x = float(s) if not isinstance(s, bool) else math.nan
        except (TypeError, ValueError):
            raise ValueError(f"{where}: {s!r} is not a number") from None
        if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
            raise ValueError(f"{where}: {s!r} is invalid: each value must be a finite number {bound}")
        if x in out:
            raise ValueError(f"{where}: {x:g} is listed twice")
        out.append(x)
    return tuple(out)


def check_target(value: Any, where: str = "--target-db") -> float:
    """The target housing change in dB: a finite negative number (a reduction)."""
    try:
        x = float(value) if not isinstance(value, bool) else math.nan
    except (TypeError, ValueError):
        raise ValueError(f"{where}: {value!r} is not a number: give a reduction in dB, e.g. -10") from None
    if not math.isfinite(x) or x >= 0.0:
        raise ValueError(f"{where}: {value!r} is invalid: give a reduction, a finite negative dB value, e.g. -10")
    return x


def default_controllers(quick: bool) -> list[str]:
    """The controllers sized by default: the standard set (quick: the quick set) without the reference;
    ``rl`` only when its realistic-rig model is there (it has no policy to run otherwise)."""
    names = [n for n in (QUICK_CONTROLLERS if quick else STANDARD_CONTROLLERS) if n != REFERENCE_CONTROLLER]
    if "rl" in names:
        from controllers.rl.policy import default_model

        if not (default_model(RIG) / "model.zip").is_file():
            names.remove("rl")
    return names


def _sizing_base(bench, frequencies, seeds, episode):
    """``(frequencies, seeds, base spec)`` on the realistic rig; grid settings in ``episode`` are refused."""
    given = sorted(set(episode or {}) & set(GRID_SETTINGS))
    if given:
        raise ValueError(
            f"--episode {', '.join(given)}: the sizing grid sets the actuator: use --slew-rates and --force-limits"
        )
    if (episode or {}).get("rig", RIG) != RIG:
        raise ValueError("--episode rig: gear-bench sizing runs on the realistic rig only")
    return episode_grid(bench, frequencies, seeds, episode, rig=RIG)


def plan_sizing(
    *,
    quick: bool = False,
    controllers: Sequence[str] | None = None,
    frequencies: Any = None,
    seeds: Any = None,
    slew_rates: Any = None,
    force_limits: Any = None,
    target_db: Any = DEFAULT_TARGET_DB,
    episode: dict[str, Any] | None = None,
    plugins: Sequence[str] = (),
    bandwidth_rule: str = "scaled",
) -> tuple[list[Task], dict[str, Any]]:
    """The tasks and manifest of ``gear-bench sizing``; raises ``ValueError`` on bad arguments.

    ``slew_rates`` (N/s, ``0`` = no limit) and ``force_limits`` (N): the grid (default
    :data:`SLEW_RATES` x :data:`FORCE_LIMITS`; quick :data:`QUICK_SLEW_RATES` x
    :data:`QUICK_FORCE_LIMITS`); ``target_db``: the housing acceleration change to reach. Each
    manifest entry of a controlled task names its grid point (``slew_rate``, ``force_limit``,
    ``actuator_bandwidth``). ``bandwidth_rule``: see :func:`actuator`.
    """
    if bandwidth_rule not in BANDWIDTH_RULES:
        raise ValueError(f"--bandwidth-rule {bandwidth_rule!r} is unknown: choose from {', '.join(BANDWIDTH_RULES)}")
    bench = QUICK if quick else STANDARD
    if slew_rates is None:
        slew_rates = QUICK_SLEW_RATES if quick else SLEW_RATES
    if force_limits is None:
        force_limits = QUICK_FORCE_LIMITS if quick else FORCE_LIMITS
    slews = parse_limits(slew_rates, "--slew-rates", allow_zero=True)
    forces = parse_limits(force_limits, "--force-limits", allow_zero=False)
    target = check_target(target_db)
    plugins = tuple(plugins)
    names = list(dict.fromkeys(controllers)) if controllers is not None else default_controllers(quick)
    names = [n for n in names if n != REFERENCE_CONTROLLER]
    if not names:
        raise ValueError(f"--controllers: name at least one controller besides the reference {REFERENCE_CONTROLLER}")
    check_controllers([*names, REFERENCE_CONTROLLER], plugins)
    freqs, seed_list, base = _sizing_base(bench, frequencies, seeds, episode)
    for s in slews:  # every actuator of the grid is a valid environment before anything runs
        for fl in forces:
            try:
                base.with_(**{k: actuator(s, fl, bandwidth_rule)[k] for k in GRID_SETTINGS})
            except ValueError as exc:
                raise ValueError(f"actuator grid point slew rate {s:g} N/s, force limit {fl:g} N: {exc}") from None
    tasks, entries = [], []
    for f in freqs:
        spec = base.with_(frequency=f)
        for seed in seed_list:
            ref = reference_task(spec, seed, REFERENCE_CONTROLLER, plugins)
            tasks.append(ref)
            entries.append(manifest_entry(ref, ref, group="reference", rig=RIG))
            for s in slews:
                for fl in forces:
                    act = actuator(s, fl, bandwidth_rule)
                    at = spec.with_(**{k: act[k] for k in GRID_SETTINGS})
                    for name in names:
                        t = tuned_task(name, at, seed, {}, plugins, group="sizing")
                        tasks.append(t)
                        point = {"slew_rate": s, "force_limit": fl, "actuator_bandwidth": act["actuator_bandwidth"]}
                        entries.append(manifest_entry(t, ref, rig=RIG, **point))
    specific = {
        "controllers": names,
        "slew_rates": list(slews),
        "force_limits": list(forces),
        "target_db": target,
        "target_metric": TARGET_METRIC,
        "bandwidth_rule": bandwidth_rule,
        "rig": RIG,
    }
    return tasks, plan_manifest(
        "sizing", bench.name, REFERENCE_CONTROLLER, base, freqs, seed_list, plugins, entries, specific
    )
