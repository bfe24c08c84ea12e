r"""The report of ``gear-bench sizing``: ``sizing.md``, ``sizing.csv`` (the answers) and the grid behind them.

For every controller and frequency the **answer** (:func:`smallest_reaching`): among the grid
points where it is stable (no seed unstable, :mod:`gear_bench.core.metrics`), the one with the
smallest slew rate (no slew limit counts as the largest) at which the seed mean of
``housing_acc_rms_change_db`` (the total housing acceleration, :data:`TARGET_METRIC`) is at or
below the target, and the smallest force limit reaching it at that slew rate; when no point
reaches it, the point with the lowest seed mean (the best it reaches) and its limits. Beside
it: the same rule on the mesh-order lines 1-3 (``housing_acc_orders_change_db``), the actuator
the point means (:func:`gear_bench.sizing.plan.actuator`: the amplifier current and number of
PD200 channels, the stack capacitance, the bandwidth), the transmission error change (``TE
raised`` above :data:`TE_RAISED_DB`) and the mount force change.

Files: ``sizing.csv`` / ``.json`` (one row per controller and frequency), ``sizing_points.csv``
(seed means per grid point), ``sizing_episodes.csv`` / ``.json`` (one row per episode).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gear_bench.core.cache import atomic_write_text
from gear_bench.core.episodes import EpisodeSpec
from gear_bench.core.metrics import MOUNT_FORCE_RAISED_DB, number
from gear_bench.sizing.plan import ORDERS_METRIC, RIG_SLEW_RATE, TARGET_METRIC, actuator
from gear_env.actuators import STACK_CAPACITANCE, STACK_FORCE_PER_VOLT

__all__ = ["MANIFEST", "TE_RAISED_DB", "grid_points", "smallest_reaching", "answers", "headline", "write_sizing_report"]

MANIFEST = "sizing_run.json"  # the plan; sizing.json is the answers table
TE_RAISED_DB = MOUNT_FORCE_RAISED_DB  # a TE change above this is flagged, as a raised mount force is
POINT_KEYS = (
    TARGET_METRIC,
    ORDERS_METRIC,
    "dte_rms_change_db",
    "mount_force_rms_change_db",
    "demand_slew_peak_N_per_s",
    "demand_force_peak_N",
    "demand_stroke_peak_um",
)


def _slew_order(slew: float) -> float:
    """Slew rate as a size: 0 (no limit) is the largest."""
    return math.inf if slew == 0.0 else slew


def _stable(p: dict[str, Any], metric: str) -> bool:
    """Every seed ran (``n_ok`` of ``n``), none unstable, a finite seed mean of ``metric``."""
    every = p.get("n_ok", 0) > 0 and p.get("n_ok") == p.get("n", p.get("n_ok"))
    return every and p.get("unstable_n", 0) == 0 and math.isfinite(number(p.get(metric)))


def smallest_reaching(
    points: Sequence[dict[str, Any]], target_db: float, metric: str = TARGET_METRIC
) -> tuple[dict[str, Any] | None, bool]:
    """``(point, reached)``: the smallest actuator whose seed-mean ``metric`` is ``<= target_db``, else the best.

    ``points``: one controller at one frequency, each with ``slew_rate`` (0 = no limit),
    ``force_limit``, ``metric``, ``n_ok`` (seeds run) and ``unstable_n``. Only stable points count
    (every seed run, none unstable, a finite value). Reached: the smallest slew rate, then the
    smallest force limit. Not reached: the lowest value, ties to the smaller slew rate and force.
    ``(None, False)`` when no point is stable.
    """
    ok = [p for p in points if _stable(p, metric)]
    size = lambda p: (_slew_order(float(p["slew_rate"])), float(p["force_limit"]))  # noqa: E731
    reaching = [p for p in ok if number(p[metric]) <= target_db]
    if reaching:
        return min(reaching, key=size), True
    if not ok:
        return None, False
    return min(ok, key=lambda p: (number(p[metric]), *size(p))), False


def grid_points(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Seed means per (controller, frequency, slew rate, force limit) of the sizing rows (``group == "sizing"``)."""
    from gear_bench.standard.tables import aggregate

    for r in rows:
        r["point"] = f"{r['controller']}|{float(r['slew_rate'])!r}|{float(r['force_limit'])!r}"
    agg = aggregate([r for r in rows if r["group"] == "sizing"], by="point")
    out = []
    for (point, f), a in agg.items():
        controller, slew, force = point.rsplit("|", 2)
        p = {"controller": controller, "frequency": f, "slew_rate": float(slew), "force_limit": float(force)}
        p |= {k: a.get(k, math.nan) for k in POINT_KEYS}
        p |= {"n": a["n"], "n_ok": a["n_ok"], "unstable_n": a["unstable_n"], "status": a["status"]}
        p["actuator_bandwidth"] = a.get("actuator_bandwidth", math.nan)  # the manifest's, as the episodes ran
        out.append(p)
    return out


