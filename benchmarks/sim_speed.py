"""Simulation speed on seeded rollouts that reach the branches, with wall contact; prints JSON.

The scripted heuristic controller drives each episode (it pushes up the aorta, turns the J-tip into the
target branch and backs up when stuck), so the wire is long and touches the walls as in real navigation.
Only ``env.step`` is timed (simulation, observation, reward), not the controller.

    .venv/bin/python benchmarks/sim_speed.py [--params params.yaml] [--episodes 10] [--repeats 5]

``--without-contact-readout`` registers no wire-wall collision handler, so pymunk calls no Python code
per contact: the same physics (the handler only reads impulses after the solver), no contact forces.
The difference to a normal run is what reading the forces costs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import pymunk

from guidewire.config import load_params
from guidewire.env import AorticArchEnv
from guidewire.env.heuristic import HeuristicController


def timed_rollouts(env: AorticArchEnv, seeds: list[int], max_steps: int) -> dict[str, float]:
    """Seconds in env.step and in reset, steps, contact share, for heuristic episodes on ``seeds``."""
    step_s = reset_s = 0.0
    steps = contact_steps = 0
    elements = []
    for seed in seeds:
        start = time.perf_counter()
        env.reset(seed=seed)
        reset_s += time.perf_counter() - start
        controller = HeuristicController(env)
        for _ in range(max_steps):
            action = controller.act()
            start = time.perf_counter()
            _, _, terminated, truncated, info = env.step(action)
            step_s += time.perf_counter() - start
            steps += 1
            contact_steps += info["contact_force_uN"] > 0
            elements.append(env.sim.n_elements)
            if terminated or truncated:
                break
    return {"step_s": step_s, "reset_s": reset_s, "steps": steps, "contact_steps": contact_steps,
            "mean_elements": float(np.mean(elements))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--without-contact-readout", action="store_true",
                        help="no post-solve callbacks (same physics, no contact forces): their cost")
    args = parser.parse_args()
    if args.without_contact_readout:
        pymunk.Space.on_collision = lambda self, *args, **kwargs: None
    params = load_params(args.params)
    env = AorticArchEnv(params=params)
    seeds = list(range(args.episodes))
    runs = [timed_rollouts(env, seeds, params.env.max_episode_steps) for _ in range(args.repeats)]
    speeds = [r["steps"] / r["step_s"] for r in runs]
    resets = [1000 * r["reset_s"] / args.episodes for r in runs]
    print(json.dumps({
        "control_steps_per_s": round(statistics.median(speeds), 1),
        "control_steps_per_s_all": [round(s, 1) for s in speeds],
        "reset_ms": round(statistics.median(resets), 2),
        "substeps": params.sim.substeps,
        "solver_iterations": params.sim.solver_iterations,
        "steps_per_repeat": runs[0]["steps"],
        "contact_step_share": round(runs[0]["contact_steps"] / runs[0]["steps"], 3),
        "mean_wire_elements": round(runs[0]["mean_elements"], 1),
        "contact_readout": not args.without_contact_readout,
    }))


if __name__ == "__main__":
    main()
