"""How often the scripted heuristic (guidewire.env.heuristic) reaches its target on arches of the family,
by arch type and variant; prints one JSON object. A bound on what a learned controller can be asked to
reach only where it reaches everything.

    .venv/bin/python benchmarks/family_reach.py [--study generalisation/params.yaml] [--set training]
        [--arches 12] [--episodes 10]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict

import numpy as np

from guidewire.config import load_params
from guidewire.env import AorticArchEnv
from guidewire.env.heuristic import HeuristicController
from guidewire.family.config import load_study
from guidewire.family.sets import FamilySets


def heuristic_episode(env: AorticArchEnv, seed: int, max_steps: int) -> tuple[str, bool]:
    """One heuristic episode: the target's branch and whether it was reached."""
    env.reset(seed=seed)
    controller = HeuristicController(env)
    terminated = False
    for _ in range(max_steps):
        _, _, terminated, truncated, _ = env.step(controller.act())
        if terminated or truncated:
            break
    graph = env.arch.centerlines
    return graph.edges[int(graph.closest(env.target).edge[0])].vessel, bool(terminated)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--study", default="generalisation/params.yaml")
    parser.add_argument("--set", default="training", choices=("training", "selection", "test"))
    parser.add_argument("--arches", type=int, default=12)
    parser.add_argument("--episodes", type=int, default=10)
    args = parser.parse_args()
    params, study = load_params(args.params), load_study(args.study)
    family = FamilySets(params.geometry, study.family, study.sets)
    start = time.perf_counter()
    per_arch, by_kind, by_branch = [], defaultdict(list), defaultdict(list)
    for draw in family.arches(args.set)[: args.arches]:
        env = AorticArchEnv(params=params, arch=draw.arch)
        outcomes = [heuristic_episode(env, 1000 * draw.seed + i, params.env.max_episode_steps)
                    for i in range(args.episodes)]
        rate = float(np.mean([ok for _, ok in outcomes]))
        per_arch.append({"seed": draw.seed, "type": draw.arch_type, "variant": draw.variant, "success": rate})
        by_kind[f"{draw.arch_type} {draw.variant}"].append(rate)
        for vessel, ok in outcomes:
            by_branch[vessel].append(ok)
    print(json.dumps({
        "set": args.set, "arches": len(per_arch), "episodes_per_arch": args.episodes,
        "success": round(float(np.mean([a["success"] for a in per_arch])), 3),
        "arches_all_reached": sum(a["success"] == 1.0 for a in per_arch),
        "by_kind": {k: round(float(np.mean(v)), 3) for k, v in sorted(by_kind.items())},
        "by_branch": {k: round(float(np.mean(v)), 3) for k, v in sorted(by_branch.items())},
        "per_arch": per_arch, "wall_s": round(time.perf_counter() - start, 1),
    }))


if __name__ == "__main__":
    main()