def answers(points: Sequence[dict[str, Any]], controllers: Sequence[str], freqs, target_db: float, rule="scaled"):
    """One answer row per controller and frequency (the module docstring's rule), in that order; ``rule``:
    the plan's bandwidth rule (:func:`gear_bench.sizing.plan.actuator`)."""
    out = []
    for f in freqs:
        for c in controllers:
            pts = [p for p in points if p["controller"] == c and math.isclose(p["frequency"], float(f))]
            best, reached = smallest_reaching(pts, target_db)
            orders, orders_reached = smallest_reaching(pts, target_db, ORDERS_METRIC)
            row: dict[str, Any] = {"controller": c, "frequency": float(f), "target_db": target_db, "reached": reached}
            if best is None:
                row["status"] = "no stable point" if pts else "not run"
                out.append(row)
                continue
            act = actuator(best["slew_rate"], best["force_limit"], rule)
            row |= {
                "status": "reached" if reached else "best reached",
                "slew_rate_N_per_s": best["slew_rate"],
                "slew_over_rig": best["slew_rate"] / RIG_SLEW_RATE,
                "force_limit_N": best["force_limit"],
                "actuator_bandwidth_Hz": act["actuator_bandwidth"],
                "peak_current_A": act["peak_current_A"],
                "rms_current_A": act["rms_current_A"],
                "pd200_channels": act["pd200_channels"],
                "capacitance_uF": act["capacitance_uF"],
                **{k: best[k] for k in POINT_KEYS},
                "te_raised": bool(number(best["dte_rms_change_db"]) > TE_RAISED_DB),
                "n_seeds": best["n_ok"],
                "orders_reached": orders_reached,
                "orders_slew_rate_N_per_s": orders["slew_rate"] if orders else math.nan,
                "orders_force_limit_N": orders["force_limit"] if orders else math.nan,
                "orders_best_db": orders[ORDERS_METRIC] if orders else math.nan,
            }
            out.append(row)
    return out


def headline(found: Sequence[dict[str, Any]], freqs, target: float) -> list[str]:
    """One sentence per frequency: the controller needing the smallest actuator to reach the target (slew rate,
    then force limit), or, when none reaches it, the controller coming closest and where."""
    lines = []
    for f in freqs:
        rows = [r for r in found if math.isclose(r["frequency"], float(f)) and "slew_rate_N_per_s" in r]
        reached = [r for r in rows if r["reached"]]
        size = lambda r: (_slew_order(r["slew_rate_N_per_s"]), r["force_limit_N"])  # noqa: E731
        if reached:
            r = min(reached, key=size)
            what = f"`{r['controller']}` reaches {target:g} dB first"
        elif rows:
            r = min(rows, key=lambda r: (number(r[TARGET_METRIC]), *size(r)))
            what = f"no controller reaches {target:g} dB; `{r['controller']}` comes closest"
        else:
            lines.append(f"- Omega = {f:g}: no stable result.")
            continue
        lines.append(
            f"- Omega = {f:g}: {what}, {_fmt(r[TARGET_METRIC], '{:+.1f}')} dB (orders 1-3 "
            f"{_fmt(r[ORDERS_METRIC], '{:+.1f}')} dB, TE {_fmt(r['dte_rms_change_db'], '{:+.1f}')} dB) with "
            f"{_limit_text(r['slew_rate_N_per_s'])} and {r['force_limit_N'] / 1e3:g} kN: {_current_text(r)}."
        )
    return lines


