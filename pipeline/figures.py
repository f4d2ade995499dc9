"""Stage `figures`: learning curves of every controller and training seed -> paper Fig. 2; rollout logs on
the arch -> paper Fig. 3 and the rerun comparison recording of the same episode (every controller to the
same target)."""

from __future__ import annotations

import argparse

from _cli import run_stage

from guidewire.config import load_params
from guidewire.criteria import read_logs
from guidewire.geometry import load_arch
from guidewire.io import staged_outputs
from guidewire.recording import write_comparison_rrd
from guidewire.reports.args import named_paths, run_files
from guidewire.reports.curves import read_best_step, read_curve
from guidewire.reports.figures import plot_learning_curves, plot_trajectories


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml",
                        help="controllers and train.seeds (the runs to draw); wire and target sizes")
    parser.add_argument("--arch", required=True, help="input: arch.json")
    parser.add_argument("--curves", required=True,
                        help="input: folder of learning curves <controller>-seed<s>.csv, one per run")
    parser.add_argument("--train-metrics", required=True,
                        help="input: folder of training metrics train_<controller>-seed<s>.json; best_step is marked")
    parser.add_argument("--log", action="append", required=True, metavar="NAME=PATH",
                        help="input: a controller's rollout log (repeat; same evaluation seeds)")
    parser.add_argument("--episode", type=int, default=None,
                        help="episode for Fig. 3 (default: the first one every controller reached)")
    parser.add_argument("--learning-curves", required=True, help="output: learning_curves.png")
    parser.add_argument("--trajectories", required=True, help="output: trajectories.png")
    parser.add_argument("--comparison", required=True, help="output: comparison.rrd (rerun)")
    args = parser.parse_args()

    params = load_params(args.params)
    controllers, seeds = list(params.controllers), params.train.seeds
    curve_files = run_files(args.curves, "{run}.csv", controllers, seeds)
    metric_files = run_files(args.train_metrics, "train_{run}.json", controllers, seeds)
    curves = {c: {s: read_curve(path) for s, path in runs.items()} for c, runs in curve_files.items()}
    best_steps = {c: {s: read_best_step(path) for s, path in runs.items()} for c, runs in metric_files.items()}
    arch = load_arch(args.arch)
    rollouts = read_logs(named_paths(args.log, "--log"))
    outputs = (args.learning_curves, args.trajectories, args.comparison)
    with staged_outputs(*outputs) as (curves_tmp, trajectories_tmp, comparison_tmp):
        plot_learning_curves(curves, curves_tmp, best_steps)
        episode = plot_trajectories(arch, rollouts, trajectories_tmp, episode=args.episode)
        write_comparison_rrd(comparison_tmp, arch, rollouts, episode=episode, params=params)
    print(f"figures: learning curves of {', '.join(controllers)} over training seeds "
          f"{', '.join(map(str, seeds))}; trajectories and comparison of episode {episode}")


if __name__ == "__main__":
    run_stage(main)
