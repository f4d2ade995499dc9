"""The paper's claims about the quality controller against the baseline, each checked on the paired
across-seed comparison of ``criteria.json`` (:mod:`guidewire.reports.seeds`): ``reports/claims.md`` and
``reports/claims.csv``.

A claim rests on one criterion and says in which direction the quality controller differs from the
baseline. Ours is the paired relative change (mean over training seeds s of quality_s / baseline_s - 1,
``<key>_rel`` of the comparison block) with its 95% percentile bootstrap interval over seeds; the verdict
reads that interval (:func:`verdict`). Forward motion is judged by how far it is from a free tip's 1:
abs(value - 1) per run (``forward_motion_all_pushes_deviation``), the paper's values likewise.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from guidewire.reports.seeds import REFERENCE, comparison_name, csv_number
from guidewire.reports.table import MISSING, PAPER_TABLE1, relative_change


@dataclass(frozen=True)
class Claim:
    """One of the paper's statements about the quality controller against the baseline."""

    text: str
    key: str
    """The criterion it rests on: a key of the comparison block."""
    higher: bool
    """The paper says the quality controller's value is higher (else lower) than the baseline's."""
    source: str
    """Where the paper says it."""
    paper_key: str | None = None
    """Its row of the paper's Tab. 1 (default: ``key``)."""
    deviation: bool = False
    """The paper's values enter as abs(value - 1)."""


CLAIMS: tuple[Claim, ...] = (
    Claim("lowers the mean contact force", "mean_contact_force_mN", False, "Abstract; Sec. 4"),
    Claim("lowers the max. contact force", "max_contact_force_mN", False, "Abstract; Sec. 4"),
    Claim("moves more smoothly (lower std of the translation speed)", "std_translation_mm_s", False, "Sec. 4"),
    Claim("withdraws more often", "n_withdrawals", True, "Sec. 3, 4"),
    Claim("withdraws less far", "withdrawal_distance_mm", False, "Tab. 1"),
    Claim("needs more time", "navigation_time_s", True, "Sec. 3, 4"),
    Claim("has a forward motion closer to 1 (lower abs(forward motion - 1); all pushes)",
          "forward_motion_all_pushes_deviation", False, "Sec. 4", "forward_motion_all_pushes", deviation=True),
    Claim("stays farther from the centerlines", "centerline_distance_mm", True, "Sec. 3"),
)
"""The paper's claims about the quality controller, in table order."""
HOLDS, OPPOSITE, NOT_SHOWN, NOT_MEASURED = "holds", "opposite", "not shown", "not measured"


def verdict(interval: Sequence[float] | None, higher: bool) -> str:
    """``holds`` if the interval of the relative change lies entirely on the claimed side of zero,
    ``opposite`` if entirely on the other side, ``not shown`` if it contains zero (or there is none)."""
    if interval is None:
        return NOT_SHOWN
    lo, hi = (interval[0], interval[1]) if higher else (-interval[1], -interval[0])
    if lo > 0:
        return HOLDS
    if hi < 0:
        return OPPOSITE
    return NOT_SHOWN


def paper_values(claim: Claim) -> tuple[float | None, float | None, float | None]:
    """The paper's baseline and quality values of the claim's criterion and its relative change."""
    base, quality = PAPER_TABLE1.get(claim.paper_key or claim.key, (None, None))
    if claim.deviation and base is not None:
        base, quality = abs(base - 1.0), abs(quality - 1.0)
    return base, quality, relative_change(quality, base)


def claim_rows(metrics_json: Mapping[str, Any], candidate: str = "quality",
               reference: str = REFERENCE) -> list[dict[str, Any]]:
    """One row per claim: the paper's numbers, our across-seed values, the paired relative change with its
    interval, and the verdict; empty when the candidate or the reference is missing."""
    comparison = metrics_json.get(comparison_name(candidate, reference))
    if comparison is None:
        return []
    rows = []
    for claim in CLAIMS:
        paper_base, paper_quality, paper_change = paper_values(claim)
        change, interval = comparison.get(f"{claim.key}_rel"), comparison.get(f"{claim.key}_rel_ci95")
        measured = f"{claim.key}_rel" in comparison and change is not None
        rows.append({
            "claim": claim.text, "criterion": claim.key, "direction": "higher" if claim.higher else "lower",
            "source": claim.source, "paper_baseline": paper_base, "paper_quality": paper_quality,
            "paper_change": paper_change, "baseline": metrics_json[reference].get(claim.key),
            "quality": metrics_json[candidate].get(claim.key), "change": change,
            "change_ci95": interval, "change_seeds": comparison.get(f"{claim.key}_rel_seeds"),
            "verdict": verdict(interval, claim.higher) if measured else NOT_MEASURED,
        })
    return rows


