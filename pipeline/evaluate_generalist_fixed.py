"""Stage `evaluate_generalist_fixed@<generalist>` (generalisation/dvc.yaml): a generalist on the fixed arch of
``params.yaml``, on the main pipeline's final evaluation seeds (the episodes of `evaluate@<c>-<s>`), logged
to MCAP (every step) and rerun (the first ``evaluate.rerun_episodes``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from _cli import run_stage

import guidewire
from guidewire.config import ConfigError, load_params
from guidewire.control.evaluate import evaluation_seeds
from guidewire.control.runs import code_digest
from guidewire.family.config import load_study
from guidewire.family.evaluation import FixedArchSetup
from guidewire.geometry import load_arch
from guidewire.recording import McapRolloutWriter, RerunRolloutWriter, file_sha256
from guidewire.recording.parallel import rollout_episodes_parallel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--controller", required=True, help="a generalist (generalists.controllers)")
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--study", required=True)
    parser.add_argument("--arch", required=True, help="input: the fixed arch.json")
    parser.add_argument("--model", required=True, help="input: the generalist's best.zip")
    parser.add_argument("--mcap", required=True, help="output: every step of every episode")
    parser.add_argument("--rrd", required=True, help="output: rerun recording of the first episodes")
    args = parser.parse_args()

    params, study = load_params(args.params), load_study(args.study)
    if args.controller not in study.generalists.controllers:
        raise ConfigError(f"generalists.controllers: no generalist {args.controller!r}")
    if not Path(args.model).exists():
        raise ConfigError(f"{args.model}: model file not found (run the stage train_generalists)")
    arch = load_arch(args.arch)
    setup = FixedArchSetup(str(Path(args.params).resolve()), str(Path(args.study).resolve()),
                           str(Path(args.arch).resolve()), args.controller, str(Path(args.model).resolve()))
    code_version = f"{guidewire.__version__}+{code_digest()[:12]}"
    with McapRolloutWriter(args.mcap, arch=arch, params=params, controller=args.controller,
                           model_sha256=file_sha256(args.model), code_version=code_version) as log, \
         RerunRolloutWriter(args.rrd, arch=arch, params=params, controller=args.controller,
                            max_episodes=params.evaluate.rerun_episodes) as recording:
        episodes = rollout_episodes_parallel(setup, evaluation_seeds(params), writers=[log, recording],
                                             workers=params.evaluate.workers)
    print(f"{args.controller} on the fixed arch: {len(episodes)} episodes, success rate "
          f"{episodes['success'].mean():.3f} -> {args.mcap}, {args.rrd}")


if __name__ == "__main__":
    run_stage(main)
