"""The scenario targets, checked on the seed statistics of the scenario runs.

Each target gives a row ``(target, measured, verdict)``; the verdict is ``met``, ``MISSED``
or ``not measured`` (a scenario is unavailable, or its runs are missing). Lower dB is
better everywhere (a change against the uncontrolled run). Velocity feedback's number is
stated beside the filters' in every row.

The targets ask for non-stationary operation what a practitioner asks of an adaptive controller:

- **ramps, realistic rig** (:func:`rig_rows`): the best adaptive filter (:data:`ADAPTIVE`: any controller that
  adapts a filter) takes at least :data:`AUTHORITY_REDUCTION_DB` off the housing acceleration's mesh orders 1-3
  over the groups where the actuator has authority (mean speed below
  :data:`gear_bench.scenarios.metrics.AUTHORITY_OMEGA`), and raises none of the 40 groups at the orders by more
  than :data:`WORST_GROUP_DB` (in any seed); ``rl`` is within :data:`RL_MARGIN_DB` of the best controller that
  does not learn (the mesh orders over all 40 groups);
- **ramps, paper rig**: the best adaptive filter beats velocity feedback (``error dB``, ``y1``);
- **load step and bearing change** (both rigs): re-convergence within :data:`RECONVERGENCE_PERIODS` mesh periods
  for the best adaptive filter (of those quieter than velocity feedback in both scenarios; VSMFxLMS's beside it); online
  modelling ends within :data:`YARDSTICK_DB` of a filter identified on the changed plant; VSMFxLMS at least
  as good as FxLMS in every case;
- **both rigs** (:func:`overall_rows`): no adaptive filter stopped by its divergence guard and no plant
  diverged in any scenario; the whole scenario set within :data:`WALL_TIME_S` of wall time on 2 cores.
"""

from __future__ import annotations

import math
from typing import Any

from gear_bench.scenarios.metrics import AUTHORITY_OMEGA
from gear_env.metrics import db

__all__ = [
    "target_rows",
    "rig_rows",
    "overall_rows",
    "targets_table",
    "ADAPTIVE",
    "AUTHORITY_REDUCTION_DB",
    "WORST_GROUP_DB",
    "RECONVERGENCE_PERIODS",
    "YARDSTICK_DB",
    "RL_MARGIN_DB",
    "WALL_TIME_S",
    "RAMPS",
]

# the controllers that adapt a filter (the kernel filters of controllers.fxlms and the bank of controllers.scheduled)
ADAPTIVE = (
    "fxlms",
    "notch-fxlms",
    "fxlms+notch",
    "vsmfxlms",
    "vsmfxlms+vfb",
    "vsmfxlms-scheduled",
    "vsmfxlms-tracking",
    "vsmfxlms+vfb-tracking",
    "fxlms-tracking",
)
RAMPS = ("run-up", "run-down")
AUTHORITY_REDUCTION_DB = -6.0  # the best filter's mean mesh-order change over the authority groups, at most
WORST_GROUP_DB = 1.0  # no group more than this above the uncontrolled run
RECONVERGENCE_PERIODS = 50.0  # after load-step and bearing-change
YARDSTICK_DB = 2.0  # online modelling ends within this of a controller identified on the changed plant
RL_MARGIN_DB = 3.0  # rl at most this above the best controller that does not learn
WALL_TIME_S = 900.0  # the scenario set on both rigs, 2 workers
_VFB = "velocity-feedback"
_RL = "rl"


def _ok(v: float | None) -> bool:
    return v is not None and math.isfinite(v)


def _main(agg, scenario: str) -> dict[str, dict[str, Any]]:
    """``{label: aggregate}`` of the main runs of ``scenario`` (its first main case; no yardsticks)."""
    out: dict[str, dict[str, Any]] = {}
    for k, a in agg.items():
        if k[0] == scenario and a["role"] == "main" and a["n_ok"] and k[2] not in out:
            out[k[2]] = a
    return out


def _get(agg, scenario: str, label: str, key: str) -> list[float]:
    """``key`` of ``label``'s runs in the main cases of ``scenario`` (not the yardsticks)."""
    return [a.get(key, math.nan) for k, a in agg.items() if k[0] == scenario and k[2] == label and a["role"] == "main"]


def _verdict(cond: bool | None) -> str:
    return "not measured" if cond is None else ("met" if cond else "MISSED")


