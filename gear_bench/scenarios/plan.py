"""Planning ``gear-bench scenarios``: the tasks and the manifest of the scenario runs.

Every case of every chosen scenario (:mod:`gear_bench.scenarios.catalog`) is run with each controller
and seed, beside its uncontrolled reference (same case and seed, the ``none`` controller);
the tasks are ordinary :class:`~gear_bench.core.runner.Task` s, so the runs are parallel,
resumable and share the cache (and default folder) of ``gear-bench run``.

Controller settings: the standard set runs the tuned settings of its rig (``controllers.presets``
``"standard"`` on the paper rig, ``"realistic"`` on the realistic one). The presets are tuned at the
standard frequencies 0.52 / 1.05 / 2.49; a case that starts elsewhere (the run-up at 0.4, the
run-down at 2.6) runs the settings tuned at the standard frequency nearest to its *start*, the rule
of ``controllers.make(name, env=env)`` (the tuned frequency is part of the task's key). Nothing
re-tunes a controller while the speed changes: the scenario tests the tuned controller as it is.
The RL policy runs its numpy actor (``fast_eval``, :data:`SCENARIO_KWARGS`), which keeps the
scenario set within its time budget.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from controllers import available as controllers_available
from controllers.presets import rig_preset, tuned_frequency
from gear_bench.core.episodes import QUICK_CONTROLLERS, REFERENCE_CONTROLLER, STANDARD_CONTROLLERS, parse_rigs
from gear_bench.core.options import check_seeds
from gear_bench.core.plan import episode_spec, manifest_entry, reference_task
from gear_bench.core.runner import Task, check_controllers, label_of, load_plugins
from gear_bench.scenarios.catalog import QUICK_SCALE, Unavailable, get_scenario, parse_scenarios

__all__ = ["plan_scenarios", "MANIFEST", "speed_table", "rig_infos"]

MANIFEST = "scenarios_run.json"
# keyword arguments of a standard controller in every scenario run: the RL policy's actor in numpy
# (controllers.rl.policy, fast_eval: >= 10x faster than SB3's predict, equal to float32 round-off)
SCENARIO_KWARGS: dict[str, dict[str, Any]] = {"rl": {"fast_eval": True}}


def speed_table(env: Any) -> list[list[float]] | None:
    """``[[mesh period, Omega], ...]`` of an env's speed schedule (None without one).

    A table in mesh periods as it is; one in seconds at the points of
    :func:`gear_env.schedule.speed_against_mesh_periods` (the speed against the mesh periods elapsed).
    """
    from gear_env.schedule import speed_against_mesh_periods

    table = dict(getattr(env, "schedule", None) or ()).get("excitation_frequency")
    if not table:
        return None
    if env.schedule_time == "mesh_periods":
        return [list(p) for p in table]
    periods, omega = speed_against_mesh_periods(table, env.params.natural_frequency)
    return [[float(n), float(v)] for n, v in zip(periods, omega, strict=True)]


def _controllers(controllers: Sequence[str] | None, quick: bool, plugins: tuple[str, ...]) -> tuple[list, list]:
    import controllers as ctl

    registered = ctl.available()
    if controllers is None:
        wanted = QUICK_CONTROLLERS if quick else STANDARD_CONTROLLERS
        return [c for c in wanted if c in registered], [c for c in wanted if c not in registered]
    names = list(dict.fromkeys(controllers))
    if not names:
        raise ValueError("no controller given: name at least one, e.g. --controllers none,vsmfxlms")
    check_controllers(names, plugins)
    return names, []


def _with_episode(spec: Any, episode: dict[str, Any] | None) -> Any:
    """A case's episode with the ``--episode`` settings on top (on the realistic rig the sensor noise follows
    the sensors and the rate, :func:`gear_bench.core.plan.episode_spec`)."""
    return episode_spec(spec, episode) if episode else spec


def rig_infos(manifest: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """``{rig: {scenario: info}}`` of a scenarios manifest (one written before the rigs: all on the paper rig)."""
    if "rigs" not in manifest:
        return {"paper": manifest["scenarios"]}
    return {r: manifest["scenarios"][r] for r in manifest["rigs"]}


def plan_scenarios(
    *,
    scenarios: Any = "all",
    controllers: Sequence[str] | None = None,
    seeds: Any = None,
    quick: bool = False,
    plugins: Sequence[str] = (),
    reference: str = REFERENCE_CONTROLLER,
    rl_model: str | None = None,
    episode: dict[str, Any] | None = None,
    rig: Any = "all",
) -> tuple[list[Task], dict[str, Any]]:
    """The tasks and manifest of ``gear-bench scenarios``; ``ValueError`` on a bad argument.

    ``seeds``: a number N (0..N-1) or a list (default 3 seeds, ``quick``: one); ``quick``
    shortens every scenario to :data:`~gear_bench.scenarios.catalog.QUICK_SCALE` of its length.
    ``rig``: ``"all"`` (default), ``"paper"`` or ``"realistic"`` (:func:`gear_bench.core.episodes.parse_rigs`):
    every scenario runs on each rig as the catalog defines it there, each controller with its rig's preset
    (``controllers.presets.rig_preset``). Unavailable scenarios (a setting the environment lacks, or a
    scenario the rig does not run) plan no task and are listed in the manifest with the reason.
    ``rl_model``: the ``rl`` controller's model directory (``model_path``; None: the rig's shipped model),
    checked before anything is planned. ``episode``: settings applied on top of every case's episode (e.g.
    ``housing="flexible"``). The manifest's ``scenarios`` are ``{rig: {scenario: info}}`` (:func:`rig_infos`),
    every task entry names its ``rig``.
    """
    plugins = tuple(plugins)
    load_plugins(plugins)
    kwargs = {name: dict(kw) for name, kw in SCENARIO_KWARGS.items()}
    if rl_model is not None:
        from controllers.rl.policy import model_directory

        kwargs.setdefault("rl", {})["model_path"] = str(model_directory(rl_model, "--rl-model")[0].resolve())
    names = parse_scenarios(scenarios)
    rigs = parse_rigs(rig)
    ctl_names, not_registered = _controllers(controllers, quick, plugins)
    check_controllers([reference], plugins)
    seed_list = check_seeds((1 if quick else 3) if seeds is None else seeds, "seeds")
    scale = QUICK_SCALE if quick else 1.0
    tasks: list[Task] = []
    entries: list[dict[str, Any]] = []
    infos: dict[str, dict[str, Any]] = {}
    registered = controllers_available()
    for r in rigs:
        preset = rig_preset(r)
        info: dict[str, Any] = infos.setdefault(r, {})
        for name in names:
            sc = get_scenario(name, r)
            info[name] = {"summary": sc.summary, "changes": list(sc.change_times(scale)), "steps": sc.steps}
            info[name].update(window_periods=sc.window_periods, n_mesh_periods=sc.length(scale))
            try:
                cases = [(case, _with_episode(spec, episode)) for case, spec in sc.cases(scale, r)]
            except Unavailable as exc:
                info[name]["unavailable"] = str(exc)
                continue
            speed = speed_table(cases[0][1].env)
            if speed:  # the speed against mesh periods, for the figures' speed axis
                info[name]["speed"] = speed
            runs = [(c, c, dict(kwargs.get(c, {}))) for c in ctl_names]
            runs += [e[:3] for e in sc.extra if e[3] in ctl_names and e[1] in registered and e[0] not in ctl_names]
            for case, spec in cases:
                for s in seed_list:
                    ref = reference_task(spec, s, reference, plugins)
                    extra = {"scenario": name, "case": case.label, "role": case.role, "rig": r}
                    tasks.append(ref)
                    entries.append(manifest_entry(ref, ref, group="reference", **extra))
                    for label, cname, kw in runs:
                        if (cname == reference and not kw) or (case.only and label not in case.only):
                            continue
                        t = Task(
                            cname,
                            spec,
                            s,
                            dict(kw),
                            plugins,
                            label=label if label != cname else label_of(cname, kw, preset),
                            group="scenario",
                            preset=preset,
                            preset_frequency=tuned_frequency(cname, spec.frequency, preset),
                        )
                        tasks.append(t)
                        entries.append(manifest_entry(t, ref, **extra))
    manifest = {
        "kind": "scenarios",
        "preset": "quick" if quick else "standard",
        "reference": reference,
        "controllers": ctl_names,
        "not_registered": not_registered,
        "rigs": list(rigs),
        "scenarios": infos,
        "scale": scale,
        "seeds": list(seed_list),
        "plugins": list(plugins),
        "tasks": entries,
    }
    return tasks, manifest