def _pct(x: float | None) -> str:
    return MISSING if x is None else f"{100 * x:+.0f}%"


def _interval_pct(interval: Sequence[float] | None) -> str:
    return MISSING if interval is None else f"[{100 * interval[0]:+.0f}, {100 * interval[1]:+.0f}]"


def _num(x: float | None) -> str:
    return MISSING if x is None else f"{x:.2f}"


def _change(change: float | None, interval: Sequence[float] | None) -> str:
    return _pct(change) if change is None or interval is None else f"{_pct(change)} {_interval_pct(interval)}"


def claims_markdown(rows: Sequence[Mapping[str, Any]], seeds: Sequence[int], episodes: int | None) -> str:
    """The claims table with a caption (how many seeds and episodes, how to read the verdicts)."""
    caption = (f"**Claims.** The paper's claims about the quality controller against the baseline, checked "
               f"over {len(seeds)} training seeds ({', '.join(map(str, seeds))}) of each, "
               f"{episodes if episodes is not None else MISSING} evaluation episodes per run. Ours: the paired "
               "relative change, mean over seeds of (quality_s / baseline_s - 1), with its 95% percentile "
               "bootstrap interval over seeds. Verdict: *holds* when the interval lies entirely on the claimed "
               "side of zero, *opposite* when entirely on the other side, *not shown* when it contains zero. "
               f"With {len(seeds)} seeds a percentile bootstrap interval is coarse (it spans about the range of "
               "the per-seed changes): *holds* means every seed agrees, not a precise 95% coverage. Paper: "
               "its Tab. 1, one run of each controller; forward motion as abs(value - 1).")
    header = ["Claim (quality vs baseline)", "Criterion", "Paper baseline", "Paper quality", "Change (paper)",
              "Ours baseline", "Ours quality", "Change (ours) [95% interval]", "Per seed", "Verdict", "Source"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        per_seed = ", ".join(_pct(x) for x in r["change_seeds"]) if r["change_seeds"] else MISSING
        cells = [r["claim"], f"`{r['criterion']}`", _num(r["paper_baseline"]), _num(r["paper_quality"]),
                 _pct(r["paper_change"]), _num(r["baseline"]), _num(r["quality"]),
                 _change(r["change"], r["change_ci95"]), per_seed, f"**{r['verdict']}**",
                 r["source"]]
        lines.append("| " + " | ".join(cells) + " |")
    if not rows:
        lines.append("| no quality and baseline controllers to compare |" + " – |" * (len(header) - 1))
    return caption + "\n\n" + "\n".join(lines) + "\n"


CLAIMS_COLUMNS = ("claim", "criterion", "direction", "source", "paper_baseline", "paper_quality", "paper_change",
                  "baseline", "quality", "change", "change_ci95_lo", "change_ci95_hi", "verdict")


def claims_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """The claims as CSV (:data:`CLAIMS_COLUMNS`; changes as fractions, undefined values empty)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CLAIMS_COLUMNS)
    for r in rows:
        lo, hi = r["change_ci95"] or (None, None)
        writer.writerow([r["claim"], r["criterion"], r["direction"], r["source"],
                         *(csv_number(r[k]) for k in ("paper_baseline", "paper_quality", "paper_change",
                                                       "baseline", "quality", "change")),
                         csv_number(lo), csv_number(hi), r["verdict"]])
    return out.getvalue()


__all__ = ["CLAIMS", "CLAIMS_COLUMNS", "Claim", "HOLDS", "NOT_MEASURED", "NOT_SHOWN", "OPPOSITE", "claim_rows",
           "claims_csv", "claims_markdown", "paper_values", "verdict"]