def _missing(manifest: dict[str, Any], names: tuple[str, ...]) -> str | None:
    for n in names:
        info = manifest["scenarios"].get(n)
        if info is None:
            return f"{n} not run"
        if "unavailable" in info:
            return info["unavailable"]
    return None


def _num(v: list[float] | float, fmt: str = "{:+.1f}") -> str:
    """``v`` (or the first of a list) formatted, ``n/a`` when it is missing or not finite."""
    if isinstance(v, list):
        v = v[0] if v else math.nan
    return fmt.format(v) if _ok(v) else "n/a"


def _adaptive(runs: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    return {lab: a for lab, a in runs.items() if a["controller"] in ADAPTIVE}


def _authority_groups(runs: dict[str, dict[str, Any]]) -> int:
    speeds = next((a["group_speed"] for a in runs.values() if a.get("group_speed")), [])
    return sum(1 for v in speeds if _ok(v) and v < AUTHORITY_OMEGA)


def _realistic_ramp(agg, manifest, name: str) -> tuple[str, str, bool | None]:
    target = (
        f"{name}: the best adaptive filter <= {AUTHORITY_REDUCTION_DB:g} dB at the housing's mesh orders over the "
        f"groups below Omega {AUTHORITY_OMEGA:g} (actuator authority), no group of 40 > +{WORST_GROUP_DB:g} dB at "
        "the orders"
    )
    why = _missing(manifest, (name,))
    runs = _main(agg, name)
    filters = {
        lab: (a.get("orders_authority_change_db", math.nan), a.get("orders_worst_group_db_max", math.nan))
        for lab, a in _adaptive(runs).items()
    }
    filters = {lab: v for lab, v in filters.items() if _ok(v[0]) and _ok(v[1])}
    if why or not filters:
        return target, why or "no adaptive filter with the mesh-order columns", None
    meets = {lab: v for lab, v in filters.items() if v[0] <= AUTHORITY_REDUCTION_DB and v[1] <= WORST_GROUP_DB}
    pool = meets or filters
    best = min(pool, key=lambda lab: pool[lab][0])
    calm = min(filters, key=lambda lab: filters[lab][1])
    vfb = runs.get(_VFB, {})
    text = (
        f"best `{best}`: {filters[best][0]:+.1f} dB over the {_authority_groups(runs)} groups below Omega "
        f"{AUTHORITY_OMEGA:g}, worst group {filters[best][1]:+.1f} dB; the lowest worst group: `{calm}` "
        f"{filters[calm][1]:+.1f} dB (velocity feedback {_num(vfb.get('orders_authority_change_db', math.nan))} / "
        f"{_num(vfb.get('orders_worst_group_db_max', math.nan))} dB)"
    )
    return target, text, bool(meets)


def _paper_ramp(agg, manifest, name: str) -> tuple[str, str, bool | None]:
    target = f"{name}: the best adaptive filter beats velocity feedback (error dB)"
    why = _missing(manifest, (name,))
    runs = _main(agg, name)
    filters = {lab: a.get("error_change_db", math.nan) for lab, a in _adaptive(runs).items()}
    filters = {lab: v for lab, v in filters.items() if _ok(v)}
    vfb = runs.get(_VFB, {}).get("error_change_db", math.nan)
    if why or not filters or not _ok(vfb):
        return target, why or "no adaptive filter or no velocity feedback run", None
    best = min(filters, key=filters.get)
    worst = runs[best].get("error_worst_group_db_max", math.nan)
    text = f"best `{best}` {filters[best]:+.1f} dB (worst group {_num(worst)} dB); velocity feedback {vfb:+.1f} dB"
    return target, text, filters[best] < vfb


def _reconvergence_of(agg, manifest, label: str) -> list[tuple[str, float]]:
    """``(change, mesh periods: the largest over the seeds)`` of ``label`` after every change of the two
    step scenarios."""
    out = []
    for name in ("load-step", "bearing-change"):
        for i in range(len(manifest["scenarios"][name]["changes"])):
            v = _get(agg, name, label, f"reconvergence_periods_{i + 1}_max")
            out.append((f"{name} {i + 1}", v[0] if v else math.nan))
    return out


def _reconvergence(agg, manifest) -> tuple[str, str, bool | None]:
    target = (
        f"re-convergence <= {RECONVERGENCE_PERIODS:g} mesh periods after load-step and bearing-change: the best "
        "adaptive filter (of those quieter than velocity feedback in both; VSMFxLMS named beside it)"
    )
    why = _missing(manifest, ("load-step", "bearing-change"))
    if why:
        return target, why, None
    steps, bearing = _main(agg, "load-step"), _main(agg, "bearing-change")

    def quieter(runs: dict[str, dict[str, Any]], lab: str) -> bool:
        """``lab``'s error below velocity feedback's (below the uncontrolled run's without a VFB row)."""
        v, ref = runs.get(lab, {}).get("error_change_db"), runs.get(_VFB, {}).get("error_change_db", 0.0)
        return _ok(v) and v < (ref if _ok(ref) else 0.0)

    lowering = [lab for lab in _adaptive(steps) if lab in bearing and quieter(steps, lab) and quieter(bearing, lab)]
    times = {lab: _reconvergence_of(agg, manifest, lab) for lab in lowering}
    times = {lab: t for lab, t in times.items() if t and all(_ok(v) for _, v in t)}

    def listed(t: list[tuple[str, float]]) -> str:
        return ", ".join(f"{c} {_num(v, '{:.0f}')}" for c, v in t)

    parts = []
    best = min(times, key=lambda lab: max(v for _, v in times[lab])) if times else None
    if best is not None:
        parts.append(f"best `{best}`: {listed(times[best])}")
    vsm = _reconvergence_of(agg, manifest, "vsmfxlms")
    parts.append(f"`vsmfxlms`: {listed(vsm)}")
    parts.append(f"velocity feedback: {listed(_reconvergence_of(agg, manifest, _VFB))}")
    if best is None:
        measured = [lab for lab in _adaptive(steps) if lab in bearing]
        why = (
            "no adaptive filter is quieter than velocity feedback in both scenarios"
            if measured
            else "no adaptive filter ran both"
        )
        return target, "; ".join([why, *parts[-2:]]), False if measured else None
    return target, "; ".join(parts), max(v for _, v in times[best]) <= RECONVERGENCE_PERIODS


def _yardstick(agg, manifest) -> tuple[str, str, bool | None]:
    target = (
        f"bearing-change with online modelling ends within {YARDSTICK_DB:g} dB of VSMFxLMS "
        "identified on the changed plant"
    )
    why = _missing(manifest, ("bearing-change",))
    online = [
        a for k, a in agg.items() if k[0] == "bearing-change" and k[2] == "vsmfxlms+online" and a["role"] == "main"
    ]
    yard = [a for k, a in agg.items() if k[0] == "bearing-change" and a["role"] == "yardstick" and k[2] == "vsmfxlms"]
    if why or not online or not yard:
        return target, why or "the online-modelling or the yardstick run is missing", None
    d = db(online[0].get("final_error_rms", math.nan), yard[0].get("final_error_rms", math.nan))
    if not _ok(d):
        return target, "n/a (a run diverged)", None
    return target, f"final-window error RMS {d:+.1f} dB against the yardstick", d <= YARDSTICK_DB


def _vsm_vs_fxlms(agg) -> tuple[str, str, bool | None]:
    target = "VSMFxLMS >= FxLMS (error dB) in every scenario case"
    lost, n = [], 0
    for k, a in agg.items():
        if k[2] != "vsmfxlms" or a["role"] != "main":
            continue
        f = agg.get((k[0], k[1], "fxlms"))
        if f is None or not (_ok(a.get("error_change_db")) and _ok(f.get("error_change_db"))):
            continue
        n += 1
        if a["error_change_db"] > f["error_change_db"]:
            lost.append(f"{k[0]} {k[1]} ({a['error_change_db']:+.1f} vs {f['error_change_db']:+.1f})")
    text = f"{n - len(lost)} of {n} cases; behind FxLMS: {', '.join(lost) or 'none'}"
    return target, text, (not lost) if n else None


def _rl_on_ramps(agg, manifest) -> tuple[str, str, bool | None]:
    target = (
        f"`rl` within {RL_MARGIN_DB:g} dB of the best controller that does not learn on the ramps "
        "(housing mesh orders, 40 groups)"
    )
    why = _missing(manifest, RAMPS)
    if why:
        return target, why, None
    parts, oks = [], []
    for name in RAMPS:
        runs = _main(agg, name)
        rl = next((a for lab, a in runs.items() if a["controller"] == _RL), None)
        others = {
            lab: a.get("orders_change_db", math.nan)
            for lab, a in runs.items()
            if a["controller"] not in (_RL, "none") and lab != "uncontrolled"
        }
        others = {lab: v for lab, v in others.items() if _ok(v)}
        if rl is None or not others or not _ok(rl.get("orders_change_db")):
            return target, f"{name}: no rl run or no other controller with the mesh-order columns", None
        best = min(others, key=others.get)
        gap = rl["orders_change_db"] - others[best]
        oks.append(gap <= RL_MARGIN_DB)
        parts.append(f"{name}: rl {rl['orders_change_db']:+.1f} dB, best `{best}` {others[best]:+.1f} dB")
    return target, "; ".join(parts), all(oks)


def rig_rows(agg, manifest: dict[str, Any], rig: str = "paper") -> list[tuple[str, str, bool | None]]:
    """``(target, measured, met)`` of the targets of one rig (``agg`` and ``manifest["scenarios"]`` of it)."""
    if rig == "realistic":
        rows = [_realistic_ramp(agg, manifest, name) for name in RAMPS] + [_rl_on_ramps(agg, manifest)]
    else:
        rows = [_paper_ramp(agg, manifest, name) for name in RAMPS]
    return rows + [_reconvergence(agg, manifest), _yardstick(agg, manifest), _vsm_vs_fxlms(agg)]


def target_rows(agg, manifest: dict[str, Any], rig: str = "paper") -> list[tuple[str, str, str]]:
    """``(target, measured, verdict)`` of every target of rig ``rig``."""
    return [(t, m, _verdict(c)) for t, m, c in rig_rows(agg, manifest, rig)]


def _stopped(aggs: dict[str, Any]) -> tuple[str, str, bool | None]:
    target = "no adaptive filter stopped by its divergence guard in any scenario, on either rig"
    stopped, n = [], 0
    for rig, agg in aggs.items():
        for k, a in agg.items():
            if not a["n_ok"] or a["controller"] not in ADAPTIVE:
                continue
            n += 1
            if a["controller_diverged_n"]:
                stopped.append(f"{rig} {k[0]} {k[1]} `{k[2]}` {a['controller_diverged_n']}/{a['n_ok']}")
    return target, f"stopped: {', '.join(stopped) or 'none'}", (not stopped) if n else None


def _plant(aggs: dict[str, Any]) -> tuple[str, str, bool | None]:
    target = "no plant diverges in any scenario, on either rig"
    runs = [(rig, k, a) for rig, agg in aggs.items() for k, a in agg.items() if a["n_ok"]]
    bad = [f"{rig} {k[0]} {k[1]} `{k[2]}` {a['diverged_n']}/{a['n_ok']}" for rig, k, a in runs if a["diverged_n"]]
    return target, f"diverged: {', '.join(bad) or 'none'}", (not bad) if runs else None


def _wall_time(manifest: dict[str, Any]) -> tuple[str, str, bool | None]:
    """The set's wall time, measured only by a run that computed every episode of every scenario on both rigs."""
    target = f"the scenario set on both rigs within {WALL_TIME_S:.0f} s of wall time on 2 cores"
    if "run_wall_s" not in manifest:
        return target, "no timed run", None
    keys = {e[k] for e in manifest.get("tasks", []) for k in ("key", "reference_key") if e.get(k)}
    wall, computed, jobs = float(manifest["run_wall_s"]), manifest.get("n_computed"), manifest.get("jobs")
    text = f"{wall:.0f} s for {computed} of {len(keys)} episodes, {jobs} worker(s)"
    from gear_bench.scenarios.catalog import SCENARIO_NAMES

    every = set(manifest.get("rigs", [])) == {"paper", "realistic"} and all(
        set(info) == set(SCENARIO_NAMES) for info in manifest["scenarios"].values()
    )
    if not every or computed != len(keys) or manifest.get("preset") != "standard":
        return target, text + " (not the whole set computed from an empty cache)", None
    return target, text, wall <= WALL_TIME_S


def overall_rows(aggs: dict[str, Any], manifest: dict[str, Any]) -> list[tuple[str, str, str]]:
    """``(target, measured, verdict)`` of the targets over both rigs (``aggs``: ``{rig: aggregate}``; the run's
    whole ``manifest``)."""
    rows = [_stopped(aggs), _plant(aggs), _wall_time(manifest)]
    return [(t, m, _verdict(c)) for t, m, c in rows]


def targets_table(rows: list[tuple[str, str, str]]) -> list[str]:
    lines = ["| target | measured | verdict |", "|---|---|---|"]
    return lines + [f"| {t} | {m} | {v} |" for t, m, v in rows]
