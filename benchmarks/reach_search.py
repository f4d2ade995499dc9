"""A stronger search on the branches the `reachability` stage left without a proof: Go-Explore with the
simulation's determinism as the "return" step (Ecoffet et al. 2021, Nature 590: 580-586).

The stage's search (guidewire.family.reach) runs whole episodes from the reset: the heuristic, then
attempts with random detours. This search keeps an archive of the states it has reached, as cells:
(the centerline edge nearest the tip, the path length to the target in ``--cell-mm`` bins, the tip's
rotation in quarter turns, the inserted length in ``--cell-mm`` bins), each with the shortest action
sequence that reached it. Every round picks a cell (more often the nearer the target and the less often
picked before), returns to it by replaying its actions from the reset (the simulation is deterministic;
the replayed steps count toward the budget), and explores ``--explore-steps`` steps from it: stretches
of 1-5 steps of the privileged heuristic (with a fresh stuck detector) or of one uniform random action.
A round that reaches the target within the episode's ``env.max_episode_steps`` is the proof; it counts
only after :func:`guidewire.family.reach.verify` replays it in a fresh env. Prints one JSON line per
branch and a summary; by default the unproven branches of ``reports/generalisation/reachability.json``.

    .venv/bin/python benchmarks/reach_search.py [--set test] [--budget-steps 12000] [--branches 200000:lcca ...]
        [--json benchmarks/results/reach_search/test.json]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from guidewire.config import load_params
from guidewire.env import AorticArchEnv
from guidewire.env.heuristic import HeuristicController
from guidewire.family.reach import distal_target, verify
from guidewire.family.report import read_arch_rows
from guidewire.family.results import target_label
from guidewire.geometry import load_arch


@dataclass
class Cell:
    actions: list[np.ndarray]
    """The shortest action sequence from the reset that reached this cell."""
    pathlength_mm: float
    picked: int = 0


@dataclass
class Search:
    env: AorticArchEnv
    target_mm: np.ndarray
    rng: np.random.Generator
    cell_mm: float
    explore_steps: int
    heuristic_share: float
    archive: dict[tuple[int, ...], Cell] = field(default_factory=dict)
    steps: int = 0

    def cell(self, info: dict) -> tuple[int, ...]:
        edge = int(self.env.arch.centerlines.closest(np.asarray(info["tip_mm"])).edge[0])
        quarter = int((self.env.sim.rotation_rad % (2 * np.pi)) // (np.pi / 2))
        return (edge, int(info["pathlength_mm"] // self.cell_mm), quarter,
                int(info["inserted_length_mm"] // self.cell_mm))

    def restore(self, actions: list[np.ndarray]) -> HeuristicController:
        """Reset to the target and replay ``actions``; a heuristic for the state reached (bend side read at reset)."""
        self.env.reset(seed=0, options={"target_mm": self.target_mm})
        controller = HeuristicController(self.env)
        for action in actions:
            self.env.step(action)
        self.steps += len(actions)
        return controller

    def pick(self, max_steps: int) -> Cell:
        cells = [c for c in self.archive.values() if len(c.actions) < max_steps - 1]
        pathlength = np.array([c.pathlength_mm for c in cells])
        weight = np.exp(-(pathlength - pathlength.min()) / (4 * self.cell_mm)) / np.sqrt(1.0 + np.array(
            [c.picked for c in cells]))
        chosen = cells[int(self.rng.choice(len(cells), p=weight / weight.sum()))]
        chosen.picked += 1
        return chosen

    def run(self, budget_steps: int) -> list[np.ndarray] | None:
        max_steps = self.env.params.env.max_episode_steps
        _, info = self.env.reset(seed=0, options={"target_mm": self.target_mm})
        self.archive[self.cell(info)] = Cell([], info["pathlength_mm"])
        while self.steps < budget_steps:
            start = self.pick(max_steps)
            controller = self.restore(start.actions)
            controller._best_pathlength, controller._since_progress = np.inf, 0  # a fresh stuck detector
            actions, left, held = list(start.actions), 0, None
            for _ in range(min(self.explore_steps, max_steps - len(actions))):
                if left == 0:
                    left = int(self.rng.integers(1, 6))
                    held = None if self.rng.uniform() < self.heuristic_share else \
                        self.rng.uniform(-1.0, 1.0, 2).astype(np.float32)
                action = controller.act() if held is None else held
                left -= 1
                _, _, terminated, truncated, info = self.env.step(action)
                self.steps += 1
                actions.append(np.asarray(action, dtype=np.float32))
                if terminated:
                    return actions
                if truncated:
                    break
                key = self.cell(info)
                known = self.archive.get(key)
                if known is None or len(actions) < len(known.actions):
                    self.archive[key] = Cell(list(actions), info["pathlength_mm"], 0 if known is None else known.picked)
        return None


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
    parser.add_argument("--cell-mm", type=float, default=4.0)
    parser.add_argument("--explore-steps", type=int, default=25)
    parser.add_argument("--heuristic-share", type=float, default=0.4)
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
        search = Search(env, target, np.random.default_rng(int(seed)), args.cell_mm, args.explore_steps,
                        args.heuristic_share)
        t0 = time.perf_counter()
        actions = search.run(args.budget_steps)
        proof = {"reached": actions is not None, "target_mm": target.tolist(),
                 "actions": [] if actions is None else [a.tolist() for a in actions]}
        row = {"branch": spec, "arch_type": info[int(seed)]["arch_type"], "variant": info[int(seed)]["variant"],
               "target": target_label(vessel, info[int(seed)]["variant"]),
               "proven": bool(actions is not None and verify(params, arch, proof)),
               "proof_steps": None if actions is None else len(actions), "search_steps": search.steps,
               "cells": len(search.archive), "seconds": round(time.perf_counter() - t0, 1)}
        rows.append(row)
        print(json.dumps(row), flush=True)
    by_target: dict[str, list[int]] = {}
    for r in rows:
        tally = by_target.setdefault(r["target"], [0, 0])
        tally[0] += r["proven"]
        tally[1] += 1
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
