"""What every ``gear-bench`` plan shares: the episode of a plan, its reference tasks, its manifest.

A plan (:func:`gear_bench.standard.plan.plan_run`, :func:`gear_bench.sweeps.plan.plan_sweep`,
:func:`gear_bench.fronts.plan.plan_fronts`, :func:`gear_bench.scenarios.plan.plan_scenarios`) checks
its arguments (``ValueError`` naming the bad one) and returns ``(tasks, manifest)``; nothing runs
and nothing is written. Each controller task is paired with its uncontrolled reference task (same
episode and seed, the ``none`` controller); the manifest lists every task with its reference.
"""

from __future__ import annotations

from typing import Any

from gear_bench.core import options as opt
from gear_bench.core.episodes import EpisodeSpec, parse_frequencies, rig_spec
from gear_bench.core.runner import Task, label_of

__all__ = [
    "episode_spec",
    "reference_task",
    "manifest_entry",
    "plan_manifest",
    "episode_grid",
    "with_references",
    "tuned_task",
]


def episode_spec(base: EpisodeSpec, episode: dict[str, Any] | None) -> EpisodeSpec:
    """``base`` with a user's episode settings (``--episode`` / ``episode:``) on top, checked."""
    if not episode:
        return base
    given = opt.episode_settings(dict(episode), "episode")
    d = base.to_dict() | given
    d["sensors"] = tuple(d["sensors"])
    d["actuators"] = tuple(d["actuators"])
    try:
        if base.rig == "realistic" and "sensor_noise" not in given:  # the rig's noise follows the sensors
            from gear_env.rig import rig_sensor_noise

            d["sensor_noise"] = 0.0
            d["sensor_noise"] = rig_sensor_noise(EpisodeSpec.from_dict(d).env)
        return EpisodeSpec.from_dict(d)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"episode settings: {exc}") from None


def reference_task(spec: EpisodeSpec, seed: int, reference: str, plugins: tuple[str, ...]) -> Task:
    """The uncontrolled run a task is compared with: the ``reference`` controller on the same episode and seed."""
    return Task(reference, spec, seed, {}, plugins, label=reference, group="standard")


def manifest_entry(t: Task, ref: Task, **extra: Any) -> dict[str, Any]:
    """A task's line in the manifest: its key, its reference's key, what it runs, and ``extra``."""
    return {
        "key": t.key,
        "reference_key": ref.key,
        "label": t.display,
        "group": t.group,
        "controller": t.controller,
        "kwargs": t.kwargs,
        "frequency": t.spec.frequency,
        "seed": t.seed,
        **extra,
    }


def episode_grid(bench, frequencies: Any, seeds: Any, episode: dict[str, Any] | None, rig: str = "paper"):
    """``(frequencies, seeds, base spec)`` of a plan: the given ones, checked, or the preset's; the base spec
    on rig ``rig`` (:func:`gear_bench.core.episodes.rig_spec`) with the user's ``episode`` settings on top."""
    freqs = parse_frequencies(bench.frequencies if frequencies is None else frequencies)
    seed_list = opt.check_seeds(bench.seeds if seeds is None else seeds, "seeds")
    return freqs, seed_list, episode_spec(rig_spec(bench.spec, rig), episode)


def with_references(base: EpisodeSpec, freqs, seed_list, reference: str, plugins: tuple[str, ...]):
    """``(spec, seed, reference task)`` for every frequency and seed, in that order."""
    for f in freqs:
        spec = base.with_(frequency=f)
        for s in seed_list:
            yield spec, s, reference_task(spec, s, reference, plugins)


def plan_manifest(kind, preset_name, reference, base, freqs, seeds, plugins, entries, specific) -> dict[str, Any]:
    """The manifest of a plan: what was planned (``tasks``) and from which settings."""
    head = {"kind": kind, "preset": preset_name, "reference": reference, **specific, "spec": base.to_dict()}
    return {**head, "frequencies": list(freqs), "seeds": list(seeds), "plugins": list(plugins), "tasks": entries}


def tuned_task(name: str, spec: EpisodeSpec, seed: int, kwargs: dict[str, Any], plugins, group: str) -> Task:
    """A controller's task on the preset of its episode's rig (``"standard"`` on the paper's, ``"realistic"``):
    at an untuned frequency, the settings tuned nearest.

    The rule of ``controllers.make(name, env=env)`` (:func:`controllers.presets.tuned_frequency`); the
    tuned frequency is then part of the task's key.
    """
    from controllers.presets import rig_preset, tuned_frequency

    preset = rig_preset(spec.rig)
    return Task(
        name,
        spec,
        seed,
        kwargs,
        plugins,
        label=label_of(name, kwargs, preset),
        group=group,
        preset=preset,
        preset_frequency=tuned_frequency(name, spec.frequency, preset),
    )
