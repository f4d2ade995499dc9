"""Command line: ``python -m guidewire heuristic`` (scripted controller's success rate) and
``python -m guidewire score LOG.mcap [LOG2.mcap ...]`` (the paper's criteria of any rollout log)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from guidewire.config import ConfigError, load_params


def _heuristic(args: argparse.Namespace) -> None:
    import gymnasium as gym

    import guidewire
    from guidewire.env.heuristic import heuristic_policy
    from guidewire.recording import rollout_episodes

    params = load_params(args.params)
    env = gym.make(guidewire.ENV_ID, params=params, max_episode_steps=params.env.max_episode_steps)
    seeds = range(args.seed, args.seed + args.episodes)
    episodes = rollout_episodes(env, heuristic_policy(env), seeds).episodes
    graph = env.unwrapped.arch.centerlines
    per_vessel: dict[str, list[bool]] = {}
    for x, y, success in episodes.select("target_x_mm", "target_y_mm", "success").rows():
        vessel = graph.edges[int(graph.closest((x, y)).edge[0])].vessel
        per_vessel.setdefault(vessel, []).append(bool(success))
    print(json.dumps({
        "episodes": len(episodes),
        "success_rate": float(episodes["success"].mean()),
        "per_vessel": {v: {"episodes": len(s), "success_rate": sum(s) / len(s)} for v, s in sorted(per_vessel.items())},
    }, indent=1))


def _column_names(paths: list[Path], controllers: list[str]) -> list[str]:
    """One column per log: its ``controller`` metadata, else the file stem; repeated names get the stem."""
    names = [c or p.stem for p, c in zip(paths, controllers)]
    return [f"{n} ({p.stem})" if names.count(n) > 1 else n for n, p in zip(names, paths)]


def _score(args: argparse.Namespace) -> None:
    from guidewire.criteria import criteria_json, read_logs
    from guidewire.reports.table import table1_markdown

    paths = [Path(p) for p in args.logs]
    rollouts = list(read_logs({str(p): p for p in paths}).values())
    names = _column_names(paths, [r.metadata.get("controller", "") for r in rollouts])
    criteria = criteria_json(dict(zip(names, rollouts)))
    print(table1_markdown(criteria, sources={n: str(p) for n, p in zip(names, paths)}, paper=False), end="")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="guidewire", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    h = sub.add_parser("heuristic", help="success rate of the scripted heuristic controller")
    h.add_argument("--params", default="params.yaml")
    h.add_argument("--episodes", type=int, default=200)
    h.add_argument("--seed", type=int, default=0, help="first episode seed")
    h.set_defaults(run=_heuristic)
    s = sub.add_parser("score", help="the paper's criteria (Tab. 1) of rollout logs in the guidewire.rollout/1 schema")
    s.add_argument("logs", nargs="+", metavar="LOG.mcap", help="rollout log(s); one table column each")
    s.set_defaults(run=_score)
    args = parser.parse_args(argv)
    try:
        args.run(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