def _limit_text(slew: float) -> str:
    if slew == 0.0:
        return "no slew limit"
    return f"a slew limit of {slew:.2g} N/s ({slew / RIG_SLEW_RATE:.3g} x the rig's)"


def _slew_text(slew: float) -> str:
    if slew == 0.0:
        return "no limit"
    return f"{slew:.2g} (x{slew / RIG_SLEW_RATE:.3g})"


def _fmt(v: Any, fmt: str) -> str:
    x = number(v)
    return fmt.format(x) if math.isfinite(x) else "n/a"


def _current_text(a: dict[str, Any]) -> str:
    if not math.isfinite(number(a.get("peak_current_A"))):
        return "unlimited"
    return f"{a['peak_current_A']:.3g} A peak, {a['rms_current_A']:.3g} A RMS ({a['pd200_channels']:.2g} x PD200)"


def _answer_table(rows: Sequence[dict[str, Any]], target: float) -> list[str]:
    head = [
        "controller",
        "Omega",
        f"reaches {target:g} dB",
        "slew rate N/s (x rig)",
        "force limit kN",
        "amplifier current",
        "bandwidth kHz",
        "housing total dB",
        "housing orders 1-3 dB",
        "TE dB",
        "mount force dB",
        "peak force used N",
        "peak slew used N/s",
        f"orders 1-3 reach {target:g} dB at",
    ]
    md = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if "slew_rate_N_per_s" not in r:
            md.append(f"| `{r['controller']}` | {r['frequency']:g} | {r['status']} |" + " |" * (len(head) - 3))
            continue
        te = _fmt(r["dte_rms_change_db"], "{:+.1f}") + (" **TE raised**" if r["te_raised"] else "")
        orders_at = (
            f"{_slew_text(r['orders_slew_rate_N_per_s'])}, {r['orders_force_limit_N'] / 1e3:g} kN"
            if r["orders_reached"]
            else f"never (best {_fmt(r['orders_best_db'], '{:+.1f}')})"
        )
        cells = [
            f"`{r['controller']}`",
            f"{r['frequency']:g}",
            "yes" if r["reached"] else "**no** (best reached)",
            _slew_text(r["slew_rate_N_per_s"]),
            f"{r['force_limit_N'] / 1e3:g}",
            _current_text(r),
            "ideal" if r["actuator_bandwidth_Hz"] == 0.0 else f"{r['actuator_bandwidth_Hz'] / 1e3:.3g}",
            _fmt(r[TARGET_METRIC], "{:+.1f}"),
            _fmt(r[ORDERS_METRIC], "{:+.1f}"),
            te,
            _fmt(r["mount_force_rms_change_db"], "{:+.1f}"),
            _fmt(r["demand_force_peak_N"], "{:.3g}"),
            _fmt(r["demand_slew_peak_N_per_s"], "{:.2g}"),
            orders_at,
        ]
        md.append("| " + " | ".join(cells) + " |")
    return md


def _grid_table(points, controllers, f: float, slews, forces, target: float) -> list[str]:
    """The whole grid at one frequency: rows controller x force limit, columns slew rate; total / orders dB."""
    head = ["controller", "force limit kN", *[_slew_text(s) for s in slews]]
    md = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    at = {(p["controller"], p["slew_rate"], p["force_limit"]): p for p in points if math.isclose(p["frequency"], f)}
    for c in controllers:
        for fl in forces:
            cells = [f"`{c}`", f"{fl / 1e3:g}"]
            for s in slews:
                p = at.get((c, float(s), float(fl)))
                if p is None or p["n_ok"] == 0:
                    cells.append(p["status"] if p else "missing")
                    continue
                text = f"{_fmt(p[TARGET_METRIC], '{:+.1f}')} / {_fmt(p[ORDERS_METRIC], '{:+.1f}')}"
                if _stable(p, TARGET_METRIC) and number(p[TARGET_METRIC]) <= target:
                    text = f"**{text}**"
                if p["unstable_n"]:
                    text += f" unstable {p['unstable_n']}/{p['n_ok']}"
                cells.append(text)
            md.append("| " + " | ".join(cells) + " |")
    return md


