"""Trade-off fronts: each controller's error reduction against its transmission-error change.

One tuned point per controller does not compare controllers: a smaller effort weight buys
error reduction with transmission error (TE). ``gear-bench fronts`` sweeps each controller's
effort-like knob (:data:`KNOBS`, the one table of them) **on top of its standard preset** at
each frequency (the runner's preset merge: the preset's other keys stay) and scores every
setting on the standard episodes and seeds, through the same runner and cache as
``gear-bench run``. A controller without a knob (the RL model) is its tuned point.

Definitions (all numbers are seed means of the standard metrics, :mod:`gear_bench.core.metrics`):

- a **point** is one setting at one frequency on one rig: error change ``e`` = the rig's score
  (:data:`RIG_SCORES`: on the paper rig ``rms_reduction_db``, the first sensor ``y1``, AC, final window;
  on the realistic rig ``housing_acc_orders_change_db``, the housing acceleration at mesh orders 1-3, its
  headline) and TE change ``t`` = ``dte_rms_change_db``, with the
  force RMS and the saturation share beside it; it is **stable** when no seed was unstable
  (``unstable``: diverged, filter stopped, or late growth > 6 dB). Unstable points are drawn
  but never count below.
- the **front** of a controller: its stable points that no other stable point of it beats
  (``t' <= t`` and ``e' <= e``, one strictly).
- its **best point at TE change <= T**: the stable point with the lowest ``e`` among those
  with ``t <= T`` (T = 0, +3, +6 dB: :data:`TE_BOUNDS`); none when no point qualifies.
- controller A is **dominated** by B (another controller, or the uncontrolled reference at
  the origin ``(0, 0)``) when every stable point of A is beaten by a stable point of B:
  ``t_B <= t_A`` and ``e_B < e_A``. Equivalently, B's envelope ``E_B(t) = min{e_B : t_B <= t}``
  lies strictly below A's at every TE level A reaches: B gives more reduction for no more
  TE everywhere on A's front. A front that reaches lower TE than any point of B is not
  dominated by B (B offers nothing there). A controller without a stable point is not
  called dominated (it has no front).
- the **optimum** (an offline reference, ``gear_bench/data/optimum/optimum_front_<Omega>.csv``, package data
  when it exists): at a TE level ``t`` its envelope ``O(t)`` = the lowest
  ``error_change_db`` of its rows with ``te_change_db <= t + OPTIMUM_TOLERANCE_DB``; a point's
  **gap** ``e - O(t)`` (dB at equal TE, >= 0 when the optimum is better) and a controller's
  gap at bound T = its best ``e`` at ``t <= T`` minus ``O(T)``. On the realistic rig the optimum is the
  periodic-force optimum on the housing score, ``optimum_realistic_<Omega>.csv`` in the same folder, when it
  exists (:func:`load_rig_optimum`).
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gear_bench.core.episodes import QUICK, REFERENCE_CONTROLLER, STANDARD, parse_rigs
from gear_bench.core.metrics import number
from gear_bench.core.plan import episode_grid, manifest_entry, plan_manifest, tuned_task, with_references
from gear_bench.core.runner import Task, check_controllers, load_plugins, preset_settings

__all__ = [
    "KNOBS",
    "TE_BOUNDS",
    "OPTIMUM_TOLERANCE_DB",
    "DEFAULT_OPTIMUM",
    "Point",
    "plan_fronts",
    "front",
    "best_at",
    "dominates",
    "dominated_by",
    "load_optimum",
    "optimum_at",
    "optimum_gap",
    "load_rig_optimum",
    "RIG_SCORES",
]

EFFORTS = (0.0, 5e-4, 2e-3, 5e-3, 0.014, 0.05, 0.2, 1.0)
# controller -> knob (a keyword of controllers.make) -> values, each applied on top of the standard preset
KNOBS: dict[str, dict[str, tuple[Any, ...]]] = {
    "velocity-feedback": {"gain": (3e3, 1e4, 3e4, 5e4, 1e5, 1.5e5, 3e5, 1e6)},  # N s/m
    "fxlms": {"leakage": (0.0, 1e-5, 1e-4, 1e-3, 1e-2, 0.1)},  # (1 - lambda) w per sample
    "notch-fxlms": {"notch_effort": EFFORTS},  # rho of mean(e^2) + rho |w|^2
    "fxlms+notch": {"notch_effort": EFFORTS},
    "vsmfxlms": {"notch_effort": EFFORTS},
    "vsmfxlms+vfb": {
        "notch_effort": EFFORTS,
        # the rule's gain margin (velocity_gain="auto", controllers.gain_rule), then fixed gains (N s/m) in its place
        "velocity_gain_margin": (2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 32.0),
        "velocity_gain": (0.0, 3e3, 1e4, 3e4, 66666.66666666667, 1e5, 3e5),
    },
    "rl": {},  # its tuned model only
}
TE_BOUNDS: tuple[float, ...] = (0.0, 3.0, 6.0)
OPTIMUM_TOLERANCE_DB = 0.05  # TE tolerance of the optimum's rows (the solver meets its bound to this)
# package data, so that `gear-bench fronts` draws the optimum after a plain `pip install`, from any folder
DEFAULT_OPTIMUM = Path(__file__).resolve().parent.parent / "data" / "optimum"
TUNED = "tuned"  # the knob name of a controller's tuned point (its preset alone)
# rig -> (the results column of a point's error change, what it measures): the rig's headline score against
# the transmission-error change (dte_rms_change_db) on both
RIG_SCORES: dict[str, tuple[str, str]] = {
    "paper": ("rms_reduction_db", "RMS change of y1 (the first sensor, AC, final window)"),
    "realistic": (
        "housing_acc_orders_change_db",
        "change of the housing acceleration at mesh orders 1-3 (true signal, final window)",
    ),
}


# -- planning ---------------------------------------------------------------------------------------------
def _knob_table(controllers: Sequence[str] | None, knobs: dict[str, dict[str, list[Any]]] | None):
    table = {c: dict(k) for c, k in KNOBS.items()}
    for name, kn in (knobs or {}).items():
        table[name] = {k: tuple(v) for k, v in kn.items()}  # a given controller's knobs replace the table's
    names = list(table) if controllers is None else list(dict.fromkeys(controllers))
    for name in names:
        table.setdefault(name, {})
    return names, table


def _points_of(
    name: str, knobs: dict[str, tuple[Any, ...]], f: float, preset_name: str = "standard"
) -> list[tuple[str, Any, dict[str, Any]]]:
    """``(knob, value, kwargs)`` of a controller at ``f``: its tuned point, then every knob value.

    A value equal to the preset's (``preset_name``, the rig's) is given as no keyword, so it is the tuned
    point's task (one key).
    """
    preset = preset_settings(name, f, preset_name) or {}
    out: list[tuple[str, Any, dict[str, Any]]] = [(TUNED, None, {})]
    for knob, values in knobs.items():
        for v in values:
            kw = {} if knob in preset and preset[knob] == v else {knob: v}
            if knob == "velocity_gain_margin" and preset.get("velocity_gain", "auto") != "auto":
                kw["velocity_gain"] = "auto"  # the margin is the gain rule's: on a preset of fixed gain, the rule on
            out.append((knob, v, kw))
    return out


def plan_fronts(
    *,
    quick: bool = False,
    controllers: Sequence[str] | None = None,
    knobs: dict[str, dict[str, list[Any]]] | None = None,
    frequencies: Any = None,
    seeds: Any = None,
    episode: dict[str, Any] | None = None,
    plugins: Sequence[str] = (),
    reference: str = REFERENCE_CONTROLLER,
    optimum: str | None = str(DEFAULT_OPTIMUM),
    rig: Any = "all",
) -> tuple[list[Task], dict[str, Any]]:
    """The tasks and manifest of ``gear-bench fronts``; raises ``ValueError`` on bad arguments.

    ``controllers``: default the controllers of :data:`KNOBS` (``--quick``: those of the quick
    set); ``knobs``: ``{controller: {knob: values}}`` replacing that controller's table entry.
    ``rig``: ``"all"`` (default), ``"paper"`` or ``"realistic"`` (:func:`gear_bench.core.episodes.parse_rigs`):
    the knobs run on each rig on top of its preset (``controllers.presets.rig_preset``), the points scored on
    the rig's headline (:data:`RIG_SCORES`). Each entry of the manifest names its ``point``
    (``controller|knob|value``) and its ``rig``. ``optimum``: the paper rig's optimum fronts (the realistic
    rig's, when given, are the files of its ``realistic`` subfolder, :func:`optimum_path`).
    """
    import controllers as ctl
    from controllers.presets import rig_preset

    rigs = parse_rigs(rig)
    bench = QUICK if quick else STANDARD
    plugins = tuple(plugins)
    load_plugins(plugins)
    if controllers is None and quick:
        controllers = [c for c in QUICK.controllers if c in KNOBS]
    names, table = _knob_table(controllers, knobs)
    names = [n for n in names if n != reference]
    if not names:
        raise ValueError("no controller to sweep: name at least one besides the reference")
    registered = ctl.available()
    if controllers is None:
        names = [n for n in names if n in registered]
    check_controllers([*names, reference], plugins)
    grids = {r: episode_grid(bench, frequencies, seeds, episode, rig=r) for r in rigs}
    if optimum is not None:  # read before any episode runs: a malformed file is a usage error
        for r in rigs:
            try:
                load_rig_optimum(optimum, r)
            except ValueError as exc:
                raise ValueError(f"--optimum: {exc}") from None
    tasks, entries = [], []
    for r, (freqs, seed_list, base) in grids.items():
        for spec, s, ref in with_references(base, freqs, seed_list, reference, plugins):
            tasks.append(ref)
            entries.append(manifest_entry(ref, ref, group="reference", point=f"{reference}|{TUNED}|", rig=r))
            for name in names:
                for knob, value, kw in _points_of(name, table[name], spec.frequency, rig_preset(r)):
                    t = tuned_task(name, spec, s, kw, plugins, group="fronts")
                    tasks.append(t)
                    point = f"{name}|{knob}|" + ("" if value is None else repr(value))
                    entries.append(manifest_entry(t, ref, point=point, knob=knob, value=value, rig=r))
    knob_list = {n: {k: list(v) for k, v in table[n].items()} for n in names}
    specific = {"controllers": names, "knobs": knob_list, "optimum": optimum, "rigs": list(rigs)}
    specific["rig_specs"] = {r: g[2].to_dict() for r, g in grids.items()}
    freqs, seed_list, base = grids[rigs[0]]
    return tasks, plan_manifest("fronts", bench.name, reference, base, freqs, seed_list, plugins, entries, specific)


def load_rig_optimum(optimum: str | Path | None, rig: str) -> dict[float, list[dict[str, float]]]:
    """``{Omega: rows}`` of rig ``rig``'s optimum: the fronts of ``optimum`` (:func:`load_optimum`) on the paper
    rig; on the realistic rig the files ``optimum_realistic_<Omega>.csv`` of a folder ``optimum`` (the
    periodic-force optimum on the housing score, :mod:`gear_bench.optimum_housing`), their rows of objective
    ``housing`` with the rig's actuator ``piezo`` (a file without those columns: every row) with
    ``error_change_db`` = ``housing_orders_change_db`` (the mesh-order 1-3 lines of the housing acceleration,
    four directions pooled: the rig's score); none for a single file (it is the paper rig's) or a folder
    without them."""
    if rig == "paper":
        return load_optimum(optimum)
    if optimum is None or not Path(optimum).is_dir():
        return {}
    out: dict[float, list[dict[str, float]]] = {}
    need = ("te_change_db", "housing_orders_change_db")
    for p in sorted(Path(optimum).iterdir()):
        m = _REALISTIC_OPT_NAME.match(p.name)
        if not m:
            continue
        rows = _csv_rows(p)
        if not rows or any(k not in rows[0] for k in need):
            raise ValueError(f"optimum file {str(p)!r} needs the columns {list(need)} and at least one row")
        picked = [
            r for r in rows if r.get("objective", "housing") == "housing" and r.get("actuator", "piezo") == "piezo"
        ]
        out[float(m.group(1))] = [
            {"te_change_db": _number_in(p, i, r, need[0]), "error_change_db": _number_in(p, i, r, need[1])}
            for i, r in enumerate(picked, start=2)
        ]
    return out


_REALISTIC_OPT_NAME = re.compile(r"^optimum_realistic_(\d+(?:\.\d+)?)\.csv$")


def _csv_rows(p: Path) -> list[dict[str, str]]:
    try:
        with open(p, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"optimum file {str(p)!r} is not a readable CSV file: {exc}") from None
    for i, r in enumerate(rows, start=2):  # line 1 is the header
        if None in r or any(v is None for v in r.values()):
            raise ValueError(f"optimum file {str(p)!r}, line {i}: expected {len(rows[0])} columns")
    return rows


def _number_in(p: Path, line: int, row: dict[str, str], key: str) -> float:
    text = row[key].strip()
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"optimum file {str(p)!r}, line {line}: {key} = {text[:40]!r} is not a number") from None


# -- the analysis ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Point:
    """One setting of a controller at one frequency, seed means (see the module docstring)."""

    controller: str
    knob: str
    value: Any
    frequency: float
    error_db: float
    te_db: float
    force_rms: float = math.nan
    saturation: float = math.nan
    n_seeds: int = 0
    unstable_n: int = 0
    tuned: bool = False  # the preset alone (a knob value equal to the preset's is the tuned point too)
    rig: str = "paper"  # the rig the point was scored on (its error is that rig's score, RIG_SCORES)

    @property
    def stable(self) -> bool:
        return self.n_seeds > 0 and self.unstable_n == 0 and math.isfinite(self.error_db) and math.isfinite(self.te_db)

    @property
    def setting(self) -> str:
        """``notch_effort=0.005``, ``tuned`` for the preset alone, ``gain=30000, tuned`` for both."""
        if self.knob == TUNED:
            return TUNED
        text = f"{self.knob}={self.value:g}" if _real(self.value) else f"{self.knob}={self.value}"
        return text + ", tuned" if self.tuned else text


def _real(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _beats(b: Point, a: Point, strict_error: bool = False) -> bool:
    if strict_error:
        return b.te_db <= a.te_db and b.error_db < a.error_db
    return b.te_db <= a.te_db and b.error_db <= a.error_db and (b.te_db < a.te_db or b.error_db < a.error_db)


def front(points: Sequence[Point]) -> list[Point]:
    """The stable points no other stable point beats, sorted by TE change."""
    ok = [p for p in points if p.stable]
    return sorted((p for p in ok if not any(_beats(q, p) for q in ok)), key=lambda p: (p.te_db, p.error_db))


def best_at(points: Sequence[Point], te_bound: float) -> Point | None:
    """The stable point with the lowest error change among those with TE change <= ``te_bound``."""
    ok = [p for p in points if p.stable and p.te_db <= te_bound]
    return min(ok, key=lambda p: (p.error_db, p.te_db, p.knob == TUNED)) if ok else None


def dominates(b_points: Sequence[Point], a_points: Sequence[Point]) -> bool:
    """Every stable point of A is beaten (``t_B <= t_A``, ``e_B < e_A``) by a stable point of B."""
    a_ok, b_ok = [p for p in a_points if p.stable], [p for p in b_points if p.stable]
    return bool(a_ok) and all(any(_beats(b, a, strict_error=True) for b in b_ok) for a in a_ok)


def dominated_by(by_controller: dict[str, list[Point]], reference: str = REFERENCE_CONTROLLER) -> dict[str, list[str]]:
    """``{controller: [controllers that dominate it]}`` at one frequency; the reference is the origin."""
    origin = [Point(reference, TUNED, None, math.nan, 0.0, 0.0, n_seeds=1)]
    out = {}
    for a, pts in by_controller.items():
        rivals = {b: q for b, q in by_controller.items() if b != a} | {reference: origin}
        out[a] = [b for b, q in rivals.items() if dominates(q, pts)]
    return out


# -- the optimum ----------------------------------------------------------------------------------------------
_OPT_NAME = re.compile(r"^optimum_front_(\d+(?:\.\d+)?)\.csv$")


def _optimum_files(path: str | Path | None) -> list[Path]:
    if path is None:
        return []
    p = Path(path)
    if p.is_dir():
        return sorted(q for q in p.iterdir() if _OPT_NAME.match(q.name))
    if p.is_file():
        if not _OPT_NAME.match(p.name):
            raise ValueError(f"optimum file {str(p)!r}: name it optimum_front_<Omega>.csv, e.g. optimum_front_0.52.csv")
        return [p]
    return []  # not there (yet): no optimum


def load_optimum(path: str | Path | None) -> dict[float, list[dict[str, float]]]:
    """``{Omega: rows}`` of the optimum fronts in ``path`` (a file or a folder; none if missing).

    A file that is unreadable, lacks the columns ``te_change_db`` and ``error_change_db``, has
    a short row or a value there that is not a number raises a ``ValueError`` naming the file
    and the line.
    """
    out: dict[float, list[dict[str, float]]] = {}
    need = ("te_change_db", "error_change_db")
    for p in _optimum_files(path):
        f = float(_OPT_NAME.match(p.name).group(1))
        try:
            with open(p, newline="", encoding="utf-8") as fh:
                rows = list(csv.DictReader(fh))
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise ValueError(f"optimum file {str(p)!r} is not a readable CSV file: {exc}") from None
        if not rows or any(k not in rows[0] for k in need):
            raise ValueError(f"optimum file {str(p)!r} needs the columns {list(need)} and at least one row")
        parsed = []
        for i, r in enumerate(rows, start=2):  # line 1 is the header
            if None in r or any(v is None for v in r.values()):
                raise ValueError(f"optimum file {str(p)!r}, line {i}: expected {len(rows[0])} columns")
            for k in need:
                text = r[k].strip()
                try:
                    float(text)
                except ValueError:
                    raise ValueError(
                        f"optimum file {str(p)!r}, line {i}: {k} = {text[:40]!r} is not a number"
                    ) from None
            parsed.append({k: number(v) for k, v in r.items()})
        out[f] = parsed
    return out


def optimum_at(rows: Sequence[dict[str, float]], te: float) -> float:
    """The optimum's envelope ``O(te)``: its lowest error change at TE change <= ``te`` (NaN: none)."""
    ok = [r["error_change_db"] for r in rows if r["te_change_db"] <= te + OPTIMUM_TOLERANCE_DB]
    ok = [e for e in ok if math.isfinite(e)]
    return min(ok) if ok else math.nan


def optimum_gap(point: Point | None, rows: Sequence[dict[str, float]], te: float | None = None) -> float:
    """``e - O(t)``: how far the point lies above the optimum at equal TE (at ``te`` if given)."""
    if point is None or not rows:
        return math.nan
    return point.error_db - optimum_at(rows, point.te_db if te is None else te)
