"""Stage `figures`: learning curves -> paper Fig. 2; rollout logs on the arch -> paper Fig. 3 and the
rerun comparison recording of the same episode (every controller to the same target)."""

from __future__ import annotations

import argparse

from _cli import run_stage

from guidewire.config import load_params
from guidewire.criteria import read_logs
from guidewire.geometry import load_arch
from guidewire.io import staged_outputs
from guidewire.recording import write_comparison_rrd
from guidewire.reports.args import named_paths
from guidewire.reports.curves import read_best_step, read_curve
from guidewire.reports.figures import plot_learning_curves, plot_trajectories


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--arch", required=True, help="input: arch.json")
    parser.add_argument("--curve", action="append", required=True, metavar="NAME=PATH",
                        help="input: a controller's learning curve CSV (repeat)")
    parser.add_argument("--train-metrics", action="append", default=[], metavar="NAME=PATH",
                        help="input: a controller's training metrics JSON; its best_step is marked (repeat)")
    parser.add_argument("--log", action="append", required=True, metavar="NAME=PATH",
                        help="input: a controller's rollout log (repeat; same evaluation seeds)")
    parser.add_argument("--episode", type=int, default=None,
                        help="episode for Fig. 3 (default: the first one every controller reached)")
    parser.add_argument("--learning-curves", required=True, help="output: learning_curves.png")
    parser.add_argument("--trajectories", required=True, help="output: trajectories.png")
    parser.add_argument("--comparison", required=True, help="output: comparison.rrd (rerun)")
    parser.add_argument("--params", default="params.yaml", help="wire and target sizes for the recording")
    args = parser.parse_args()

    arch = load_arch(args.arch)
    curves = {name: read_curve(path) for name, path in named_paths(args.curve, "--curve").items()}
    best_steps = {name: read_best_step(path) for name, path in named_paths(args.train_metrics, "--train-metrics").items()}
    rollouts = read_logs(named_paths(args.log, "--log"))
    params = load_params(args.params)
    outputs = (args.learning_curves, args.trajectories, args.comparison)
    with staged_outputs(*outputs) as (curves_tmp, trajectories_tmp, comparison_tmp):
        plot_learning_curves(curves, curves_tmp, best_steps)
        episode = plot_trajectories(arch, rollouts, trajectories_tmp, episode=args.episode)
        write_comparison_rrd(comparison_tmp, arch, rollouts, episode=episode, params=params)
    print(f"figures: learning curves of {', '.join(curves)}; trajectories and comparison of episode {episode}")


if __name__ == "__main__":
    run_stage(main)