def _figure(plt, path: Path, points, controllers, f: float, slews, forces, target: float) -> None:
    """Housing total change against slew rate at one frequency: a panel per controller, a line per force
    limit, the target dashed; 'no limit' drawn one grid step right of the largest slew rate."""
    limited = [s for s in slews if s > 0.0]
    xs = {s: s for s in limited}
    if 0.0 in slews:
        xs[0.0] = (max(limited) * 3.0) if limited else RIG_SLEW_RATE
    at = {(p["controller"], p["slew_rate"], p["force_limit"]): p for p in points if math.isclose(p["frequency"], f)}
    fig, axes = plt.subplots(1, len(controllers), figsize=(3.2 * len(controllers), 3.0), sharey=True, squeeze=False)
    for ax, c in zip(axes[0], controllers, strict=True):
        for fl in forces:
            pts = [at.get((c, float(s), float(fl))) for s in slews]
            y = [number(p[TARGET_METRIC]) if p and _stable(p, TARGET_METRIC) else math.nan for p in pts]
            ax.plot([xs[s] for s in slews], y, "o-", ms=3, label=f"{fl / 1e3:g} kN")
        ax.axhline(target, color="0.4", ls="--", lw=0.8)
        ax.set_xscale("log")
        ax.set_title(c, fontsize=9)
        ax.set_xlabel("slew limit N/s (right: none)", fontsize=8)
    axes[0][0].set_ylabel("housing acceleration change dB")
    axes[0][0].legend(fontsize=7, title="force limit", title_fontsize=7)
    fig.suptitle(
        f"Omega = {f:g}: the housing acceleration against the actuator (seed means, stable points)", fontsize=9
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


_RULE_TEXT = {
    "scaled": "Bandwidth rule `scaled`: the channels in parallel divide the output resistance, so the bandwidth "
    "rises with the current: bandwidth = 18 kHz x (slew / 1.2e7 N/s) x (5 kN / force limit) (63 kHz uF / C per "
    "PD200, gear_env/actuators.py); 'no limit' is an ideal actuator (no slew limit, no lag) with the force "
    "limit kept.",
    "pd200": "Bandwidth rule `pd200`: one PD200's small-signal bandwidth on the stack, 63 kHz uF / C = 18 kHz x "
    "(5 kN / force limit), whatever the current: only the slew limit grows ('no limit': no slew limit, the "
    "lag kept).",
}


def _intro(manifest: dict[str, Any], spec: EpisodeSpec, target: float) -> list[str]:
    rule = manifest.get("bandwidth_rule", "scaled")
    forces = ", ".join(f"{fl / 1e3:g}" for fl in manifest["force_limits"])
    return [
        "# gear-bench sizing: the actuator each controller needs on the realistic rig\n",
        f"For each controller and frequency: the smallest slew rate, and the smallest force limit with it, at "
        f"which the seed mean of the total housing acceleration change (`{TARGET_METRIC}`) reaches {target:g} dB; "
        "when no grid point reaches it, the best it reaches and at which limits. Only stable points count (no seed "
        "unstable). The mesh-order lines 1-3 (`housing_acc_orders_change_db`, the whine) are given beside it, with "
        "the smallest actuator at which they reach the target.\n",
        f"Grid: slew rates {', '.join(_slew_text(s) for s in manifest['slew_rates'])} N/s (the rig's "
        f"{RIG_SLEW_RATE:.2g} N/s times the factor) x force limits {forces} kN. Each point is an actuator that "
        "can be bought (gear_bench/sizing/plan.py): a larger force is a stack of larger cross-section "
        "(capacitance 3.5 uF per 5 kN, 33.3 N/V per 5 kN, 150 V); a larger slew rate is more amplifier current, "
        f"I_peak = slew x C / (force per volt) = slew x {STACK_CAPACITANCE / STACK_FORCE_PER_VOLT:.3g} A s/N "
        "whatever the force, i.e. I_rms / 0.9 A PiezoDrive PD200 channels. " + _RULE_TEXT[rule] + "\n",
        f"Episodes: the realistic rig's standard episode, {spec.describe()} (actuator: the grid point's). "
        "Controllers on their `realistic` presets, tuned on the rig's own actuator and kept at every grid point "
        "(a larger actuator is not retuned for: a controller whose preset holds back its force does not use it). "
        f"Seeds {manifest['seeds']}. The reference is the "
        "uncontrolled episode of the same frequency and seed (an actuator at zero force gives zero force at every "
        f"grid point). `TE raised`: transmission-error change above +{TE_RAISED_DB:g} dB.\n",
    ]


def write_sizing_report(out: str | Path, progress: bool = True, figures: bool = True) -> str:
    """Write ``sizing.md``, ``sizing.csv`` / ``.json``, ``sizing_points.csv`` and the episode tables for the
    sizing run in ``out`` (and ``figures/sizing_<Omega>.png`` with ``figures``); return the answers as a text
    table. ``progress`` is accepted for the common writer interface."""
    from gear_bench.standard.tables import load_rows, write_tables

    out = Path(out)
    manifest, rows = load_rows(out, MANIFEST)
    for r, t in zip(rows, manifest["tasks"], strict=True):
        r["slew_rate"] = t.get("slew_rate", math.nan)
        r["force_limit"] = t.get("force_limit", math.nan)
        r["actuator_bandwidth"] = t.get("actuator_bandwidth", math.nan)
    write_tables(out, rows, "sizing_episodes")
    points = grid_points(rows)
    target = float(manifest["target_db"])
    freqs = [float(f) for f in manifest["frequencies"]]
    rule = manifest.get("bandwidth_rule", "scaled")
    found = answers(points, manifest["controllers"], freqs, target, rule)
    write_tables(out, found, "sizing")
    write_tables(out, points, "sizing_points")
    spec = EpisodeSpec.from_dict(
        {
            **manifest["spec"],
            "sensors": tuple(manifest["spec"]["sensors"]),
            "actuators": tuple(manifest["spec"]["actuators"]),
        }
    )
    md = _intro(manifest, spec, target)
    md += [*headline(found, freqs, target), ""]
    md += ["## The smallest actuator reaching the target\n", *_answer_table(found, target), ""]
    slews = sorted(manifest["slew_rates"], key=_slew_order)
    forces = sorted(manifest["force_limits"])
    for f in freqs:
        md.append(f"## The grid at Omega = {f:g}: housing total / orders 1-3 dB (bold: total reaches {target:g} dB)\n")
        md += [*_grid_table(points, manifest["controllers"], f, slews, forces, target), ""]
        if figures:
            from gear_bench.standard.figures import pyplot

            (out / "figures").mkdir(exist_ok=True)
            name = f"sizing_{f:g}".replace(".", "p") + ".png"
            _figure(pyplot(), out / "figures" / name, points, manifest["controllers"], f, slews, forces, target)
            md.append(f"![housing acceleration against the actuator at {f:g}](figures/{name})\n")
    atomic_write_text(out / "sizing.md", "\n".join(md))
    lines = [f"{'controller':<16} {'Omega':<5} {'reached':<8} {'slew N/s':<20} {'force kN':<8} housing dB / TE dB"]
    for r in found:
        if "slew_rate_N_per_s" not in r:
            lines.append(f"{r['controller']:<16} {r['frequency']:<5g} {r['status']}")
            continue
        lines.append(
            f"{r['controller']:<16} {r['frequency']:<5g} {'yes' if r['reached'] else 'no':<8} "
            f"{_slew_text(r['slew_rate_N_per_s']):<20} {r['force_limit_N'] / 1e3:<8g} "
            f"{_fmt(r[TARGET_METRIC], '{:+.1f}')} / {_fmt(r['dte_rms_change_db'], '{:+.1f}')}"
        )
    return "\n".join(lines)
