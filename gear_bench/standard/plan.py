"""The plan of ``gear-bench run``: every standard controller and the claims' runs on the standard episodes.

:func:`plan_run` checks every argument (``ValueError`` naming it) and returns ``(tasks,
manifest)``; nothing runs and nothing is written here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from gear_bench.claims import catalog as claims_mod
from gear_bench.core.episodes import QUICK, REFERENCE_CONTROLLER, STANDARD, parse_rigs
from gear_bench.core.plan import episode_grid, manifest_entry, plan_manifest, tuned_task, with_references
from gear_bench.core.runner import Task, check_controllers, label_of, load_plugins

__all__ = ["plan_run"]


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
    rig: Any = "all",
) -> tuple[list[Task], dict[str, Any]]:
    """The tasks and manifest of ``gear-bench run``; raises ``ValueError`` on bad arguments.

    ``rig``: ``"all"`` (default), ``"paper"``, ``"realistic"`` (:func:`gear_bench.core.episodes.parse_rigs`);
    every controller runs on each. A controller of the standard set runs the tuned settings of its
    rig (``controllers.presets`` ``"standard"`` on the paper's, ``"realistic"``) at each frequency
    with its ``overrides`` merged on top, key by key; the claims' runs (about the paper: on its rig
    only) are their literal settings on the class defaults.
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
    rigs = parse_rigs(rig)
    tasks: list[Task] = []
    entries: list[dict[str, Any]] = []
    specs: dict[str, Any] = {}
    for r in rigs:
        freqs, seed_list, base = episode_grid(preset, frequencies, seeds, episode, rig=r)
        specs[r] = base.to_dict()
        for spec, s, ref in with_references(base, freqs, seed_list, reference, plugins):
            if reference not in names:
                tasks.append(ref)
                entries.append(manifest_entry(ref, ref, group="reference", rig=r))
            for name in names:
                t = tuned_task(name, spec, s, overrides.get(name, {}), plugins, group="standard")
                tasks.append(t)
                entries.append(manifest_entry(t, ref, rig=r))
            if claims and r == "paper":
                for run_name, cname, kw, cf in claims_mod.claim_tasks_needed():
                    if cf != spec.frequency or cname not in registered:
                        continue
                    t = Task(cname, spec, s, kw, plugins, label=label_of(cname, kw), group="claims", preset=None)
                    tasks.append(t)
                    entries.append(manifest_entry(t, ref, claim_run=run_name, rig=r))
    specific = {"controllers": names, "not_registered": not_registered, "rigs": list(rigs), "rig_specs": specs}
    first = episode_grid(preset, frequencies, seeds, episode, rig=rigs[0])[2]
    return tasks, plan_manifest("run", preset.name, reference, first, freqs, seed_list, plugins, entries, specific)
