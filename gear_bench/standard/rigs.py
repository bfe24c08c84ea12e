"""The two rigs side by side in ``report.md``: the realistic rig's housing table first, the paper's beside it.

Every number is a seed mean of the rows of one rig (:func:`gear_bench.standard.tables.aggregate`);
the columns are those of :mod:`gear_bench.core.metrics` (housing acceleration, mount force, shaft
probes, transmission error, actuator demand against the realistic actuator's limits). On the
realistic rig the headline is the housing acceleration at mesh orders 1-3; on the paper rig it
stays the shaft probe ``y1`` (the paper's summary table, :func:`~gear_bench.standard.tables.summary_table`).
"""

from __future__ import annotations

import math
from typing import Any

from gear_bench.core.metrics import MOUNT_FORCE_RAISED_DB, number
from gear_bench.standard.tables import TE_TOLERANCE_DB, aggregate, best_tuned_point

__all__ = [
    "RIG_SENTENCES",
    "RIG_COLUMNS",
    "rows_of_rig",
    "rigs_in",
    "operating_points_table",
    "rig_table",
    "rig_best_sentence",
    "optimum_lines",
]

# one sentence per rig: what it assumes (README and report)
RIG_SENTENCES: dict[str, str] = {
    "realistic": (
        "**Realistic rig**: a 20 kg gearbox housing on mounts (1 kHz mount modes), the filters adapting on "
        "the housing accelerometers `ahy1, ahy2` (PCB 353B34 noise) with the shaft probes `y1, y2` for the "
        "inner feedback (capacitive-probe noise), a fixed 100 kHz sample rate with one sample of latency "
        "(a dSPACE MicroLabBox FPGA), and a 5 kN piezo stack on a PiezoDrive PD200 amplifier (18 kHz "
        "bandwidth, 1.2e7 N/s slew limit); scored on the housing acceleration at mesh orders 1-3."
    ),
    "paper": (
        "**Paper rig**: the paper's ideal set-up: bearings on rigid ground, an ideal actuator (any force up to "
        "5 kN, at once), 20 samples per mesh period locked to the tachometer, no latency and no sensor noise; "
        "scored on the shaft probe `y1` beside the actuator."
    ),
}

# (aggregate key, header, format) of the rig table
RIG_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("housing_acc_orders_change_db", "housing orders 1-3 dB", "{:+.1f}"),
    ("housing_acc_rms_change_db", "housing total dB", "{:+.1f}"),
    ("mount_force_rms_change_db", "mount force dB", "{:+.1f}"),
    ("shaft_y1_change_db", "y1 dB", "{:+.1f}"),
    ("shaft_probes_change_db", "probes dB", "{:+.1f}"),
    ("dte_rms_change_db", "TE dB", "{:+.1f}"),
    ("dte_orders_change_db", "TE orders dB", "{:+.1f}"),
    ("dte_off_orders_change_db", "TE off-orders dB", "{:+.1f}"),
    ("demand_force_peak_N", "peak force N", "{:.0f}"),
    ("demand_slew_peak_N_per_s", "peak slew N/s", "{:.2g}"),
    ("demand_slew_ratio", "slew / limit", "{:.2f}"),
    ("demand_stroke_ratio", "load line", "{:.2f}"),
    ("demand_power_W", "amp. power W", "{:.1f}"),
)
TUNING_TE_TOLERANCE_DB = 0.5 + 1e-9  # the TE rise the realistic presets were tuned under (tune_controllers.py)
_CI_KEYS = ("housing_acc_orders_change_db", "mount_force_rms_change_db", "shaft_y1_change_db", "dte_rms_change_db")
_LIMIT_RATIOS = ("demand_force_ratio", "demand_slew_ratio", "demand_stroke_ratio", "demand_power_ratio")


def rows_of_rig(rows: list[dict[str, Any]], rig: str) -> list[dict[str, Any]]:
    """The rows scored on ``rig`` (a row without a ``rig`` is the paper's)."""
    return [r for r in rows if (r.get("rig") or "paper") == rig]


def rigs_in(rows: list[dict[str, Any]]) -> list[str]:
    """The rigs of ``rows``, the realistic one first (the order of the report)."""
    present = {r.get("rig") or "paper" for r in rows}
    return [r for r in ("realistic", "paper") if r in present]


def operating_points_table(frequencies: list[float]) -> str:
    """Mesh frequency (Hz) and pinion speed (rpm) of this gear pair at each standard frequency."""
    from gear_env.rig import CONTROLLER_SAMPLE_RATE, operating_point

    out = ["| Omega | mesh frequency Hz | pinion speed rpm | samples per mesh period at 100 kHz |", "|---|---|---|---|"]
    for f in frequencies:
        hz, rpm = operating_point(f)
        out.append(f"| {f:g} | {hz:.0f} | {rpm:.0f} | {CONTROLLER_SAMPLE_RATE / hz:.1f} |")
    return "\n".join(out)


