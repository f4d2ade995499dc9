"""What the env on a set of arches costs (guidewire.family.env): loading the arch files, the first reset
on an arch (it builds that arch's simulation), a reset on an arch already built, and control steps per
second with the tracking observation against the paper's observation on one arch; prints one JSON object.

    .venv/bin/python benchmarks/family_env_speed.py [--arches data/generalisation/arches] [--steps 2000]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from guidewire.config import load_params
from guidewire.env import AorticArchEnv
from guidewire.family.config import load_study
from guidewire.family.env import ArchSetEnv
from guidewire.geometry import load_arch


def steps_per_s(env, steps: int, seed: int) -> float:
    """Control steps per second under a fixed random push-and-turn policy (episodes restarted as they end)."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    start = time.perf_counter()
    for i in range(steps):
        _, _, terminated, truncated, _ = env.step(rng.uniform([-0.3, -1.0], [1.0, 1.0]).astype(np.float32))
        if terminated or truncated or (i + 1) % 200 == 0:
            env.reset(seed=seed + i)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--study", default="generalisation/params.yaml")
    parser.add_argument("--arches", default="data/generalisation/arches")
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    params, study = load_params(args.params), load_study(args.study)
    files = [Path(args.arches) / "training" / f"{seed}.json" for seed in study.sets.seeds("training")]
    start = time.perf_counter()
    arches = [load_arch(f) for f in files]
    load_s = time.perf_counter() - start
    env = ArchSetEnv(params, "quality", arches, study.observation, cycle_arches=True)
    first = []
    for seed in range(1, 21):  # arches 1..20: each reset builds its arch's simulation
        start = time.perf_counter()
        env.reset(seed=seed)
        first.append(time.perf_counter() - start)
    again = []
    for seed in range(1, 21):
        start = time.perf_counter()
        env.reset(seed=seed)
        again.append(time.perf_counter() - start)
    single = AorticArchEnv(params=params, controller="quality", arch=arches[0])
    print(json.dumps({
        "arches": len(arches), "load_arch_files_s": round(load_s, 3),
        "first_reset_on_an_arch_ms": round(1000 * float(np.median(first)), 1),
        "reset_on_a_built_arch_ms": round(1000 * float(np.median(again)), 1),
        "steps_per_s_tracking_observation_200_arches": round(steps_per_s(env, args.steps, 0), 1),
        "steps_per_s_paper_observation_one_arch": round(steps_per_s(single, args.steps, 0), 1),
        "observation_size": {"tracking": int(env.observation_space.shape[0]),
                             "paper": int(single.observation_space.shape[0])},
    }))


if __name__ == "__main__":
    main()
