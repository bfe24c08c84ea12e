"""The claims C1-C10 against the paper's unstated displacement scale ``b_c``: ``gear-bench claims-scan``.

The paper never states ``b_c``, and its step sizes only mean something in it: the error the
filters see is ``y / b_c`` and the force unit ``m_1 b_c omega_n^2``, so a step ``mu`` acts as
``mu / b_c^2`` in SI. The scan runs only the claim tasks of :mod:`.catalog` (their literal
settings, the standard episodes and seeds, and the uncontrolled reference) at each scale of
:data:`SCALES_UM` (micrometres; the standard scale is 1 um) through the same planner, runner
and cache as ``gear-bench run`` (one ``plan_run(claims=True)`` per scale, with
``params={"displacement_scale": b}``), and judges every claim at every scale with the same
criteria. A scale's claim runs are exactly those of::

    gear-bench run --controllers none --episode 'params={"displacement_scale": 3e-06}'

It writes ``claims_scan.csv`` (claim x scale: verdict and numbers) and ``claims_scan.md``;
the report of ``gear-bench run`` adds a column "reproduced at b_c =" to its claims table when a
scan is in its folder (or given: ``gear-bench report DIR --claims-scan SCAN_DIR``).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from gear_bench.claims import catalog as claims_mod
from gear_bench.core.cache import atomic_write_text
from gear_bench.core.episodes import QUICK, REFERENCE_CONTROLLER, STANDARD
from gear_bench.core.options import parse_scales
from gear_bench.core.plan import episode_spec
from gear_bench.core.runner import Task
from gear_bench.standard.plan import plan_run
from gear_bench.standard.tables import claims_rows, load_rows

__all__ = ["SCALES_UM", "MANIFEST", "parse_scales", "plan_claims_scan", "scan_verdicts", "write_scan_report"]
__all__ += ["reproduced_at"]

SCALES_UM: tuple[float, ...] = (1.0, 3.0, 5.0, 10.0, 20.0, 30.0, 100.0)
MANIFEST = "claims_scan_manifest.json"
_MARK = {"reproduced": "**yes**", "not reproduced": "no", "not evaluated": "n/e"}


def plan_claims_scan(
    *, scales: Any = None, episode: dict[str, Any] | None = None, **settings: Any
) -> tuple[list[Task], dict[str, Any]]:
    """The tasks and manifest of ``gear-bench claims-scan``: the claim runs at every scale.

    ``settings``: ``quick``, ``seeds``, ``plugins``, ``reference`` as for :func:`gear_bench.standard.plan.plan_run`.
    Each manifest entry carries its ``scale_um``. A user's ``params`` in ``episode`` stay,
    with ``displacement_scale`` set per scale.
    """
    if "frequencies" in settings or "controllers" in settings:
        raise ValueError("the claims scan runs the claims' own controllers and frequencies")
    if settings.pop("rig", "paper") != "paper":
        raise ValueError("--rig: the claims are about the paper's rig; the claims scan runs on --rig paper only")
    scale_list = parse_scales(SCALES_UM if scales is None else scales, "scales")
    reference = settings.get("reference", REFERENCE_CONTROLLER)
    tasks: list[Task] = []
    entries: list[dict[str, Any]] = []
    manifest: dict[str, Any] = {}
    for b in scale_list:
        ep = dict(episode or {})
        ep["params"] = dict(ep.get("params") or {}) | {"displacement_scale": b / 1e6}
        t, manifest = plan_run(
            controllers=[reference], frequencies=claims_mod.ALL, episode=ep, claims=True, rig="paper", **settings
        )
        tasks += t
        entries += [e | {"scale_um": b} for e in manifest["tasks"]]
    base = episode_spec((QUICK if settings.get("quick") else STANDARD).spec, episode)
    manifest.update(kind="claims-scan", scales_um=list(scale_list), spec=base.to_dict(), tasks=entries)
    return tasks, manifest


def scan_verdicts(out: str | Path) -> tuple[dict[str, Any], dict[float, list[dict[str, Any]]]]:
    """The manifest and ``{scale_um: claim rows}`` of a scan folder (the rows of ``claims_rows``)."""
    manifest, rows = load_rows(out, MANIFEST)
    for entry, row in zip(manifest["tasks"], rows, strict=True):
        row["scale_um"] = entry["scale_um"]
    return manifest, {b: claims_rows([r for r in rows if r["scale_um"] == b]) for b in manifest["scales_um"]}


def _at(scales: list[float], verdicts: dict[float, str]) -> str:
    yes = [b for b in scales if verdicts[b] == "reproduced"]
    if yes:
        return "at " + ", ".join(f"{b:g}" for b in yes) + " um"
    pending = [b for b in scales if verdicts[b] == "not evaluated"]
    span = f"{min(scales):g}-{max(scales):g} um" if len(scales) > 1 else f"{scales[0]:g} um"
    return f"at no scale of {span}" + (
        f" (not evaluated at {', '.join(f'{b:g}' for b in pending)} um)" if pending else ""
    )


def write_scan_report(out: str | Path, progress: bool = True, figures: bool = True) -> str:
    """Write ``claims_scan.csv`` and ``claims_scan.md``; return the plain-text table."""
    out = Path(out)
    manifest, by_scale = scan_verdicts(out)
    scales = [float(b) for b in manifest["scales_um"]]
    claims = [c for c in by_scale[scales[0]]]
    with open(out / "claims_scan.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["claim", "scale_um", "verdict", "numbers"])
        for b in scales:
            for c in by_scale[b]:
                w.writerow([c["id"], f"{b:g}", claims_mod.VERDICT_WORDS[c["verdict"]], c["numbers"]])
    verdicts = {
        c["id"]: {b: claims_mod.VERDICT_WORDS[r["verdict"]] for b in scales for r in by_scale[b] if r["id"] == c["id"]}
        for c in claims
    }
    md = [
        "# The claims C1-C10 against the displacement scale b_c\n",
        "The paper never states its displacement scale `b_c`; the error the filters see is `y / b_c` and "
        "the force unit `m_1 b_c omega_n^2`, so a step size `mu` acts as `mu / b_c^2`. Each column judges "
        "the claims (same criteria as `gear-bench run`'s report) on the claim runs at that scale; the "
        f"standard scale is 1 um. Seeds {', '.join(map(str, manifest['seeds']))}, seed means.\n",
        "Run: `gear-bench claims-scan --scales " + ",".join(f"{b:g}" for b in scales) + "`; one scale alone: "
        "`gear-bench run --controllers none --episode 'params={\"displacement_scale\": 3e-06}'`.\n",
    ]
    head = ["claim"] + [f"{b:g} um" for b in scales] + ["reproduced"]
    md += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    text = ["  ".join(f"{h:<9}" for h in head)]
    for c in claims:
        v = verdicts[c["id"]]
        md.append(
            f"| **{c['id']}** {c['text']} | " + " | ".join(_MARK[v[b]] for b in scales) + f" | {_at(scales, v)} |"
        )
        text.append("  ".join(f"{x:<9}" for x in [c["id"], *(_MARK[v[b]].strip("*") for b in scales), _at(scales, v)]))
    refuted = [c["id"] for c in claims if all(v == "not reproduced" for v in verdicts[c["id"]].values())]
    md.append("\nNot reproduced at any scale: " + (", ".join(refuted) or "none") + ".\n")
    md.append("## The numbers behind each verdict\n")
    for c in claims:
        md += [f"### {c['id']}: {c['text']}\n", f"Criterion: {c['criterion']}.\n", "| b_c | verdict | numbers |"]
        md.append("|---|---|---|")
        md += [
            f"| {b:g} um | {verdicts[c['id']][b]} | {r['numbers']} |"
            for b in scales
            for r in by_scale[b]
            if r["id"] == c["id"]
        ]
        md.append("")
    atomic_write_text(out / "claims_scan.md", "\n".join(md))
    return "\n".join(text)


def reproduced_at(folder: str | Path | None) -> dict[str, str] | None:
    """``{claim id: "at 3, 5 um" | "at no scale of 1-100 um"}`` from a folder's ``claims_scan.csv`` (None: none)."""
    path = Path(folder) / "claims_scan.csv" if folder is not None else None
    if path is None or not path.is_file():
        return None
    verdicts: dict[str, dict[float, str]] = {}
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            verdicts.setdefault(r["claim"], {})[float(r["scale_um"])] = r["verdict"]
    return {cid: _at(sorted(v), v) for cid, v in verdicts.items()}
