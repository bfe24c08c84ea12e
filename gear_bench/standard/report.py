"""Turn cached runs into ``results.csv``, ``results.json``, figures and ``report.md``.

Everything written here is computed from the stored results of the runs listed in the
output folder's manifest (``run.json`` of ``gear-bench run``, ``sweep.json`` of
``gear-bench sweep``); no number is typed in. ``gear-bench report DIR`` rebuilds it all.
The rows and tables are made in :mod:`.tables`, the figures in :mod:`.figures`; this module
writes the report around them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from gear_bench.claims import catalog as claims_mod
from gear_bench.core.cache import atomic_write_text
from gear_bench.core.episodes import EpisodeSpec
from gear_bench.core.metrics import METRICS
from gear_bench.standard.figures import make_figures
from gear_bench.standard.rigs import (
    RIG_SENTENCES,
    operating_points_table,
    optimum_lines,
    rig_best_sentence,
    rig_table,
    rigs_in,
    rows_of_rig,
)
from gear_bench.standard.tables import (
    aggregate,
    best_sentence,
    build_rows,
    claims_rows,
    damping_line,
    load_manifest,
    load_rows,
    number,
    summary_table,
    write_tables,
)

__all__ = ["build_rows", "aggregate", "write_report", "summary_table", "load_manifest", "load_rows", "claims_rows"]


# the reason for the 1.05 verdicts (measured by benchmarks/quasi_periodic_analysis.py; docs/quasi_periodic.md)
QUASI_PERIODIC_NOTE = (
    "At Omega = 1.05 the uncontrolled motion is a self-excited torus (sidebands at +-0.092 mesh orders "
    "around the order-0.5 line, not locked to the mesh, born from the instability of the period-2 orbit) "
    "whose dynamics change when it is acted upon: the identified path's phase at order 0.5 moves by 110 "
    "degrees with the injection amplitude and by 116 degrees with the inner velocity feedback, and the notch "
    "weights wind up while the output is clipped (`notch-fxlms` |w| 7.9 -> 242, `vsmfxlms` 44 -> 1093 in 400 "
    "mesh periods; measured with identification version 2). The feedforward assumption of FxLMS is false "
    "there and the NLMS-notch filters saturate; with the identification aligned (version 3) the matrix-"
    "normalised notch of `vsmfxlms` with a small effort weight holds the torus, and the filter around an inner "
    "velocity feedback works best (see docs/quasi_periodic.md)."
)


def _seeds_note(n_seeds: int) -> list[str]:
    """The summary's note on the seeds and the 95 % intervals (none for one seed)."""
    if n_seeds < 2:
        return []
    return [
        f"Means over the {n_seeds} seeds; the dB columns of the error, DTE and mesh force give "
        f"mean ± the half-width of its 95 % interval, t_(0.975,{n_seeds - 1}) s / sqrt({n_seeds}) "
        "(s: the seeds' sample standard deviation). A seed picks the start on the attractor "
        "(seeded burn-in jitter), the initial perturbation and, with seeded identification, the "
        "identification excitation; three seeds are the fewest that give a spread at a third of "
        "five seeds' cost.\n"
    ]


def _timing(manifest: dict[str, Any], rows: list[dict[str, Any]]) -> list[str]:
    """The report's timing section: the last run's episodes and the episodes' own wall time."""
    md = ["## Timing\n"]
    ok = [r for r in rows if r["status"] == "ok"]
    if "run_wall_s" in manifest:
        jobs = manifest.get("jobs")
        workers = f"{jobs} worker{'s' if jobs != 1 else ''}" if isinstance(jobs, int) else "all cores"
        md.append(
            f"- last `gear-bench run`, its episodes: {manifest['run_wall_s']:.1f} s wall time on "
            f"{workers}, backend {manifest.get('backend')} "
            f"({manifest.get('n_computed', 0)} episodes computed, the rest from the cache; the tables "
            "and figures come on top)"
        )
    if ok:
        md.append(
            f"- episode wall time (reset + control loop), sum over all rows: "
            f"{sum(number(r.get('wall_s')) for r in ok):.1f} s; median samples/s "
            f"{np.nanmedian([number(r.get('samples_per_s')) for r in ok]):.3g}"
        )
    md.append("")
    return md


