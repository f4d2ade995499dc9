"""Command line: ``python -m guidewire heuristic`` (scripted controller's success rate),
``python -m guidewire score LOG.mcap [LOG2.mcap ...]`` (the paper's criteria of any rollout log) and
``python -m guidewire watch --controller heuristic|<name>`` (a controller's episodes in the rerun viewer)."""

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


DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"
"""Where a viewer started with ``rerun`` listens."""


def _watch(args: argparse.Namespace) -> None:
    """Stream a controller's episodes to a rerun viewer (spawned or running) or save them to an ``.rrd``,
    with the same logging code as the evaluation's recording (:class:`~guidewire.recording.rerun_io.EpisodeLogger`)."""
    import os
    import tempfile

    from guidewire.control.evaluate import HEURISTIC, EvaluationSetup
    from guidewire.geometry import build_arch
    from guidewire.io import run_name
    from guidewire.recording import rollout_episodes
    from guidewire.recording.rerun_io import EpisodeLogger, RerunRolloutWriter, live_stream

    if args.episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {args.episodes}")
    if args.controller == HEURISTIC and args.model:
        raise ConfigError("--model: the heuristic controller has no model")
    params = load_params(args.params)
    default_model = f"data/models/{run_name(args.controller, args.train_seed)}/best.zip"
    model = None if args.controller == HEURISTIC else args.model or default_model
    with tempfile.TemporaryDirectory(prefix="guidewire_watch_") as tmp:
        arch_path = args.arch
        if arch_path is None:  # the arch of the params, as the geometry stage builds it
            arch_path = Path(tmp) / "arch.json"
            arch_path.write_text(build_arch(params.geometry).to_json())
        setup = EvaluationSetup(str(args.params), str(arch_path), args.controller, model)
        if model is not None:
            setup.checked_model_path()
        env, policy = setup()
    arch = env.unwrapped.arch
    first = params.seed + params.evaluate.seed_offset if args.seed is None else args.seed
    seeds = range(first, first + args.episodes)
    if args.save:
        with RerunRolloutWriter(args.save, arch=arch, params=params, controller=args.controller,
                                max_episodes=args.episodes) as writer:
            episodes = rollout_episodes(env, policy, seeds, writers=[writer]).episodes
        where = str(args.save)
    else:
        # rr.spawn looks for the `rerun` executable on the PATH: the one beside this Python comes first.
        os.environ["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"
        rec = live_stream(arch, params, args.controller, connect=args.connect, spawn=args.connect is None)
        try:
            episodes = rollout_episodes(env, policy, seeds, writers=[EpisodeLogger(rec, arch=arch, params=params)])
            episodes = episodes.episodes
        finally:
            rec.flush()
            rec.disconnect()
        where = args.connect or "the spawned viewer"
    print(f"{args.controller}: {len(episodes)} episodes (seeds {first}..{first + args.episodes - 1}), "
          f"success rate {episodes['success'].mean():.3f} -> {where}")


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
    w = sub.add_parser("watch", help="a controller's episodes in the rerun viewer (live) or in an .rrd")
    w.add_argument("--controller", default="heuristic", help="heuristic, or a key of controllers: in the params")
    w.add_argument("--model", help="the controller's model (default data/models/<controller>-seed<S>/best.zip)")
    w.add_argument("--train-seed", type=int, default=0, help="S: which training seed's model (default 0)")
    w.add_argument("--params", default="params.yaml")
    w.add_argument("--arch", help="arch.json (default: built from the params)")
    w.add_argument("--episodes", type=int, default=5)
    w.add_argument("--seed", type=int, help="first episode seed (default: the first final-evaluation seed)")
    sink = w.add_mutually_exclusive_group()
    sink.add_argument("--spawn", action="store_true", help="start a viewer and stream to it (the default)")
    sink.add_argument("--connect", nargs="?", const=DEFAULT_VIEWER_URL, metavar="URL",
                      help=f"stream to a running viewer (default URL {DEFAULT_VIEWER_URL})")
    sink.add_argument("--save", type=Path, metavar="FILE.rrd", help="write a recording instead")
    w.set_defaults(run=_watch)
    args = parser.parse_args(argv)
    try:
        args.run(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
