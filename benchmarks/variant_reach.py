"""Which branches of one bovine form the reachability search proves: the `reachability` stage's search
(guidewire.family.reach: the heuristic, then attempts with random detours; each proof replayed) on the
first arches of a set that a family with the given variant shares draws as that form. Prints one JSON
object: per arch its type and, per branch, whether the replayed proof reached it and after how many
attempts; per branch the share proven.

    .venv/bin/python benchmarks/variant_reach.py --variant common_origin [--common-origin 0.25]
        [--lcca-from-bct 0.07] [--set test] [--arches 10] [--max-attempts 40]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict

import torch

from guidewire.config import load_params
from guidewire.family.anatomy import VARIANTS
from guidewire.family.config import load_study
from guidewire.family.reach import reach_arch, verify
from guidewire.family.sets import FamilySets


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--study", default="generalisation/params.yaml")
    parser.add_argument("--variant", required=True, choices=VARIANTS)
    parser.add_argument("--common-origin", type=float, default=0.25, help="variant share of the common origin")
    parser.add_argument("--lcca-from-bct", type=float, default=0.07, help="variant share of the LCCA from the BCT")
    parser.add_argument("--set", default="test", choices=("training", "selection", "test"))
    parser.add_argument("--arches", type=int, default=10)
    parser.add_argument("--max-attempts", type=int, default=40)
    args = parser.parse_args()
    torch.set_num_threads(1)
    params, study = load_params(args.params), load_study(args.study)
    shares = {"common_origin": args.common_origin, "lcca_from_bct": args.lcca_from_bct}
    family = FamilySets(params.geometry, study.family.model_copy(update={"variant_shares": shares}), study.sets)
    start = time.perf_counter()
    per_arch, proven = [], defaultdict(list)
    for seed in study.sets.seeds(args.set):
        if len(per_arch) == args.arches:
            break
        draw = family.draw(seed)
        if draw.variant != args.variant:
            continue
        branches = {}
        for result in reach_arch(params, draw.arch, seed, args.max_attempts):
            ok = bool(result["reached"]) and verify(params, draw.arch, result)
            branches[result["vessel"]] = {"proven": ok, "attempts": result["attempts"]}
            proven[result["vessel"]].append(ok)
        per_arch.append({"seed": seed, "type": draw.arch_type, "branches": branches})
        print(json.dumps(per_arch[-1]), flush=True)
    print(json.dumps({
        "set": args.set, "variant": args.variant, "variant_shares": shares, "arches": len(per_arch),
        "max_attempts": args.max_attempts,
        "proven_by_branch": {v: f"{sum(ok)} of {len(ok)}" for v, ok in sorted(proven.items())},
        "wall_s": round(time.perf_counter() - start, 1),
    }))


if __name__ == "__main__":
    main()