def _cell(a: dict[str, Any], key: str, fmt: str) -> str:
    v = number(a.get(key))
    if not math.isfinite(v):
        return "n/a"
    text = fmt.format(v)
    hw = number(a.get(key + "_ci95"))
    if key in _CI_KEYS and math.isfinite(hw):
        text += f" ± {hw:.1f}"
    if key == "mount_force_rms_change_db" and v > MOUNT_FORCE_RAISED_DB:
        text += " **raised**"
    if key in _LIMIT_RATIOS and v > 1.0 + 1e-6:  # at the limit (a slew-limited force) is not beyond it
        text = f"**{text}**"
    return text


def rig_table(rows: list[dict[str, Any]], group: str = "standard", markdown: bool = True) -> str:
    """The housing / shaft / TE / demand table of one rig's ``rows`` (seed means, ``± 95 %`` over seeds)."""
    sel = [r for r in rows if r["group"] == group]
    agg = aggregate(sel)
    labels = list(dict.fromkeys(r["label"] for r in sel))
    header = ["controller", "Omega", "seeds"] + [h for _, h, _ in RIG_COLUMNS] + ["filter stopped"]
    lines = []
    for f in sorted({float(r["frequency"]) for r in sel}):
        for lab in labels:
            a = agg.get((lab, f))
            if a is None:
                continue
            head = [lab, f"{f:g}", f"{a['n_ok']}/{a['n']}"]
            if a["n_ok"] == 0:
                lines.append(head + ["-"] * len(RIG_COLUMNS) + [a["status"]])
                continue
            stopped = f"{a['controller_diverged_n'] + a['diverged_n']}/{a['n_ok']}"
            lines.append(head + [_cell(a, k, fmt) for k, _, fmt in RIG_COLUMNS] + [stopped])
    if markdown:
        out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        return "\n".join(out + ["| " + " | ".join(c) + " |" for c in lines])
    widths = [max(len(str(x)) for x in col) for col in zip(header, *lines, strict=True)]
    fmt_line = "  ".join("{:<" + str(w) + "}" for w in widths)
    plain = [fmt_line.format(*header), fmt_line.format(*["-" * w for w in widths])]
    return "\n".join(plain + [fmt_line.format(*(c.replace("**", "") for c in cells)) for cells in lines])


def rig_best_sentence(rows: list[dict[str, Any]], reference: str, group: str = "standard") -> str:
    """The controller with the lowest housing acceleration at mesh orders 1-3 per frequency, TE not raised,
    and the change of its force into the ground."""
    sel = [r for r in rows if r["group"] == group]
    agg = aggregate(sel)
    controller = {r["label"]: r["controller"] for r in sel}
    parts = []
    for f in sorted({float(r["frequency"]) for r in sel}):
        best = best_tuned_point(agg, controller, f, "housing_acc_orders_change_db", exclude=(reference,))
        if best is None:
            parts.append(f"Omega = {f:g}: none")
            continue
        a = agg[(best[1], f)]
        mount = number(a.get("mount_force_rms_change_db"))
        parts.append(
            f"Omega = {f:g}: `{best[1]}`, {best[0]:+.1f} dB (TE {best[2]:+.1f} dB, mount force {mount:+.1f} dB)"
        )
    return (
        "**Best controller on the housing at transmission-error change <= 0 dB** (housing acceleration at "
        "mesh orders 1-3, seed means of the tuned points): " + "; ".join(parts) + "."
    )


def optimum_lines(rows: list[dict[str, Any]], reference: str, group: str = "standard") -> list[str]:
    """The realistic table's yardstick: the offline optimum periodic force on the housing at each frequency it
    is committed for (:func:`gear_bench.optimum_housing.realistic_optimum_row`: the piezo's force and slew
    limits, TE not raised), and how far the best adaptive controller is from it."""
    from gear_bench.optimum_housing import realistic_optimum_row

    sel = [r for r in rows if r["group"] == group]
    agg = aggregate(sel)
    controller = {r["label"]: r["controller"] for r in sel}
    out = []
    for f in sorted({float(r["frequency"]) for r in sel}):
        try:
            o = realistic_optimum_row(f, "housing", "piezo", 0.0)
        except (FileNotFoundError, ValueError):
            continue
        not_filters = (reference, "velocity-feedback", "rl")
        gap = ""
        for tolerance, words in ((TE_TOLERANCE_DB, "TE not raised"), (TUNING_TE_TOLERANCE_DB, "TE within +0.5 dB")):
            best = best_tuned_point(agg, controller, f, "housing_acc_orders_change_db", tolerance, not_filters)
            if best is not None:
                d = best[0] - o["housing_orders_change_db"]
                gap += (
                    f"; the best adaptive filter with {words}, `{best[1]}` ({best[0]:+.1f} dB), is {d:+.1f} dB from it"
                )
        out.append(
            f"Omega = {f:g}: the best periodic force (mesh orders 1-8, both actuators, the piezo's force and slew "
            f"limits, TE not raised; `gear_bench/optimum_housing.py`, checked in the env, seed 0) takes "
            f"{o['housing_orders_change_db']:+.1f} dB at orders 1-3 ({o['housing_acc_rms_change_db']:+.1f} dB in "
            f"total, mount force {o['mount_force_rms_change_db']:+.1f} dB, TE {o['te_change_db']:+.2f} dB, "
            f"{o['force_peak_N']:.0f} N peak){gap}."
        )
    return out
