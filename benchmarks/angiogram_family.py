"""The study's controllers on arches drawn at the angiograms' bovine shares, a form of which no training arch
has; prints one JSON object.

The committed study draws its whole bovine share (0.25) as the rarer form, the LCCA leaving the BCT, and no
common origin of BCT and LCCA; angiograms show the common origin in about 25% of patients and the LCCA from
the BCT in about 7% (README, the arch family). This draws ``--arches`` arches of the study's family at
those shares from seeds outside every set of the study (``--first-seed``; the study's sets start at 0,
100000 and 200000 and hold at most a few hundred), and runs ``--episodes`` episodes on each arch for each
controller (the study's generalists with their tracking observation, or the heuristic), with the models the
study committed, on two processes. With ``--reach`` it also runs the ``reachability`` stage's search on
every arch (each proof replayed) and reports success on the proven targets. Reported: success overall, by
variant, by target branch (the LCCA apart per form) and by arch type, with 95% Wilson intervals.

    .venv/bin/python benchmarks/angiogram_family.py [--arches 100] [--episodes 10] [--reach]
        [--controllers generalist_baseline generalist_quality] [--out FILE]
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium.wrappers import TimeLimit

from _generalists import report
from guidewire.config import Params, load_params
from guidewire.control.training import load_policy, mean_action
from guidewire.criteria import wilson_interval
from guidewire.env.heuristic import heuristic_policy
from guidewire.family.config import StudyConfig, load_study
from guidewire.family.evaluation import HeldOutArchEnv, reward_of
from guidewire.family.reach import reach_arch, verify
from guidewire.family.results import target_label
from guidewire.family.sets import FamilySets

ANGIOGRAM_SHARES = {"common_origin": 0.25, "lcca_from_bct": 0.07}
"""Variant shares of the family at the angiograms' frequencies (README: the arch family)."""
RESET_SEED_BASE = 50_000_000
"""Episode j on arch a resets with seed RESET_SEED_BASE + 100 a + j: seeds no stage uses."""


def family_draws(params: Params, study: StudyConfig, first_seed: int, count: int) -> list[Any]:
    family = FamilySets(params.geometry, study.family.model_copy(update={"variant_shares": ANGIOGRAM_SHARES}),
                        study.sets)
    return [family.draw(seed) for seed in range(first_seed, first_seed + count)]


def target_vessel(arch, target_mm: np.ndarray) -> str:
    graph = arch.centerlines
    return graph.edges[int(graph.closest(target_mm).edge[0])].vessel


def run_controller(job: tuple[str, str, str, int, int, int]) -> list[dict[str, Any]]:
    """Every episode of one controller: arch index, reset seed, target branch, success, steps."""
    params_path, study_path, controller, first_seed, count, episodes = job
    torch.set_num_threads(1)
    params, study = load_params(params_path), load_study(study_path)
    draws = family_draws(params, study, first_seed, count)
    seeds = [(a, RESET_SEED_BASE + 100 * a + j) for a in range(count) for j in range(episodes)]
    generalist = controller in study.generalists.controllers
    env = HeldOutArchEnv(params, reward_of(controller, params, study), [d.arch for d in draws], study,
                         {seed: a for a, seed in seeds}, paper_observation=not generalist)
    env = TimeLimit(env, max_episode_steps=params.env.max_episode_steps)
    if controller == "heuristic":
        policy = heuristic_policy(env)
    else:
        model = Path("data/generalisation/models") / controller / "best.zip"
        policy = mean_action(load_policy(model, params.sac.algorithm))
    rows = []
    for a, seed in seeds:
        observation, _ = env.reset(seed=seed)
        vessel = target_vessel(draws[a].arch, env.unwrapped.target)
        for step in range(1, params.env.max_episode_steps + 1):
            observation, _, terminated, truncated, _ = env.step(policy(observation))
            if terminated or truncated:
                break
        rows.append({"arch": a, "seed": seed, "vessel": vessel, "success": bool(terminated), "steps": step})
    return rows