def write_report(
    out: str | Path, progress: bool = True, figures: bool = True, fronts: Any = None, claims_scan: Any = None
) -> str:
    """Write results and ``report.md`` for the run in ``out``; return the plain-text summary table.

    ``fronts`` / ``claims_scan``: folders of a ``gear-bench fronts`` / ``claims-scan`` result
    (default: ``out``); when one holds its result, the summary table starts with each
    controller's best point at TE change <= 0 dB, and the claims table says at which
    displacement scales each claim is reproduced. ``results.csv`` does not change.
    """
    from gear_bench.claims.scan import reproduced_at
    from gear_bench.fronts.report import load_headline

    out = Path(out)
    manifest, rows = load_rows(out, "run.json")
    headline = load_headline(fronts or out)
    scan = reproduced_at(claims_scan or out)
    write_tables(out, rows, "results")
    rigs = rigs_in(rows) or ["paper"]
    md = [f"# gear-bench report ({manifest['preset']})\n"]
    md.append(
        f"Frequencies {', '.join(f'{f:g}' for f in manifest['frequencies'])}; seeds "
        f"{', '.join(str(s) for s in manifest['seeds'])}; rigs {', '.join(rigs)}. Uncontrolled reference: the "
        f"same episode with controller `{manifest['reference']}`. What the frequencies mean for this gear pair "
        "(27 / 55 teeth):\n"
    )
    md.append(operating_points_table(manifest["frequencies"]) + "\n")
    if manifest.get("preset") == "quick":
        md.append("**Quick run**: short episodes and one seed, for smoke tests; do not draw conclusions.\n")
    printed: list[str] = []
    if "realistic" in rigs:
        md += _realistic_section(rows_of_rig(rows, "realistic"), manifest, printed)
    paper = rows_of_rig(rows, "paper")
    spec = EpisodeSpec.from_dict(_rig_spec_dict(manifest, "paper"))
    if "paper" in rigs:
        md += _paper_section(paper, manifest, spec, headline, str(fronts or out), printed)
    notes = _notes(rows, manifest)
    if notes:
        md.append("## Notes\n")
        md += [f"- {n}" for n in notes]
        md.append("")
    md.append("## Paper claims C1-C10\n")
    md.append(
        "Judged from the claim runs below (standard episodes, all seeds, seed means); the criterion "
        "of each verdict is stated. `diverged` = the plant left the physical range; `filter stopped` = "
        "the controller reported its filter diverged (it then stops and outputs nothing); `unstable` = "
        "either, or the last group's RMS > 6 dB above the episode's lowest.\n"
    )
    if not any(t.get("claim_run") for t in manifest["tasks"]):
        md.append("*The claim runs were not part of this run (`gear-bench run --claims`): no claim is judged.*\n")
    scan_head = " reproduced at b_c = |" if scan is not None else ""
    md.append("| claim | paper | criterion | numbers | verdict |" + scan_head)
    md.append("|---|---|---|---|---|" + ("---|" if scan is not None else ""))
    for c in claims_rows(rows):
        md.append(
            f"| **{c['id']}** {c['text']} | {c['figure']} | {c['criterion']} | {c['numbers']} | "
            f"**{claims_mod.VERDICT_WORDS[c['verdict']] if c['verdict'] is not None else _not_run(c)}** |"
            + (f" {scan.get(c['id'], 'not scanned')} |" if scan is not None else "")
        )
    if scan is not None:
        where = Path(claims_scan or out) / "claims_scan.md"
        md.append(f"\nThe last column: the claim at each displacement scale of `gear-bench claims-scan` ({where}).")
    md.append("\n" + damping_line(spec.env.params))
    if figures and paper:
        md.append("## Figures\n")
        md += make_figures(out, paper, manifest, progress)
    md += _timing(manifest, rows)
    md.append("## Metric definitions (gear_bench/metrics.py)\n")
    md.append("| column | variant | unit | definition |")
    md.append("|---|---|---|---|")
    for k, (variant, unit, text) in METRICS.items():
        md.append(f"| `{k}` | {variant} | {unit} | {text} |")
    md.append(
        "\nColumns `prepare_*` are the cost the controller's `prepare` reported (e.g. identification "
        "samples and injected force). Full rows: `results.csv`, `results.json`.\n"
    )
    atomic_write_text(out / "report.md", "\n".join(md))
    return "\n\n".join(printed)


