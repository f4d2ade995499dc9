"""What the generalist benchmarks share: the committed selection curve to compare with, and their output."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any


def committed_curve(name: str) -> dict[int, float]:
    """Selection success by step of the study's committed run of generalist ``name``."""
    with open(Path("reports/generalisation/curves") / f"{name}.csv") as f:
        return {int(r["step"]): float(r["success_rate"]) for r in csv.DictReader(f)}


def report(result: dict[str, Any], out: str | None) -> None:
    """Print ``result`` as one JSON object; also write it to ``out`` when given."""
    text = json.dumps(result)
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text + "\n")
    print(text)
