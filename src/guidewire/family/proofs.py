"""The reachability table (``reports/generalisation/reachability.csv``, stage ``reachability``) as the
(arch seed, branch) pairs whose proof replayed: what the test evaluation draws its targets from."""

from __future__ import annotations

import csv
from pathlib import Path

from guidewire.config import ConfigError

COLUMNS = ("arch_seed", "vessel", "verified")
"""The columns read here (the table has more: :class:`guidewire.family.reach.BranchReach`)."""


def proven_branches(path: Path) -> set[tuple[int, str]]:
    """(arch seed, branch) pairs of ``path`` whose proof replayed; ConfigError naming a missing file or column."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: reachability table not found (run the stage reachability)")
    with open(path, newline="") as f:
        rows = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (rows.fieldnames or ())]
        if missing:
            raise ConfigError(f"{path}: no column {missing[0]!r} (not a reachability table)")
        return {(int(r["arch_seed"]), r["vessel"]) for r in rows if r["verified"] == "true"}
