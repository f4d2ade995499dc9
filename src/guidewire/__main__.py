"""Command line: ``python -m guidewire heuristic`` (scripted controller's success rate)."""

from __future__ import annotations

import argparse
import json
import sys

from guidewire.config import ConfigError, load_params


def _heuristic(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from guidewire.env import AorticArchEnv
    from guidewire.env.heuristic import HeuristicController

    params = load_params(args.params)
    env = AorticArchEnv(params=params)
    per_vessel: dict[str, list[bool]] = {}
    for seed in tqdm(range(args.seed, args.seed + args.episodes), desc="heuristic", unit="episode"):
        _, info = env.reset(seed=seed)
        controller = HeuristicController(env)
        for _ in range(params.env.max_episode_steps):
            _, _, terminated, truncated, info = env.step(controller.act())
            if terminated or truncated:
                break
        edge = int(env.arch.centerlines.closest(info["target_mm"]).edge[0])
        per_vessel.setdefault(env.arch.centerlines.edges[edge].vessel, []).append(bool(info["is_success"]))
    results = [s for v in per_vessel.values() for s in v]
    print(json.dumps({
        "episodes": len(results),
        "success_rate": sum(results) / len(results),
        "per_vessel": {v: {"episodes": len(s), "success_rate": sum(s) / len(s)} for v, s in sorted(per_vessel.items())},
    }, indent=1))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="guidewire", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    h = sub.add_parser("heuristic", help="success rate of the scripted heuristic controller")
    h.add_argument("--params", default="params.yaml")
    h.add_argument("--episodes", type=int, default=200)
    h.add_argument("--seed", type=int, default=0, help="first episode seed")
    h.set_defaults(run=_heuristic)
    args = parser.parse_args(argv)
    try:
        args.run(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
