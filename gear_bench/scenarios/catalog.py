"""The non-stationary scenarios: named, documented episodes in which the operation changes.

A standard episode (:mod:`gear_bench.core.episodes`) holds one speed, one load and one plant for
400 mesh periods; a scenario changes them while the controller runs, through the
environment's ``schedule`` (piecewise-linear tables of ``(time, value)``, constant before the
first and after the last point; :class:`gear_env.config.EnvConfig`): in mesh periods
(``schedule_time="mesh_periods"``) for the changes at constant speed, in seconds for the run-ups,
whose speed a drive imposes (:mod:`gear_env.schedule`: the speed change's inertia torque acts).
Each scenario is one or more *cases* (an :class:`~gear_bench.core.episodes.EpisodeSpec` each:
the standard episodes with a changed setting have one case per standard frequency), with
the times of its changes, which the metrics (:mod:`gear_bench.scenarios.metrics`) measure
the re-convergence after.

======================  =========================================================================
``run-up``              the speed ramps ``Omega`` 0.4 -> 2.6 (period-1, quasi-periodic and chaotic
                        motion) linearly in time over 1 s (:data:`RAMP_SECONDS`), after 50 mesh
                        periods at 0.4 and before 50 at 2.6: 9,106 mesh periods in all (on the
                        realistic rig in 0.5 s, below)
``run-down``            the reverse, 2.6 -> 0.4 (gear systems jump: the two differ)
``load-step``           at 0.52: the mean mesh force ``F0`` steps by +50 % at mesh period 200 and
                        back at 400 (each step a one-mesh-period ramp), 600 in all
``bearing-change``      at 0.52: the pinion bearing's stiffness drops by 20 % at mesh period 200
                        (the secondary path changes), 600 in all; a second case runs the changed
                        plant from the start, so a controller identified on it is the yardstick
``tooth-crack``         at 0.52: a root crack through half the root half thickness of pinion tooth 0
                        (its pair loses 1-30 % of its stiffness along the path of contact,
                        ``gear_env.tooth_crack``), from mesh period 270 (10 pinion revolutions
                        of 27 mesh periods), 810 in all
``noisy-sensors``       the standard episodes (0.52, 1.05, 2.49) with the sensor noise of an
                        capacitive probe (:func:`gear_env.sensors.probe_noise`: 0.013 b_c at 0.52)
``real-actuator``       the standard episodes with a piezo actuator's bandwidth and slew rate
                        (:data:`gear_env.actuators.PIEZO_ACTUATOR`)
======================  =========================================================================

On the paper rig sampling stays tachometer-synchronous (20 samples per mesh period at any speed), so mesh
period ``t`` of a scenario is sample ``t * samples_per_mesh``.

The seeds are those of the standard episode: a seeded start on the attractor
(``burn_in_jitter_periods``) and a seeded identification excitation (``seeded_identification``).
A scenario whose settings the environment does not have (yet) is *unavailable*: :meth:`Scenario.cases` raises
:class:`Unavailable` naming the missing setting, and the report says so instead of a number.

The run-ups are run-ups a motor can drive: a ramp linear in time is a constant angular
acceleration, ``alpha_1 = (omega_n / z1) 2.2 / 1 s = 3,074 rad/s^2`` on the pinion shaft, which
takes the drive an inertia torque of 43.4 N m (the train's 0.0141 kg m^2 on the motor shaft),
0.68 times the rated drive torque of 63.4 N m (limit:
:data:`gear_env.schedule.MAX_INERTIA_TORQUE_RATIO`: 2), and raises the mean mesh force by 593 N (of
2 kN) during the run-up, lowers it as much during the run-down. The ramp's length is a cost: with
its 9,006 mesh periods a run-up episode lasts 9,106 mesh periods (182,120 samples), 6.1 times an
episode of 1,500 mesh periods that sweeps the same range in 1,400 (0.198 s: 483 N m of inertia
torque at 2.6, 7.6 rated drive torques, which only a frequency sweep, ``speed_change="sweep"``,
models). A faster ramp is cheaper and loads the mesh more (0.5 s: 87 N m, +1.19 kN); the shortest
the limit allows over this range is 0.34 s. ``--quick`` (:data:`QUICK_SCALE`) keeps the
acceleration and shortens the ramp, which then covers that fraction of the speed range
(0.4 -> 0.84, 2.6 -> 2.16).

**The realistic rig** (``--rig realistic``, :func:`gear_env.rig.realistic_rig`: the housing on its mounts,
the accelerometers and probes with their noise, the piezo stack actuators, a fixed 100 kHz with one sample
of latency; :func:`scenario_env`) runs the same scenarios with three differences:

- its run-ups and run-downs (:data:`REALISTIC_SCENARIOS`) ramp 0.4 <-> 2.6 in
  :data:`REALISTIC_RAMP_SECONDS` = 0.5 s, with the same 50 mesh periods before and after (4,603 mesh
  periods in all). A motor can drive it: ``alpha_1 = 6,147 rad/s^2`` takes an inertia torque of 86.7 N m,
  1.37 rated drive torques (within the 2 of :data:`gear_env.schedule.MAX_INERTIA_TORQUE_RATIO`; the
  shortest ramp allowed is 0.34 s) and raises the mean mesh force by 1.19 kN (of 2 kN) during the run-up,
  lowers it as much during the run-down (``speed_change="driven"``). The rig samples at a fixed rate, so
  a second is 100,000 samples whatever the speed: the 0.5 s ramp is 52,404 samples (at 0.4 the sample
  holds 0.024 mesh periods, at 2.6 0.156), the paper rig's 1 s ramp would be 102,000 here; the half
  second keeps the scenario set on both rigs within its time budget
  (``benchmarks/scenarios_timing.py``) and still sweeps through every motion state and the housing's
  mount modes (the resonances cross the mesh orders during the ramp). ``--quick`` keeps the acceleration,
  as on the paper rig (0.4 -> 0.84, 2.6 -> 2.16).
- ``noisy-sensors`` and ``real-actuator`` do not run on it: its standard episodes already carry the
  sensors' noise and the piezo actuator (``gear-bench run --rig realistic`` is those scenarios).
- the changes at constant speed (``load-step``, ``bearing-change``, ``tooth-crack``) keep their times in
  mesh periods; at 0.52 a mesh period is 32.0 samples of the 100 kHz controller.

Its episodes are scored on the housing acceleration (:mod:`gear_bench.scenarios.metrics`).

>>> sorted(SCENARIOS) == sorted(SCENARIO_NAMES)
True
>>> parse_scenarios("load-step,run-up")
('load-step', 'run-up')
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from controllers.presets import ONLINE_MODELLING as _ONLINE_PRESETS
from gear_bench.core.episodes import (
    BENCH_REWARD,
    STANDARD_FREQUENCIES,
    STANDARD_JITTER_PERIODS,
    EpisodeSpec,
    bench_env_config,
)
from gear_env.config import EnvConfig
from gear_env.rig import RIGS, realistic_rig

__all__ = [
    "Scenario",
    "Case",
    "Unavailable",
    "SCENARIOS",
    "SCENARIO_NAMES",
    "REALISTIC_SCENARIOS",
    "get_scenario",
    "scenario_env",
    "parse_scenarios",
    "QUICK_SCALE",
    "ONLINE_MODELLING",
]

QUICK_SCALE = 0.2  # --quick: every scenario's times (and length) times this
# online modelling of the whole path on the paper rig (the rig's settings: controllers.presets.ONLINE_MODELLING,
# the vsmfxlms+online entries the scenarios run)
ONLINE_MODELLING: dict[str, Any] = dict(_ONLINE_PRESETS["standard"])
# the extra run of online modelling: the registered controller on its rig's preset
_ONLINE_RUN = ("vsmfxlms+online", "vsmfxlms+online", {}, "vsmfxlms")


class Unavailable(ValueError):
    """A scenario needs an environment setting or helper that this installation does not have."""


@dataclass(frozen=True)
class Case:
    """One episode of a scenario: its label, start frequency and environment settings.

    ``role`` is ``"main"`` for the scenario's episode(s), ``"yardstick"`` for a comparison
    episode (e.g. the changed plant from the start, its controller identified on it);
    ``only``: the controllers run on it (empty: all).
    """

    label: str
    frequency: float
    settings: dict[str, Any]
    role: str = "main"
    only: tuple[str, ...] = ()


@dataclass(frozen=True)
class Scenario:
    """A named, documented non-stationary episode (see the module docstring for the list).

    ``build(scale)`` returns the cases (times multiplied by ``scale``); ``changes`` are
    ``(mesh period, what)`` at ``scale = 1``; ``timeline(scale)``, when given, returns the length and
    the change times (mesh periods) at ``scale`` for a scenario whose times do not simply scale (a
    run-up in seconds); ``window_periods`` is the length of the windows
    the re-convergence time is measured in (whole mesh periods, one pinion revolution for
    the cracked tooth, whose excitation repeats once a revolution); ``steps``: the changes
    are steps, after which a re-convergence time is measured (not for a ramp); ``extra``
    lists extra controller runs ``(label, controller, kwargs, with)`` besides the standard set,
    made when the controller ``with`` is among those of the run.
    """

    name: str
    summary: str
    n_mesh_periods: int
    build: Callable[[float], tuple[Case, ...]]
    changes: tuple[tuple[float, str], ...] = ()
    window_periods: int = 5
    steps: bool = True
    extra: tuple[tuple[str, str, dict[str, Any], str], ...] = field(default=())
    timeline: Callable[[float], tuple[float, tuple[float, ...]]] | None = None
    not_on: dict[str, str] = field(default_factory=dict)  # rig -> why the scenario does not run on it

    def length(self, scale: float = 1.0) -> int:
        """Mesh periods of the episode at ``scale``."""
        n = self.timeline(scale)[0] if self.timeline is not None else self.n_mesh_periods * scale
        return max(1, int(round(n)))

    def change_times(self, scale: float = 1.0) -> tuple[float, ...]:
        """The mesh periods of the changes at ``scale``."""
        if self.timeline is not None:
            return self.timeline(scale)[1]
        return tuple(t * scale for t, _ in self.changes)

    def cases(self, scale: float = 1.0, rig: str = "paper") -> tuple[tuple[Case, EpisodeSpec], ...]:
        """``(case, spec)`` of every case on rig ``rig``; :class:`Unavailable` when a setting is missing or the
        scenario does not run on that rig (``not_on``)."""
        if rig in self.not_on:
            raise Unavailable(self.not_on[rig])
        out = []
        for case in self.build(scale):
            settings = {**COMMON_SETTINGS, **case.settings}
            missing = [k for k in settings if k not in EnvConfig.field_names()]
            if missing:
                raise Unavailable(
                    f"scenario {self.name!r} needs the environment setting(s) {missing}, "
                    "which this gear_env does not have"
                )
            env = scenario_env(rig, case.frequency, settings)
            spec = EpisodeSpec(env, n_mesh_periods=self.length(scale), seeded_identification=True, rig=rig)
            out.append((case, spec))
        return tuple(out)


def scenario_env(rig: str, frequency: float, settings: dict[str, Any]) -> EnvConfig:
    """The settings of a scenario episode on rig ``rig`` at start frequency ``frequency``: the paper rig's
    (:func:`gear_bench.core.episodes.bench_env_config`) or the realistic rig's (:func:`gear_env.rig.realistic_rig`,
    its sensor noise following its sensors and rate), with the benchmark's reward and the case's ``settings``."""
    if rig == "paper":
        return bench_env_config(excitation_frequency=frequency, **settings)
    if rig == "realistic":
        return realistic_rig(frequency, **{"reward": BENCH_REWARD, **settings})
    raise ValueError(f"rig {rig!r} is unknown: choose from {', '.join(RIGS)}")


# settings every scenario episode gets: the seeds of the standard episode (gear_bench.core.episodes): a seeded
# start on the attractor; EpisodeSpec.seeded_identification: a seeded identification excitation
COMMON_SETTINGS: dict[str, Any] = {"burn_in_jitter_periods": STANDARD_JITTER_PERIODS}


def _in_mesh_periods(schedule: dict[str, Any]) -> dict[str, Any]:
    """The settings of a schedule timed in mesh periods (the changes at constant speed)."""
    return {"schedule": schedule, "schedule_time": "mesh_periods"}


def _step(values: list[tuple[float, float]], s: float, before: float = 1.0) -> list[tuple[float, float]]:
    """Steps at the given times (each a one-mesh-period ramp, times strictly increasing)."""
    out, level = [], before
    for t, v in values:
        out += [(t * s, level), (t * s + 1.0, v)]
        level = v
    return out


def _load_step(s: float) -> tuple[Case, ...]:
    return (Case("0.52", 0.52, _in_mesh_periods({"load_factor": _step([(200, 1.5), (400, 1.0)], s)})),)


def _bearing_change(s: float) -> tuple[Case, ...]:
    changed = _in_mesh_periods({"bearing1_stiffness_factor": [(0.0, 0.8)]})
    return (
        Case("0.52", 0.52, _in_mesh_periods({"bearing1_stiffness_factor": _step([(200, 0.8)], s)})),
        Case("0.52 changed plant", 0.52, changed, role="yardstick", only=("vsmfxlms",)),
    )


def _tooth_crack(s: float) -> tuple[Case, ...]:
    crack = {**_in_mesh_periods({"crack_depth": _step([(270, 0.5)], s, before=0.0)}), "cracked_tooth": 0}
    return (Case("0.52", 0.52, crack),)


def _from_module(module: str, attr: str, what: str) -> Any:
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError):
        raise Unavailable(f"{what} needs {module}.{attr}, which this gear_env does not have") from None


def _standard(settings: Callable[[float], dict[str, Any]]) -> Callable[[float], tuple[Case, ...]]:
    def build(s: float) -> tuple[Case, ...]:
        return tuple(Case(f"{f:g}", f, settings(f)) for f in STANDARD_FREQUENCIES)

    return build


def _noisy(f: float) -> dict[str, Any]:
    probe_noise = _from_module("gear_env.sensors", "probe_noise", "noisy-sensors")
    return {"sensor_noise": float(probe_noise(bench_env_config(excitation_frequency=f)))}


def _actuator(f: float) -> dict[str, Any]:
    return dict(_from_module("gear_env.actuators", "PIEZO_ACTUATOR", "real-actuator"))


# a run-up's practitioner's answers: the filter bank scheduled by speed (controllers.scheduled), online modelling,
# and one filter whose path model follows the tachometer speed (controllers.path_tracking), alone and around
# velocity feedback
TRACKING_RUNS = (
    ("vsmfxlms-tracking", "vsmfxlms-tracking", {}, "vsmfxlms"),
    ("vsmfxlms+vfb-tracking", "vsmfxlms+vfb-tracking", {}, "vsmfxlms"),
)
RUN_EXTRA = (("vsmfxlms-scheduled", "vsmfxlms-scheduled", {}, "vsmfxlms"), _ONLINE_RUN, *TRACKING_RUNS)

RAMP_SECONDS = 1.0  # s, the paper rig's run-up ramp 0.4 -> 2.6 (module docstring: its inertia torque and its cost)
REALISTIC_RAMP_SECONDS = 0.5  # s, the realistic rig's (module docstring: the drive, the 100 kHz samples, the budget)
RAMP_MARGIN_PERIODS = 50.0  # mesh periods at the start speed before the ramp, and at the end speed after it
# mesh frequency (Hz) per unit Omega of the scenarios' gear (default parameters): the ramp's mesh periods
_MESH_HZ_PER_OMEGA = EnvConfig().params.natural_frequency / (2.0 * math.pi)


def _ramp_timeline(a: float, b: float, s: float, seconds: float) -> tuple[float, float, float, float, float, float]:
    """``(t0, t1, end speed, n0, n1, n)`` of the run ``a -> b`` in ``seconds`` at scale ``s``: the ramp from ``t0``
    to ``t1`` seconds, at mesh periods ``n0`` to ``n1`` of ``n``. The scale shortens the margins and the ramp and
    keeps the acceleration, so the ramp covers the fraction ``s`` of the speed range."""
    end = round(a + (b - a) * s, 9)
    margin = RAMP_MARGIN_PERIODS * s
    t0 = margin / (a * _MESH_HZ_PER_OMEGA)
    t1 = t0 + seconds * s
    n1 = margin + _MESH_HZ_PER_OMEGA * 0.5 * (a + end) * seconds * s  # the integral of the mesh frequency
    return t0, t1, end, margin, n1, n1 + margin


def _run(a: float, b: float, seconds: float) -> Callable[[float], tuple[Case, ...]]:
    def build(s: float) -> tuple[Case, ...]:
        t0, t1, end, *_ = _ramp_timeline(a, b, s, seconds)
        ramp = {"excitation_frequency": [(0.0, a), (t0, a), (t1, end)]}
        return (Case(f"{a:g}->{end:.4g}", a, {"schedule": ramp, "schedule_time": "seconds"}),)

    return build


def _speed_ramp(name: str, a: float, b: float, seconds: float = RAMP_SECONDS) -> Scenario:
    def timeline(s: float) -> tuple[float, tuple[float, ...]]:
        *_, n0, n1, n = _ramp_timeline(a, b, s, seconds)
        return n, (n0, n1)

    n, (n0, n1) = timeline(1.0)
    what = (
        f"speed ramp Omega {a:g} -> {b:g} in {seconds:g} s (constant acceleration), "
        f"mesh periods {n0:.0f}-{n1:.0f} of {n:.0f}"
    )
    changes = ((n0, "ramp starts"), (n1, "ramp ends"))
    build = _run(a, b, seconds)
    return Scenario(name, what, int(round(n)), build, changes, steps=False, extra=RUN_EXTRA, timeline=timeline)


_SCENARIO_LIST = (
    _speed_ramp("run-up", 0.4, 2.6),
    _speed_ramp("run-down", 2.6, 0.4),
    Scenario(
        "load-step",
        "Omega 0.52; F0 +50 % at mesh period 200, back at 400, 600 in all",
        600,
        _load_step,
        ((200.0, "load +50 %"), (400.0, "load back")),
        extra=TRACKING_RUNS,
    ),
    Scenario(
        "bearing-change",
        "Omega 0.52; pinion bearing stiffness -20 % at mesh period 200, 600 in all",
        600,
        _bearing_change,
        ((200.0, "bearing stiffness -20 %"),),
        extra=(_ONLINE_RUN, *TRACKING_RUNS),
    ),
    Scenario(
        "tooth-crack",
        "Omega 0.52; root crack of depth 0.5 in pinion tooth 0 from mesh period 270, 810 in all",
        810,
        _tooth_crack,
        ((270.0, "crack appears"),),
        window_periods=27,
    ),
    Scenario(
        "noisy-sensors",
        "the standard episodes with a capacitive displacement probe's sensor noise",
        400,
        _standard(_noisy),
    ),
    Scenario(
        "real-actuator",
        "the standard episodes with a piezo actuator's bandwidth and slew rate",
        400,
        _standard(_actuator),
    ),
)

SCENARIOS: dict[str, Scenario] = {s.name: s for s in _SCENARIO_LIST}
SCENARIO_NAMES: tuple[str, ...] = tuple(SCENARIOS)

# the realistic rig's own versions of scenarios (module docstring): its run-ups in REALISTIC_RAMP_SECONDS, and the
# scenarios whose change the rig has already
_HAS_ALREADY = (
    "the realistic rig has this already: its standard episodes (gear-bench run --rig realistic) carry {what}, "
    "so the scenario is not run on it"
)
REALISTIC_SCENARIOS: dict[str, Scenario] = {
    "run-up": _speed_ramp("run-up", 0.4, 2.6, REALISTIC_RAMP_SECONDS),
    "run-down": _speed_ramp("run-down", 2.6, 0.4, REALISTIC_RAMP_SECONDS),
    "noisy-sensors": replace(
        SCENARIOS["noisy-sensors"],
        not_on={"realistic": _HAS_ALREADY.format(what="the accelerometers' and the capacitive probes' noise")},
    ),
    "real-actuator": replace(
        SCENARIOS["real-actuator"],
        not_on={"realistic": _HAS_ALREADY.format(what="the piezo stack's bandwidth, slew rate and force limit")},
    ),
}


def get_scenario(name: str, rig: str = "paper") -> Scenario:
    """The scenario called ``name`` as it runs on rig ``rig``; ``ValueError`` listing the known names otherwise."""
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}: choose from {list(SCENARIO_NAMES)} (or all)")
    if rig not in RIGS:
        raise ValueError(f"rig {rig!r} is unknown: choose from {', '.join(RIGS)}")
    if rig == "realistic" and name in REALISTIC_SCENARIOS:
        return REALISTIC_SCENARIOS[name]
    return SCENARIOS[name]


def parse_scenarios(value: Any) -> tuple[str, ...]:
    """Scenario names from ``"all"``, a comma-separated string or a list (checked, in order)."""
    if value is None or (isinstance(value, str) and value.strip().lower() == "all"):
        return SCENARIO_NAMES
    items = value.split(",") if isinstance(value, str) else list(value)
    names = [str(v).strip() for v in items if str(v).strip()]
    if not names:
        raise ValueError(f"no scenario given: choose from {list(SCENARIO_NAMES)} (or all)")
    for n in names:
        get_scenario(n)
    if len(set(names)) != len(names):
        raise ValueError(f"a scenario is listed twice: {names}")
    return tuple(names)
