"""Planning a ``gear-bench`` command: the tasks and the manifest of a run or a sweep.

:func:`plan_run` and :func:`plan_sweep` check every argument (``ValueError`` naming it) and return
``(tasks, manifest)``; nothing runs and nothing is written here. Each controller task is paired
with its uncontrolled reference task (same episode and seed, the ``none`` controller).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from . import claims as claims_mod
from . import options as opt
from .episodes import QUICK, REFERENCE_CONTROLLER, STANDARD, EpisodeSpec, parse_frequencies
from .runner import Task, check_controllers, label_of, load_plugins
from .sweeps import expand_grid

__all__ = ["plan_run", "plan_sweep"]


def _spec(base: EpisodeSpec, episode: dict[str, Any] | None) -> EpisodeSpec:
    if not episode:
        return base
    d = base.to_dict() | opt.episode_settings(dict(episode), "episode")
    d["sensors"] = tuple(d["sensors"])
    d["actuators"] = tuple(d["actuators"])
    try:
        return EpisodeSpec.from_dict(d)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"episode settings: {exc}") from None


def _ref_task(spec: EpisodeSpec, seed: int, reference: str, plugins: tuple[str, ...]) -> Task:
    return Task(reference, spec, seed, {}, plugins, label=reference, group="standard")


def _entry(t: Task, ref: Task, **extra: Any) -> dict[str, Any]:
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


def plan_run(
    *,
    quick: bool = False,
    controllers: Sequence[str] | None = None,
    frequencies: Any = None,
    seeds: Any = None,
    overrides: dict[str, dict[str, Any]] | None = None,
    episode: dict[str, Any] | None = None,
    claims: bool = True,
    plugins: Sequence[str] = (),
    reference: str = REFERENCE_CONTROLLER,
) -> tuple[list[Task], dict[str, Any]]:
    """The tasks and manifest of ``gear-bench run``; raises ``ValueError`` on bad arguments.

    A controller of the standard set runs its tuned settings (``controllers.presets``
    ``"standard"``) at each frequency with its ``overrides`` merged on top, key by key; the
    claims' runs are their literal settings on the class defaults.
    """
    import controllers as ctl

    preset = QUICK if quick else STANDARD
    plugins = tuple(plugins)
    load_plugins(plugins)
    registered = ctl.available()
    if reference not in registered:
        raise ValueError(
            f"the uncontrolled reference controller {reference!r} is not registered; registered: {registered}"
        )
    not_registered: list[str] = []
    if controllers is None:
        names = [c for c in preset.controllers if c in registered]
        not_registered = [c for c in preset.controllers if c not in registered]
    else:
        names = list(dict.fromkeys(controllers))
        if not names:
            raise ValueError("no controller given: name at least one, e.g. --controllers none,fxlms")
        check_controllers(names, plugins)
    overrides = dict(overrides or {})
    for name in overrides:
        if name not in names:
            raise ValueError(f"--set names controller {name!r}, which is not in this run: {names}")
    freqs, seed_list, base = episode_grid(preset, frequencies, seeds, episode)
    tasks: list[Task] = []
    entries: list[dict[str, Any]] = []
    for spec, s, ref in with_references(base, freqs, seed_list, reference, plugins):
        if reference not in names:
            tasks.append(ref)
            entries.append(_entry(ref, ref, group="reference"))
        for name in names:
            kw = overrides.get(name, {})
            t = Task(name, spec, s, kw, plugins, label=label_of(name, kw, "standard"), group="standard")
            tasks.append(t)
            entries.append(_entry(t, ref))
        if claims:
            for run_name, cname, kw, cf in claims_mod.claim_tasks_needed():
                if cf != spec.frequency or cname not in registered:
                    continue
                t = Task(cname, spec, s, kw, plugins, label=label_of(cname, kw), group="claims", preset=None)
                tasks.append(t)
                entries.append(_entry(t, ref, claim_run=run_name))
    specific = {"controllers": names, "not_registered": not_registered}
    return tasks, _manifest("run", preset.name, reference, base, freqs, seed_list, plugins, entries, specific)


def plan_sweep(
    *,
    controller: str,
    grid: dict[str, list[Any]],
    fixed: dict[str, Any] | None = None,
    quick: bool = False,
    frequencies: Any = None,
    seeds: Any = None,
    episode: dict[str, Any] | None = None,
    plugins: Sequence[str] = (),
    reference: str = REFERENCE_CONTROLLER,
    preset: str | None = None,
) -> tuple[list[Task], dict[str, Any]]:
    """The tasks and manifest of ``gear-bench sweep``; raises ``ValueError`` on bad arguments.

    ``preset``: the tuned settings the fixed and swept keywords are merged onto (default
    ``None``: the class defaults, as in the paper's Figs. 12-13).
    """
    if preset is not None:
        from controllers.presets import PRESETS

        if preset not in PRESETS:
            raise ValueError(f"preset {preset!r} is unknown: choose from {sorted(PRESETS)} (or none)")
    plugins = tuple(plugins)
    check_controllers([controller, reference], plugins)
    fixed = dict(fixed or {})
    both = set(fixed) & set(grid)
    if both:
        raise ValueError(f"parameter(s) {sorted(both)} are both fixed and swept")
    points = expand_grid(grid)
    bench = QUICK if quick else STANDARD
    freqs, seed_list, base = episode_grid(bench, frequencies, seeds, episode)
    tasks, entries = [], []
    for spec, s, ref in with_references(base, freqs, seed_list, reference, plugins):
        tasks.append(ref)
        entries.append(_entry(ref, ref, group="reference"))
        for pt in points:
            kw = fixed | pt
            t = Task(
                controller,
                spec,
                s,
                kw,
                plugins,
                label=label_of(controller, kw, preset),
                group="sweep",
                preset=preset,
            )
            tasks.append(t)
            entries.append(_entry(t, ref, point=pt))
    specific = {"controller": controller, "controller_preset": preset, "grid": grid, "fixed": fixed}
    return tasks, _manifest("sweep", bench.name, reference, base, freqs, seed_list, plugins, entries, specific)


def episode_grid(bench, frequencies: Any, seeds: Any, episode: dict[str, Any] | None):
    """``(frequencies, seeds, base spec)`` of a plan: the given ones, checked, or the preset's."""
    freqs = parse_frequencies(bench.frequencies if frequencies is None else frequencies)
    seed_list = opt.check_seeds(bench.seeds if seeds is None else seeds, "seeds")
    return freqs, seed_list, _spec(bench.spec, episode)


def with_references(base: EpisodeSpec, freqs, seed_list, reference: str, plugins: tuple[str, ...]):
    """``(spec, seed, reference task)`` for every frequency and seed, in that order."""
    for f in freqs:
        spec = base.with_(frequency=f)
        for s in seed_list:
            yield spec, s, _ref_task(spec, s, reference, plugins)


def _manifest(kind, preset_name, reference, base, freqs, seeds, plugins, entries, specific) -> dict[str, Any]:
    """The manifest of a run or a sweep: what was planned (``tasks``) and from which settings."""
    head = {"kind": kind, "preset": preset_name, "reference": reference, **specific, "spec": base.to_dict()}
    return {**head, "frequencies": list(freqs), "seeds": list(seeds), "plugins": list(plugins), "tasks": entries}