def _paper_section(paper, manifest, spec, headline, fronts_dir: str, printed: list[str]) -> list[str]:
    """The paper rig's part of the report: its summary table (the paper's score ``y1``) and its housing side."""
    md: list[str] = []
    md.append("## Paper rig (seed means)\n")
    md.append(RIG_SENTENCES["paper"] + "\n")
    md.append(
        f"Episodes: {spec.describe()}. Error signal: the first sensor (`{spec.env.sensors[0]}`, "
        "dimensionless, b_c = 1 um: the paper's q2); step sizes are in this scale.\n"
    )
    md.append(best_sentence(paper, manifest["reference"], headline) + "\n")
    md += _seeds_note(len(manifest["seeds"]))
    if headline is not None:
        md.append(
            "The first two columns: the controller's best point at transmission-error change <= 0 dB "
            f"over its effort knob (`gear-bench fronts`, {fronts_dir}); the others: its tuned point.\n"
        )
    md.append(summary_table(paper, headline=headline) + "\n")
    md.append(
        "The same episodes on the housing side: the mount force is the bearing and actuator force into the "
        "rigid ground; the actuator demand is set against the realistic rig's piezo stack and amplifier (a "
        "ratio above 1 in bold: a real actuator cannot deliver it).\n"
    )
    md.append(rig_table(paper) + "\n")
    md.append(damping_line(spec.env.params))
    if any(abs(float(f) - 1.05) < 1e-9 for f in manifest["frequencies"]):
        md.append(QUASI_PERIODIC_NOTE + "\n")
    best = best_sentence(paper, manifest["reference"], headline).replace("**", "").replace("`", "")
    printed.append("Paper rig. " + best + "\n\n" + summary_table(paper, markdown=False, headline=headline))
    return md


def _rig_spec_dict(manifest: dict[str, Any], rig: str) -> dict[str, Any]:
    """The episode settings of ``rig`` in a run's manifest (older manifests: the one ``spec``)."""
    return (manifest.get("rig_specs") or {}).get(rig) or manifest["spec"]


def _realistic_section(rows: list[dict[str, Any]], manifest: dict[str, Any], printed: list[str]) -> list[str]:
    """The realistic rig's part of the report (its table first: what a rig that can be built shows)."""
    spec = EpisodeSpec.from_dict(_rig_spec_dict(manifest, "realistic"))
    best = rig_best_sentence(rows, manifest["reference"])
    md = ["## Realistic rig (seed means)\n", RIG_SENTENCES["realistic"] + "\n"]
    md.append(f"Episodes: {spec.describe()}.\n")
    md.append(best + "\n")
    md.append(
        "Columns: dB changes against the uncontrolled episode (negative is quieter; ± the 95 % interval over "
        "the seeds); the mount force flagged **raised** above +0.5 dB; the actuator demand against the stack "
        "and amplifier (ratios above 1 in bold: beyond what the actuator can deliver).\n"
    )
    md.append(rig_table(rows) + "\n")
    yardstick = optimum_lines(rows, manifest["reference"])
    if yardstick:
        md.append("**The yardstick** (an offline optimum, not a causal controller): " + " ".join(yardstick) + "\n")
    plain = best.replace("**", "").replace("`", "")
    printed.append("Realistic rig. " + plain + "\n\n" + rig_table(rows, markdown=False))
    return md


def _notes(rows: list[dict[str, Any]], manifest: dict[str, Any]) -> list[str]:
    notes = []
    for name in manifest.get("not_registered", []):
        notes.append(f"controller `{name}` is not registered in this installation: not run")
    seen = set()
    for r in rows:
        if r["status"] in ("skipped", "error", "missing") and (r["label"], r["status"], r["message"]) not in seen:
            seen.add((r["label"], r["status"], r["message"]))
            notes.append(f"`{r['label']}` at {r['frequency']:g} seed {r['seed']}: {r['status']} -- {r['message']}")
    return notes


def _not_run(claim: dict) -> str:
    """The verdict cell of a claim whose runs are missing: what it needs, not a failure."""
    return f"not run (needs {', '.join(claim.get('needs') or ['its runs'])})"
