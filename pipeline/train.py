"""Stage `train@<controller>`: SAC on guidewire/AorticArch-v0 -> best checkpoint, learning curve, metrics.

With ``train.parallel`` the first train stage also starts every other out-of-date controller in the
background (one core each); later train stages then only wait for theirs. See guidewire.control.runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from _cli import run_stage

from guidewire.config import load_params
from guidewire.control.runs import RunManager, exported_key, export_run
from guidewire.geometry import load_arch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--controller", required=True)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--arch", required=True, help="input: arch.json")
    parser.add_argument("--runs", default="data/train_runs", help="work directories of the training runs")
    parser.add_argument("--models", default="data/models", help="parent of every controller's model folder")
    parser.add_argument("--model-dir", required=True, help="output: this controller's model folder")
    parser.add_argument("--curve", required=True, help="output: learning curve CSV")
    parser.add_argument("--metrics", required=True, help="output: training metrics JSON (DVC metrics)")
    parser.add_argument("--timing", help="output: wall time and speed of the run (not a DVC metric)")
    args = parser.parse_args()

    params = load_params(args.params)
    params.controller(args.controller)
    load_arch(args.arch)  # a clear error now rather than in a background worker
    manager = RunManager(Path(args.runs), Path(args.params), Path(args.arch), params)
    if params.train.parallel:
        for other in params.controllers:
            if other != args.controller and exported_key(Path(args.models) / other) != manager.key(other):
                manager.ensure_started(other)
    manager.ensure_started(args.controller)
    manager.wait(args.controller)
    metrics = export_run(manager.workdir(args.controller), Path(args.model_dir), Path(args.curve),
                         Path(args.metrics), manager.key(args.controller),
                         Path(args.timing) if args.timing else None)
    print(f"{args.controller}: best success {metrics['best_success_rate']:.3f} at step {metrics['best_step']}, "
          f"{metrics['env_steps_per_s']:.0f} env steps/s")


if __name__ == "__main__":
    run_stage(main)
