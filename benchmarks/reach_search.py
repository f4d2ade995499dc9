"""The `reachability` stage's archive phase (Go-Explore, :class:`guidewire.family.reach.ArchiveSearch`) alone on
chosen branches, with its budget and cell settings as options: how far a larger budget or other cells get on
the branches the stage left without a proof.

Each branch gets a fresh env and the archive phase seeded by its arch's seed (as in the stage); a proof
counts only after :func:`guidewire.family.reach.verify` replays it in a fresh env. Prints one JSON line per
branch and a summary; by default the unproven branches of ``reports/generalisation/reachability.json``.

    .venv/bin/python benchmarks/reach_search.py [--set test] [--budget-steps 12000] [--branches 200000:lcca ...]
        [--json benchmarks/results/reach_search/test.json]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from guidewire.config import load_params
from guidewire.env import AorticArchEnv
from guidewire.family.reach import CELL_MM, DISTAL_INSET_MM, EXPLORE_STEPS, HEURISTIC_SHARE, ArchiveSearch, \
    distal_target, reached_by_target, verify
from guidewire.family.report import read_arch_rows
from guidewire.geometry import load_arch


def _depth(search: ArchiveSearch, edge: int, target_s_mm: float) -> dict[str, float | None]:
    """How far along the target's centerline edge the search got: the deepest arc length [mm] of an archived
    cell nearest that edge (its path length to the target subtracted from the target's), None if none was."""
    on_edge = [c.pathlength_mm for key, c in search.archive.items() if key[0] == edge]
    return {"target_s_mm": round(target_s_mm, 1),
            "deepest_s_mm": round(target_s_mm - min(on_edge), 1) if on_edge else None,
            "closest_pathlength_mm": round(min(c.pathlength_mm for c in search.archive.values()), 1)}


def unproven(summary_path: Path, name: str) -> list[str]:
    return json.loads(summary_path.read_text())[name]["unreached"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--set", default="test", choices=("training", "selection", "test"))
    parser.add_argument("--arches", default="data/generalisation/arches")
    parser.add_argument("--arch-table", default="reports/generalisation/arch_sets.csv")
    parser.add_argument("--summary", default="reports/generalisation/reachability.json")
    parser.add_argument("--branches", nargs="*", help="arch seed:vessel; default: the set's unproven branches")
    parser.add_argument("--budget-steps", type=int, default=12000, help="simulation steps per branch, replays included")
    parser.add_argument("--cell-mm", type=float, default=CELL_MM)
    parser.add_argument("--explore-steps", type=int, default=EXPLORE_STEPS)
    parser.add_argument("--heuristic-share", type=float, default=HEURISTIC_SHARE)
    parser.add_argument("--json", help="also write the summary here")
    args = parser.parse_args()
    torch.set_num_threads(1)
    params = load_params(args.params)
    info = read_arch_rows(Path(args.arch_table))
    branches = args.branches or unproven(Path(args.summary), args.set)
    rows, start = [], time.perf_counter()
    for spec in branches:
        seed, vessel = spec.split(":")
        arch = load_arch(Path(args.arches) / args.set / f"{seed}.json")
        region = next(r for r in arch.target_regions if r.vessel == vessel)
        env = AorticArchEnv(params=params, controller=next(iter(params.controllers)), arch=arch)
        target = distal_target(arch, region)
        search = ArchiveSearch(env, target, np.random.default_rng(int(seed)), args.cell_mm,
                               args.explore_steps, args.heuristic_share)
        t0 = time.perf_counter()
        actions = search.run(args.budget_steps)
        proof = {"reached": actions is not None, "target_mm": target.tolist(),
                 "actions": [] if actions is None else [a.tolist() for a in actions]}
        row = {"branch": spec, "arch_type": info[int(seed)]["arch_type"], "variant": info[int(seed)]["variant"],
               "vessel": vessel,
               "proven": bool(actions is not None and verify(params, arch, proof)),
               "proof_steps": None if actions is None else len(actions), "search_steps": search.steps,
               "cells": len(search.archive), **_depth(search, region.edge, region.s_max_mm - DISTAL_INSET_MM),
               "seconds": round(time.perf_counter() - t0, 1)}
        rows.append(row)
        print(json.dumps(row), flush=True)
    by_target = reached_by_target(rows, proven_key="proven")
    result = {
        "set": args.set, "budget_steps": args.budget_steps, "cell_mm": args.cell_mm,
        "explore_steps": args.explore_steps, "heuristic_share": args.heuristic_share,
        "branches": len(rows), "proven": sum(r["proven"] for r in rows),
        "proven_by_target": {k: f"{v[0]} of {v[1]}" for k, v in by_target.items()},
        "proven_by_type": dict(Counter(r["arch_type"] for r in rows if r["proven"])),
        "seconds": round(time.perf_counter() - start, 1), "torch": torch.__version__, "rows": rows,
    }
    print(json.dumps({k: v for k, v in result.items() if k != "rows"}))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