def reach_arches(job: tuple[str, str, int, int, list[int]]) -> dict[tuple[int, str], bool]:
    """(arch index, branch) -> whether the search reached it and its replay confirmed it."""
    params_path, study_path, first_seed, count, indices = job
    torch.set_num_threads(1)
    params, study = load_params(params_path), load_study(study_path)
    draws = family_draws(params, study, first_seed, count)
    proven = {}
    for a in indices:
        for result in reach_arch(params, draws[a].arch, first_seed + a, study.reachability.max_attempts):
            proven[(a, result["vessel"])] = bool(result["reached"]) and verify(params, draws[a].arch, result)
    return proven


def rate(rows: list[dict[str, Any]]) -> dict[str, Any]:
    wins = sum(r["success"] for r in rows)
    return {"episodes": len(rows), "success": round(wins / len(rows), 4) if rows else None,
            "ci95": [round(bound, 4) for bound in wilson_interval(wins, len(rows))] if rows else None}


def grouped(rows: list[dict[str, Any]], key) -> dict[str, Any]:
    groups = defaultdict(list)
    for r in rows:
        groups[key(r)].append(r)
    return {name: rate(group) for name, group in sorted(groups.items())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--study", default="generalisation/params.yaml")
    parser.add_argument("--controllers", nargs="+", default=["generalist_baseline", "generalist_quality"])
    parser.add_argument("--arches", type=int, default=100)
    parser.add_argument("--episodes", type=int, default=10, help="episodes per arch (at most 100)")
    parser.add_argument("--first-seed", type=int, default=400_000)
    parser.add_argument("--reach", action="store_true", help="also prove each arch's targets reachable")
    parser.add_argument("--out", help="also write the JSON object here")
    args = parser.parse_args()
    start = time.perf_counter()
    params, study = load_params(args.params), load_study(args.study)
    taken = {s for name in ("training", "selection", "test") for s in study.sets.seeds(name)}
    if taken & set(range(args.first_seed, args.first_seed + args.arches)):
        raise SystemExit(f"--first-seed {args.first_seed}: seeds overlap the study's arch sets")
    draws = family_draws(params, study, args.first_seed, args.arches)
    arch = {a: {"seed": args.first_seed + a, "variant": d.variant, "type": d.arch_type}
            for a, d in enumerate(draws)}
    jobs = [(args.params, args.study, c, args.first_seed, args.arches, args.episodes) for c in args.controllers]
    with ProcessPoolExecutor(max_workers=2) as pool:
        episodes = dict(zip(args.controllers, pool.map(run_controller, jobs)))
        proven: dict[tuple[int, str], bool] = {}
        if args.reach:
            halves = [list(range(args.arches))[k::2] for k in range(2)]
            for part in pool.map(reach_arches, [(args.params, args.study, args.first_seed, args.arches, h)
                                                for h in halves]):
                proven.update(part)
    result: dict[str, Any] = {
        "variant_shares": ANGIOGRAM_SHARES, "arch_seeds": [args.first_seed, args.first_seed + args.arches - 1],
        "arches": args.arches, "episodes_per_arch": args.episodes,
        "arches_by_variant": {v: sum(a["variant"] == v for a in arch.values())
                              for v in sorted({a["variant"] for a in arch.values()})},
        "controllers": {},
    }
    for controller, rows in episodes.items():
        for r in rows:
            r["label"] = target_label(r["vessel"], arch[r["arch"]]["variant"])
        block = {**rate(rows),
                 "by_variant": grouped(rows, lambda r: arch[r["arch"]]["variant"]),
                 "by_target": grouped(rows, lambda r: r["label"]),
                 "by_type": grouped(rows, lambda r: arch[r["arch"]]["type"])}
        if args.reach:
            block["proven_reachable"] = rate([r for r in rows if proven[(r["arch"], r["vessel"])]])
        result["controllers"][controller] = block
    if args.reach:
        result["reachability"] = {
            "branches": len(proven), "proven": sum(proven.values()),
            "unproven": sorted(f"{args.first_seed + a}:{target_label(v, arch[a]['variant'])}"
                               for (a, v), ok in proven.items() if not ok)}
    result["wall_s"] = round(time.perf_counter() - start, 1)
    report(result, args.out)


if __name__ == "__main__":
    main()
